"""The ergonomic cost of paper section 3, in metres, from polygon distances.

Rules (paper sec. 3; distances are shapely's Euclidean polygon distances, 0 when rooms touch):
- entrance: each entrance room's distance to the front door segment;
- kitchen: every entrance and dining room is assigned its nearest kitchen; a kitchen costs the
  mean distance to the rooms assigned to it (a kitchen nobody is assigned to has no cost);
- bathroom: the same with entrance, living, master and second rooms assigned to bathrooms;
- balcony: the minimum distance to a room of the preferred neighbour types.
The plan's cost is the mean over all rooms of those four types that have a cost; a plan with
none has cost NaN (reported apart, never counted as zero).

Two protocols (docs/evaluation.md). `strict` is the rules above, as the paper's text states them.
`paper` is how the paper's published evaluation code computes the cost: a user room is assigned
to the kitchen or bathroom whose *centroid* is nearest to its centroid (ties: the first), every
kitchen or bathroom counts in the plan's mean (one nobody was assigned to as a zero-cost room,
provided some room was assigned at all), and a balcony's preferred neighbours leave out the dining
room that the text lists. The distances themselves are the same polygon distances.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Sequence

import numpy as np
import shapely

from ..core.plan import METRES_PER_UNIT, FloorPlan, RoomType as T

TERMS = ("entrance", "kitchen", "bathroom", "balcony")
KITCHEN_USERS = (T.ENTRANCE, T.DINING)
BATHROOM_USERS = (T.ENTRANCE, T.LIVING, T.MASTER, T.SECOND)
# The paper's revised rule (iv): kitchen, dining, living, master, second and study rooms.
BALCONY_NEIGHBOURS = (T.KITCHEN, T.DINING, T.LIVING, T.MASTER, T.SECOND, T.STUDY)
# The paper's evaluation code: the same without the dining room.
PAPER_BALCONY_NEIGHBOURS = (T.KITCHEN, T.LIVING, T.MASTER, T.SECOND, T.STUDY)
PROTOCOLS = ("paper", "strict")


def check_protocol(protocol: str) -> str:
    if protocol not in PROTOCOLS:
        raise ValueError(f"protocol must be one of {', '.join(PROTOCOLS)}, got {protocol!r}")
    return protocol


@dataclass
class ErgonomicCost:
    total: float                                    # metres; NaN when no room has a cost
    terms: dict[str, float]                         # mean per term (NaN when it does not apply)
    rooms: list[tuple[int, str, float]] = field(default_factory=list)  # (room index, term, metres)
    assignments: list[tuple[int, int, float, str]] = field(default_factory=list)  # (from, to, metres, term); to=-1: door

    @property
    def defined(self) -> bool:
        return not math.isnan(self.total)


def _pairs_for(plan: FloorPlan, protocol: str = "strict"):
    """The (room i, room j or -1 for the door) distances this plan's cost needs."""
    idx = {t: [i for i, r in enumerate(plan.rooms) if r.type == t] for t in T}
    pairs = [(i, -1) for i in idx[T.ENTRANCE]]
    for users, target in ((KITCHEN_USERS, (T.KITCHEN,)), (BATHROOM_USERS, (T.BATHROOM,))):
        targets = [j for t in target for j in idx[t]]
        if targets:
            pairs += [(i, j) for t in users for i in idx[t] for j in targets]
    neighbours = [j for t in (PAPER_BALCONY_NEIGHBOURS if protocol == "paper" else BALCONY_NEIGHBOURS) for j in idx[t]]
    pairs += [(i, j) for i in idx[T.BALCONY] for j in neighbours]
    return idx, neighbours, pairs


def ergonomic_costs(plans: Sequence[FloorPlan], protocol: str = "strict") -> list[ErgonomicCost]:
    """Costs of many plans with one vectorised shapely distance call, under `protocol`."""
    check_protocol(protocol)
    prepared = [_pairs_for(p, protocol) for p in plans]
    geoms_a, geoms_b, polygons = [], [], []
    for plan, (_, _, pairs) in zip(plans, prepared):
        polys = plan.room_polygons()
        polygons.append(polys)
        door = plan.door_segment()
        for i, j in pairs:
            geoms_a.append(polys[i])
            geoms_b.append(door if j < 0 else polys[j])
    dist = shapely.distance(np.array(geoms_a, dtype=object), np.array(geoms_b, dtype=object)) * METRES_PER_UNIT \
        if geoms_a else np.zeros(0)
    out, k = [], 0
    for polys, (idx, neighbours, pairs) in zip(polygons, prepared):
        d = {pair: float(v) for pair, v in zip(pairs, dist[k:k + len(pairs)])}
        k += len(pairs)
        near = _centroid_distances(polys, pairs) if protocol == "paper" else d
        out.append(_combine(idx, neighbours, d, near, every_target=protocol == "paper"))
    return out


def _centroid_distances(polys, pairs) -> dict:
    """Centroid-to-centroid distances for the room pairs (the paper code's assignment)."""
    c = [p.centroid for p in polys]
    return {(i, j): (c[i].distance(c[j]) if j >= 0 else 0.0) for i, j in pairs}


def _combine(idx, neighbours, d, near=None, every_target: bool = False) -> ErgonomicCost:
    """`d`: polygon distances (the cost); `near`: the distances that choose a user room's
    kitchen or bathroom (`d` itself, or centroid distances); `every_target`: every kitchen or
    bathroom counts in the mean once some room was assigned, an unassigned one at zero."""
    near = d if near is None else near
    rooms, assignments = [], []
    for i in idx[T.ENTRANCE]:
        rooms.append((i, "entrance", d[(i, -1)]))
        assignments.append((i, -1, d[(i, -1)], "entrance"))
    for term, users, target in (("kitchen", KITCHEN_USERS, T.KITCHEN), ("bathroom", BATHROOM_USERS, T.BATHROOM)):
        if not idx[target]:
            continue
        assigned: dict[int, list[float]] = {}
        for t in users:
            for i in idx[t]:
                j = min(idx[target], key=lambda j: (near[(i, j)], j))   # nearest; ties to the first
                assigned.setdefault(j, []).append(d[(i, j)])
                assignments.append((i, j, d[(i, j)], term))
        for j in idx[target]:
            if j in assigned:
                rooms.append((j, term, sum(assigned[j]) / len(assigned[j])))
            elif every_target and assigned:
                rooms.append((j, term, 0.0))
    if neighbours:
        for i in idx[T.BALCONY]:
            j = min(neighbours, key=lambda j: (d[(i, j)], j))
            rooms.append((i, "balcony", d[(i, j)]))
            assignments.append((i, j, d[(i, j)], "balcony"))
    terms = {}
    for term in TERMS:
        v = [c for _, t, c in rooms if t == term]
        terms[term] = sum(v) / len(v) if v else math.nan
    total = sum(c for *_, c in rooms) / len(rooms) if rooms else math.nan
    rooms.sort()
    return ErgonomicCost(total, terms, rooms, assignments)


def ergonomic_cost(plan: FloorPlan, protocol: str = "strict") -> ErgonomicCost:
    """>>> from ergoshort.core.plan import FloorPlan, FrontDoor, Room
    >>> sq = lambda x, y: ((x, y), (x + 10, y), (x + 10, y + 10), (x, y + 10))
    >>> p = FloorPlan(sq(0, 0), FrontDoor((0, 0), (0, 5)), (Room(T.LIVING, sq(0, 0)), Room(T.BATHROOM, sq(10, 0))))
    >>> ergonomic_cost(p).total
    0.0
    >>> math.isnan(ergonomic_cost(p.replace(rooms=p.rooms[:1])).total)
    True
    """
    return ergonomic_costs([plan], protocol)[0]
