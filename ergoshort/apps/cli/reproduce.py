"""`python -m ergoshort reproduce`: train ce and ergo within a wall budget, evaluate both, write Table 1."""
from __future__ import annotations

import sys

from ..guard import UsageError, bounded, check_output, positive_int
from .common import MAX_BATCH, parse_sets


def _holds_a_line(path) -> bool:
    with open(path, encoding="utf-8", errors="replace") as f:
        return any(line.strip() for line in f)


def _reproduce_args(p):
    p.add_argument("--preset", default="paper", help="smoke | cpu | paper")
    p.add_argument("--budget-minutes", type=bounded(float, 1, 7 * 24 * 60), required=True,
                   help="wall time for everything, in minutes (1 to 10080); SIGTERM or Ctrl-C stops every stage "
                        "and keeps what was saved")
    p.add_argument("--device", default="auto", choices=["auto", "cpu", "cuda"])
    p.add_argument("--data", default="data/rplan", help="prepared folder with train/valid/test.jsonl")
    p.add_argument("--out", default="build/reproduce", help="results folder")
    p.add_argument("--eval-limit", type=positive_int, default=None, help="test prompts evaluated (default: all)")
    p.add_argument("--batch-size", type=bounded(int, 1, MAX_BATCH), default=256, help=f"generation batch (1 to {MAX_BATCH})")
    p.add_argument("--set", nargs="*", default=[], metavar="KEY=VALUE", help="training overrides, as for train")
    p.add_argument("--force", action="store_true", help="replace an existing results folder")


def _reproduce(a) -> int:
    """Train ce then ergo within a wall budget, evaluate both, write a results folder."""
    import shutil
    from pathlib import Path

    from ..reproduce import reproduce
    out = Path(a.out)
    from ...core.paths import SPLITS, split_file
    for split in SPLITS:
        if not _holds_a_line(split_file(split, a.data)):
            raise UsageError(f"{split_file(split, a.data)}: holds no plans; reproduce trains on train, validates "
                             "on valid and evaluates on test")
    check_output(out, a.force, what="results folder", folder=True)
    if out.exists() and a.force:
        if not (out / "results.json").exists() and any(out.iterdir()):
            raise UsageError(f"{out}: not a results folder of this command; not replacing it")
        shutil.rmtree(out)
    from ..reproduce import ReproduceConfig, Stopped
    try:
        folder = reproduce(ReproduceConfig(a.preset, a.budget_minutes, a.data, a.device, a.eval_limit, a.batch_size,
                                           overrides=parse_sets(a.set)), out)
    except Stopped as e:
        print(f"stopped by {e}: what was saved is in {out} (results.json says how far it got)", file=sys.stderr)
        return 143
    print((folder / "table1.md").read_text())
    print(f"results in {folder}")
    return 0


COMMAND = ('reproduce', 'train ce and ergo within a wall budget, evaluate both, write Table 1',
           _reproduce_args, _reproduce)
