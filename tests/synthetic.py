"""Synthetic plans for unit tests only (never a stand-in for a result)."""
from __future__ import annotations

import random

from ergoshort.core.plan import FloorPlan, FrontDoor, Room, RoomType, canonical_polygon


def rect(x0, y0, x1, y1):
    return canonical_polygon([(x0, y0), (x1, y0), (x1, y1), (x0, y1)])


def rect_plan(*rooms, door=((0, 2), (0, 8)), boundary=None, pid: str = "h") -> FloorPlan:
    """A hand plan of rectangular rooms: each room is (type, (x0, y0, x1, y1))."""
    return FloorPlan(boundary or rect(0, 0, 250, 250), FrontDoor(*door),
                     tuple(Room(t, rect(*b)) for t, b in rooms), pid)


def guillotine_plan(rng: random.Random, n_rooms: int = 5, pid: str = "syn") -> FloorPlan:
    """A rectangular apartment cut into rectangles by random guillotine cuts: rooms tile the
    boundary exactly; the door sits on the top wall."""
    x0, y0 = rng.randrange(10, 60), rng.randrange(10, 60)
    x1, y1 = x0 + rng.randrange(60, 180), y0 + rng.randrange(60, 180)
    boxes = [(x0, y0, x1, y1)]
    while len(boxes) < n_rooms:
        boxes.sort(key=lambda b: (b[2] - b[0]) * (b[3] - b[1]))
        bx0, by0, bx1, by1 = boxes.pop()
        if bx1 - bx0 >= by1 - by0 and bx1 - bx0 > 8:
            c = rng.randrange(bx0 + 4, bx1 - 3)
            boxes += [(bx0, by0, c, by1), (c, by0, bx1, by1)]
        elif by1 - by0 > 8:
            c = rng.randrange(by0 + 4, by1 - 3)
            boxes += [(bx0, by0, bx1, c), (bx0, c, bx1, by1)]
        else:
            boxes.append((bx0, by0, bx1, by1))
            break
    rooms = tuple(Room(RoomType(rng.randrange(13)), rect(*b)) for b in boxes)
    dx = rng.randrange(x0, x1 - 3)
    return FloorPlan(rect(x0, y0, x1, y1), FrontDoor((dx, y0), (dx + 3, y0)), rooms, pid)


def l_shaped_plan(pid: str = "L") -> FloorPlan:
    """An L-shaped apartment: a living room that wraps a bathroom, a kitchen and a balcony."""
    boundary = canonical_polygon([(20, 20), (120, 20), (120, 60), (80, 60), (80, 120), (20, 120)])
    rooms = (
        Room(RoomType.LIVING, canonical_polygon([(40, 20), (120, 20), (120, 60), (80, 60), (80, 100), (40, 100)])),
        Room(RoomType.BATHROOM, rect(20, 20, 40, 60)),
        Room(RoomType.KITCHEN, rect(20, 60, 40, 120)),
        Room(RoomType.BALCONY, rect(40, 100, 80, 120)),
    )
    return FloorPlan(boundary, FrontDoor((120, 30), (120, 45)), rooms, pid)
