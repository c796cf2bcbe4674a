"""Plausible-programme rules (`ergoshort.knowledge.plausible`, learned from the training split).

- Counts: a type at the count that real plans of the row's boundary area reach is used up.
- On the outline: a room of a type that lies on the outline (the balcony) closes only where it
  shares a wall with it.
- Usual first: where the model starts a sleeping room other than the master room in a plan
  with none, the room is a master room where one fits.
- Not the fallback: a rare type (storage, entrance, ...) comes next only where the model chose it
  or nothing else fits.
- A stuck room keeps its type where the plan lacks it and real plans (almost) always have one
  (`backtrack.rollback` asks): a stuck living or master room is retried as one, elsewhere, not
  turned into what fits.
(That every plan has its always-there rooms is the capacity rules' required groups, which
`state.Tables` extends with them.)
A user's programme wins over all of these for the types it names.
"""
from __future__ import annotations

import torch
import torch.nn.functional as F

from ...core import tokens as tk
from ...core.plan import METRES_PER_UNIT
from ..grid import any_cell
from ..state import DecodeState
from .capacity import lacking_types
from .preferences import prefer


def count_limits(state: DecodeState, rows: torch.Tensor) -> torch.Tensor:
    """(n, types): per row the most rooms of each type a plan of its boundary's area has."""
    t = state.tables
    band = torch.bucketize(state.area[rows].double() * METRES_PER_UNIT ** 2, t.band_edges_m2, right=True)
    return t.band_max[band]


def below_counts(state: DecodeState, r: int, counts: torch.Tensor) -> torch.Tensor:
    """(T,) the types row r, with room counts `counts` (T,), may have one more of: below the
    programme's maximum and the count plans of its size reach."""
    row = torch.tensor([r], device=counts.device)
    return (counts < state.tables.prog_max) & (counts < count_limits(state, row)[0])


def plausible_types(state: DecodeState, rows: torch.Tensor, counts: torch.Tensor, fits: torch.Tensor,
                    top: torch.Tensor | None) -> torch.Tensor:
    """Of the types that may come next in `rows` (n, types), with the plan's room counts `counts`:
    those below their count limit; rare ones only where the model's top token `top` (n,) chose
    them or no other fits."""
    fits = fits & (counts < count_limits(state, rows))
    chosen = torch.zeros_like(fits)
    if top is not None:
        is_type = tk.is_room_type(top)
        chosen[is_type.nonzero().squeeze(1), (top[is_type] - tk.ROOM_BASE)] = True
    return prefer(fits, ~state.tables.rare[None] | chosen)


def usual_first(state: DecodeState, rows: torch.Tensor, counts: torch.Tensor, fits: torch.Tensor,
                top: torch.Tensor | None) -> torch.Tensor:
    """Of the types that may come next in `rows` (n, types): where the model's top token `top`
    (n,) is a type of a required group that lists a usual type before it (RPLAN lists the master
    room first of the sleeping rooms) and the plan has no room of that type, that type where it
    fits. Left alone, the model writes a second bedroom first and the master room last, where
    the constrained plan has often no place left for it."""
    t = state.tables
    if top is None or not t.config.plausible:
        return fits
    is_type = tk.is_room_type(top)
    chosen = (top - tk.ROOM_BASE).clamp(0, fits.shape[1] - 1)
    siblings = (t.required[:, chosen].T @ t.required) > 0                 # (n, types)
    types = torch.arange(fits.shape[1], device=fits.device)
    before = types[None] < chosen[:, None]
    want = siblings & before & (t.usual[None] & (counts == 0)) & is_type[:, None]
    return prefer(fits, want & ~state.retry.banned[rows])         # a master room that got stuck: not again


def on_outline(state: DecodeState, rows: torch.Tensor, interior: torch.Tensor,
               window: tuple[slice, slice]) -> torch.Tensor:
    """(n,) rows about to close a room of `interior` (n, y, x; on `window` of the grid, which
    keeps a cell's margin round the rooms where the grid has one): true unless its type lies on
    the outline and no cell of it borders a cell outside the boundary."""
    needs = state.tables.outside[state.path.room_type[rows]]
    ok = torch.ones(len(rows), dtype=torch.bool, device=interior.device)
    if needs.any():
        sel = needs.nonzero().squeeze(1)
        ys, xs = window
        ok[sel] = borders(interior[sel], state.outside[rows[sel], ys, xs])
    return ok


def borders(cells: torch.Tensor, outside: torch.Tensor) -> torch.Tensor:
    """(n,) some cell of `cells` (n, y, x) has a side on a cell of `outside` or on the grid's edge.

    >>> c = torch.zeros(1, 4, 4, dtype=torch.bool); c[0, 1, 1] = True
    >>> o = torch.zeros(1, 4, 4, dtype=torch.bool)
    >>> borders(c, o).item(), borders(c, o | (torch.arange(4) == 2)[None, None]).item()
    (False, True)
    """
    o = F.pad(outside.to(torch.uint8), (1, 1, 1, 1), value=1).bool()
    near = o[:, 1:-1, :-2] | o[:, 1:-1, 2:] | o[:, :-2, 1:-1] | o[:, 2:, 1:-1]
    return any_cell(cells & near, (1, 2))


def keeps_type(state: DecodeState, rows: torch.Tensor) -> torch.Tensor:
    """(n,) the room being written in `rows` is of a type the plan lacks (a required, an
    always-there or a usual room): a retry keeps its type. False everywhere with `plausible` off."""
    if not state.tables.config.plausible:
        return torch.zeros(len(rows), dtype=torch.bool, device=state.free.device)
    t = state.tables
    lacking = lacking_types(state.counts[rows], t) | ((t.always | t.usual)[None] & (state.counts[rows] == 0))
    return lacking[torch.arange(len(rows), device=lacking.device), state.path.room_type[rows]]
