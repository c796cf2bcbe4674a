"""Livability: can a flat be walked through as people live in it (docs/evaluation.md).

The plans carry no interior doors, so access is read from walls: two rooms are joined where
they share at least `DOOR_M` of wall (a door fits). On that access graph:

- the front door's room (the room whose outline runs furthest along the front door) should be
  circulation: a living room, dining room or entrance;
- every private room (a bedroom, the kitchen, a bathroom) should border circulation; a
  bathroom that borders none but borders a bedroom that does is an en-suite, reached through
  its bedroom (counted apart);
- every room should be reachable from the front door's room;
- every habitable room (living, dining, bedrooms, kitchen) should touch the outline with at
  least `DOOR_M` of wall, where a window can go.

Real RPLAN plans meet these nearly always; they are checks, not preferences.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

import numpy as np
import shapely

from ..core.plan import METRES_PER_UNIT, FloorPlan, RoomType

DOOR_M = 0.9                            # the widest common interior door leaf with its frame
CIRCULATION = frozenset({RoomType.LIVING, RoomType.DINING, RoomType.ENTRANCE})
BEDROOMS = frozenset({RoomType.MASTER, RoomType.SECOND, RoomType.CHILD, RoomType.STUDY, RoomType.GUEST})
PRIVATE = BEDROOMS | {RoomType.KITCHEN, RoomType.BATHROOM}
HABITABLE = BEDROOMS | {RoomType.LIVING, RoomType.DINING, RoomType.KITCHEN}
# bands of boundary area (m²) in which bedrooms per plan are compared
AREA_BANDS_M2 = (60.0, 90.0, 120.0)


def shared_wall_m(a, b) -> float:
    """Metres of wall two polygons (grid units) share."""
    return float(shapely.Polygon(a).exterior.intersection(shapely.Polygon(b).exterior).length) * METRES_PER_UNIT


def access_graph(plan: FloorPlan) -> dict[int, set[int]]:
    """{room index: the rooms it is joined to}: a shared wall of at least `DOOR_M`."""
    polys = [shapely.Polygon(r.polygon) for r in plan.rooms]
    rings = [p.exterior for p in polys]
    tree = shapely.STRtree(polys)
    out = {i: set() for i in range(len(polys))}
    for i, j in zip(*tree.query(polys, predicate="intersects")):
        if i < j and rings[i].intersection(rings[j]).length * METRES_PER_UNIT >= DOOR_M - 1e-9:
            out[int(i)].add(int(j))
            out[int(j)].add(int(i))
    return out


def front_door_room(plan: FloorPlan) -> int | None:
    """The room whose outline runs furthest along the front door (None: no room touches it)."""
    door = plan.door_segment()
    best, length = None, 0.0
    for i, r in enumerate(plan.rooms):
        along = shapely.Polygon(r.polygon).exterior.intersection(door.buffer(1e-6)).length
        if along > length + 1e-9:
            best, length = i, along
    return best


@dataclass(frozen=True)
class Access:
    """One plan's livability checks."""
    door_room: RoomType | None          # the front door's room's type
    private: int                        # bedrooms, kitchens and bathrooms
    private_reached: int                # ... that border circulation
    ensuite: int                        # bathrooms reached only through a bedroom that borders circulation
    reachable: bool                     # every room reachable from the front door's room
    habitable: int
    habitable_outside: int              # habitable rooms with a window's wall on the outline
    bedrooms: int

    @property
    def door_in_circulation(self) -> bool:
        return self.door_room in CIRCULATION

    @property
    def private_reached_with_ensuite(self) -> int:
        return self.private_reached + self.ensuite

    @property
    def failures(self) -> int:
        """Checks failed: the front door into a private room, each private room with no way in
        (an en-suite has one), some room that no one reaches from the front door's room."""
        return (not self.door_in_circulation) + self.private - self.private_reached_with_ensuite + (not self.reachable)


def private_access(types: Sequence[RoomType], graph: dict[int, set[int]]) -> tuple[list, set, set]:
    """(the private rooms, those that border circulation, the en-suites: bathrooms reached only
    through a bedroom that does), as room indices of `types` on the access graph `graph`."""
    circ = {i for i, t in enumerate(types) if t in CIRCULATION}
    private = [i for i, t in enumerate(types) if t in PRIVATE]
    reached = {i for i in private if graph[i] & circ}
    ensuite = {i for i in private if i not in reached and types[i] == RoomType.BATHROOM
               and any(types[j] in BEDROOMS and j in reached for j in graph[i])}
    return private, reached, ensuite


def access(plan: FloorPlan) -> Access:
    """The livability checks of one (valid) plan."""
    graph = access_graph(plan)
    types = [r.type for r in plan.rooms]
    private, reached, ensuite = private_access(types, graph)
    door = front_door_room(plan)
    seen = set() if door is None else _reach(graph, door)
    outline = shapely.Polygon(plan.boundary).exterior
    habitable = [i for i, t in enumerate(types) if t in HABITABLE]
    outside = sum(shapely.Polygon(plan.rooms[i].polygon).exterior.intersection(outline).length * METRES_PER_UNIT
                  >= DOOR_M - 1e-9 for i in habitable)
    return Access(None if door is None else types[door], len(private), len(reached), len(ensuite),
                  len(seen) == len(types) and bool(types), len(habitable), outside,
                  sum(t in BEDROOMS for t in types))


def _reach(graph: dict[int, set[int]], start: int) -> set[int]:
    seen, todo = {start}, [start]
    while todo:
        for j in graph[todo.pop()] - seen:
            seen.add(j)
            todo.append(j)
    return seen


def _pct(a: int, b: int) -> float:
    return 100.0 * a / b if b else math.nan


def livability(valid: Sequence[FloorPlan]) -> dict:
    """The livability fields of `metrics.Table` over valid plans."""
    found = [access(p) for p in valid]
    private = sum(a.private for a in found)
    return dict(
        door_in_circulation_pct=_pct(sum(a.door_in_circulation for a in found), len(found)),
        private_reached_pct=_pct(sum(a.private_reached for a in found), private),
        private_reached_ensuite_pct=_pct(sum(a.private_reached_with_ensuite for a in found), private),
        all_reachable_pct=_pct(sum(a.reachable for a in found), len(found)),
        habitable_outside_pct=_pct(sum(a.habitable_outside for a in found), sum(a.habitable for a in found)),
        bedrooms_per_plan=float(np.mean([a.bedrooms for a in found])) if found else math.nan)


def area_band(plan: FloorPlan) -> int:
    """Index of the boundary's area band (`AREA_BANDS_M2`)."""
    area = shapely.Polygon(plan.boundary).area * METRES_PER_UNIT ** 2
    return int(np.searchsorted(AREA_BANDS_M2, area, side="right"))


def band_names() -> list[str]:
    edges = [0.0, *AREA_BANDS_M2]
    return [f"{a:.0f}-{b:.0f} m²" for a, b in zip(edges, edges[1:])] + [f"over {edges[-1]:.0f} m²"]


def bedrooms_against_real(generated: Sequence[FloorPlan | None], real: Sequence[FloorPlan]) -> dict:
    """Bedrooms per plan of the generated plans against the real plans of the same outlines
    (pairs in order; a missing or invalid generated plan is left out with its real one), per
    area band of the outline and over all: {band: {plans, generated, real, same_count_pct}}."""
    rows: dict[str, list] = {name: [] for name in band_names() + ["all"]}
    names = band_names()
    for g, r in zip(generated, real):
        if g is None:
            continue
        pair = (sum(x.type in BEDROOMS for x in g.rooms), sum(x.type in BEDROOMS for x in r.rooms))
        rows[names[area_band(r)]].append(pair)
        rows["all"].append(pair)
    return {name: {"plans": len(p),
                   "generated": float(np.mean([a for a, _ in p])) if p else None,
                   "real": float(np.mean([b for _, b in p])) if p else None,
                   "same_count_pct": _pct(sum(a == b for a, b in p), len(p)) if p else None}
            for name, p in rows.items()}
