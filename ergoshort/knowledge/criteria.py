"""Computed criteria for the qualitative figure (paper Fig. 3's row labels), stated precisely.

- inaccessible bathroom: a bathroom that shares less than `door_m` of wall with every circulation
  room (living, entrance, dining), so it is reached only through a bedroom, kitchen or storage;
- blind corridor: the parts of the living room and entrance narrower than `width_m` (what a
  morphological opening of radius width_m / 2 removes), in m^2: narrow dead-end passages;
- better room arrangement: the drop in ergonomic cost from one plan to another.
"""
from __future__ import annotations

from ..core.plan import FloorPlan, RoomType as T

CIRCULATION = (T.LIVING, T.ENTRANCE, T.DINING)


def inaccessible_bathrooms(plan: FloorPlan, door_m: float = 0.8) -> int:
    polys = plan.room_polygons("m")
    n = 0
    for i, r in enumerate(plan.rooms):
        if r.type != T.BATHROOM:
            continue
        wall = max((polys[i].intersection(polys[j]).length for j, s in enumerate(plan.rooms)
                    if s.type in CIRCULATION and j != i), default=0.0)
        n += wall < door_m
    return n


def blind_corridor_area(plan: FloorPlan, width_m: float = 1.2) -> float:
    r = width_m / 2
    area = 0.0
    for room, poly in zip(plan.rooms, plan.room_polygons("m")):
        if room.type in (T.LIVING, T.ENTRANCE) and poly.is_valid:
            opened = poly.buffer(-r, join_style="mitre").buffer(r, join_style="mitre")
            area += poly.difference(opened).area
    return area


__all__ = ["inaccessible_bathrooms", "blind_corridor_area", "CIRCULATION"]
