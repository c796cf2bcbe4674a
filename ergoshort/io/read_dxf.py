"""DXF outlines: a closed polyline, or the outer face of walls drawn as LINEs and ARCs; the door as a LINE or block on a DOOR layer."""
from __future__ import annotations

from .candidates import Candidate, choose, distinct, joined_rooms, polygon_m, ring_in
from .export import UNITS_M, _need
from .fitting import Outline, OutlineError, SeveralDoors
from .reading import BOUNDARY_NAMES, DOOR_NAMES, MALFORMED, MAX_BLOCK_ENTITIES, _door_or_problem, _front_door_name
from . import shapes

DXF_UNIT_CODES = {6: "m", 5: "cm", 4: "mm", 1: "in", 2: "ft"}     # $INSUNITS (AutoCAD DXF reference)
MIN_FACE_M2 = 4.0       # line work enclosing less than this is furniture or a symbol, not an outline
LINE_WORK = "LINE ARC LWPOLYLINE POLYLINE"
MAX_ROOMS = 2000        # closed polylines joined into flats at most (each is tested against each)


def _open(path):
    """(model space, unit, metres per unit, notes) of a readable DXF."""
    ezdxf = _need("ezdxf", "DXF")
    import logging
    logging.getLogger("ezdxf").addHandler(logging.NullHandler())   # its notes on the file are not our error line
    try:
        doc = ezdxf.readfile(str(path))
        msp = doc.modelspace()
    except (OSError, ezdxf.DXFError, *MALFORMED) as e:      # ezdxf parses values as it reads
        raise OutlineError(f"not a readable DXF file ({type(e).__name__}: {e})") from None
    code = doc.header.get("$INSUNITS", 0)
    code = code if isinstance(code, int) else -1
    if code == 0:
        return msp, "m", 1.0, ("no $INSUNITS: metres assumed",)
    if code not in DXF_UNIT_CODES:
        raise OutlineError(f"$INSUNITS {code} is not a unit for a floor plan (use m, cm, mm, in or ft)")
    unit = DXF_UNIT_CODES[code]
    return msp, unit, UNITS_M[unit], ()


def _polylines(msp) -> list[Candidate]:
    return [Candidate("closed polyline", e.dxf.layer, tuple(ring), marked=bool(BOUNDARY_NAMES.search(e.dxf.layer)))
            for e in msp.query("LWPOLYLINE POLYLINE") if (ring := _dxf_ring(e)) is not None]


def _candidates(msp, unit_m: float, polylines: list[Candidate]) -> list[Candidate]:
    """The closed straight polylines, rooms drawn so joined, then the outer face of each layer's
    line work and of all of it (door layers aside: a door's swing is not a wall), repeats dropped."""
    found = polylines + _rooms_joined(polylines, unit_m)
    by_layer: dict[str, list] = {}
    for e in msp.query(LINE_WORK):
        if DOOR_NAMES.search(e.dxf.layer):
            continue            # a door's swing is not a wall
        if e.dxftype() in ("LWPOLYLINE", "POLYLINE") and _dxf_ring(e) is not None:
            continue            # a straight closed polyline is an outline of its own (above)
        by_layer.setdefault(e.dxf.layer, []).extend(_lines(e, unit_m))
    groups = [(name, lines) for name, lines in sorted(by_layer.items())]
    if len(groups) > 1:
        groups.append(("", [line for _, lines in groups for line in lines]))
    for name, lines in groups:
        face = shapes.outer_face([f for f in shapes.faces(lines) if f.area >= 0.01])
        if face is not None and face.area >= MIN_FACE_M2:
            ring = ring_in(face.simplify(shapes.SNAP_M), unit_m)
            kind = "outer face of the line work on layer" if name else "outer face of all line work"
            found.append(Candidate(kind, name, ring, marked=bool(name and BOUNDARY_NAMES.search(name))))
    return distinct(found, 0.05 / unit_m)


def _rooms_joined(polylines: list[Candidate], unit_m: float) -> list[Candidate]:
    """Rooms drawn as closed polylines (those enclosing no other polyline: not a site or a
    frame), joined across the walls between them: each group of two or more is a flat."""
    if not 2 <= len(polylines) <= MAX_ROOMS:
        return []
    polys = [polygon_m(c, unit_m) for c in polylines]
    rooms = [p for p in polys if p.area > 0 and not any(q is not p and p.contains(q.representative_point())
                                                        for q in polys)]
    return joined_rooms(rooms, unit_m, "closed polylines joined across walls", "rooms")


def _lines(e, unit_m: float) -> list[list[tuple[float, float]]]:
    """An entity's line work in metres: a LINE, an ARC as chords, a polyline with its bulges."""
    k = unit_m
    t = e.dxftype()
    if t == "LINE":
        return [[(e.dxf.start[0] * k, e.dxf.start[1] * k), (e.dxf.end[0] * k, e.dxf.end[1] * k)]]
    if t == "ARC":
        c = (e.dxf.center[0] * k, e.dxf.center[1] * k)
        return [shapes.arc_points(c, e.dxf.radius * k, e.dxf.start_angle, e.dxf.end_angle)]
    if t == "LWPOLYLINE":
        pts, closed = [(x * k, y * k, b) for x, y, b in e.get_points("xyb")], e.closed
    elif e.is_poly_face_mesh or e.is_polygon_mesh:
        return []
    else:
        pts, closed = [(v.dxf.location[0] * k, v.dxf.location[1] * k, v.dxf.bulge) for v in e.vertices], e.is_closed
    if closed and pts:
        pts = pts + [pts[0]]
    out = []
    for (x0, y0, b), (x1, y1, _) in zip(pts, pts[1:]):
        out += shapes.bulge_points((x0, y0), (x1, y1), b)
    return [out + [pts[-1][:2]]] if pts else []


def candidates(path, scale=None):
    """Every outline the DXF offers, and metres per drawing unit."""
    msp, _, unit_m, _ = _open(path)
    return _candidates(msp, unit_m, _polylines(msp)), unit_m


def read(path, layer=None, scale=None, pick=None) -> Outline:
    """The boundary: the candidate picked or named (--layer: a layer), else the one on a layer
    named like BOUNDARY, else the only one of a flat's size; the door as a LINE or a block INSERT
    on a layer named like DOOR."""
    msp, unit, unit_m, notes = _open(path)
    cands = _polylines(msp)         # a file that marks its boundary needs nothing derived
    if pick is not None or layer is not None or sum(c.marked for c in cands) != 1:
        cands = _candidates(msp, unit_m, cands)
    if not cands:
        raise OutlineError("no closed polyline and no line work that closes into an outline (layers: "
                           f"{', '.join(sorted({e.dxf.layer for e in msp})) or 'none'})")
    index, c = choose(cands, "outline", unit_m, layer, pick)
    doors = _door_or_problem(lambda: _dxf_door(msp))
    source = f"DXF candidate {index}: {c.kind}" + (f" {c.name!r}" if c.name else "") + f" ({len(c.ring)} vertices)"
    return Outline(c.ring, unit=unit, unit_m=unit_m, source=source, notes=notes, **doors)


def _dxf_ring(e):
    """The polyline's vertices if it is closed (flagged, or ending where it starts) and straight
    (one with arcs is line work, not an outline the grid can hold)."""
    if e.dxftype() == "LWPOLYLINE":
        pts = [(x, y, b) for x, y, b in e.get_points("xyb")]
        closed = e.closed
    else:
        if e.is_poly_face_mesh or e.is_polygon_mesh:
            return None
        pts = [(v.dxf.location[0], v.dxf.location[1], v.dxf.bulge) for v in e.vertices]
        closed = e.is_closed
    if len(pts) < 2:
        return None
    if not closed and (pts[0][0], pts[0][1]) != (pts[-1][0], pts[-1][1]):
        return None
    if any(b for *_, b in (pts if closed else pts[:-1])):
        return None
    return [(x, y) for x, y, _ in pts]


def _dxf_door(msp):
    lines = [e for e in msp.query("LINE") if _front_door_name(e.dxf.layer)]
    inserts = [e for e in msp.query("INSERT") if _front_door_name(e.dxf.layer) or _front_door_name(e.dxf.name)]
    found = len(lines) + len(inserts)
    if found == 0:
        return None
    if found > 1:
        raise SeveralDoors(f"{found} doors found on DOOR layers: keep the front door, or give --door EDGE:OFFSET")
    if lines:
        return ((lines[0].dxf.start[0], lines[0].dxf.start[1]), (lines[0].dxf.end[0], lines[0].dxf.end[1]))
    from ezdxf import bbox
    box = bbox.extents(_block_entities(inserts[0]))
    if not box.has_data:
        raise OutlineError(f"the door block {inserts[0].dxf.name!r} draws nothing")
    (x0, y0, _), (x1, y1, _) = box.extmin, box.extmax
    return ((x0, y0), (x1, y0), (x1, y1), (x0, y1))


def _block_entities(insert, depth: int = 0, seen=None, name=None) -> list:
    """What a block insert draws, nested inserts expanded, at most MAX_BLOCK_ENTITIES of them."""
    seen, name = [0] if seen is None else seen, name or insert.dxf.name
    if depth > 8:
        raise OutlineError(f"the door block {name!r} nests blocks more than 8 deep")
    out = []
    for e in insert.virtual_entities():
        seen[0] += 1
        if seen[0] > MAX_BLOCK_ENTITIES:
            raise OutlineError(f"the door block {name!r} draws over {MAX_BLOCK_ENTITIES} entities "
                               "(nested inserts): a door is a few lines")
        if e.dxftype() == "INSERT":
            out += _block_entities(e, depth + 1, seen, name)
        else:
            out.append(e)
    return out
