"""How long an SVG's user unit is, where the drawing says so in its own way: --scale, the
project's `data-units`, a paper drawing at a stated scale, rooms' dimension labels, or the door
swings drawn (docs/import.md, "Real drawings")."""
from __future__ import annotations

import math
import re

from .export import UNITS_M
from .fitting import OutlineError
from .reading import _unit_for
from .svg_geometry import SHAPES, _svg_points, _tag, _transform_of, _walk

SPACE = re.compile(r"^Space\b")              # CubiCasa5k: <g class="Space Bedroom"><polygon .../></g>
DIMENSION = re.compile(r"(\d+(?:[.,]\d+)?)\s*m\s*[x×]\s*(\d+(?:[.,]\d+)?)\s*m")   # "2.99 m x 4.00 m"
PAPER_SCALE = re.compile(r"^\s*1\s*:\s*(\d+(?:\.\d+)?)\s*$")                       # data-scale="1:100"
SVG_LENGTH = re.compile(r"^\s*([\d.]+)\s*(mm|cm|in)\s*$")
PAPER_M = {"mm": 0.001, "cm": 0.01, "in": 0.0254}


def _svg_unit(root, parents, scale):
    """(unit name, metres per user unit or None, how it was found)."""
    if scale is not None:
        if not (math.isfinite(scale) and scale > 0):
            raise OutlineError(f"--scale must be a positive number of metres per user unit, got {scale}")
        return _unit_for(scale), scale, ""
    own = root.get("data-units")
    if own in UNITS_M:
        return own, UNITS_M[own], ""
    paper = _paper_scale(root)
    if paper is not None:
        return _unit_for(paper[0]), paper[0], paper[1]
    for found in (_label_scale(root, parents), _swing_scale(root, parents)):
        if found is not None:
            return _unit_for(found[0]), found[0], found[1]
    return "user unit", None, ""


DOOR_LEAF_M = 0.85      # doors are 0.8-1.0 m wide; a swing's radius is the leaf
SWING_CHORD = (0.7, 1.5)    # chord / radius of a door's swing as drawn: an arc of 40 to 100 degrees
SWING_SPREAD = 1.3      # door swings of one drawing agree within this factor


def _swing_scale(root, parents):
    """Metres per user unit from the door swings drawn: paths of one or two circular arcs of a
    quarter turn or so, the largest group of them of about one radius (at least three), taken as
    0.85 m leaves."""
    radii = []
    for el in root.iter():
        if _tag(el) != "path":
            continue
        a, b, c, d, _, _ = _transform_of(el, parents)
        k = math.sqrt(abs(a * d - b * c))
        arcs = _walk(el.get("d", ""))[1]          # a swing is drawn with an arc or two; more is a rounded shape
        swing = [rx for rx, ry, chord in arcs if rx > 0 and math.isclose(rx, ry, rel_tol=0.05)
                 and SWING_CHORD[0] <= chord / rx <= SWING_CHORD[1]]
        if 1 <= len(arcs) <= 2 and len(swing) == len(arcs):
            radii.append(swing[0] * k)
    radii.sort()
    groups = [[r for r in radii if lo <= r <= lo * SWING_SPREAD] for lo in radii]
    best = max(groups, key=lambda g: (len(g), g[0]), default=[])
    if len(best) < 3:
        return None
    mid = best[len(best) // 2]
    return (DOOR_LEAF_M / mid, f"scale {DOOR_LEAF_M / mid:.4g} m per user unit from {len(best)} door swings of radius "
            f"{best[0]:.4g}-{best[-1]:.4g} units, taken as {DOOR_LEAF_M:g} m leaves (--scale overrides)")


def _paper_scale(root):
    """A drawing on paper (width="160mm" over a viewBox) at a stated scale (data-scale="1:100",
    as IfcOpenShell's drawings write it): metres per user unit, and the evidence."""
    m, w = PAPER_SCALE.match(root.get("data-scale", "")), SVG_LENGTH.match(root.get("width", ""))
    box = root.get("viewBox", "").replace(",", " ").split()
    if not (m and w and len(box) == 4):
        return None
    try:
        per_unit = float(w.group(1)) * PAPER_M[w.group(2)] / float(box[2]) * float(m.group(1))
    except (ValueError, ZeroDivisionError):
        return None
    if not (math.isfinite(per_unit) and per_unit > 0):
        return None
    return per_unit, f"scale {per_unit:.4g} m per user unit: {w.group(0).strip()} paper at 1:{m.group(1)}"


def _label_scale(root, parents):
    """Metres per user unit from room dimension labels ("2.99 m x 4.00 m", CubiCasa5k) against
    the size of the polygon they label: the median over the rooms, with its spread."""
    ratios = []
    for g in root.iter():
        shapes_ = [el for el in g if _tag(el) in SHAPES]
        texts = [m for t in g.iter() if _tag(t) == "text" for m in [DIMENSION.search("".join(t.itertext()))] if m]
        if not (shapes_ and texts and SPACE.match(g.get("class", ""))):
            continue
        try:
            pts = _svg_points(shapes_[0])
        except OutlineError:
            continue
        w = max(p[0] for p in pts) - min(p[0] for p in pts)
        h = max(p[1] for p in pts) - min(p[1] for p in pts)
        a, b = (float(v.replace(",", ".")) for v in texts[0].groups())
        if w > 0 and h > 0:
            pairs = [(a / w, b / h), (b / w, a / h)]
            r1, r2 = min(pairs, key=lambda r: abs(r[0] - r[1]) / max(r))
            if abs(r1 - r2) / max(r1, r2) < 0.1:
                ratios.append((r1 + r2) / 2)
    if len(ratios) < 2:
        return None
    ratios.sort()
    mid = ratios[len(ratios) // 2]
    spread = (ratios[-1] - ratios[0]) / mid
    return mid, f"scale {mid:.4g} m per user unit from {len(ratios)} rooms' dimension labels (spread {spread:.0%})"
