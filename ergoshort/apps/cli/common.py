"""What several commands share: the bounds of their options, prompts read and checked, a model
on its device, an outline fitted from a drawing, and reports printed or written as JSON."""
from __future__ import annotations

import argparse
import sys

from ..guard import UsageError, bounded, positive_float

MAX_SAMPLES = 64          # best of N: beyond this, draws add cost and no plan worth the wait
MAX_BATCH = 4096
MAX_BACKTRACK = 256       # rooms given back; no plan holds a tenth of that
MAX_WORKERS = 32
AUTO_WORKERS_ROWS = 128   # rows of decoding (prompts x samples) from which --workers defaults to the cores
# (where workers fork, on Linux; elsewhere each spawns an interpreter and loads the model: 4 x that)
MAX_PLANS_DRAWN = 1000    # plans in one figure


def print_report(text: str, data: dict, json_path: str | None) -> int:
    """The text for people on standard output and the JSON to `json_path`; with '-', the JSON
    alone on standard output and the text on standard error."""
    import json

    from ...core.plan import atomic_write
    if json_path == "-":
        print(text, file=sys.stderr)
        print(json.dumps(data, indent=2))
        return 0
    print(text)
    if json_path:
        atomic_write(json_path, [json.dumps(data, indent=2) + "\n"])
    return 0


def parse_sets(items):
    out = {}
    for s in items or []:
        if "=" not in s:
            raise UsageError(f"--set expects key=value, got {s!r}")
        k, v = s.split("=", 1)
        out[k.strip()] = v.strip()
    return out


def read_prompts(path, limit):
    from ...core.plan import read_jsonl
    prompts = read_jsonl(path, limit=limit)      # every line checked before decoding
    if not prompts:
        raise UsageError(f"{path}: holds no prompts")
    ids = [p.id for p in prompts]
    if len(set(ids)) != len(ids):
        dup = next(i for i in ids if ids.count(i) > 1)
        raise UsageError(f"{path}: prompt id {dup!r} appears more than once (ids name the generated plans)")
    return prompts


def model_on_device(run, device):
    """A model on the asked device, else CUDA when there is one, else the CPU."""
    import torch

    from ...training.model import load_model
    return load_model(run, device=device or ("cuda" if torch.cuda.is_available() else "cpu"))


def outline_args(p):
    from ...io.fitting import DEFAULT_TOLERANCE_M
    g = p.add_argument_group("an outline from a drawing (docs/import.md)")
    g.add_argument("--layer", default=None,
                   help="where the boundary is: a DXF layer, a GeoJSON feature id or name, an SVG element id, an "
                        "IFC storey name (default: the one named like BOUNDARY, else the only one)")
    g.add_argument("--pick", type=bounded(int, 0, 100_000), default=None, metavar="N",
                   help="the outline numbered N among those the file offers (design --list numbers and draws them)")
    g.add_argument("--door", default=None, metavar="EDGE:OFFSET[:WIDTH]",
                   help="the front door on the outline's edge EDGE (as the file lists its vertices, from 0), "
                        "starting OFFSET metres from the edge's first vertex, WIDTH metres wide (default 0.9); "
                        "default: the door drawn in the file")
    g.add_argument("--scale", type=bounded(float, 1e-6, 1e3, low_open=True), default=None,
                   help="metres per SVG user unit (an SVG not written by this project has no unit of its own)")
    g.add_argument("--tolerance", type=bounded(float, 0, 1), default=DEFAULT_TOLERANCE_M,
                   help=f"metres an edge may stray off the axes and still be snapped onto them (0 to 1, "
                        f"default {DEFAULT_TOLERANCE_M:g})")


def fit_outline(a, path, propose: bool = False):
    """The outline of `path` on the grid (or, with `propose` and no door in the drawing, its
    candidate doors: `design.Proposals`); the fitting report goes to stderr."""
    from ..design import fit_file
    fitted = fit_file(path, a.layer, a.door, a.scale, a.tolerance, a.pick, propose)
    print(fitted.report(), file=sys.stderr)
    return fitted


def percentile(text: str) -> float:
    v = positive_float(text)
    if v >= 100:
        raise argparse.ArgumentTypeError(f"must be below 100, got {text!r}")
    return v


def fmt(v) -> str:
    return "-" if v is None else f"{v:.3f}"


def auto_workers(n: int, samples: int, on_cpu: bool) -> int:
    """`--workers` left out: one process per CPU core where the run is long enough to repay their
    start (much of a decoding step is Python on one core), else one.

    >>> auto_workers(10, 8, True), auto_workers(4007, 8, False)
    (1, 1)
    """
    from ...core.shards import cores, forks
    if not on_cpu or n * max(samples, 1) < AUTO_WORKERS_ROWS * (1 if forks(on_cpu) else 4):
        return 1
    return max(1, min(cores(), MAX_WORKERS))
