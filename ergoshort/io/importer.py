"""Outlines in from the tools architects use: DXF, GeoJSON, SVG and IFC.

Each format's reader (`read_dxf`, `read_geojson`, `read_svg`, `read_ifc`) lists the outlines a
file offers as `candidates.Candidate`s and returns the chosen one as a `fitting.Outline`: the
boundary ring in the file's own units with y up, the front door's points where the file has one,
and the unit. `read_outline` picks the reader by suffix and checks the file before it is parsed;
`fitting.fit` then puts the outline on the model's grid. What each format may hold and how the
boundary and the door are found is in docs/import.md. DXF needs `ezdxf` and IFC `ifcopenshell`
(the `export` extra).
"""
from __future__ import annotations

from pathlib import Path

from .export import ExportError
from .fitting import Outline, OutlineError

SUFFIXES = {".dxf": "dxf", ".geojson": "geojson", ".json": "geojson", ".svg": "svg", ".ifc": "ifc"}
MAX_FILE_BYTES = 64 << 20        # an apartment outline is kB; a larger file is not one


def _format(path: Path, scale) -> str:
    fmt = SUFFIXES.get(path.suffix.lower())
    if fmt is None:
        raise OutlineError(f"{path}: unknown outline format {path.suffix or '(no suffix)'!r}: use "
                           ".dxf, .geojson, .svg or .ifc")
    if not path.is_file():
        raise OutlineError(f"{path}: no such file")
    if path.stat().st_size > MAX_FILE_BYTES:
        raise OutlineError(f"{path}: {path.stat().st_size >> 20} MiB is too large for an outline "
                           f"(at most {MAX_FILE_BYTES >> 20} MiB)")
    if scale is not None and fmt != "svg":
        raise OutlineError(f"{path}: --scale is for SVG's user units; a {fmt.upper()} file says its own units")
    return fmt


def _reader(fmt: str):
    from . import read_dxf, read_geojson, read_ifc, read_svg
    return {"dxf": read_dxf, "geojson": read_geojson, "svg": read_svg, "ifc": read_ifc}[fmt]


def read_outline(path, layer: str | None = None, scale: float | None = None, pick: int | None = None) -> Outline:
    """The outline of a DXF, GeoJSON, SVG or IFC file (by suffix). `layer` chooses the boundary
    by name where the file has several (a DXF layer, a GeoJSON feature id or name, an SVG element
    id or class, an IFC storey or zone name), `pick` by its number in `list_candidates`; `scale`
    is metres per SVG user unit where the drawing does not say."""
    path = Path(path)
    fmt = _format(path, scale)
    try:
        return _reader(fmt).read(path, layer=layer, scale=scale, pick=pick)
    except ExportError as e:
        raise OutlineError(str(e).replace("export needs", "import needs")) from None
    except OutlineError as e:
        raise OutlineError(f"{path}: {e}") from None


def list_candidates(path, scale: float | None = None):
    """(candidates, metres per file unit or None where the drawing has no scale): every outline
    the file offers, numbered as --pick counts them."""
    path = Path(path)
    fmt = _format(path, scale)
    try:
        return _reader(fmt).candidates(path, scale=scale)
    except ExportError as e:
        raise OutlineError(str(e).replace("export needs", "import needs")) from None
    except OutlineError as e:
        raise OutlineError(f"{path}: {e}") from None
