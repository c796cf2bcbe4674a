"""The closing rule: when the room being written may close.

A room may close at an even vertex count of at least 4 standing at the first vertex's x, when
the closing edge (down to the first vertex) crosses no visited point and no taken cell, its
interior (winding number != 0) is all free (so it contains no earlier room), it is at least its
type's minimum area and holds a square of its minimum width, with `largest` at most its type's
largest area, a room of a type that lies on the
outline shares a wall with it (`plausible.on_outline`), and it leaves a place for every room the
programme (and, with `reserve`, the required rooms; with `keep_always`, the always-there ones)
still needs.
"""
from __future__ import annotations

import torch

from ..grid import N, any_cell, between, both, bounds, holds_squares
from ..state import DecodeState
from .capacity import Memo, leaves_room_for_missing
from .plausible import on_outline


def room_window(state: DecodeState, rows: torch.Tensor) -> tuple[slice, slice]:
    """(rows, columns) of the grid holding every cell a room of `rows` could enclose, with a
    cell's margin (where the grid has one) for the outline test: the window of the points
    their paths visited. The closing rules ask their questions there, at a fraction of the
    grid's cost."""
    ys, xs = bounds(state.path.visited[rows])
    grow = lambda s: slice(max(s.start - 1, 0), min(s.stop + 1, N))
    return grow(ys), grow(xs)


def closing_interior(state: DecodeState, rows: torch.Tensor, window: tuple[slice, slice]) -> torch.Tensor:
    """(n, y, x): the interior of each row's room if it closed now, on `window` (`room_window`).
    The closing edge runs down at x = first_x over [first_y, prev_y) and adds -1
    left of it."""
    p, v = state.path, state.tables.v
    ys, xs = window
    px, py, fy = p.prev_x[rows], p.prev_y[rows], p.first_y[rows]
    close_w = -both(between(fy, py, v[ys])[:, :, None], v[None, None, xs] < px[:, None, None]).to(torch.int16)
    return (p.winding[rows, ys, xs] + close_w) != 0


def closing_edge_ok(state: DecodeState, rows: torch.Tensor) -> torch.Tensor:
    """(n,) the closing edge goes down to the first vertex along free cells and unvisited points."""
    p, v = state.path, state.tables.v
    px, py, fy = p.prev_x[rows], p.prev_y[rows], p.first_y[rows]
    col_pts = p.visited[rows, :, px]                    # (n, y) lattice points of column px
    col_cells = state.free[rows, :, px]                 # (n, y) cells right of column px
    return (py > fy) & ~(col_pts & between(fy + 1, py, v)).any(1) & ~(~col_cells & between(fy, py, v)).any(1)


def close_check(state: DecodeState, memo: Memo, rows: torch.Tensor) -> tuple[torch.Tensor, dict]:
    """For rows standing at the first vertex's x after an even number (>= 4) of vertices:
    (may the room close here (n,), {row: its interior} for the rows that may)."""
    if rows.numel() == 0:
        return torch.zeros(0, dtype=torch.bool, device=state.free.device), {}
    ys, xs = room_window(state, rows)
    interior = closing_interior(state, rows, (ys, xs))
    ok = closing_edge_ok(state, rows) & ~any_cell(interior & ~state.free[rows, ys, xs], (1, 2))
    t = state.path.room_type[rows]
    area = interior.flatten(1).sum(1)
    ok &= (area >= state.tables.min_area[t]) & (area <= state.tables.max_area[t])
    if ok.any():
        sel = ok.nonzero().squeeze(1)
        ok[sel] = holds_squares(interior[sel], state.tables.min_width[t[sel]])
    if ok.any():
        sel = ok.nonzero().squeeze(1)
        ok[sel] = on_outline(state, rows[sel], interior[sel], (ys, xs))
    sel = ok.nonzero().squeeze(1)
    full = torch.zeros(len(sel), N, N, dtype=torch.bool, device=interior.device)
    full[:, ys, xs] = interior[sel]
    if len(state.tables.group_min) and len(sel):
        keep = leaves_room_for_missing(state, memo, rows[sel], full)
        ok[sel] = keep
        sel, full = sel[keep], full[keep]
    return ok, {int(rows[i]): full[k] for k, i in enumerate(sel.tolist())}
