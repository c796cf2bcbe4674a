"""ergoshort: ergonomics-guided apartment layout generation (GPT-2 over plan token sequences)."""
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
