"""Interior doors, placed from the access graph (`livability.access_graph`): the plans carry
none, so that a reader can see how a flat is walked through, they are drawn where an architect
would expect them.

A door goes on each edge of a tree that reaches every room it can from the front door's room:
circulation rooms from each other first, then every room that borders circulation from it, then
an en-suite bathroom through its bedroom, then what is left (a balcony off a bedroom) through
the room beside it, each time through the longest shared wall. On that wall's longest straight
piece the door is `WIDTH_M` wide (less where the piece is shorter), centred, at least `CLEAR_M`
from the piece's ends where it can be: clear of the corners.
"""
from __future__ import annotations

from dataclasses import dataclass

import shapely

from .livability import BEDROOMS, CIRCULATION, access_graph, front_door_room
from ..core.plan import METRES_PER_UNIT, FloorPlan, RoomType

WIDTH_M = 0.85                  # an interior door leaf (0.8-0.9 m is usual)
CLEAR_M = 0.1                   # kept from a corner or a crossing wall, where the wall is long enough


@dataclass(frozen=True)
class Door:
    """An interior door: its opening from `a` to `b` (grid units) on the wall between room
    `rooms[0]` (nearer the front door) and `rooms[1]` (the room it serves)."""
    a: tuple[float, float]
    b: tuple[float, float]
    rooms: tuple[int, int]

    @property
    def width_m(self) -> float:
        return shapely.LineString([self.a, self.b]).length * METRES_PER_UNIT


def door_tree(plan: FloorPlan, walls: "_Walls | None" = None) -> list[tuple[int, int]]:
    """(from, to) room pairs, in the order they were joined: a tree over the access graph from
    the front door's room (none where no room touches the front door). `walls`: the plan's
    shared walls, where the caller has them."""
    start = front_door_room(plan)
    if start is None:
        return []
    graph, types = access_graph(plan), [r.type for r in plan.rooms]
    walls = walls or _Walls(plan)
    reached, edges = {start}, []
    circulation = lambda i: types[i] in CIRCULATION               # noqa: E731
    steps = ((circulation, circulation),                          # the circulation rooms, from each other
             (lambda j: True, circulation),                       # every room beside circulation
             (lambda j: types[j] == RoomType.BATHROOM, lambda i: types[i] in BEDROOMS),   # en-suites
             (lambda j: True, lambda i: True))                    # what is left, through its neighbour
    for joins, through in steps:
        grew = True
        while grew:
            grew = False
            for j in range(len(types)):
                parents = [i for i in graph[j] & reached if through(i)] if j not in reached and joins(j) else []
                if parents:
                    i = max(parents, key=lambda i: (walls.length(i, j), -i))
                    reached.add(j)
                    edges.append((i, j))
                    grew = True
    return edges


class _Walls:
    """The walls rooms share, worked out once a pair."""

    def __init__(self, plan: FloorPlan):
        self.rings = [shapely.Polygon(r.polygon).exterior for r in plan.rooms]
        self.found: dict = {}

    def shared(self, i: int, j: int):
        key = (min(i, j), max(i, j))
        if key not in self.found:
            self.found[key] = self.rings[i].intersection(self.rings[j])
        return self.found[key]

    def length(self, i: int, j: int) -> float:
        return float(self.shared(i, j).length)


def _pieces(shared) -> list[tuple[tuple[float, float], tuple[float, float]]]:
    """The straight pieces of a shared wall (a line, lines or a collection with points)."""
    merged = shapely.line_merge(shapely.union_all([g for g in shapely.get_parts(shared) if g.length > 0])) \
        if shared.length > 0 else None
    if merged is None or merged.is_empty:
        return []
    out = []
    for line in shapely.get_parts(merged):
        pts = list(shapely.simplify(line, 0).coords)
        out += list(zip(pts, pts[1:]))
    return out


def door_on(a: tuple[float, float], b: tuple[float, float]) -> tuple[tuple[float, float], tuple[float, float]]:
    """The opening of a door on the straight wall piece from a to b: `WIDTH_M` wide, centred,
    `CLEAR_M` from its ends where the piece is long enough, else as wide as the piece allows."""
    length, width = shapely.LineString([a, b]).length, WIDTH_M / METRES_PER_UNIT
    if length < width + 2 * CLEAR_M / METRES_PER_UNIT:
        width = min(width, length)
    t0, t1 = (1 - width / length) / 2, (1 + width / length) / 2
    at = lambda t: (a[0] + (b[0] - a[0]) * t, a[1] + (b[1] - a[1]) * t)      # noqa: E731
    return at(t0), at(t1)


def interior_doors(plan: FloorPlan) -> list[Door]:
    """A door on each edge of `door_tree`, on the longest straight piece of the wall between the
    two rooms. A plan whose rooms are not valid polygons gets none."""
    walls = _Walls(plan)
    try:
        edges = door_tree(plan, walls)
    except shapely.errors.GEOSException:
        return []
    out = []
    for i, j in edges:
        pieces = _pieces(walls.shared(i, j))
        if not pieces:
            continue
        a, b = max(pieces, key=lambda p: shapely.LineString(p).length)
        out.append(Door(*door_on(a, b), (i, j)))
    return out
