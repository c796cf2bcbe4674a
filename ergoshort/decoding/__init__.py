"""The constrained decoder, as a package of small rules (docs/decoding.md).

config      the frozen `DecoderConfig`, its presets (`CONSTRAINED`, `BEST_OF`) and cache key
grid        pure, batched free-space geometry on the 256 grid
state       the decoding state as data, and `advance`
rules/      one module per rule family: path, closing, capacity, programme, preferences, rectangle
masks       the rules combined per phase of the grammar (writes no state)
backtrack   the retry and give-back policy: its decisions, and what it keeps once a row went back
stages      the stage contract: each rule a stage returning instructions, in one declared order
sampling    argmax, or a draw at a temperature with top-p
cache       prompts into a batch, the rewinding KV cache
loop        the decoding loop: applies the stages' instructions (the only place that rewinds), refill
processor   a transformers `LogitsProcessor` for plain constrained greedy / sampling
stepper     `PlanState`: the decoder stepped by hand
"""
from .config import BEST_OF, CONSTRAINED, RULESET_VERSION, DecoderConfig  # noqa: F401
from .loop import Prompts  # noqa: F401
from .stepper import PlanState  # noqa: F401
