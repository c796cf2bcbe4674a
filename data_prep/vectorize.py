"""Category map -> vector plan whose rooms tile the interior exactly.

1. interior: every pixel enclosed by the exterior wall ring (exterior wall + front door);
2. rooms: 4-connected regions of one room category (walls tell rooms of one type apart);
3. interior walls and doors go to the neighbouring rooms: across a wall's thickness (a short run
   of unassigned pixels between two rooms) the run is split at its middle; what is left (wall
   junctions) takes the nearest room. Every interior pixel ends in exactly one room;
4. specks (rooms under `min_room_area` pixels) merge into the neighbour they share most edge with;
5. each room is traced to a rectilinear polygon on pixel corners, vertices only where it turns;
   the boundary is the outline of the union, the front door the stretch of boundary that the
   door pixels touch.
Anything that cannot become a clean plan raises `Rejected` with a named reason.
"""
from __future__ import annotations

from bisect import bisect_left, bisect_right

import numpy as np
from scipy import ndimage

from ergoshort.core.plan import GRID, FloorPlan, FrontDoor, Room, RoomType, canonical_polygon
from ergoshort.core.tokens import CONTEXT_LENGTH, sequence_length as tokens_in_plan
from .readers import EXTERIOR_WALL, FRONT_DOOR

MIN_ROOM_AREA = 16   # pixels (0.08 m^2); smaller regions are rendering noise, not rooms
WALL_MAX = 8         # thickest wall split across its thickness, in pixels (RPLAN walls are ~3)
MAX_TOKENS = CONTEXT_LENGTH

FOUR = ndimage.generate_binary_structure(2, 1)


class Rejected(Exception):
    """A plan the pipeline drops; `reason` is the manifest key."""

    def __init__(self, reason: str, detail: str = ""):
        super().__init__(f"{reason}: {detail}" if detail else reason)
        self.reason, self.detail = reason, detail


# --- tracing ------------------------------------------------------------------------------

def outline(mask: np.ndarray) -> tuple[tuple[int, int], ...]:
    """The outer outline of a 4-connected pixel region as a rectilinear polygon on pixel corners
    (pixel (r, c) spans x in [c, c+1], y in [r, r+1]), canonical, without collinear vertices.
    Raises Rejected('hole') when the region encloses something and Rejected('pinch') when two
    of its pixels touch only at a corner.

    >>> m = np.zeros((4, 4), bool); m[1:3, 1:3] = True
    >>> outline(m)
    ((1, 1), (3, 1), (3, 3), (1, 3))
    >>> m[2, 2] = False            # an L
    >>> len(outline(m))
    6
    """
    ys, xs = np.nonzero(mask)
    if len(ys) == 0:
        raise Rejected("empty", "region has no pixels")
    y0, x0 = ys.min(), xs.min()
    crop = mask[y0:ys.max() + 1, x0:xs.max() + 1]
    p = np.pad(crop, 1)
    tl, tr, bl, br = p[:-1, :-1], p[:-1, 1:], p[1:, :-1], p[1:, 1:]
    n = tl.astype(np.int8) + tr + bl + br
    if ((tl & br & ~tr & ~bl) | (tr & bl & ~tl & ~br)).any():
        raise Rejected("pinch", "pixels touching only at a corner")
    cy, cx = np.nonzero((n == 1) | (n == 3))
    # the one outgoing edge at each corner, walking with the region on the left (y down)
    east, west = tr & ~br, bl & ~tl
    south = br & ~bl                     # north (tl & ~tr) is what is left
    rows: dict[int, list[int]] = {}
    cols: dict[int, list[int]] = {}
    for y, x in zip(cy.tolist(), cx.tolist()):
        rows.setdefault(y, []).append(x)
        cols.setdefault(x, []).append(y)
    for v in rows.values():
        v.sort()
    for v in cols.values():
        v.sort()
    start = (int(cy[0]), int(cx[0]))   # np.nonzero is row-major: the top-left corner
    loop = []
    y, x = start
    for _ in range(len(cy) + 1):
        loop.append((x, y))
        if east[y, x]:
            r = rows[y]; x = r[bisect_right(r, x)]
        elif west[y, x]:
            r = rows[y]; x = r[bisect_left(r, x) - 1]
        elif south[y, x]:
            c = cols[x]; y = c[bisect_right(c, y)]
        else:
            c = cols[x]; y = c[bisect_left(c, y) - 1]
        if (y, x) == start:
            break
    else:
        raise Rejected("pinch", "outline does not close")
    if len(loop) != len(cy):
        raise Rejected("hole", f"outline has {len(cy) - len(loop)} corners on an inner loop")
    return canonical_polygon((int(px + x0), int(py + y0)) for px, py in loop)


# --- labelling ----------------------------------------------------------------------------

def interior_mask(cat: np.ndarray) -> np.ndarray:
    ring = (cat == EXTERIOR_WALL) | (cat == FRONT_DOOR)
    if not ring.any():
        raise Rejected("no_boundary", "no exterior wall pixels")
    lab, _ = ndimage.label(~ring, FOUR)
    border = np.unique(np.concatenate([lab[0], lab[-1], lab[:, 0], lab[:, -1]]))
    inside = ~ring & ~np.isin(lab, border)
    if not inside.any():
        raise Rejected("empty_plan", "nothing inside the exterior wall")
    return inside


def room_instances(cat: np.ndarray, inside: np.ndarray) -> tuple[np.ndarray, list[int]]:
    """Instance map (0 = not yet a room) and the room type of each instance id (1-based)."""
    inst = np.zeros(cat.shape, np.int32)
    types = [-1]
    for t in np.unique(cat[inside]):
        if t > RoomType.WALL_IN:
            continue
        lab, n = ndimage.label((cat == t) & inside, FOUR)
        inst[lab > 0] = lab[lab > 0] + (len(types) - 1)
        types += [int(t)] * n
    return inst, types


def _runs_along_rows(inst: np.ndarray, free: np.ndarray, wall_max: int):
    """For every free pixel, the room that a row-wise split of its run would give it."""
    h, w = inst.shape
    pos = np.broadcast_to(np.arange(w, dtype=np.int32), (h, w))
    left = np.maximum.accumulate(np.where(~free, pos, -1), axis=1)
    right = np.minimum.accumulate(np.where(~free, pos, w)[:, ::-1], axis=1)[:, ::-1]
    rr = np.arange(h)[:, None]
    lab_l = np.where(left >= 0, inst[rr, np.clip(left, 0, w - 1)], 0)
    lab_r = np.where(right < w, inst[rr, np.clip(right, 0, w - 1)], 0)
    nearer_left = (pos - left) <= (right - pos)
    choice = np.where((lab_l > 0) & (lab_r > 0), np.where(nearer_left, lab_l, lab_r), np.maximum(lab_l, lab_r))
    length = right - left - 1
    ok = free & (length <= wall_max) & (choice > 0)
    return choice, length, ok


def assign_walls(inst: np.ndarray, inside: np.ndarray, wall_max: int = WALL_MAX) -> np.ndarray:
    inst = inst.copy()
    for _ in range(2):
        free = inside & (inst == 0)
        if not free.any():
            return inst
        ch, lh, okh = _runs_along_rows(inst, free, wall_max)
        cv, lv, okv = _runs_along_rows(inst.T, free.T, wall_max)
        cv, lv, okv = cv.T, lv.T, okv.T
        use_v = okv & (~okh | (lv < lh))
        inst = np.where(okh & ~use_v, ch, inst)
        inst = np.where(use_v, cv, inst)
    free = inside & (inst == 0)
    if free.any():
        if not (inst > 0).any():
            raise Rejected("empty_plan", "no room pixels inside the boundary")
        _, (iy, ix) = ndimage.distance_transform_edt(inst == 0, return_indices=True)
        inst = np.where(free, inst[iy, ix], inst)
    return inst


def _shared_edges(inst: np.ndarray) -> dict[tuple[int, int], int]:
    pairs = []
    for a, b in ((inst[:, :-1], inst[:, 1:]), (inst[:-1, :], inst[1:, :])):
        m = (a != b) & (a > 0) & (b > 0)
        pairs.append(np.stack([a[m], b[m]], 1))
    p = np.concatenate(pairs)
    p = np.concatenate([p, p[:, ::-1]])
    keys, counts = np.unique(p, axis=0, return_counts=True)
    return {(int(a), int(b)): int(c) for (a, b), c in zip(keys, counts)}


def merge_specks(inst: np.ndarray, min_area: int = MIN_ROOM_AREA) -> np.ndarray:
    inst = inst.copy()
    isolated: set[int] = set()   # specks with no neighbouring room: left for the filters
    while True:
        ids, areas = np.unique(inst[inst > 0], return_counts=True)
        small = [(a, i) for i, a in zip(ids.tolist(), areas.tolist()) if a < min_area and i not in isolated]
        if not small or len(ids) == 1:
            return inst
        _, sid = min(small)
        shared = {b: c for (a, b), c in _shared_edges(inst).items() if a == sid}
        if not shared:
            isolated.add(sid)
            continue
        inst[inst == sid] = max(shared, key=lambda b: (shared[b], -b))


# --- front door ---------------------------------------------------------------------------

def door_segment(cat: np.ndarray, inside: np.ndarray) -> tuple[tuple[int, int], tuple[int, int]]:
    door = cat == FRONT_DOOR
    if not door.any():
        raise Rejected("no_front_door", "no front door pixels")
    lines: dict[tuple[str, int], list[int]] = {}
    # vertical edges at x = c + 1 between (r, c) and (r, c + 1), and horizontal ones likewise
    for (r, c) in zip(*np.nonzero(door[:, :-1] & inside[:, 1:])):
        lines.setdefault(("v", c + 1), []).append(r)
    for (r, c) in zip(*np.nonzero(inside[:, :-1] & door[:, 1:])):
        lines.setdefault(("v", c + 1), []).append(r)
    for (r, c) in zip(*np.nonzero(door[:-1, :] & inside[1:, :])):
        lines.setdefault(("h", r + 1), []).append(c)
    for (r, c) in zip(*np.nonzero(inside[:-1, :] & door[1:, :])):
        lines.setdefault(("h", r + 1), []).append(c)
    if not lines:
        raise Rejected("zero_width_door", "front door pixels do not touch the interior")
    best = None
    for (kind, k), cells in lines.items():
        cells = sorted(set(int(v) for v in cells))
        start = prev = cells[0]
        for v in cells[1:] + [None]:
            if v is None or v != prev + 1:
                run = (prev + 1 - start, kind, k, start, prev + 1)
                best = run if best is None or run[0] > best[0] else best
                start = v
            prev = v if v is not None else prev
    _, kind, k, a, b = best
    pts = ((k, a), (k, b)) if kind == "v" else ((a, k), (b, k))
    return tuple((int(x), int(y)) for x, y in pts)


# --- the whole conversion -----------------------------------------------------------------

def sequence_length(boundary, rooms) -> int:
    return tokens_in_plan(len(boundary), [len(r.polygon) for r in rooms])


def vectorise(cat: np.ndarray, plan_id: str = "", min_room_area: int = MIN_ROOM_AREA,
              wall_max: int = WALL_MAX, max_tokens: int = MAX_TOKENS, drop_imperfect: bool = False) -> FloorPlan:
    """Category map -> FloorPlan, or Rejected(reason). Filters run in a fixed order, so the
    reason is the first problem found."""
    ring = (cat == EXTERIOR_WALL) | (cat == FRONT_DOOR)
    if not ring.any():
        raise Rejected("no_boundary", "no exterior wall pixels")
    # work on the ring's bounding box plus a 1-pixel margin of outside: same result, less area
    ys, xs = np.nonzero(ring.any(1))[0], np.nonzero(ring.any(0))[0]
    oy, ox = max(int(ys[0]) - 1, 0), max(int(xs[0]) - 1, 0)
    cat = cat[oy:int(ys[-1]) + 2, ox:int(xs[-1]) + 2]
    inside = interior_mask(cat)
    door = door_segment(cat, inside)
    inst, types = room_instances(cat, inside)
    if len(types) == 1:
        raise Rejected("empty_plan", "no room pixels inside the boundary")
    inst = merge_specks(assign_walls(inst, inside, wall_max), min_room_area)
    _, n_parts = ndimage.label(inside, FOUR)
    if n_parts != 1:
        raise Rejected("boundary_not_simple", f"the interior has {n_parts} separate parts")
    try:
        boundary = outline(inside)
    except Rejected as e:
        raise Rejected("boundary_not_simple", f"boundary {e.reason}: {e.detail}") from None
    rooms = []
    for rid in np.unique(inst[inside]).tolist():
        if rid <= 0:
            continue
        m = inst == rid
        if m.sum() < min_room_area:
            raise Rejected("degenerate_room", f"an isolated {RoomType(types[rid]).label} of {int(m.sum())} pixels")
        if ndimage.label(m, FOUR)[1] != 1:
            raise Rejected("degenerate_room", f"a {RoomType(types[rid]).label} in several pieces")
        try:
            poly = outline(m)
        except Rejected as e:
            reason = "room_inside_another" if e.reason == "hole" else "degenerate_room"
            raise Rejected(reason, f"{RoomType(types[rid]).label}: {e.detail}") from None
        rooms.append(Room(RoomType(types[rid]), poly))
    rooms.sort(key=lambda r: (int(r.type), r.polygon[0][1], r.polygon[0][0]))
    present = {r.type for r in rooms}
    if RoomType.BATHROOM not in present:
        raise Rejected("no_bathroom")
    extra = {}
    if RoomType.KITCHEN not in present:   # the paper's "imperfect" plans: kept, flagged, counted apart
        if drop_imperfect:
            raise Rejected("no_kitchen")
        extra["imperfect"] = "no_kitchen"
    for poly in [boundary] + [r.polygon for r in rooms]:
        for (xa, ya), (xb, yb) in zip(poly, poly[1:] + poly[:1]):
            if xa != xb and ya != yb:
                raise Rejected("non_manhattan", f"edge ({xa},{ya})-({xb},{yb})")
        if any(not (0 <= x + ox < GRID and 0 <= y + oy < GRID) for x, y in poly):
            raise Rejected("out_of_grid", "a vertex on the image edge (coordinate 256)")
    n = sequence_length(boundary, rooms)
    if n > max_tokens:
        raise Rejected("too_long", f"{n} tokens > {max_tokens}")
    return _shift(FloorPlan(boundary, FrontDoor(*door).canonical(), tuple(rooms), plan_id, extra), ox, oy)


def _shift(plan: FloorPlan, dx: int, dy: int) -> FloorPlan:
    move = lambda pts: tuple((x + dx, y + dy) for x, y in pts)
    return FloorPlan(move(plan.boundary), FrontDoor(*move(plan.door.points)),
                     tuple(Room(r.type, move(r.polygon)) for r in plan.rooms), plan.id, plan.extra)
