"""The access rule: every bedroom, kitchen and bathroom borders circulation (a living room,
dining room or entrance) with a door's width of wall (`livability.DOOR_M`), or is an en-suite
bathroom beside a bedroom, as in nearly every real flat.

The rule acts where a room closes. A private room that borders no circulation room keeps a way
in while it borders, with a door's width of wall, a free region that holds a circulation room
the plan may still have (`circulation.Openings`). A closing room that leaves a private room
(itself, or one beside it) with no way in, or a circulation room that uses up the last one the
plan may have, is the one to fail: it is written again, the same outline, as a circulation
type that fits it and is itself reached (`circulation.circulation_type`), so that the rooms
beside it open into it, and the room it was meant to be is written elsewhere; where no
circulation type fits, it is rolled back like a stuck room while the row has retries left. A
plan that ends counts no free cell as a way in. A last region is typed to keep access
(`region_types`).
"""
from __future__ import annotations

import torch

from ...core import tokens as tk
from ...knowledge.livability import BEDROOMS, PRIVATE
from ...core.plan import RoomType
from ..state import CLOSE, CLOSE_LAST, DecodeState
from .circulation import DOOR_CELLS, Openings, box, circulation_type, near, wall

_PRIVATE = frozenset(int(t) for t in PRIVATE)
_BEDROOMS = frozenset(int(t) for t in BEDROOMS)


def _joined(p: tuple, q: tuple) -> bool:
    return near(box(p[0]), box(q[0])) and wall(p[0], q[0]) >= DOOR_CELLS


def _reached(p: tuple, rooms: list, circulation: torch.Tensor) -> bool:
    """Room p borders a circulation room of `rooms`, or is a bathroom beside a bedroom."""
    return any(q is not p and (bool(circulation[q[1]]) or (p[1] == RoomType.BATHROOM and q[1] in _BEDROOMS))
               and _joined(p, q) for q in rooms)


def unreached(state: DecodeState, r: int, interior: torch.Tensor, t: int, ending: bool) -> list[tuple]:
    """The private rooms row r's closing room (of `interior`, type t) leaves with no access: the
    room itself, or earlier ones beside it whose last way in it takes; none borders circulation,
    and none borders free cells where a circulation room may still come (`circulation.Openings`;
    none where the plan ends)."""
    me = (interior, t)
    rooms = [(cells, rt) for cells, rt, _ in state.history[r]] + [me]
    circulation = state.tables.circulation
    mine = box(interior)
    after = None if ending else Openings.after(state, r, interior, t)
    before, out = None, []
    # a circulation room may use up the last one the plan may have: it concerns every room
    uses_up = bool(circulation[t])
    for p in rooms:
        if p[1] not in _PRIVATE:
            continue
        if p is not me and not uses_up and (not near(box(p[0]), mine) or wall(p[0], interior) == 0):
            continue                    # not beside this room: not its doing
        if _reached(p, rooms, circulation) or (after is not None and after.beside(p[0])):
            continue
        if p is not me and not _reached(p, rooms[:-1], circulation):
            before = before or Openings.now(state, r)
            if not before.beside(p[0]):
                continue                # it had no way in before this room either
        out.append(p)
    return out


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
