"""A drawn outline onto the model's grid, honestly: every step says what it did and how far it
moved the outline, and what the model cannot write is refused with the reason and the value.

An `Outline` (`ergoshort.io.importer` reads one from DXF, GeoJSON, SVG or IFC) is a ring in the
file's units with y up, and perhaps a door. `fit` turns it into a prompt on the 256 grid and the
`Frame` that maps the grid back onto the file, so plans written with that frame overlay the
source drawing (docs/import.md):

1. metres: the file's unit (a DXF's $INSUNITS, an IFC's length unit, an SVG's --scale);
2. rotation: a rotated rectilinear outline is turned onto the axes by its edges' mean direction
   (modulo 90 degrees, weighted by length); an edge still off the axes by more than the
   tolerance is refused;
3. placement: an outline already on grid points of the 18 m square stays where it is (the
   project's own exports); any other is centred on the grid, as RPLAN's plans are;
4. snapping: each horizontal edge gets one whole grid row and each vertical edge one column
   (18 m / 256 = 7.03 cm), so the ring stays rectilinear; edges that snapping shortens to nothing
   are dropped;
5. the door: projected onto the nearest snapped edge and rounded to grid points.
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field

from ..core.errors import UserError
from .export import Frame
from ..core.plan import GRID, METRES_PER_UNIT, FloorPlan, FrontDoor, canonical_polygon, without_collinear

DEFAULT_TOLERANCE_M = 0.10      # how far an edge may stray off the axes and still be snapped onto them
MIN_DOOR_M = 0.6                # narrower is not a front door (99.3% of RPLAN's doors are wider)
MAX_UNITS = GRID - 1            # coordinates are 0..255
PLACE_EPS = 1e-6                # "already on a grid point", in grid units


class OutlineError(UserError, ValueError):
    """An outline the model cannot write; the message names the problem and the value."""


class SeveralDoors(OutlineError):
    """The drawing has several doors that could be the front door (design proposes one)."""


@dataclass(frozen=True)
class Outline:
    """A ring (file units, y up, no repeated closing vertex) and the door's two points if the file
    has one. `unit` names the file's unit and `unit_m` is its length in metres; `source` says
    where the ring came from. `door_problem`: why the file's door could not be read (several
    candidates, say), said only where no door is given by hand: `--door` wins. `crs`: the source's
    coordinate reference system as it names it (a GeoJSON's `crs` member, as JSON), written back
    with the plans. `geo`: (lon0, lat0, east m/deg, north m/deg) where the file is in longitude and
    latitude and `ring` has been projected to metres on the plane tangent there (`geodesy`)."""
    ring: tuple
    door: tuple | None = None
    unit: str = "m"
    unit_m: float = 1.0
    source: str = ""
    notes: tuple = ()
    door_problem: str | None = None
    door_unsure: bool = False       # the problem is a choice among several drawn doors, not a broken one
    crs: str | None = None
    geo: tuple | None = None


@dataclass(frozen=True)
class DoorSpec:
    """A door given by hand: on the source ring's edge `edge` (vertex edge -> edge + 1),
    starting `offset_m` from its first vertex, `width_m` wide."""
    edge: int
    offset_m: float
    width_m: float = 0.9

    @classmethod
    def parse(cls, text: str) -> "DoorSpec":
        """'EDGE:OFFSET[:WIDTH]' in metres.

        >>> DoorSpec.parse("2:1.5")
        DoorSpec(edge=2, offset_m=1.5, width_m=0.9)
        >>> DoorSpec.parse("x")
        Traceback (most recent call last):
        ...
        ergoshort.io.fitting.OutlineError: --door expects EDGE:OFFSET[:WIDTH] (metres), e.g. 0:1.2 or 3:0.5:1.0, got 'x'
        """
        parts = str(text).split(":")
        try:
            if len(parts) not in (2, 3):
                raise ValueError
            edge, nums = int(parts[0]), [float(v) for v in parts[1:]]
            if edge < 0 or not all(math.isfinite(v) and v >= 0 for v in nums):
                raise ValueError
        except ValueError:
            raise OutlineError("--door expects EDGE:OFFSET[:WIDTH] (metres), e.g. 0:1.2 or 3:0.5:1.0, "
                               f"got {text!r}") from None
        return cls(edge, *nums)

    def points(self, ring, unit_m: float) -> tuple:
        if self.edge >= len(ring):
            raise OutlineError(f"--door edge {self.edge}: the outline has edges 0 to {len(ring) - 1}")
        (x0, y0), (x1, y1) = ring[self.edge], ring[(self.edge + 1) % len(ring)]
        length = math.hypot(x1 - x0, y1 - y0) * unit_m
        if self.offset_m + self.width_m > length + 1e-9:
            raise OutlineError(f"--door {self.edge}:{self.offset_m:g}:{self.width_m:g}: edge {self.edge} is "
                               f"{length:.2f} m long")
        at = lambda t: (x0 + (x1 - x0) * t / length, y0 + (y1 - y0) * t / length)  # noqa: E731
        return (at(self.offset_m), at(self.offset_m + self.width_m))


@dataclass(frozen=True)
class Fit:
    """The prompt on the grid, the frame back to the file, and what each step did."""
    prompt: FloorPlan
    frame: Frame
    steps: tuple
    warnings: tuple = ()
    max_move_cm: float = 0.0
    angle_deg: float = 0.0
    source_m: tuple = field(default=(), repr=False)   # the outline in metres, y up, as read

    def report(self) -> str:
        return "\n".join([*self.steps, *(f"warning: {w}" for w in self.warnings)])


# --- steps ---------------------------------------------------------------------------------

MAX_COORDINATE = 1e12    # no drawing's unit puts a flat this far out (a UTM northing in mm is ~1e10)


def point(p, what: str = "outline") -> tuple[float, float]:
    """(x, y) of a vertex as read from a file: two real numbers, finite and of a drawing's size.

    >>> point(("1", 2.5))
    Traceback (most recent call last):
    ...
    ergoshort.io.fitting.OutlineError: outline: vertex ('1', 2.5) is not two numbers
    """
    ok = isinstance(p, (tuple, list)) and len(p) >= 2 and all(
        isinstance(v, (int, float)) and not isinstance(v, bool) for v in p[:2])
    if not ok:
        raise OutlineError(f"{what}: vertex {_short(p)} is not two numbers")
    try:
        x, y = float(p[0]), float(p[1])
    except OverflowError:
        x = y = math.inf
    if not (math.isfinite(x) and math.isfinite(y)):
        raise OutlineError(f"{what}: vertex {_short(p)} is not a finite number")
    if max(abs(x), abs(y)) > MAX_COORDINATE:
        raise OutlineError(f"{what}: vertex ({x:.3g}, {y:.3g}) is beyond any drawing's extent ({MAX_COORDINATE:g})")
    return x, y


def _short(v, limit: int = 60) -> str:
    text = repr(tuple(v) if isinstance(v, list) else v)
    return text if len(text) <= limit else text[:limit - 3] + "..."


def clean_ring(ring, what: str = "outline") -> list[tuple[float, float]]:
    """Finite points, a repeated closing vertex and repeated neighbours dropped; at least 4 left.

    >>> clean_ring([(0, 0), (1, 0), (1, 0), (1, 1), (0, 1), (0, 0)])
    [(0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0)]
    """
    pts = []
    for p in ring:
        x, y = point(p, what)
        if not pts or (x, y) != pts[-1]:
            pts.append((x, y))
    while len(pts) > 1 and pts[0] == pts[-1]:
        pts.pop()
    if len(pts) < 4:
        raise OutlineError(f"{what}: {len(pts)} vertices; an apartment outline has at least 4")
    return pts


def check_simple(ring, what: str = "outline") -> None:
    from shapely.geometry import Polygon
    from shapely.validation import explain_validity
    poly = Polygon(ring)
    if not poly.is_valid or poly.area <= 0:
        raise OutlineError(f"{what}: the ring is not a simple polygon ({explain_validity(poly).lower()})")


def main_angle(ring) -> float:
    """The edges' direction modulo 90 degrees (length-weighted circular mean), in (-45, 45].

    >>> round(main_angle([(0, 0), (2, 0), (2, 1), (0, 1)]), 9)
    0.0
    >>> c, s = math.cos(math.radians(30)), math.sin(math.radians(30))
    >>> round(main_angle([(0, 0), (2 * c, 2 * s), (2 * c - s, 2 * s + c), (-s, c)]), 6)
    30.0
    """
    sx = sy = 0.0
    for (x0, y0), (x1, y1) in zip(ring, ring[1:] + ring[:1]):
        length = math.hypot(x1 - x0, y1 - y0)
        phi = math.atan2(y1 - y0, x1 - x0)
        sx, sy = sx + length * math.cos(4 * phi), sy + length * math.sin(4 * phi)
    deg = math.degrees(math.atan2(sy, sx) / 4)
    return 0.0 if abs(deg) < 1e-9 else deg


def rotate(points, deg: float, about) -> list[tuple[float, float]]:
    c, s = math.cos(math.radians(deg)), math.sin(math.radians(deg))
    ox, oy = about
    return [(ox + c * (x - ox) - s * (y - oy), oy + s * (x - ox) + c * (y - oy)) for x, y in points]


def axis_edges(ring, tolerance_m: float) -> list[str]:
    """'h' or 'v' per edge; an edge whose smaller extent exceeds the tolerance is refused."""
    kinds = []
    for i, ((x0, y0), (x1, y1)) in enumerate(zip(ring, ring[1:] + ring[:1])):
        dx, dy = abs(x1 - x0), abs(y1 - y0)
        off = min(dx, dy)
        if off > tolerance_m:
            deg = math.degrees(math.atan2(min(dx, dy), max(dx, dy)))
            raise OutlineError(f"edge {i} is not axis-aligned: {deg:.1f} degrees off ({off:.2f} m across "
                               f"{math.hypot(dx, dy):.2f} m; --tolerance is {tolerance_m:g} m)")
        kinds.append("h" if dx >= dy else "v")
    return kinds


def merge_runs(ring, kinds):
    """Drop the vertices between two edges of the same direction (a straight run)."""
    keep = [i for i in range(len(ring)) if kinds[i - 1] != kinds[i]]
    if len(keep) < 4:
        raise OutlineError(f"outline: {len(keep)} corners after merging straight runs; at least 4 are needed")
    return [ring[i] for i in keep], [kinds[i] for i in keep]


def placement(ring_m, scale: float) -> tuple[float, float, bool]:
    """(tx, ty, kept): grid x = X / scale + tx, grid y = ty - Y / scale. An outline whose
    vertices are already grid points of the square keeps the project's own frame; any other is
    centred, to within a step."""
    on_grid = all(abs(v - round(v)) < PLACE_EPS and -PLACE_EPS <= v <= MAX_UNITS + PLACE_EPS
                  for x, y in ring_m for v in (x / scale, GRID - y / scale))
    if on_grid:
        return 0.0, float(GRID), True
    # centred to within a step, and shifted by the fraction of a step that brings the corners
    # nearest to grid points (a drawing on a regular grid of its own then snaps without moving)
    xs, ys = [x / scale for x, _ in ring_m], [y / scale for _, y in ring_m]
    px, py = _phase(xs), _phase(ys)
    return (round(GRID / 2 - (min(xs) + max(xs)) / 2 + px) - px,
            round(GRID / 2 + (min(ys) + max(ys)) / 2 - py) + py, False)


def _phase(values) -> float:
    """The offset in [-0.5, 0.5) that values lie nearest to, modulo 1 (their circular mean).

    >>> round(_phase([3.25, 7.25, -1.75]), 9)
    0.25
    """
    sx = sum(math.cos(2 * math.pi * v) for v in values)
    sy = sum(math.sin(2 * math.pi * v) for v in values)
    return math.atan2(sy, sx) / (2 * math.pi) if (sx, sy) != (0, 0) else 0.0


def snap(grid_pts, kinds) -> list[tuple[int, int]]:
    """Each horizontal edge onto its nearest grid row, each vertical edge onto its column; vertex i
    sits where edge i - 1 meets edge i.

    >>> snap([(0.2, 0.1), (9.6, -0.2), (9.9, 5.2), (0.4, 4.6)], ["h", "v", "h", "v"])
    [(0, 0), (10, 0), (10, 5), (0, 5)]
    """
    n = len(grid_pts)
    line = [round((grid_pts[i][1] + grid_pts[(i + 1) % n][1]) / 2) if k == "h"
            else round((grid_pts[i][0] + grid_pts[(i + 1) % n][0]) / 2) for i, k in enumerate(kinds)]
    out = []
    for i in range(n):
        a, b = line[i - 1], line[i]        # edge into vertex i, edge out of it
        out.append((a, b) if kinds[i] == "h" else (b, a))
    return out


# --- the whole fit ---------------------------------------------------------------------------

def fit(outline: Outline, tolerance_m: float = DEFAULT_TOLERANCE_M, door: DoorSpec | None = None,
        name: str = "outline") -> Fit:
    """The outline as a prompt on the grid, with the frame back to the file (module docstring)."""
    if not (math.isfinite(tolerance_m) and 0 <= tolerance_m <= 1):
        raise OutlineError(f"--tolerance must be from 0 to 1 m, got {tolerance_m:g}")
    k, s = outline.unit_m, METRES_PER_UNIT
    steps = [f"read {outline.source or 'the outline'}" + (f" ({'; '.join(outline.notes)})" if outline.notes else "")]
    ring_file = clean_ring(outline.ring)
    ring = [(x * k, y * k) for x, y in ring_file]
    check_simple(ring)
    steps.append(f"units: {outline.unit}" + ("" if k == 1 else f" ({k:g} m each)"))
    angle = main_angle(ring)
    pivot = _centre(ring)
    if abs(angle) > 1e-7:
        ring = rotate(ring, -angle, pivot)
        steps.append(f"rotated by {-angle:+.2f} degrees onto the axes")
    else:
        angle = 0.0
        steps.append("axis-aligned already: not rotated")
    ring, kinds = merge_runs(ring, axis_edges(ring, tolerance_m))
    w, h = _extent(ring)
    if max(w, h) > MAX_UNITS * s:
        raise OutlineError(f"outline is {w:.2f} x {h:.2f} m; the grid spans 18 m, so at most "
                           f"{MAX_UNITS * s:.2f} m across")
    tx, ty, kept = placement(ring, s)
    steps.append("on the project's grid already: not moved" if kept else
                 f"centred on the grid ({w:.2f} x {h:.2f} m in an 18 x 18 m square)")
    place = lambda p: (p[0] / s + tx, ty - p[1] / s)  # noqa: E731  metres on the axes -> grid
    grid_f = [place(p) for p in ring]
    boundary = canonical_polygon(snap(grid_f, kinds))
    boundary = without_collinear(boundary)
    if len(boundary) < 4:
        raise OutlineError("outline: snapping to the 7.03 cm grid collapses it (an edge shorter than a grid step?)")
    check_simple(boundary, "snapped outline")
    refuse_furniture(boundary)
    move = _max_move_cm(grid_f, boundary, s)
    steps.append(f"snapped {len(grid_f)} corners to the 7.03 cm grid: the farthest moved {move:.1f} cm"
                 + (f", {len(grid_f) - len(boundary)} dropped" if len(boundary) < len(grid_f) else ""))
    frame = _frame(angle, pivot, tx, ty, s, k, outline.unit, kept)
    if (outline.crs or outline.geo) and frame.matrix is not None:
        frame = dataclasses.replace(frame, crs=outline.crs, geo=outline.geo)
    door_m = door_metres(outline, door, ring_file)
    door_m = rotate(door_m, -angle, pivot) if angle else door_m
    front, door_step = place_door(boundary, [place(p) for p in door_m], s, tolerance_m)
    steps.append(door_step)
    prompt = FloorPlan(boundary, front, (), name)
    warnings = size_warnings(prompt)
    width = prompt.door_segment().length * s
    if width < MIN_DOOR_M:
        if not kept:
            raise OutlineError(f"the door is {width:.2f} m wide on the grid (a front door is at least {MIN_DOOR_M:g} m)")
        warnings.append(f"the door is {width:.2f} m wide, narrower than a front door ({MIN_DOOR_M:g} m); kept, as "
                        "this outline is on the project's grid already (RPLAN has a few such doors)")
    return Fit(prompt, frame, tuple(steps), tuple(warnings), move, angle,
               tuple((x * k, y * k) for x, y in ring_file))


def door_metres(outline: Outline, door: DoorSpec | None, ring_file) -> list[tuple[float, float]]:
    """The front door's points in metres, in the file's frame: `door` given by hand wins over
    the file's own door, whose problem (`Outline.door_problem`) is said only without one."""
    k = outline.unit_m
    pts = door.points(ring_file, k) if door is not None else outline.door
    if door is None and outline.door_problem:
        raise OutlineError(outline.door_problem)
    if pts is None:
        raise OutlineError("no front door: draw it as a LINE on a layer named DOOR (a LineString in GeoJSON, "
                           "a <line id=\"door\"> in SVG, an IfcDoor), or give --door EDGE:OFFSET[:WIDTH]")
    if len(pts) < 2:
        raise OutlineError(f"the door has {len(pts)} point(s); a door is a line (two points) or a box")
    return [(x * k, y * k) for x, y in (point(p, "door") for p in pts)]


def place_door(boundary, pts, scale: float, tolerance_m: float) -> tuple[FrontDoor, str]:
    """The door (grid, float: a line's two ends, or a door block's box) on the boundary edge it
    runs along furthest, among those within the tolerance of it (the nearest breaking ties), as
    its extent along that edge, rounded to grid points."""
    from shapely.geometry import LineString, Polygon
    door = LineString(pts) if len(pts) == 2 else Polygon(pts)
    limit = tolerance_m + scale          # the outline's own snapping moves edges up to half a step
    near, nearest = [], math.inf
    for (x0, y0), (x1, y1) in zip(boundary, boundary[1:] + boundary[:1]):
        kind = "h" if y0 == y1 else "v"
        lo, hi = sorted((x0, x1) if kind == "h" else (y0, y1))
        along = [p[0] if kind == "h" else p[1] for p in pts]
        d = LineString([(x0, y0), (x1, y1)]).distance(door)
        nearest = min(nearest, d)
        if d * scale <= limit:
            overlap = min(hi, max(along)) - max(lo, min(along))
            near.append((-overlap, d, kind, y0 if kind == "h" else x0, lo, hi, along))
    if not near:
        raise OutlineError(f"the door is {nearest * scale:.2f} m from the outline (at most {limit:.2f} m): "
                           "a front door lies on the boundary")
    _, d, kind, at, lo, hi, along = min(near, key=lambda c: c[:2])
    a, b = (min(max(round(v), lo), hi) for v in (min(along), max(along)))
    if b == a:
        raise OutlineError("the door has no width along the boundary")
    ends = ((a, at), (b, at)) if kind == "h" else ((at, a), (at, b))
    return (FrontDoor(*ends).canonical(),
            f"door: {(b - a) * scale:.2f} m on the boundary, moved {d * scale * 100:.1f} cm onto it")


def refuse_furniture(boundary) -> None:
    """An outline (grid points) smaller than the smallest flat of the training split is no
    apartment (a piece of furniture, one room): refused, saying so, before the door is looked at."""
    from shapely.geometry import Polygon

    from ..knowledge.plausible import PlausibleProgramme
    smallest = PlausibleProgramme.load().smallest_m2
    area = Polygon(boundary).area * METRES_PER_UNIT ** 2
    if smallest is not None and area < smallest:
        raise OutlineError(f"the outline is {area:.1f} m2, smaller than any flat the model learned from (the "
                           f"smallest training plan is {smallest:.0f} m2): a room or a piece of furniture? "
                           "choose the flat's outline (--layer)")


def size_warnings(prompt: FloorPlan) -> list[str]:
    """An outline outside the boundary areas RPLAN's plans span (learned with the plausible
    programme: `python -m ergoshort plausible`)."""
    lo, hi = area_range_m2()
    if lo is None:
        return []
    area = prompt.boundary_polygon().area * METRES_PER_UNIT ** 2
    if not lo <= area <= hi:
        side = "smaller" if area < lo else "larger"
        return [f"the outline is {area:.0f} m2, {side} than RPLAN's plans ({lo:.0f} to {hi:.0f} m2, 1st to 99th "
                "percentile): the model learned from those sizes"]
    return []


def area_range_m2() -> tuple:
    from ..knowledge.plausible import PlausibleProgramme
    return PlausibleProgramme.load().area_range_m2 or (None, None)


# --- helpers -------------------------------------------------------------------------------

def _centre(ring):
    xs, ys = [x for x, _ in ring], [y for _, y in ring]
    return ((min(xs) + max(xs)) / 2, (min(ys) + max(ys)) / 2)


def _extent(ring):
    xs, ys = [x for x, _ in ring], [y for _, y in ring]
    return max(xs) - min(xs), max(ys) - min(ys)


def _max_move_cm(grid_f, boundary, scale) -> float:
    """The farthest any source corner lies from the snapped ring, in centimetres."""
    from shapely.geometry import Point, Polygon
    ring = Polygon(boundary).exterior
    return max(ring.distance(Point(p)) for p in grid_f) * scale * 100


def _frame(angle, pivot, tx, ty, s, k, unit, kept) -> Frame:
    if kept and not angle and k == 1:
        return Frame(s)
    def file_point(g):
        x, y = (g[0] - tx) * s, (ty - g[1]) * s
        if angle:
            (x, y), = rotate([(x, y)], angle, pivot)
        return (x / k, y / k)
    o, ex, ey = file_point((0, 0)), file_point((1, 0)), file_point((0, 1))
    return Frame(s, (ex[0] - o[0], ey[0] - o[0], o[0], ex[1] - o[1], ey[1] - o[1], o[1]), unit, k)
