"""The outlines a drawing offers, and choosing one: by `--pick N`, by name (`--layer`), or by
default the one a name marks as the boundary, else the only one of a flat's size.

A real drawing holds many closed shapes: furniture, hatches, the rooms, the storeys of a house.
Each reader lists them as `Candidate`s (in the file's units); `choose` picks one or refuses with
the list, so that `design --list` and the refusal say what the next command can name.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from .fitting import OutlineError

MAX_LISTED = 4          # a refusal names this many candidates (one line); `design --list` names them all


@dataclass(frozen=True)
class Candidate:
    """One outline a file offers: `ring` in file units (y up), `kind` what it is ("closed
    polyline", "walls' outer face", "storey"), `name` what --layer matches (a layer, storey, id,
    class), `marked` when the file names it the boundary; `note` says more, or starts "error: "
    with why the shape cannot be an outline."""
    kind: str
    name: str
    ring: tuple
    marked: bool = False
    note: str = ""
    raw: tuple = ()         # the ring as the file has it, where `ring` is projected (longitude / latitude)

    def area(self, unit_m: float = 1.0) -> float:
        a = 0.5 * abs(sum(x0 * y1 - x1 * y0 for (x0, y0), (x1, y1) in zip(self.ring, self.ring[1:] + self.ring[:1])))
        return a * unit_m ** 2

    def extent_m(self, unit_m: float) -> float:
        xs, ys = [p[0] for p in self.ring], [p[1] for p in self.ring]
        return max(max(xs) - min(xs), max(ys) - min(ys)) * unit_m

    def describe(self, index: int, unit_m: float | None) -> str:
        size = f"{self.area(unit_m):.1f} m2" if unit_m else f"{self.area():.4g} units2 (no scale)"
        name = f" {self.name!r}" if self.name else ""
        return f"[{index}] {self.kind}{name}: {size}, {len(self.ring)} vertices" + (f" ({self.note})" if self.note else "")


def flat_limits() -> tuple[float | None, float]:
    """(smallest training flat in m2 or None where not learned, the grid's span in m): a flat's size."""
    from ..core.plan import METRES_PER_UNIT
    from ..knowledge.plausible import PlausibleProgramme
    from .fitting import MAX_UNITS
    return PlausibleProgramme.load().smallest_m2, MAX_UNITS * METRES_PER_UNIT


def flat_sized(c: Candidate, unit_m: float | None, limits: tuple | None = None) -> bool:
    """Of a flat's size (`flat_limits`): no smaller than the smallest training flat, no wider than the grid."""
    if unit_m is None:
        return True
    smallest_m2, span_m = limits or flat_limits()
    return (smallest_m2 is None or c.area(unit_m) >= smallest_m2) and c.extent_m(unit_m) <= span_m


def polygon_m(c: Candidate, unit_m: float):
    """The candidate's ring as a shapely polygon in metres (made valid)."""
    from shapely.geometry import Polygon
    return Polygon([(x * unit_m, y * unit_m) for x, y in c.ring]).buffer(0)


def ring_in(polygon_m_, unit_m: float) -> tuple:
    """A polygon in metres as a ring in file units, its holes filled."""
    from .shapes import filled, ring_of
    return tuple((x / unit_m, y / unit_m) for x, y in ring_of(filled(polygon_m_)))


def joined_rooms(rooms_m: list, unit_m: float, kind: str, noun: str) -> list[Candidate]:
    """Rooms (polygons in metres) joined across the walls between them: each group of two or
    more is a candidate flat, its note counting them."""
    from .shapes import joined
    out = []
    for group in joined(rooms_m):
        members = sum(1 for r in rooms_m if group.contains(r.representative_point()))
        if members >= 2:
            out.append(Candidate(kind, "", ring_in(group, unit_m), note=f"{members} {noun}"))
    return out


def choose(cands: list[Candidate], what: str, unit_m: float | None, layer: str | None = None,
           pick: int | None = None) -> tuple[int, Candidate]:
    """(index, candidate): `pick` by index, else those named `layer`, else the marked ones, else
    those of a flat's size; exactly one must remain, or the refusal lists them."""
    if pick is not None:
        if not 0 <= pick < len(cands):
            raise OutlineError(f"--pick {pick}: the file offers {len(cands)} {what}(s), numbered 0 to "
                               f"{len(cands) - 1} (design --list draws them)")
        return pick, cands[pick]
    indexed = list(enumerate(cands))
    if layer is not None:
        indexed = [(i, c) for i, c in indexed if c.name.lower() == layer.lower()]
        if not indexed:
            names = sorted({c.name for c in cands if c.name})
            raise OutlineError(f"no {what} named {layer!r}; the names are: {', '.join(names[:30]) or 'none'}")
    elif len(indexed) > 1:
        marked = [(i, c) for i, c in indexed if c.marked]
        indexed = marked or _flat_sized(indexed, unit_m) or _none_flat_sized(indexed, what, unit_m)
    if len(indexed) == 1:
        return indexed[0]
    if not indexed:
        raise OutlineError(f"no {what} found")
    raise OutlineError(f"{len(indexed)} {what}s could be the flat: " + "; ".join(
        c.describe(i, unit_m) for i, c in indexed[:MAX_LISTED]) + ("; ..." if len(indexed) > MAX_LISTED else "")
        + ". Choose one with --pick N (design --list draws them numbered)")


def _none_flat_sized(indexed, what: str, unit_m):
    smallest, span = flat_limits()
    largest = max(indexed, key=lambda ic: ic[1].area(unit_m or 1.0))
    raise OutlineError(f"none of the {len(indexed)} {what}s is of a flat's size (at least {smallest or 0:.0f} m2, the "
                       f"smallest training flat, and at most {span:.1f} m across); the "
                       f"largest is {largest[1].describe(largest[0], unit_m)}"
                       + (f", {largest[1].extent_m(unit_m):.1f} m across" if unit_m else "") + " (design --list draws them all)")


def _flat_sized(indexed, unit_m):
    limits = flat_limits()
    return [(i, c) for i, c in indexed if flat_sized(c, unit_m, limits)]


def distinct(cands: list[Candidate], tolerance: float) -> list[Candidate]:
    """The candidates without repeats: one whose bounds round to an earlier one's on a grid of
    `tolerance` (file units) and whose area matches within 1% is the same outline found two ways
    (a layer's faces and all faces)."""
    out: list[Candidate] = []
    seen: dict[tuple, list[float]] = {}
    for c in cands:
        if not c.ring or not all(abs(v) < 1e15 for p in c.ring for v in p):     # nan and inf fail too
            out.append(c)
            continue
        key = tuple(round(v / tolerance) for v in _bounds(c.ring))
        if any(math.isclose(c.area(), a, rel_tol=0.01) for a in seen.get(key, [])):
            continue
        seen.setdefault(key, []).append(c.area())
        out.append(c)
    return out


def _bounds(ring):
    xs, ys = [p[0] for p in ring], [p[1] for p in ring]
    return (min(xs), min(ys), max(xs), max(ys))
