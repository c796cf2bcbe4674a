"""ergoshort: ergonomics-guided apartment layout generation (GPT-2 over plan token sequences).

The public API is here; the package's layers are in docs/architecture.md.

>>> import ergoshort
>>> model = ergoshort.load_pretrained("ergo")                                   # doctest: +SKIP
>>> plans = ergoshort.generate(model, prompts, decoding="constrained")          # doctest: +SKIP
>>> print(ergoshort.evaluate([r.plan for r in plans]))                          # doctest: +SKIP
"""
from .core.plan import FloorPlan, FrontDoor, PlanError, Room, RoomType, read_jsonl, write_jsonl  # noqa: F401

__version__ = "0.1.0"


def explain(plan):
    """Where a plan's ergonomic cost comes from (`ergoshort.apps.explain.explain`)."""
    from .apps.explain import explain as _explain
    return _explain(plan)


def load_pretrained(name: str = "ergo", device: str = "cpu"):
    """A shipped model by name ('ergo' or 'ce'), or a run folder path."""
    from .training.model import load_model
    return load_model(name, device=device)


def generate(model, prompts=None, config=None, **settings):
    """Plans from `model` for each prompt's boundary and door (`ergoshort.generation.generate.generate`:
    `config` a `GenerateConfig`, or its fields and the decoder's as keywords)."""
    from .generation.generate import generate as _generate
    return _generate(model, prompts, config, **settings)


def evaluate(plans, protocol: str = "paper"):
    """Table 1's metrics of plans (`ergoshort.evaluation.metrics.evaluate`; None for a plan that
    did not parse)."""
    from .evaluation.metrics import evaluate as _evaluate
    return _evaluate(plans, protocol)
