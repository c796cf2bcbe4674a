"""`python -m ergoshort design`: plans for your own outline (DXF, GeoJSON, SVG, IFC), written back in its frame."""
from __future__ import annotations

from ..guard import UsageError, bounded, device, input_file, seed
from .common import MAX_SAMPLES, fit_outline, model_on_device, outline_args


def _design_args(p):
    p.add_argument("outline", type=input_file, help="the apartment's outline: a .dxf, .geojson, .svg or .ifc file")
    p.add_argument("--model", default="ergo", help="a shipped model name (ergo, ce), a run folder or a model folder")
    p.add_argument("--out", required=True, help="folder for the plans: every export format in the outline's own "
                                                "frame, a PNG, the .jsonl and the fitting report")
    p.add_argument("--plans", type=bounded(int, 1, 16), default=3, help="alternative plans, best first (1 to 16)")
    p.add_argument("--samples", type=bounded(int, 1, MAX_SAMPLES), default=8,
                   help=f"each plan is the best of this many constrained draws (1: one constrained greedy plan; "
                        f"1 to {MAX_SAMPLES})")
    p.add_argument("--seed", type=seed, default=0, help="0 to 2^32 - 1")
    p.add_argument("--device", type=device, default=None, help="cpu, cuda, cuda:N (default: cuda if present)")
    p.add_argument("--force", action="store_true", help="replace files in --out that already exist")
    p.add_argument("--list", action="store_true", help="list the outlines the file offers, numbered for --pick, "
                                                       "and draw them (edges numbered for --door) to --out; plan none")
    outline_args(p)


def _design(a) -> int:
    """Outline file -> fitted prompt -> best plans -> the same formats, in the file's frame."""
    import sys
    from pathlib import Path

    from ..design import Proposals, alternatives, choose_door, design, outputs, write
    from ...io.export import refuse_existing
    if a.samples == 1 and a.plans > 1:
        raise UsageError(f"--plans {a.plans} needs --samples 2 or more: constrained greedy decoding writes one "
                         "plan per outline")
    out = Path(a.out)
    if out.exists() and not out.is_dir():
        raise UsageError(f"{out}: exists and is not a folder")
    if a.list:
        from ..design import list_file
        lines, png = list_file(a.outline, a.scale, out.mkdir(parents=True, exist_ok=True) or out)
        print("\n".join(lines))
        print(f"wrote {png}")
        return 0
    fitted = fit_outline(a, a.outline, propose=True)
    first = fitted.first if isinstance(fitted, Proposals) else fitted
    refuse_existing([p for ps in outputs(first.prompt.id, out, alternatives(first, a.plans)).values() for p in ps],
                    a.force)        # before the model loads
    model = model_on_device(a.model, a.device)
    if isinstance(fitted, Proposals):
        fitted, note = choose_door(model, fitted)
        print(f"{fitted.steps[-1]}\n{note}", file=sys.stderr)        # the chosen door's step
    records = design(model, fitted, a.plans, a.samples, a.seed)
    for p in write(fitted, records, out, force=a.force):
        print(f"wrote {p}")
    return 0


COMMAND = ('design', 'plans for your own outline (DXF, GeoJSON, SVG, IFC), written back in its frame',
           _design_args, _design)
