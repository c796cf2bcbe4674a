"""IFC outlines: a storey's FootPrint, its IfcSpaces joined across the walls, or its walls' outer face; the storey's front IfcDoor."""
from __future__ import annotations

import math

from .candidates import Candidate, choose, ring_in
from .export import _need
from .fitting import Outline, OutlineError, SeveralDoors, point
from .reading import FRONT_NAMES, INTERIOR_NAMES, MALFORMED, _door_along, _door_or_problem, _unit_for
from . import shapes

DOOR_REACH_M = 0.6      # an IfcDoor's placement within this of the outline is in its outer wall


def _open(path):
    ifcopenshell = _need("ifcopenshell", "IFC")
    import ifcopenshell.util.unit as units
    try:
        model = ifcopenshell.open(str(path))
    except (OSError, RuntimeError, ifcopenshell.Error) as e:
        raise OutlineError(f"not a readable IFC file ({e})") from None
    unit_m = _ifc_read(lambda: float(units.calculate_unit_scale(model)), "the project's units (IfcUnitAssignment)")
    return model, unit_m


def _storey_candidates(model, storey, unit_m: float) -> list[Candidate]:
    """A storey's outlines: its FootPrint (the project's own IFC), else its IfcSpaces joined
    across the walls (one candidate per group: two flats of a storey are two), else its slabs,
    else the outer face of its walls; and each IfcZone's spaces on it, joined."""
    import ifcopenshell.util.placement as placement
    name = storey.Name or ""
    ring, _ = _ifc_read(lambda: _ifc_footprint(storey, placement), f"storey {name}: the FootPrint")
    if ring is not None:
        return [Candidate("storey FootPrint", name, tuple(ring), marked=True)]
    back = lambda poly: ring_in(poly, unit_m)  # noqa: E731
    out = []
    spaces = _contained(model, storey, "IfcSpace")
    groups = shapes.joined(_footprints(spaces, unit_m))
    for k, g in enumerate(groups):
        out.append(Candidate("storey's IfcSpaces joined across walls" + (f" (group {k + 1})" if len(groups) > 1 else ""),
                             name, back(g), note=f"{len(spaces)} spaces"))
    for zone in model.by_type("IfcZone"):
        members = [o for rel in zone.IsGroupedBy for o in rel.RelatedObjects if o in spaces]
        for g in shapes.joined(_footprints(members, unit_m))[:1] if members else []:
            out.append(Candidate("IfcZone's spaces joined across walls", zone.Name or "", back(g),
                                 note=f"storey {name}, {len(members)} spaces"))
    if out:
        return out
    slabs = shapes.joined(_footprints(_contained(model, storey, "IfcSlab"), unit_m), 0.05)
    if slabs:
        return [Candidate("storey's slab", name, back(slabs[0]))]
    face = shapes.outer_face(_footprints(_contained(model, storey, "IfcWall"), unit_m))
    return [Candidate("outer face of the storey's walls", name, back(face))] if face is not None else []


def _contained(model, storey, ifc_class: str) -> list:
    import ifcopenshell.util.element as element
    return [e for e in model.by_type(ifc_class)
            if _ifc_read(lambda: element.get_container(e), f"{ifc_class} {e.GlobalId}: its storey") == storey
            or element.get_aggregate(e) == storey]


def _all(model, unit_m):
    out = []
    for storey in model.by_type("IfcBuildingStorey"):
        out += [(storey, c) for c in _storey_candidates(model, storey, unit_m)]
    return out


def candidates(path, scale=None):
    model, unit_m = _open(path)
    return [c for _, c in _all(model, unit_m)], unit_m


def read(path, layer=None, scale=None, pick=None) -> Outline:
    """A storey's (or an IfcZone's) outline: the one picked or named (--layer: a storey or zone
    name), else the FootPrint, else the only one of a flat's size; the storey's front IfcDoor."""
    model, unit_m = _open(path)
    if not model.by_type("IfcBuildingStorey"):
        raise OutlineError("no IfcBuildingStorey found")
    found = _all(model, unit_m)
    if not found:
        raise OutlineError("no storey has a FootPrint, IfcSpaces, slabs or walls to take an outline from")
    index, c = choose([c for _, c in found], "storey outline", unit_m, layer, pick)
    storey = found[index][0]
    import ifcopenshell.util.placement as placement
    doors = _door_or_problem(lambda: _ifc_door(model, storey, c.ring, placement, unit_m))
    return Outline(c.ring, unit=_unit_for(unit_m), unit_m=unit_m,
                   source=f"IFC storey {storey.Name or ''!s} ({c.kind})".replace("  ", " "), **doors)


def _ifc_door(model, storey, ring, placement, unit_m: float):
    """The storey's front IfcDoor as two points along the ring's nearest edge: of its doors
    (the model's, where none is in a storey; interior ones aside) those in the outline's wall,
    then one named like front door or entrance (`FRONT_NAMES`) where several are; None: none."""
    import ifcopenshell.util.element as element
    name = lambda d: f"{d.Name or ''} {d.ObjectType or ''}"          # noqa: E731
    doors = [d for d in model.by_type("IfcDoor") if not INTERIOR_NAMES.search(name(d))]
    where = [_ifc_read(lambda: element.get_container(d), f"IfcDoor {d.GlobalId}: its storey") for d in doors]
    doors = [d for d, w in zip(doors, where) if w == storey] or [d for d, w in zip(doors, where) if w is None]
    place = {d: _ifc_read(lambda: placement.get_local_placement(d.ObjectPlacement),
                          f"IfcDoor {d.Name or d.GlobalId!s}: the placement") for d in doors}
    at = {d: place[d][:2, 3] for d in doors}
    outer = [d for d in doors if _in_wall(ring, at[d], place[d][:2, 0], unit_m)]
    doors = outer or doors
    doors = [d for d in doors if FRONT_NAMES.search(name(d))] or doors
    if len(doors) > 1:
        raise SeveralDoors(f"{len(doors)} IfcDoors: name the front door 'front door', or give --door EDGE:OFFSET")
    if not doors:
        return None
    door = doors[0]
    label = door.Name or door.GlobalId
    width = door.OverallWidth
    if width is None:
        width = MIN_WIDTH_FALLBACK_M / unit_m
    elif not (isinstance(width, (int, float)) and math.isfinite(width) and width > 0):
        raise OutlineError(f"IfcDoor {label!s}: OverallWidth {width!r} is not a door's width (a positive "
                          "length); give --door EDGE:OFFSET:WIDTH")
    # IFC places a door at a corner of its lining, its width along the placement's x axis
    x, y, (ux, uy) = float(at[door][0]), float(at[door][1]), place[door][:2, 0]
    norm = math.hypot(ux, uy) or 1.0
    centre = (x + ux / norm * width / 2, y + uy / norm * width / 2)
    return _door_along(list(ring), centre, float(width))


def _in_wall(ring, p, axis, unit_m: float) -> bool:
    """A door placed within DOOR_REACH_M of the outline, its width along the nearest edge (a
    door across the outline, into a void or a stair, is not in its wall)."""
    best = None
    for (x0, y0), (x1, y1) in zip(ring, ring[1:] + ring[:1]):
        dx, dy = x1 - x0, y1 - y0
        n2 = dx * dx + dy * dy
        if n2 == 0:
            continue
        t = max(0.0, min(1.0, ((p[0] - x0) * dx + (p[1] - y0) * dy) / n2))
        d = math.hypot(p[0] - x0 - t * dx, p[1] - y0 - t * dy)
        if best is None or d < best[0]:
            best = (d, dx, dy)
    if best is None or best[0] * unit_m > DOOR_REACH_M:
        return False
    _, dx, dy = best
    cos = abs(dx * axis[0] + dy * axis[1]) / (math.hypot(dx, dy) * (math.hypot(*axis) or 1.0))
    return cos >= math.cos(math.radians(10))


MIN_WIDTH_FALLBACK_M = 0.9      # an IfcDoor without OverallWidth: a common front-door width


def _ifc_footprint(storey, placement):
    rep = storey.Representation
    for r in (rep.Representations if rep else ()):
        if r.RepresentationIdentifier == "FootPrint":
            for item in r.Items:
                if item.is_a("IfcPolyline"):
                    m = placement.get_local_placement(storey.ObjectPlacement) if storey.ObjectPlacement else None
                    pts = [point(p.Coordinates, "the FootPrint") for p in item.Points]
                    if m is not None:
                        pts = [(m[0, 0] * x + m[0, 1] * y + m[0, 3], m[1, 0] * x + m[1, 1] * y + m[1, 3]) for x, y in pts]
                    return [(float(x), float(y)) for x, y in pts], "its FootPrint"
    return None, ""


def _ifc_read(read, what: str):
    """`read()`, with what a malformed entity makes ifcopenshell's helpers raise (a missing or
    wrong-typed reference, a point of one coordinate) as one line naming `what`."""
    try:
        return read()
    except MALFORMED as e:
        raise OutlineError(f"{what} is malformed ({type(e).__name__}: {e})") from None


def _footprints(elements, unit_m: float) -> list:
    """Each element's shape seen from above, in metres (its triangles projected and united; the
    shapes come in the file's length unit, as this ifcopenshell writes them)."""
    import ifcopenshell.geom
    from shapely.geometry import Polygon
    from shapely.ops import unary_union
    settings = ifcopenshell.geom.settings()
    settings.set("use-world-coords", True)
    settings.set("disable-opening-subtractions", True)   # seen from above, a wall's door is still wall: faster, too
    out = []
    for s in elements:
        try:
            g = ifcopenshell.geom.create_shape(settings, s).geometry
        except RuntimeError:
            if s.is_a("IfcSpace"):
                raise OutlineError(f"{s.is_a()} {s.Name!r} has no geometry ifcopenshell can read") from None
            continue        # a slab or wall without a body (a ceiling's finish) does not bound a storey
        v, f = g.verts, g.faces
        tris = [Polygon([(v[3 * f[i + j]] * unit_m, v[3 * f[i + j] + 1] * unit_m) for j in range(3)])
                for i in range(0, len(f), 3)]
        shape = unary_union([t for t in tris if t.area > 1e-8]).buffer(0)
        if not shape.is_empty:
            out.append(shape)
    return out
