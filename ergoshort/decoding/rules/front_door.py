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

from ...core import tokens as tk
from ...core.plan import RoomType
from ..state import CLOSE, CLOSE_LAST, DecodeState
from .circulation import Openings, circulation_type

def _door_counts(state: DecodeState, r: int, interior: torch.Tensor):
    """Row r's door cells (a few: the counts are worked out in their box) that the room of
    `interior` takes, that it leaves free, and (type, cells) of the earlier room taking most;
    None: no door known."""
    y0, y1, x0, x1 = state.door_box[r].tolist()
    if y1 <= y0:
        return None
    box = (slice(y0, y1), slice(x0, x1))
    door = state.door[r][box]
    mine = int((interior[box] & door).sum())
    left = int((state.free[r][box] & ~interior[box] & door).sum())
    before = max(((int((cells[box] & door).sum()), t) for cells, t, _ in state.history[r]), default=(0, -1))
    return mine, left, before


def takes_the_door(state: DecodeState, r: int, interior: torch.Tensor) -> bool:
    """Row r's room of `interior`, closing now, would be the front door's room."""
    found = _door_counts(state, r, interior)
    if found is None:
        return False
    mine, left, (before, _) = found
    return mine > 0 and mine >= before and mine >= left


def leaves_the_door(state: DecodeState, r: int, interior: torch.Tensor, t: int) -> bool:
    """Row r's room of `interior` (type t), closing away from the door while no circulation room
    holds the door, leaves the door's free cells where no circulation room may come any more
    (`circulation.Openings`): a room of another type would take them."""
    found = _door_counts(state, r, interior)
    if found is None:
        return False
    mine, left, (before, t_before) = found
    if mine >= max(before, left) or left <= before or (before and bool(state.tables.circulation[t_before])):
        return False
    return not Openings.after(state, r, interior, t).over(state.door[r]) and Openings.now(state, r).over(state.door[r])


def region_types(state: DecodeState, r: int, region: torch.Tensor) -> torch.Tensor:
    """(T,) the types a last room over `region` may be: circulation where it takes the door."""
    if not state.tables.config.front_door or not takes_the_door(state, r, region):
        return torch.ones_like(state.tables.circulation)
    return state.tables.circulation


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
        if r not in step.close_interior or forced not in ([], [CLOSE], [CLOSE_LAST]):
            continue
        interior = step.close_interior[r]
        if not takes_the_door(state, r, interior):
            if not forced and int(state.retry.retries_left[r]) > 0 and leaves_the_door(state, r, interior, t):
                back.append(r)
            continue
        if state.tables.circulation[t]:
            continue
        c = circulation_type(state, r, interior)
        if c is not None:
            again[r] = [tk.room_token(c)] + written(r)[-1][1:] + (forced or [CLOSE])
        elif not forced and int(state.retry.retries_left[r]) > 0:
            back.append(r)
    return again, back
