"""The front door rule: the front door opens into circulation (a living room, an entrance or a
dining room), as in nearly every real flat.

The rule acts where a room closes: a room that would become the front door's room (it takes at
least as many of the cells just inside the door as any room before it, and as the cells it
leaves free there: no later room can take more) but is of another type is written again, the
same outline, as a circulation type that fits it: the living room where the plan has none, else
an entrance, else a dining room (each within its size and count limits). The room it was meant
to be is then lacking, and the plan writes it elsewhere as it writes any lacking room. Where no
circulation type fits it (a narrow balcony), the room is rolled back like a stuck one, its start
forbidden, while the row has retries left; the plan's last region is only written again.
"""
from __future__ import annotations

import torch

from ... import tokens as tk
from ...plan import RoomType
from ..grid import holds_squares
from ..state import CLOSE, CLOSE_LAST, DecodeState
from .plausible import below_counts

ORDER = (RoomType.LIVING, RoomType.DINING, RoomType.ENTRANCE)


def takes_the_door(state: DecodeState, r: int, interior: torch.Tensor) -> bool:
    """Row r's room of `interior`, closing now, would be the front door's room."""
    y0, y1, x0, x1 = state.door_box[r].tolist()       # a few cells: the counts are worked out there
    if y1 <= y0:
        return False
    box = (slice(y0, y1), slice(x0, x1))
    door = state.door[r][box]
    mine = int((interior[box] & door).sum())
    if mine == 0:
        return False
    left = int((state.free[r][box] & ~interior[box] & door).sum())
    before = max((int((cells[box] & door).sum()) for cells, _, _ in state.history[r]), default=0)
    return mine >= before and mine >= left


def circulation_type(state: DecodeState, r: int, interior: torch.Tensor) -> RoomType | None:
    """The circulation type row r's closing room of `interior` may be instead (None: none fits
    its size or the plan's counts)."""
    t = state.tables
    counts = state.counts[r]
    below = below_counts(state, r, counts)
    area = int(interior.sum())
    for c in ORDER:
        if c == RoomType.LIVING and int(counts[c]) > 0:
            continue
        if not bool(below[c]) or not int(t.min_area[c]) <= area <= int(t.max_area[c]):
            continue
        if bool(holds_squares(interior[None], t.min_width[[int(c)]])[0]):
            return c
    return None


def door_rooms(state: DecodeState, step, tok: torch.Tensor, written) -> tuple[dict[int, list], list[int]]:
    """Rows whose chosen token closes a room that would be the front door's room, of a type the
    door may not open into: ({row: the room's tokens again, as a circulation type that fits,
    then its close}, [rows to roll the room back: no such type fits]). `written(r)`: the
    tokens of each room in row r's sequence (None: no sequence, nothing is written again)."""
    if written is None or not state.tables.config.front_door:
        return {}, []
    ends = (tk.is_room_type(tok) | (tok == tk.EOS)) & state.path.in_room & ~state.done
    again, back = {}, []
    for r in ends.nonzero().squeeze(1).tolist():
        t = int(state.path.room_type[r])
        forced = state.retry.forced[r][:1]
        if state.tables.circulation[t] or r not in step.close_interior or forced not in ([], [CLOSE], [CLOSE_LAST]):
            continue
        interior = step.close_interior[r]
        if not takes_the_door(state, r, interior):
            continue
        c = circulation_type(state, r, interior)
        if c is not None:
            again[r] = [tk.room_token(c)] + written(r)[-1][1:] + (forced or [CLOSE])
        elif not forced and int(state.retry.retries_left[r]) > 0:
            back.append(r)
    return again, back
