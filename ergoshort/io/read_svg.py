"""SVG outlines: a polygon, rect or straight path (CubiCasa5k-style Space classes too); the door as a line."""
from __future__ import annotations

import math
import re

from .candidates import Candidate, choose, distinct
from .export import UNITS_M
from .fitting import Outline, OutlineError, SeveralDoors
from .reading import BOUNDARY_NAMES, _door_or_problem, _front_door_name, _unit_for
from . import shapes as geometry

SVG_NS = "{http://www.w3.org/2000/svg}"
SHAPES = ("polygon", "rect", "path")
SPACE = re.compile(r"^Space\b")              # CubiCasa5k: <g class="Space Bedroom"><polygon .../></g>
WALL = re.compile(r"\bwall\b|IfcWall|\bwindow\b|IfcWindow|IfcDoor", re.I)   # walls and what fills their openings
OUTDOOR = re.compile(r"\bOutdoor\b")        # its gardens and yards are not the flat
DIMENSION = re.compile(r"(\d+(?:[.,]\d+)?)\s*m\s*[x×]\s*(\d+(?:[.,]\d+)?)\s*m")   # "2.99 m x 4.00 m"
PAPER_SCALE = re.compile(r"^\s*1\s*:\s*(\d+(?:\.\d+)?)\s*$")                       # data-scale="1:100"
SVG_LENGTH = re.compile(r"^\s*([\d.]+)\s*(mm|cm|in)\s*$")
PAPER_M = {"mm": 0.001, "cm": 0.01, "in": 0.0254}


def _parse(path):
    import xml.etree.ElementTree as ET
    try:
        root = ET.parse(str(path)).getroot()
    except (OSError, ET.ParseError) as e:
        raise OutlineError(f"not a readable SVG file ({e})") from None
    return root, {c: p for p in root.iter() for c in p}


def _classes(el, parents) -> str:
    """The element's class, else its nearest ancestor's (CubiCasa puts it on the group)."""
    node = el
    while node is not None and not node.get("class"):
        node = parents.get(node)
    return node.get("class", "") if node is not None else ""


def _lineage(el, parents) -> str:
    """The classes of the element and all its ancestors."""
    out = []
    while el is not None:
        out.append(el.get("class", ""))
        el = parents.get(el)
    return " ".join(out)


def _element_candidates(root, parents) -> list[Candidate]:
    out = []
    for el in root.iter():
        if _tag(el) not in SHAPES or el.get("class") == "room":
            continue
        label = f"{el.get('id', '')} {el.get('class', '')}"
        try:
            ring, note = tuple(_apply(_transform_of(el, parents), p) for p in _svg_points(el)), ""
        except OutlineError as e:
            ring, note = (), f"error: {e}"
        name = el.get("id") or _classes(el, parents)
        out.append(Candidate(f"<{_tag(el)}>", name, ring, marked=bool(BOUNDARY_NAMES.search(label)), note=note))
    return out


def _polygons(cands, unit_m):
    from shapely.geometry import Polygon
    polys = [Polygon([(x * unit_m, y * unit_m) for x, y in c.ring]).buffer(0) for c in cands if len(c.ring) >= 3]
    return [p for p in polys if p.area > 0]


def _drawing_candidates(root, parents, elements, unit_m) -> list[Candidate]:
    """CubiCasa5k's Space polygons (outdoor ones aside) joined across the walls, marked as the
    flat; and the outer face of the walls (classed so), else of everything drawn straight."""
    back = lambda poly: tuple((x / unit_m, y / unit_m) for x, y in geometry.ring_of(poly))  # noqa: E731
    out = []
    spaces = [c for c, el in zip(elements, _shape_elements(root)) if c.ring and SPACE.match(_classes(el, parents))
              and not OUTDOOR.search(_classes(el, parents))]
    for group in geometry.joined(_polygons(spaces, unit_m)):
        out.append(Candidate("Space polygons joined across walls", "Space", back(geometry.filled(group)),
                             marked=True, note=f"{len(spaces)} spaces"))
    pieces = [(p, el) for c, el in zip(elements, _shape_elements(root)) for p in _pieces(c, el, parents)]
    walls = [p for p, el in pieces if WALL.search(_lineage(el, parents))]
    filled = _polygons(walls or [p for p, _ in pieces], unit_m)
    drawn = [(line, el) for line, el in _strokes(root, parents) if not walls or WALL.search(_lineage(el, parents))]
    strokes = [[(x * unit_m, y * unit_m) for x, y in line] for line, _ in drawn]
    several = len({id(el) for _, el in pieces} | {id(el) for _, el in drawn}) > 1
    face = geometry.outer_face(filled + geometry.faces(strokes)) if several else None
    if face is not None:                # one shape's outer face is that shape: nothing to add
        out.append(Candidate("outer face of the walls" if walls else "outer face of the drawing", "", back(face)))
    return out


def _strokes(root, parents):
    """Line work: each <line>, and each path drawn as separate segments (a window's or a wall's
    outline in an IfcOpenShell drawing), with the element it belongs to."""
    for el in root.iter():
        tag = _tag(el)
        if tag not in ("line", "path"):
            continue
        m = _transform_of(el, parents)
        if tag == "line":
            try:
                yield [_apply(m, (_num(el, "x1"), _num(el, "y1"))), _apply(m, (_num(el, "x2"), _num(el, "y2")))], el
            except OutlineError:
                continue
        else:
            for sub in _walk(el.get("d", ""))[0]:
                if len(sub) >= 2:
                    yield [_apply(m, p) for p in sub], el


def _pieces(c: Candidate, el, parents) -> list[Candidate]:
    """What an element fills: its ring, or a path's closed subpaths (curves as chords)."""
    if c.ring or _tag(el) != "path":
        return [c] if c.ring else []
    m = _transform_of(el, parents)
    return [Candidate(c.kind, c.name, tuple(_apply(m, p) for p in sub)) for sub in _walk(el.get("d", ""))[0]
            if len(sub) >= 3]


def _shape_elements(root):
    return [el for el in root.iter() if _tag(el) in SHAPES and el.get("class") != "room"]


def _all(path, scale, derived: bool = True):
    """The SVG's candidates; without `derived`, its own elements only (enough where one is marked)."""
    root, parents = _parse(path)
    elements = _element_candidates(root, parents)
    unit, unit_m, evidence = _svg_unit(root, parents, scale)
    cands = elements + (_drawing_candidates(root, parents, elements, unit_m) if unit_m and derived else [])
    return root, parents, distinct(cands, 0.05 / (unit_m or 1.0)), unit, unit_m, evidence


def candidates(path, scale=None):
    _, _, cands, _, unit_m, _ = _all(path, scale)
    return [_flipped(c) for c in cands], unit_m


def _flipped(c: Candidate) -> Candidate:
    from dataclasses import replace
    return replace(c, ring=tuple((x, -y) for x, y in c.ring))      # SVG's y runs down


def read(path, layer=None, scale=None, pick=None) -> Outline:
    """A <polygon>, <rect> or straight <path>, CubiCasa5k's Space polygons joined, or the outer
    face of the drawing: the one picked or named (--layer: an element's id or class), else the
    one marked (id or class 'boundary', the Space polygons), else the only one of a flat's size;
    the door as a <line> with id or class 'door'. The scale: --scale, else the project's own
    data-units, a drawing scale on paper units (data-scale 1:100), or room dimension labels."""
    root, parents, cands, unit, unit_m, evidence = _all(path, scale, derived=False)
    if pick is not None or layer is not None or sum(c.marked for c in cands) != 1:
        root, parents, cands, unit, unit_m, evidence = _all(path, scale)
    if unit_m is None:
        raise OutlineError("an SVG's user units have no size of their own and this drawing states none (no "
                           "data-units, no paper scale, no room dimension labels): give --scale, the metres per "
                           "user unit (e.g. 0.01 for a drawing in centimetres)")
    if not cands:
        raise OutlineError("no polygon, rect or path found")
    index, c = choose(cands, "polygon, rect or path", unit_m, layer, pick)
    if c.note.startswith("error: "):
        raise OutlineError(c.note[len("error: "):])
    doors = _door_or_problem(lambda: _svg_door(root, parents))
    flip = lambda p: (p[0], -p[1])  # noqa: E731  SVG's y runs down
    if doors["door"]:
        doors["door"] = tuple(map(flip, doors["door"]))
    return Outline(tuple(map(flip, c.ring)), unit=unit, unit_m=unit_m,
                   source=f"SVG candidate {index}: {c.kind}" + (f" {c.name!r}" if c.name else ""),
                   notes=(evidence,) if evidence else (), **doors)


def _svg_door(root, parents):
    """The door <line> or <polyline> (id or class like door, not like interior)'s points, its
    transforms applied; None: none."""
    doors = [d for d in root.iter() if _tag(d) in ("line", "polyline")
             and _front_door_name(f"{d.get('id', '')} {d.get('class', '')}")]
    if len(doors) > 1:
        raise SeveralDoors(f"{len(doors)} door lines: keep one with id 'door', or give --door EDGE:OFFSET")
    if not doors:
        return None
    d = doors[0]
    pts = (((_num(d, "x1"), _num(d, "y1")), (_num(d, "x2"), _num(d, "y2"))) if _tag(d) == "line"
           else _pairs(d.get("points", "")))
    return tuple(_apply(_transform_of(d, parents), p) for p in pts)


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


def _tag(el):
    return el.tag.replace(SVG_NS, "") if isinstance(el.tag, str) else ""


def _num(el, key):
    try:
        return float(el.get(key, "0"))
    except ValueError:
        raise OutlineError(f"<{_tag(el)}> has {key}={el.get(key)!r}, not a number in user units") from None


SVG_NUMBER = re.compile(r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?")


def _pairs(text):
    """A points list: numbers separated by commas and white space, and nothing else (an SVG
    renderer stops drawing at the first thing that is not a number)."""
    words = [w for w in re.split(r"[\s,]+", text.strip()) if w]
    bad = next((w for w in words if not SVG_NUMBER.fullmatch(w)), None)
    if bad is not None:
        raise OutlineError(f"a points list has {bad[:20]!r}, not a number in user units")
    nums = [float(w) for w in words]
    if len(nums) % 2:
        raise OutlineError("a points list has an odd count of numbers")
    return list(zip(nums[::2], nums[1::2]))


def _svg_points(el):
    tag = _tag(el)
    if tag == "polygon":
        return _pairs(el.get("points", ""))
    if tag == "rect":
        x, y, w, h = (_num(el, k) for k in ("x", "y", "width", "height"))
        if not (w > 0 and h > 0):
            raise OutlineError(f"<rect> has width {w:g} and height {h:g}; both must be positive (SVG draws no rect otherwise)")
        return [(x, y), (x + w, y), (x + w, y + h), (x, y + h)]
    return _path_points(el.get("d", ""))


def _path_points(d):
    """The vertices of a path of straight segments (M, L, H, V, Z and their relative forms)."""
    tokens = re.findall(r"[A-Za-z]|" + SVG_NUMBER.pattern, d)
    pts, x, y, cmd, i, closed = [], 0.0, 0.0, None, 0, False
    while i < len(tokens):
        if tokens[i].isalpha():
            cmd, i = tokens[i], i + 1
            if cmd in "Zz":
                closed = True
                continue
            if cmd not in "MmLlHhVv":
                raise OutlineError(f"the path has a curve or arc ({cmd!r}): straight segments only")
            if cmd in "Mm" and pts:
                raise OutlineError("the path has more than one subpath (a second polygon or a hole)")
            continue
        if closed or cmd is None:
            raise OutlineError("the path goes on after it closes (a second polygon or a hole)")
        rel = cmd.islower()
        if cmd in "Hh":
            x, i = (x if rel else 0) + float(tokens[i]), i + 1
        elif cmd in "Vv":
            y, i = (y if rel else 0) + float(tokens[i]), i + 1
        else:
            if i + 1 >= len(tokens) or tokens[i + 1].isalpha():
                raise OutlineError(f"the path's {cmd!r} command has an x without its y")
            dx, dy = float(tokens[i]), float(tokens[i + 1])
            x, y, i = (x + dx, y + dy, i + 2) if rel else (dx, dy, i + 2)
            cmd = {"M": "L", "m": "l"}.get(cmd, cmd)
        pts.append((x, y))
    return pts


ARGS = {"M": 2, "L": 2, "H": 1, "V": 1, "C": 6, "S": 4, "Q": 4, "T": 2, "A": 7, "Z": 0}


def _walk(d):
    """Any path read tolerantly: (subpaths as point lists, each curve replaced by its chord;
    arcs as (rx, ry, chord length)). For the outer face and the scale, not for an outline."""
    tokens = re.findall(r"[A-Za-z]|" + SVG_NUMBER.pattern, d)
    subpaths, arcs, cur, x, y, i, cmd = [], [], [], 0.0, 0.0, 0, None
    while i < len(tokens):
        if tokens[i].isalpha():
            cmd, i = tokens[i], i + 1
            if cmd.upper() not in ARGS:
                return subpaths, arcs
            if cmd in "Zz":
                if cur:
                    subpaths.append(cur)
                    x, y = cur[0]
                cur = []
            continue
        n = ARGS.get((cmd or "").upper(), 0)
        if not n or i + n > len(tokens) or any(t.isalpha() for t in tokens[i:i + n]):
            return subpaths, arcs
        v, i, rel = [float(t) for t in tokens[i:i + n]], i + n, cmd.islower()
        if cmd in "Mm" and cur:
            subpaths.append(cur)
            cur = []
        if cmd in "Hh":
            x = (x if rel else 0) + v[0]
        elif cmd in "Vv":
            y = (y if rel else 0) + v[0]
        else:
            nx, ny = (x + v[-2], y + v[-1]) if rel else (v[-2], v[-1])
            if cmd in "Aa":
                arcs.append((abs(v[0]), abs(v[1]), math.hypot(nx - x, ny - y)))
            x, y = nx, ny
            cmd = {"M": "L", "m": "l"}.get(cmd, cmd)
        cur.append((x, y))
    if cur:
        subpaths.append(cur)
    return subpaths, arcs


def _transform_of(el, parents):
    """The element's transform composed with its ancestors' (matrix, translate, scale, rotate)."""
    m = (1.0, 0.0, 0.0, 1.0, 0.0, 0.0)
    node = el
    while node is not None:              # a list applies right to left; a parent's applies after
        local = (1.0, 0.0, 0.0, 1.0, 0.0, 0.0)
        for name, args in re.findall(r"(\w+)\s*\(([^)]*)\)", node.get("transform", "")):
            local = _compose(local, _svg_matrix(name, [_transform_number(v, name) for v in
                                                       re.split(r"[\s,]+", args.strip()) if v]))
        m = _compose(local, m)
        node = parents.get(node)
    return m


def _transform_number(text: str, name: str) -> float:
    try:
        v = float(text)
    except ValueError:
        v = math.nan
    if not math.isfinite(v):
        raise OutlineError(f"transform {name}(...) has {text[:20]!r}, not a finite number")
    return v


def _svg_matrix(name, v):
    if name == "matrix" and len(v) == 6:
        return tuple(v)
    if name == "translate" and len(v) in (1, 2):
        return (1.0, 0.0, 0.0, 1.0, v[0], v[1] if len(v) == 2 else 0.0)
    if name == "scale" and len(v) in (1, 2):
        return (v[0], 0.0, 0.0, v[-1], 0.0, 0.0)
    if name == "rotate" and len(v) in (1, 3):
        c, s = math.cos(math.radians(v[0])), math.sin(math.radians(v[0]))
        cx, cy = (v[1], v[2]) if len(v) == 3 else (0.0, 0.0)
        return (c, s, -s, c, cx - c * cx + s * cy, cy - s * cx - c * cy)
    raise OutlineError(f"transform {name}({', '.join(map(str, v))}) is not supported: flatten it first")


def _compose(outer, inner):
    a, b, c, d, e, f = outer
    A, B, C, D, E, F = inner
    return (a * A + c * B, b * A + d * B, a * C + c * D, b * C + d * D, a * E + c * F + e, b * E + d * F + f)


def _apply(m, p):
    a, b, c, d, e, f = m
    return (a * p[0] + c * p[1] + e, b * p[0] + d * p[1] + f)
