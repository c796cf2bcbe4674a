"""python -m ergoshort <command>: each command imports only what it needs."""
from __future__ import annotations

import argparse
import sys


def _draw(a) -> int:
    from .draw import draw_grid, save_figure, use_headless_backend
    from .plan import read_jsonl
    use_headless_backend()
    errors: list[str] = []
    plans = read_jsonl(a.plans, skip_errors=True, errors=errors)[: a.limit]
    for e in errors[:5]:
        print(f"skipped: {e}", file=sys.stderr)
    fig = draw_grid(plans, ncols=a.cols, titles=[p.id for p in plans], labels=a.labels)
    for p in save_figure(fig, a.out):
        print(p)
    return 0


def _demo(a) -> int:
    from .demo import run_demo
    return run_demo(a)


COMMANDS = {
    "draw": ("draw plans from a JSON Lines file to PNG/SVG", _draw),
    "demo": ("the README's main job", _demo),
}


def build_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="python -m ergoshort", description=__doc__)
    sub = ap.add_subparsers(dest="cmd", required=True, metavar="command")
    d = sub.add_parser("draw", help=COMMANDS["draw"][0])
    d.add_argument("plans", help="plans .jsonl")
    d.add_argument("--out", default="figures/plans.png")
    d.add_argument("--limit", type=int, default=16)
    d.add_argument("--cols", type=int, default=4)
    d.add_argument("--labels", action="store_true")
    m = sub.add_parser("demo", help=COMMANDS["demo"][0])
    m.add_argument("--out", default=None, help="figure path (default figures/demo.png)")
    m.add_argument("--n", type=int, default=8, help="number of plans")
    for name, (help_, _) in COMMANDS.items():
        if name not in sub.choices:
            sub.add_parser(name, help=help_)
    return ap


def main(argv=None) -> int:
    a = build_parser().parse_args(argv)
    return COMMANDS[a.cmd][1](a)
