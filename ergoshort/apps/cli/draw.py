"""`python -m ergoshort draw`: draw plans from a JSON Lines file to PNG/SVG."""
from __future__ import annotations

import sys

from ..guard import UsageError, bounded, check_output, input_file
from .common import MAX_PLANS_DRAWN


def _draw_args(p):
    p.add_argument("plans", type=input_file, help="plans .jsonl")
    p.add_argument("--out", default="figures/plans.png", help="PNG/SVG path (no suffix: both)")
    p.add_argument("--limit", type=bounded(int, 1, MAX_PLANS_DRAWN), default=16,
                   help=f"plans drawn (1 to {MAX_PLANS_DRAWN})")
    p.add_argument("--cols", type=bounded(int, 1, 50), default=4, help="columns (1 to 50)")
    p.add_argument("--labels", action="store_true")
    p.add_argument("--force", action="store_true", help="replace an existing figure")


def _draw(a) -> int:
    from ...io.draw import draw_grid, figure_targets, save_figure, use_headless_backend
    from ...core.plan import read_jsonl
    try:
        targets = figure_targets(a.out)
    except ValueError as e:
        raise UsageError(str(e)) from None
    for t in targets:
        check_output(t, a.force, inputs=[a.plans])
    use_headless_backend()
    errors: list[str] = []
    plans = read_jsonl(a.plans, skip_errors=True, errors=errors)[: a.limit]
    for e in errors[:5]:
        print(f"skipped: {e}", file=sys.stderr)
    fig = draw_grid(plans, ncols=a.cols, titles=[p.id for p in plans], labels=a.labels)
    for p in save_figure(fig, a.out):
        print(p)
    return 0


COMMAND = ('draw', 'draw plans from a JSON Lines file to PNG/SVG', _draw_args, _draw)
