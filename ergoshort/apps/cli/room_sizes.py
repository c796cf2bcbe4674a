"""`python -m ergoshort room-sizes`: learn the decoder's minimum room sizes from a training split."""
from __future__ import annotations

from ..guard import UsageError, check_output, positive_int
from .common import percentile


MIN_ROOM_SIZE_PLANS = 300     # a percentile per room type, and some types are in one plan in ten


def _room_sizes_args(p):
    p.add_argument("--data", default="data/rplan", help="prepared folder with train.jsonl")
    p.add_argument("--limit", type=positive_int, default=2000, help="training plans sampled (seeded)")
    p.add_argument("--percentile", type=percentile, default=1.0)
    p.add_argument("--out", default=None, help="default: the shipped ergoshort/pretrained/room_sizes.json")
    p.add_argument("--force", action="store_true", help="replace an existing file (the shipped one included)")


def _room_sizes(a) -> int:
    """The decoder's per-type minimum room area and width, learned from the training split."""
    import json
    import random
    from pathlib import Path

    from ...core import paths
    from ...decoding.room_sizes import learn_room_sizes
    from ...core.plan import atomic_write, read_jsonl
    from ...core.paths import split_file
    train = split_file("train", a.data)
    out = check_output(Path(a.out) if a.out else paths.PRETRAINED / "room_sizes.json", a.force, inputs=[train])
    plans = read_jsonl(train)
    if not plans:
        raise UsageError(f"{train}: holds no plans")
    used = min(len(plans), a.limit)
    if used < MIN_ROOM_SIZE_PLANS and not a.force:
        raise UsageError(f"{train}: {used} plans are too few to learn the decoder's room sizes from (its 1st "
                         f"percentiles need at least {MIN_ROOM_SIZE_PLANS}); --force learns them anyway")
    random.Random(0).shuffle(plans)
    sizes = learn_room_sizes(plans[: a.limit], a.percentile)
    atomic_write(out, [json.dumps(sizes.to_dict(), indent=2) + "\n"])
    print(f"wrote {out}")
    return 0


COMMAND = ('room-sizes', "learn the decoder's minimum room sizes from a training split",
           _room_sizes_args, _room_sizes)
