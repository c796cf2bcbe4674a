"""Where a notebook's plans come from: the prepared RPLAN split, RPLAN converted live, or, when
RPLAN is nowhere, plans the project makes itself (tilings of the demo outlines), so a fresh
clone runs every notebook. Project-made plans illustrate the code; they are never a result.
"""
from __future__ import annotations

import random

from ..core.plan import FloorPlan, Room, RoomType, canonical_polygon

# Types for the tilings' pieces: the larger half, largest first; the smaller half, smallest first.
_LARGE = (RoomType.LIVING, RoomType.MASTER, RoomType.SECOND, RoomType.CHILD, RoomType.STUDY)
_SMALL = (RoomType.BATHROOM, RoomType.KITCHEN, RoomType.BALCONY, RoomType.BATHROOM, RoomType.STORAGE)


class NoPlans(SystemExit):
    """A notebook that cannot get the plans it needs (printed as one message, no traceback)."""


def _pieces(boundary: tuple, rng: random.Random, n_rooms: int) -> list[tuple]:
    """Cut a rectilinear outline into rectangles: vertical strips between its vertices' x, then
    guillotine cuts of the largest piece until there are `n_rooms` (cuts keep pieces >= 16 units)."""
    from shapely.geometry import Polygon, box
    poly = Polygon(boundary)
    xs = sorted({x for x, _ in boundary})
    ys = [y for _, y in boundary]
    rects = []
    for x0, x1 in zip(xs, xs[1:]):
        part = poly.intersection(box(x0, min(ys), x1, max(ys)))
        for g in getattr(part, "geoms", [part]):
            if g.area > 0:
                bx0, by0, bx1, by1 = (int(round(v)) for v in g.bounds)
                rects.append((bx0, by0, bx1, by1))
    while len(rects) < n_rooms:
        rects.sort(key=lambda r: (r[2] - r[0]) * (r[3] - r[1]))
        x0, y0, x1, y1 = rects.pop()
        w, h = x1 - x0, y1 - y0
        if max(w, h) < 32:
            rects.append((x0, y0, x1, y1))
            break
        if w >= h:
            c = rng.randrange(x0 + 16, x1 - 15)
            rects += [(x0, y0, c, y1), (c, y0, x1, y1)]
        else:
            c = rng.randrange(y0 + 16, y1 - 15)
            rects += [(x0, y0, x1, c), (x0, c, x1, y1)]
    return rects


def tiled_plans(n: int, seed: int = 0) -> list[FloorPlan]:
    """`n` plans that tile the demo outlines (in their 8 rotations and mirror images) exactly
    with rectangular rooms: valid, fully covered, overlap-free, with a kitchen and a bathroom.

    >>> ps = tiled_plans(3)
    >>> [len(p.rooms) >= 4 for p in ps], ps[0].id
    ([True, True, True], 'made-0')
    """
    from ..training.augment import mirror, rotate
    from .outlines import demo_prompts
    rng = random.Random(seed)
    outlines = demo_prompts()
    out = []
    for i in range(n):
        base = outlines[i % len(outlines)]
        k = (i // len(outlines)) % 8
        shaped = rotate(base, k % 4)
        shaped = mirror(shaped, "x") if k >= 4 else shaped
        rects = _pieces(shaped.boundary, rng, rng.randrange(5, 9))
        rects.sort(key=lambda r: -(r[2] - r[0]) * (r[3] - r[1]))
        n_small = len(rects) // 2
        types = list(_LARGE[: len(rects) - n_small]) + list(reversed(_SMALL[:n_small]))
        rooms = tuple(Room(t, canonical_polygon([(x0, y0), (x1, y0), (x1, y1), (x0, y1)]))
                      for t, (x0, y0, x1, y1) in zip(types, rects))
        out.append(FloorPlan(shaped.boundary, shaped.door, rooms, f"made-{i}", {"made_by": "ergoshort.apps.samples"}))
    return out


def real_split(split: str, limit: int | None, publish: bool = False) -> tuple[list[FloorPlan], str] | None:
    """(plans, where they come from) of one real split, or None when RPLAN is nowhere: the
    prepared split (`make data`), else (not when publishing) a sample of that split converted
    live. Never plans of another split."""
    from ..core import paths
    full = paths.prepared_data()
    if full is not None:
        plans = paths.read_split(split, full, limit=limit)
        return plans, f"real RPLAN plans: {len(plans):,} of the prepared {split} split ({full})"
    if publish:
        raise NoPlans(f"figures/ is made from the prepared {split} split, which is missing: run `make data` first")
    source = paths.rplan_source()
    if source is not None and source.exists():
        from data_prep.pipeline import convert_sample
        plans = convert_sample(split, limit=limit)
        full = paths.prepared_data()
        if full is not None:        # a large sample prepares every split once instead
            return plans, f"real RPLAN plans: {len(plans):,} of the {split} split, prepared now in {full}"
        return plans, (f"real RPLAN plans: {len(plans)} {split} plans converted live from {source.name} "
                       f"(`make data` prepares the whole split)")
    return None


def notebook_plans(split: str, limit: int | None, smoke: bool, publish: bool = False) -> tuple[list[FloorPlan], str]:
    """(plans, where they come from) for a notebook.

    1. The prepared split (`make data`): real RPLAN, that split only.
    2. Publishing (`make figures`) without it: refused, so figures/ only ever shows the full split.
    3. RPLAN reachable but not prepared: a sample converted live, only the plans of that split.
    4. No RPLAN anywhere: project-made tilings of the demo outlines, said so loudly.
    """
    real = real_split(split, limit, publish)
    if real is not None:
        return real
    plans = tiled_plans(limit or 60)
    return plans, (f"RPLAN NOT FOUND: {len(plans)} plans made by the project (tilings of the demo outlines) "
                   "stand in so the notebook runs. They illustrate the code, they are not results; set "
                   "ERGOSHORT_RPLAN and run `make data` for the real figures.")
