"""The decoder's rules as a transformers `LogitsProcessor`, for plain constrained greedy decoding
or sampling through `model.generate(logits_processor=...)`.

transformers' loop cannot go back, so this adapter has no rollback, no give-back, no row refill
and none of the tiling rules' rooms (a grown room is written again; a last region is forced): a
row that gets stuck ends its plan there (EOS). Where the package's own loop
(`loop.py`) needs none of those, both write the same plans.

    proc = ConstrainedProcessor([boundary], prompt_length=len(ids))
    out = model.generate(torch.tensor([ids]), logits_processor=LogitsProcessorList([proc]),
                         do_sample=False, max_length=320, eos_token_id=tk.EOS, pad_token_id=tk.PAD)
"""
from __future__ import annotations

import torch
from transformers import LogitsProcessor

from ..core import tokens as tk
from .config import DecoderConfig
from .masks import step_masks
from .rules.capacity import Memo
from .backtrack import advance_rows
from .state import DecodeState


class ConstrainedProcessor(LogitsProcessor):
    """Masks each step's scores to the tokens the rules allow. `boundaries`: one per row (grid
    units); `prompt_length`: tokens of the (unpadded) prompts, which end with the front door."""

    def __init__(self, boundaries: list, prompt_length: int, config: DecoderConfig | None = None,
                 max_len: int = tk.CONTEXT_LENGTH, device="cpu"):
        self.config = config or DecoderConfig()
        self.state = DecodeState.start(boundaries, self.config, device)
        self.memo, self.step = Memo(), None
        self.prompt_length, self.max_len = prompt_length, max_len

    def __call__(self, input_ids: torch.LongTensor, scores: torch.FloatTensor) -> torch.FloatTensor:
        if input_ids.shape[1] > self.prompt_length:          # the token chosen last step
            advance_rows(self.state, self.memo, self.step, input_ids[:, -1])
        top = scores.argmax(-1)
        remaining = torch.full_like(top, self.max_len - input_ids.shape[1])
        self.step = step_masks(self.state, self.memo, remaining, top)
        ok = self.step.ok.clone()
        ok[self.step.stuck] = False                           # no rollback here: a stuck row ends
        ok[self.step.stuck, tk.EOS] = True
        return scores.masked_fill(~ok, float("-inf"))
