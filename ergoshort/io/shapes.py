"""From what a drawing draws to the outline of a flat: rooms joined across the walls between
them, walls drawn as lines closed into faces, and the outer face of a drawing's walls.

Architects rarely draw the flat's outline itself: an IFC storey has its rooms (IfcSpaces), which
stop at the walls' faces; a DXF has its walls as LINEs and ARCs; a floor-plan SVG has room and wall
polygons. Each helper here takes plain shapely geometry in metres and returns polygons; the
readers (`importer`) decide which of them to offer (docs/import.md, "Real drawings").
"""
from __future__ import annotations

import math

WALL_GAP_M = 0.5        # rooms further apart than this are not one flat (walls are 0.1-0.45 m thick)
DOOR_GAP_M = 1.2        # an opening in a wall up to this wide is bridged when walls are closed
SLIVER_M = 0.4          # a ledge thinner than this on a drawing's outer face is a pilaster, a sill or a symbol
SNAP_M = 0.005          # line ends closer than this are one point (drawings are rarely exact)
ARC_STEP_DEG = 10       # an arc, for the outer face, as chords at most this many degrees apart
MAX_EXTENT_M = 1000.0   # a shape wider than this, or further out than MAX_FAR_M, is not part of a flat's drawing
MAX_FAR_M = 1e7         # (a mutated number, a site plan): left out, so the geometry stays bounded in time
MAX_SHAPES = 20_000     # shapes or segments one outline is computed from, at most


def _mitre(shape, d: float):
    return shape.buffer(d, join_style="mitre", mitre_limit=10.0)


def joined(polygons, gap_m: float = WALL_GAP_M) -> list:
    """`polygons` (rooms) joined across gaps up to `gap_m` wide (the walls between them): a
    morphological closing with mitred corners, so rectilinear rooms keep their corners. Each
    polygon of the result is one group of rooms, largest first, holes (a courtyard, a shaft)
    kept."""
    from shapely.ops import unary_union
    polygons = [p for p in polygons if _sane(p.bounds)][:MAX_SHAPES]
    parts = [p for p in polygons if p.is_valid and p.area > 0] or [p.buffer(0) for p in polygons]
    if not parts:
        return []
    grown = _mitre(unary_union([_mitre(p, gap_m / 2) for p in parts]), -gap_m / 2)
    return sorted(_polygons(grown.simplify(SNAP_M)), key=lambda p: -p.area)


def faces(lines, snap_m: float = SNAP_M) -> list:
    """The closed faces that line work (walls drawn as LINEs, ARC chords, open polylines) makes,
    ends within `snap_m` of each other joined; largest first. At most MAX_SHAPES segments."""
    import itertools

    import numpy as np
    import shapely
    from shapely.ops import polygonize
    pairs = itertools.islice(((a, b) for line in lines for a, b in zip(line, line[1:])), 4 * MAX_SHAPES)
    seg = np.asarray([(a[0], a[1], b[0], b[1]) for a, b in pairs], dtype=float).reshape(-1, 4)
    seg = np.round(seg / snap_m) * snap_m
    lo, hi = np.minimum(seg[:, :2], seg[:, 2:]), np.maximum(seg[:, :2], seg[:, 2:])
    keep = (np.isfinite(seg).all(1) & (np.abs(seg) <= MAX_FAR_M).all(1) & ((hi - lo) <= MAX_EXTENT_M).all(1)
            & (seg[:, :2] != seg[:, 2:]).any(1))
    seg = seg[keep][:MAX_SHAPES]
    if not len(seg):
        return []
    segments = shapely.linestrings(seg.reshape(-1, 2, 2))
    return sorted(polygonize(shapely.union_all(segments)), key=lambda p: -p.area)


def outer_face(shapes, gap_m: float = DOOR_GAP_M):
    """The outline around a drawing's walls: the shapes (wall faces, filled wall polygons) united,
    openings up to `gap_m` (doors, windows drawn as gaps) bridged, and holes (the rooms) filled;
    ledges thinner than SLIVER_M trimmed; the largest such outline, or None."""
    from shapely.geometry import Polygon
    groups = joined(shapes, gap_m)
    if not groups:
        return None
    face = _mitre(_mitre(Polygon(groups[0].exterior), -SLIVER_M / 2), SLIVER_M / 2)
    parts = _polygons(face.simplify(SNAP_M))
    return Polygon(max(parts, key=lambda p: p.area).exterior) if parts else None


def filled(polygon):
    """The polygon without its holes: a flat's outline encloses its rooms."""
    from shapely.geometry import Polygon
    return Polygon(polygon.exterior)


def ring_of(polygon) -> list[tuple[float, float]]:
    """The exterior as a list of (x, y), without the repeated closing vertex."""
    return [(float(x), float(y)) for x, y in polygon.exterior.coords[:-1]]


def arc_points(centre, radius: float, start_deg: float, end_deg: float) -> list[tuple[float, float]]:
    """An arc (counter-clockwise from start to end, as DXF draws them) as chord points."""
    sweep = (end_deg - start_deg) % 360 or 360
    n = max(2, math.ceil(sweep / ARC_STEP_DEG) + 1)
    return [(centre[0] + radius * math.cos(math.radians(start_deg + sweep * i / (n - 1))),
             centre[1] + radius * math.sin(math.radians(start_deg + sweep * i / (n - 1)))) for i in range(n)]


def bulge_points(p0, p1, bulge: float) -> list[tuple[float, float]]:
    """A polyline segment with a bulge (tan of a quarter of its arc's angle) as chord points,
    p0 first, p1 left out (the next segment starts there)."""
    if not bulge:
        return [p0]
    theta = 4 * math.atan(bulge)
    chord = math.dist(p0, p1)
    if chord == 0:
        return [p0]
    radius = chord / (2 * math.sin(abs(theta) / 2))
    mx, my = (p0[0] + p1[0]) / 2, (p0[1] + p1[1]) / 2
    ux, uy = (p1[0] - p0[0]) / chord, (p1[1] - p0[1]) / chord
    h = math.copysign(math.sqrt(max(radius ** 2 - (chord / 2) ** 2, 0.0)), bulge) * (1 if abs(theta) < math.pi else -1)
    cx, cy = mx - uy * h, my + ux * h
    a0 = math.degrees(math.atan2(p0[1] - cy, p0[0] - cx))
    sweep = math.degrees(theta)
    n = max(2, math.ceil(abs(sweep) / ARC_STEP_DEG) + 1)
    return [(cx + radius * math.cos(math.radians(a0 + sweep * i / (n - 1))),
             cy + radius * math.sin(math.radians(a0 + sweep * i / (n - 1)))) for i in range(n - 1)]


def _sane(bounds) -> bool:
    x0, y0, x1, y1 = bounds
    return (all(math.isfinite(v) and abs(v) <= MAX_FAR_M for v in bounds)
            and x1 - x0 <= MAX_EXTENT_M and y1 - y0 <= MAX_EXTENT_M)


def _polygons(shape) -> list:
    if shape.is_empty:
        return []
    if shape.geom_type == "Polygon":
        return [shape]
    return [g for g in getattr(shape, "geoms", []) if g.geom_type == "Polygon" and g.area > 0]
