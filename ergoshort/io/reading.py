"""What every outline reader shares: the names that mark a boundary or a door in any of the
languages drawings are labelled in, one-of-several choice, and a door given by its centre."""
from __future__ import annotations

import math
import re

from .export import UNITS_M
from .fitting import OutlineError, SeveralDoors

BOUNDARY_NAMES = re.compile(r"boundary|outline|footprint|umriss|contour", re.I)
# door and front door in English, German, French, Spanish, Italian and Dutch (a part of the name)
DOOR_NAMES = re.compile(r"door|entr|t(ü|ue|u)r\b|porte|puerta|porta|deur|eingang|ingang|ingresso", re.I)
FRONT_NAMES = re.compile(r"front|entr|main|haust(ü|ue|u)r|eingang|wohnungst|principal|ingresso|voordeur|ingang", re.I)
# a door named like this is one between rooms (the project's exports write them): not the front door
INTERIOR_NAMES = re.compile(r"interior|internal|inner|innen|int(é|e)rieur|interno|interna|binnen", re.I)


def _front_door_name(text: str) -> bool:
    """A name that may be the front door's: like a door, not like an interior one."""
    return bool(DOOR_NAMES.search(text)) and not INTERIOR_NAMES.search(text)


MAX_BLOCK_ENTITIES = 10_000      # a door block draws tens; nested inserts multiply without bound
# what a parser of a malformed file raises from inside its own code (a value of the wrong type)
MALFORMED = (ValueError, TypeError, KeyError, IndexError, AttributeError, OverflowError)


def _one(items, what: str, how: str):
    if len(items) == 1:
        return items[0]
    if not items:
        raise OutlineError(f"no {what} found; {how}")
    raise OutlineError(f"{len(items)} {what}s found (a second polygon or a hole?); {how}")


def _unit_for(metres: float) -> str:
    return next((name for name, m in UNITS_M.items() if math.isclose(m, metres, rel_tol=1e-9)), f"{metres:g} m")


def _door_along(ring, centre, width):
    """A door given by its centre and width (an IfcDoor) as two points along the nearest edge."""
    best = None
    for (x0, y0), (x1, y1) in zip(ring, ring[1:] + ring[:1]):
        dx, dy = x1 - x0, y1 - y0
        length = math.hypot(dx, dy)
        if length == 0:
            continue
        t = max(0.0, min(length, ((centre[0] - x0) * dx + (centre[1] - y0) * dy) / length))
        px, py = x0 + dx * t / length, y0 + dy * t / length
        d = math.hypot(centre[0] - px, centre[1] - py)
        if best is None or d < best[0]:
            best = (d, px, py, dx / length, dy / length)
    _, px, py, ux, uy = best
    h = width / 2
    return ((px - ux * h, py - uy * h), (px + ux * h, py + uy * h))



def _door_or_problem(read) -> dict:
    """Outline's door fields from `read()`: the door's points, or why not (several candidates,
    a malformed one) and whether that is only a choice among several doors: the outline is still
    read, and the problem is said only where no door is given by hand (`Outline.door_problem`)."""
    try:
        return {"door": read()}
    except OutlineError as e:
        return {"door": None, "door_problem": str(e), "door_unsure": isinstance(e, SeveralDoors)}
