"""`python -m ergoshort export-plan`: write plans as SVG, GeoJSON, DXF or IFC files in metres."""
from __future__ import annotations

import sys

from ..guard import UsageError, input_file
from ...core.safefile import refuse_link_folder


def _export_plan_args(p):
    p.add_argument("plans", type=input_file, help="plans .jsonl (generated or ground truth)")
    p.add_argument("--format", required=True, choices=["svg", "geojson", "dxf", "ifc", "all"],
                   help="svg, geojson, dxf (ezdxf), ifc (ifcopenshell, IFC4) or all four (in subfolders)")
    p.add_argument("--out", required=True, help="folder for one file per plan, named by plan id")
    p.add_argument("--scale-m", default="18/256", help="metres per grid unit (RPLAN: 256 units = 18 m)")
    p.add_argument("--force", action="store_true", help="replace files that already exist")


def _export_plan(a) -> int:
    """Plans to SVG / GeoJSON / DXF / IFC in metres, y up (docs/export.md)."""
    from pathlib import Path

    from ...io.export import (FORMATS, export_plans, parse_scale, read_plans_for_export, refuse_existing,
                             targets)
    try:
        scale = parse_scale(a.scale_m)
    except ValueError as e:
        raise UsageError(str(e)) from None
    plans, skipped = read_plans_for_export(a.plans)
    outs = {fmt: Path(a.out) / fmt if a.format == "all" else Path(a.out)
            for fmt in (FORMATS if a.format == "all" else (a.format,))}
    refuse_link_folder(a.out)
    for fmt, out in outs.items():   # refuse before writing anything
        if out.exists() and not out.is_dir():
            raise UsageError(f"{out}: exists and is not a folder")
        refuse_existing(targets(plans, out, fmt), a.force)
    if skipped:
        shown = ", ".join(skipped[:10]) + (" ..." if len(skipped) > 10 else "")
        print(f"skipped {len(skipped)} unparsable plans: {shown}", file=sys.stderr)
    for fmt, out in outs.items():
        written = export_plans(plans, out, fmt, scale, force=a.force)
        print(f"wrote {len(written)} {fmt} files to {out}")
    return 0


COMMAND = ('export-plan', 'write plans as SVG, GeoJSON, DXF or IFC files in metres',
           _export_plan_args, _export_plan)
