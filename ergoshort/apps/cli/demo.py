"""`python -m ergoshort demo`: the README's main job."""
from __future__ import annotations

from ..guard import bounded, positive_int


def _demo_args(p):
    p.add_argument("--out", default=None, help="figure path (default build/demo/demo.png)")
    p.add_argument("--force", action="store_true", help="replace an existing --out figure")
    p.add_argument("--n", type=bounded(int, 1, 64), default=4, help="plans generated from nothing per model (1 to 64)")
    p.add_argument("--eval-limit", type=positive_int, default=256,
                   help="real test prompts evaluated when RPLAN is available")


def _demo(a) -> int:
    from ..demo import run_demo
    return run_demo(a)


COMMAND = ('demo', "the README's main job", _demo_args, _demo)
