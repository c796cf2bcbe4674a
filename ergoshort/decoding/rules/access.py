"""The access rule: every bedroom, kitchen and bathroom borders circulation (a living room,
dining room or entrance) with a door's width of wall (`livability.DOOR_M`), or is an en-suite
bathroom beside a bedroom, as in nearly every real flat.

The rule acts where a room closes. A private room that borders no circulation room must keep
a door's width of wall on free cells, where a circulation room may still come; a room that
would take the last of that wall from an earlier private room is the one to give it access.
Either way the closing room, where it fails, is written again, the same outline, as a
circulation type that fits it and is itself reached (`front_door.circulation_type`), so that
the private rooms beside it open into it; the room it was meant to be is then lacking and is
written elsewhere. Where no circulation type fits, it is rolled back like a stuck room while the
row has retries left. A plan that ends counts no free cell as a promise.
"""
from __future__ import annotations

import math
import weakref

import numpy as np
import torch

from ... import tokens as tk
from ...livability import BEDROOMS, DOOR_M, PRIVATE
from ...plan import METRES_PER_UNIT, RoomType
from ..state import CLOSE, CLOSE_LAST, DecodeState
from ..grid import largest_square, regions
from .front_door import circulation_type
from .plausible import below_counts

# the shared wall (unit cell edges) a door needs: what `livability.access_graph` counts as joined
DOOR_CELLS = math.ceil(DOOR_M / METRES_PER_UNIT - 1e-6)
_PRIVATE = frozenset(int(t) for t in PRIVATE)
_BEDROOMS = frozenset(int(t) for t in BEDROOMS)
# boxes of closed rooms' interiors, computed once a room: its tensor is never written after it
# closes, and the weak reference tells a reused id from the room it was computed for
_BOXES: dict[int, tuple] = {}


def box(cells: torch.Tensor) -> tuple[int, int, int, int]:
    """y0, y1, x0, x1 of a room's cells (a closed room's, cached)."""
    hit = _BOXES.get(id(cells))
    if hit is not None and hit[0]() is cells:
        return hit[1]
    a = cells.cpu().numpy()
    rows, cols = a.any(1), a.any(0)
    n = len(rows)
    found = (int(rows.argmax()), n - int(rows[::-1].argmax()), int(cols.argmax()), n - int(cols[::-1].argmax()))
    if len(_BOXES) > 50_000:
        _BOXES.clear()
    _BOXES[id(cells)] = (weakref.ref(cells), found)
    return found


def near(a: tuple, b: tuple) -> bool:
    """Two boxes overlap or touch."""
    return a[0] <= b[1] and b[0] <= a[1] and a[2] <= b[3] and b[2] <= a[3]


def wall(cells: torch.Tensor, b: torch.Tensor) -> int:
    """Unit edges between the cells of `cells` (a room) and those of `b`: their shared wall."""
    y0, y1, x0, x1 = box(cells)
    n = cells.shape[0]
    win = (slice(max(y0 - 1, 0), min(y1 + 1, n)), slice(max(x0 - 1, 0), min(x1 + 1, n)))
    a, o = cells[win].cpu().numpy(), b[win].cpu().numpy()
    return int(np.count_nonzero(a[:, :-1] & o[:, 1:]) + np.count_nonzero(a[:, 1:] & o[:, :-1])
               + np.count_nonzero(a[:-1] & o[1:]) + np.count_nonzero(a[1:] & o[:-1]))


def _joined(p: tuple, q: tuple) -> bool:
    return near(box(p[0]), box(q[0])) and wall(p[0], q[0]) >= DOOR_CELLS


def _reached(p: tuple, rooms: list, circulation: torch.Tensor) -> bool:
    """Room p borders a circulation room of `rooms`, or is a bathroom beside a bedroom."""
    return any(q is not p and (bool(circulation[q[1]]) or (p[1] == RoomType.BATHROOM and q[1] in _BEDROOMS))
               and _joined(p, q) for q in rooms)


class FreeWall:
    """Where a circulation room may still come in row r once its closing room (of `interior`,
    type t) is taken: free regions that hold the smallest circulation type the plan may still
    have (its count limits), worked out when first asked."""

    def __init__(self, state: DecodeState, r: int, interior: torch.Tensor, t: int):
        self.state, self.r = state, r
        self.free = state.free[r] & ~interior
        counts = state.counts[r].clone()
        counts[t] += 1
        tables = state.tables
        may = tables.circulation & below_counts(state, r, counts)
        self.types = may.nonzero().squeeze(1).tolist()
        self._labels = None

    def regions(self):
        if self._labels is None:
            self._labels = regions(self.free.cpu().numpy())[0]
        return self._labels

    def opens(self, cells: torch.Tensor) -> bool:
        """A circulation room may still come beside the room of `cells`: a free region it
        borders with a door's width of wall holds one of the types the plan may still have."""
        if not self.types or wall(cells, self.free) < DOOR_CELLS:
            return False
        t, labels = self.state.tables, self.regions()
        n = cells.shape[0]
        y0, y1, x0, x1 = box(cells)
        win = (slice(max(y0 - 1, 0), min(y1 + 1, n)), slice(max(x0 - 1, 0), min(x1 + 1, n)))
        a = cells[win].cpu().numpy()
        beside = np.zeros_like(a)
        beside[1:] |= a[:-1]
        beside[:-1] |= a[1:]
        beside[:, 1:] |= a[:, :-1]
        beside[:, :-1] |= a[:, 1:]
        found = np.bincount(labels[win][beside & ~a].ravel())
        for label in np.nonzero(found >= DOOR_CELLS)[0]:
            if label == 0:
                continue
            region = labels == label
            area = int(region.sum())
            if any(area >= int(t.min_area[c]) and largest_square(region) >= int(t.min_width[c]) for c in self.types):
                return True
        return False


def unreached(state: DecodeState, r: int, interior: torch.Tensor, t: int, ending: bool) -> list[tuple]:
    """The private rooms row r's closing room (of `interior`, type t) leaves with no access: the
    room itself, or earlier ones beside it whose last way in it takes; none borders circulation,
    and none borders free cells where a circulation room may still come (`FreeWall`; none
    where the plan ends)."""
    me = (interior, t)
    rooms = [(cells, rt) for cells, rt, _ in state.history[r]] + [me]
    circulation = state.tables.circulation
    mine = box(interior)
    after = None if ending else FreeWall(state, r, interior, t)
    out = []
    # a circulation room may use up the last one the plan may have: it concerns every room
    uses_up = bool(circulation[t])
    for p in rooms:
        if p[1] not in _PRIVATE:
            continue
        if p is not me and not uses_up and (not near(box(p[0]), mine) or wall(p[0], interior) == 0):
            continue                    # not beside this room: not its doing
        if _reached(p, rooms, circulation) or (after is not None and after.opens(p[0])):
            continue
        if p is not me and not _reached(p, rooms[:-1], circulation) and not _opened_before(state, r, p):
            continue                    # it had no way in before this room either
        out.append(p)
    return out


def _opened_before(state: DecodeState, r: int, p: tuple) -> bool:
    """Room p had a way in before row r's closing room: a circulation room could come beside it."""
    before = FreeWall.__new__(FreeWall)
    before.state, before.r, before.free, before._labels = state, r, state.free[r], None
    before.types = (state.tables.circulation & below_counts(state, r, state.counts[r])).nonzero().squeeze(1).tolist()
    return before.opens(p[0])


def _as_circulation(state: DecodeState, r: int, interior: torch.Tensor, lost: list[tuple]) -> RoomType | None:
    """The circulation type row r's closing room may be instead, giving access to every room of
    `lost` but itself, and itself reached (beside circulation or free cells); None: none."""
    me = (interior, -1)
    if any(p[0] is not interior and not _joined(p, me) for p in lost):
        return None
    circ = [(cells, rt) for cells, rt, _ in state.history[r] if bool(state.tables.circulation[rt])]
    if circ and not any(_joined(me, q) for q in circ) and wall(interior, state.free[r] & ~interior) < DOOR_CELLS:
        return None
    return circulation_type(state, r, interior)


def access_rooms(state: DecodeState, step, tok: torch.Tensor, written, skip=()) -> tuple[dict[int, list], list[int]]:
    """Rows whose chosen token closes a room that leaves a private room with no access: ({row:
    the room's tokens again, as a circulation type, then its close}, [rows to roll the room
    back: no circulation type fits]). `written(r)`: the tokens of each room in row r's sequence
    (None: nothing is written again); `skip`: rows another rule has rewound this step."""
    if written is None or not state.tables.config.access:
        return {}, []
    ends = (tk.is_room_type(tok) | (tok == tk.EOS)) & state.path.in_room & ~state.done
    again, back = {}, []
    for r in ends.nonzero().squeeze(1).tolist():
        forced = state.retry.forced[r][:1]
        if r in skip or r not in step.close_interior or forced not in ([], [CLOSE], [CLOSE_LAST]):
            continue
        t, interior = int(state.path.room_type[r]), step.close_interior[r]
        lost = unreached(state, r, interior, t, bool(tok[r] == tk.EOS) or forced == [CLOSE_LAST])
        if not lost:
            continue
        c = None if bool(state.tables.circulation[t]) else _as_circulation(state, r, interior, lost)
        if c is not None:
            again[r] = [tk.room_token(c)] + written(r)[-1][1:] + (forced or [CLOSE])
        elif not forced and int(state.retry.retries_left[r]) > 0:
            back.append(r)
    return again, back


def region_types(state: DecodeState, r: int, region: torch.Tensor) -> torch.Tensor:
    """(T,) the types a last room over `region` (y, x) may be in row r for access: a private
    type only beside circulation (a bathroom also beside a bedroom), and only circulation where
    a private room beside it would have no other way in."""
    tables = state.tables
    rooms = [(cells, rt) for cells, rt, _ in state.history[r]]
    me = (region, int(RoomType.BATHROOM))
    joined = [q for q in rooms if _joined(me, q)]
    ok = torch.ones(len(tables.circulation), dtype=torch.bool, device=region.device)
    if not any(bool(tables.circulation[q[1]]) for q in joined):
        ok[list(_PRIVATE)] = False
        ok[int(RoomType.BATHROOM)] = any(q[1] in _BEDROOMS for q in joined)
    rest = state.free[r] & ~region
    if any(p[1] in _PRIVATE and wall(p[0], rest) < DOOR_CELLS and not _reached(p, rooms, tables.circulation)
           for p in joined):
        ok &= tables.circulation
    return ok
