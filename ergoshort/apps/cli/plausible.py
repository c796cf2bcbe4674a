"""`python -m ergoshort plausible`: learn the plausible programme (counts per size, rooms on the outline) from a training split."""
from __future__ import annotations

from ..guard import UsageError, bounded, check_output, positive_int
from .common import percentile


def _plausible_args(p):
    p.add_argument("--data", default="data/rplan", help="prepared folder with train.jsonl")
    p.add_argument("--limit", type=positive_int, default=20000, help="training plans sampled (seeded)")
    p.add_argument("--percentile", type=percentile, default=99.0, help="of the room count per type and band")
    p.add_argument("--bands", type=bounded(int, 1, 20), default=5, help="bands of boundary area (quantiles, 1 to 20)")
    p.add_argument("--out", default=None, help="default: the shipped ergoshort/pretrained/plausible.json")
    p.add_argument("--force", action="store_true", help="replace an existing file (the shipped one included)")


def _plausible(a) -> int:
    """The plausible programme (rooms always there, counts per size, rooms on the outline, rare
    types), learned from the training split."""
    import json
    import random
    from pathlib import Path

    from ...core import paths
    from ...core.plan import atomic_write, read_jsonl
    from ...knowledge.plausible import learn_plausible
    train = paths.split_file("train", a.data)
    out = check_output(Path(a.out) if a.out else paths.PRETRAINED / "plausible.json", a.force, inputs=[train])
    plans = read_jsonl(train)
    if not plans:
        raise UsageError(f"{train}: holds no plans")
    random.Random(0).shuffle(plans)
    learned = learn_plausible(plans[: a.limit], a.bands, a.percentile)
    atomic_write(out, [json.dumps(learned.to_dict(), indent=2) + "\n"])
    print(f"wrote {out}")
    return 0


COMMAND = ('plausible', 'learn the plausible programme (counts per size, rooms on the outline) from a training split',
           _plausible_args, _plausible)
