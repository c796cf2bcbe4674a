"""The paper's augmentations: rotations by 90/180/270 degrees, mirror symmetry, room permutation.

Transforms map the grid 0..255 onto itself (v -> 255 - v), so every result stays in range; each
returns a canonical plan (orientation and start vertex recomputed, mirrored polygons re-oriented).
"""
from __future__ import annotations

import random
from typing import Callable

from ..core.plan import GRID, FloorPlan, FrontDoor, Room

M = GRID - 1


def _map(plan: FloorPlan, f: Callable[[int, int], tuple[int, int]]) -> FloorPlan:
    pts = lambda poly: tuple(f(x, y) for x, y in poly)
    return FloorPlan(pts(plan.boundary), FrontDoor(*pts(plan.door.points)),
                     tuple(Room(r.type, pts(r.polygon)) for r in plan.rooms), plan.id, plan.extra).canonical()


def rotate(plan: FloorPlan, quarter_turns: int) -> FloorPlan:
    """Rotate by 90 degrees `quarter_turns` times (any integer; taken mod 4)."""
    k = quarter_turns % 4
    f = {0: lambda x, y: (x, y), 1: lambda x, y: (M - y, x),
         2: lambda x, y: (M - x, M - y), 3: lambda x, y: (y, M - x)}[k]
    return _map(plan, f)


def mirror(plan: FloorPlan, axis: str) -> FloorPlan:
    """axis 'x' flips x, 'y' flips y, 'xy' flips both (a half turn)."""
    f = {"x": lambda x, y: (M - x, y), "y": lambda x, y: (x, M - y),
         "xy": lambda x, y: (M - x, M - y)}.get(axis)
    if f is None:
        raise ValueError(f"mirror axis must be 'x', 'y' or 'xy', got {axis!r}")
    return _map(plan, f)


def permute_rooms(plan: FloorPlan, rng: random.Random) -> FloorPlan:
    rooms = list(plan.rooms)
    rng.shuffle(rooms)
    return plan.replace(rooms=tuple(rooms))


def random_augment(plan: FloorPlan, rng: random.Random, rotations: bool = True,
                   mirrors: bool = True, permutation: bool = True) -> FloorPlan:
    """One random element of the group (4 rotations x optional mirror) and a room shuffle."""
    if rotations:
        plan = rotate(plan, rng.randrange(4))
    if mirrors and rng.random() < 0.5:
        plan = mirror(plan, "x")
    if permutation:
        plan = permute_rooms(plan, rng)
    return plan
