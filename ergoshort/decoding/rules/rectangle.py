"""Rectangle mode: a lacking required room that the retry policy asks to write as a rectangle
(`RetryMemory.rectangle`) is one. The model still picks its corner, width and height, among the
rectangles of at least the type's minimum width and area that fit in the free cells; then the
path goes back to the start and the room closes.
"""
from __future__ import annotations

import torch

from ..grid import N, free_above, rectangle_corners, rectangle_widths
from ..state import DecodeState
from .capacity import lacking_types


def writing_lacking(state: DecodeState, rows: torch.Tensor) -> torch.Tensor:
    """(n,) the room `rows` are writing is of a required type their plan still lacks."""
    return lacking_types(state.counts[rows], state.tables).gather(1, state.path.room_type[rows, None])[:, 0]


def rectangle_rows(state: DecodeState) -> torch.Tensor:
    """(B,) rows writing a lacking room as a rectangle."""
    if not bool(state.retry.rectangle.any()):
        return torch.zeros_like(state.done)
    every = torch.arange(state.B, device=state.free.device)
    return state.retry.rectangle & state.path.in_room & writing_lacking(state, every)


def _size(state: DecodeState, r: int) -> tuple[int, int]:
    t = int(state.path.room_type[r])
    return int(state.tables.min_width[t]), int(state.tables.min_area[t])


def rectangle_starts(state: DecodeState, r: int) -> torch.Tensor:
    """(y, x): lower-left corners of the rectangles that fit row r's room."""
    width, area = _size(state, r)
    return rectangle_corners(free_above(state.free[r][None]), width, area)[0]


def rectangle_end(state: DecodeState, r: int, s: int, raw: torch.Tensor) -> torch.Tensor:
    """(N,): where row r's edge of kind s (+1 horizontal, -1 vertical) may end in rectangle
    mode, of the path's `raw` ends: the width, then the height, then back to the start's x;
    a rectangle has no other edges."""
    n_v = int(state.path.n_vertices[r])
    if s > 0:
        return rectangle_width(state, r) & raw if n_v == 1 else state.tables.v == state.path.first_x[r]
    return rectangle_height(state, r) & raw if n_v == 2 else torch.zeros_like(raw)


def rectangle_width(state: DecodeState, r: int) -> torch.Tensor:
    """(N,): the second vertex's x of such a rectangle from row r's start."""
    width, area = _size(state, r)
    fx, fy = int(state.path.first_x[r]), int(state.path.first_y[r])
    up = free_above(state.free[r][None])[0]
    out = torch.zeros(N, dtype=torch.bool, device=state.free.device)
    out[fx + 1:] = rectangle_widths(up[fy, fx:][None], width, area)[0][:N - fx - 1]
    return out


def rectangle_height(state: DecodeState, r: int) -> torch.Tensor:
    """(N,): the third vertex's y: tall enough for the area, no taller than the free cells."""
    width, area = _size(state, r)
    fx, fy = int(state.path.first_x[r]), int(state.path.first_y[r])
    up = free_above(state.free[r][None])[0]
    w = int(state.path.prev_x[r]) - fx
    reach = int(up[fy, fx:fx + w].min())
    v = state.tables.v
    return (v >= fy + max(width, -(-area // w))) & (v <= fy + reach)
