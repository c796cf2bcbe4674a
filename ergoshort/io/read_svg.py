"""SVG outlines: a polygon, rect or straight path (CubiCasa5k-style Space classes too); the door as a line."""
from __future__ import annotations

import re

from .candidates import Candidate, choose, distinct
from .fitting import Outline, OutlineError, SeveralDoors
from .reading import BOUNDARY_NAMES, _door_or_problem, _front_door_name
from . import shapes as geometry
from .svg_geometry import SHAPES, _apply, _num, _pairs, _svg_points, _tag, _transform_of, _walk
from .svg_scale import SPACE, _svg_unit

WALL = re.compile(r"\bwall\b|IfcWall|\bwindow\b|IfcWindow|IfcDoor", re.I)   # walls and what fills their openings
OUTDOOR = re.compile(r"\bOutdoor\b")        # its gardens and yards are not the flat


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


def _element_candidates(shown, parents) -> list[Candidate]:
    out = []
    for el in shown:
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


def _drawing_candidates(root, parents, shown, elements, unit_m) -> list[Candidate]:
    """CubiCasa5k's Space polygons (outdoor ones aside) joined across the walls, marked as the
    flat; and the outer face of the walls (classed so), else of everything drawn straight."""
    back = lambda poly: tuple((x / unit_m, y / unit_m) for x, y in geometry.ring_of(poly))  # noqa: E731
    out = []
    spaces = [c for c, el in zip(elements, shown) if c.ring and SPACE.match(_classes(el, parents))
              and not OUTDOOR.search(_classes(el, parents))]
    for group in geometry.joined(_polygons(spaces, unit_m)):
        out.append(Candidate("Space polygons joined across walls", "Space", back(geometry.filled(group)),
                             marked=True, note=f"{len(spaces)} spaces"))
    pieces = [(p, el) for c, el in zip(elements, shown) for p in _pieces(c, el, parents)]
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


def _own(path, scale):
    """(root, parents, its shape elements, their candidates, unit, metres per unit, evidence)."""
    root, parents = _parse(path)
    shown = _shape_elements(root)
    unit, unit_m, evidence = _svg_unit(root, parents, scale)
    return root, parents, shown, _element_candidates(shown, parents), unit, unit_m, evidence


def _with_derived(own) -> list[Candidate]:
    """The elements' candidates and, where the scale is known, the outlines derived from them."""
    root, parents, shown, elements, _, unit_m, _ = own
    derived = _drawing_candidates(root, parents, shown, elements, unit_m) if unit_m else []
    return distinct(elements + derived, 0.05 / (unit_m or 1.0))


def candidates(path, scale=None):
    own = _own(path, scale)
    return [_flipped(c) for c in _with_derived(own)], own[5]


def _flipped(c: Candidate) -> Candidate:
    from dataclasses import replace
    return replace(c, ring=tuple((x, -y) for x, y in c.ring))      # SVG's y runs down


def read(path, layer=None, scale=None, pick=None) -> Outline:
    """A <polygon>, <rect> or straight <path>, CubiCasa5k's Space polygons joined, or the outer
    face of the drawing: the one picked or named (--layer: an element's id or class), else the
    one marked (id or class 'boundary', the Space polygons), else the only one of a flat's size;
    the door as a <line> with id or class 'door'. The scale: --scale, else the project's own
    data-units, a drawing scale on paper units (data-scale 1:100), or room dimension labels."""
    own = _own(path, scale)
    root, parents, _, cands, unit, unit_m, evidence = own
    if pick is not None or layer is not None or sum(c.marked for c in cands) != 1:
        cands = _with_derived(own)       # a file that marks its boundary needs nothing derived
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
