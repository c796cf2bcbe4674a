"""Path rules: where the room being written may start and where its next edge may end.

The codec writes a room in one fixed form (positive orientation, first vertex the smallest
(x, y), first edge along +x), so its interior lies left of every edge. Hence:
- edges alternate horizontal / vertical, the first horizontal, and the closing edge is vertical
  at the first vertex's x;
- an edge's cells on its left (inside) must be free: it may run along the boundary or an earlier
  room's wall, never through either;
- the path visits no lattice point twice, and no vertex lies left of the first one (or level
  with it and lower), so the first vertex stays the canonical start;
- an edge ends at the wall or at least `gap` cells before it, so it leaves no sliver;
- an edge ends only where the next edge (or the close) can go on;
- an edge of no length (the model writes its previous vertex again) is allowed where the edge
  after it can go on straight: the model repeats a vertex where it means to go on along a wall,
  and a mask without it makes it bend the wall instead (`repeats`).
A horizontal edge at line y moves along x; a vertical one at line x moves along y. Both are one
computation over an axis (`edge_ends`) with `s`, the side its inside is on: +1 for horizontal
edges (moving +x, the inside is the row above), -1 for vertical ones (moving +y, the inside is
the column to the left).
"""
from __future__ import annotations

import torch
import torch.nn.functional as F

from ..grid import N, both, either, per_width, prefix_count, same_count, shifted_same, square_corners
from ..state import DecodeState

HORIZONTAL, VERTICAL = +1, -1


def cells_line(state: DecodeState, rows: torch.Tensor, s: int, k: torch.Tensor) -> torch.Tensor:
    """(n, N) free cells of row y = k (s = +1) or column x = k (s = -1) of `rows`; lines off the
    grid are not free."""
    inside = ((k >= 0) & (k < N))[:, None]
    k = k.clamp(0, N - 1)
    line = state.free[rows, k] if s == HORIZONTAL else state.free[rows, :, k]
    return both(line, inside)


def points_line(state: DecodeState, rows: torch.Tensor, s: int, k: torch.Tensor) -> torch.Tensor:
    """(n, N) lattice points the path of `rows` visited on line k; lines off the grid count as
    visited (no edge goes there)."""
    inside = ((k >= 0) & (k < N))[:, None]
    k = k.clamp(0, N - 1)
    line = state.path.visited[rows, k] if s == HORIZONTAL else state.path.visited[rows, :, k]
    return either(line, ~inside)


def along(state: DecodeState, rows: torch.Tensor, s: int):
    """(line, position) of the previous vertex of `rows` for an edge of kind s: a horizontal
    edge lies on line y and moves along x, a vertical one the other way."""
    p = state.path
    return (p.prev_y[rows], p.prev_x[rows]) if s == HORIZONTAL else (p.prev_x[rows], p.prev_y[rows])


def sides(state: DecodeState, rows: torch.Tensor, s: int):
    """(ahead, behind): the free cells an edge of kind s has on its inside when it moves + and
    when it moves - along its line."""
    line, _ = along(state, rows, s)
    return cells_line(state, rows, s, line - (1 - s) // 2), cells_line(state, rows, s, line - (1 + s) // 2)


def edge_ends(state: DecodeState, rows: torch.Tensor, s: int, lines=None):
    """(forward, backward) (n, N): end positions of an edge of kind s from the previous vertex,
    moving + and -, that cross no visited point and no taken cell on their inside, and stop at
    the wall or at least `gap` cells before it. `lines`: `sides` of the rows, where known."""
    line, pos = along(state, rows, s)
    ahead, behind = lines or sides(state, rows, s)
    vis = prefix_count(points_line(state, rows, s, line))
    taken_ahead, taken_behind = prefix_count(~ahead), prefix_count(~behind)
    V, P = state.tables.v[None], pos[:, None]
    # no visited point in (pos, v] forwards, in [v, pos) backwards; no taken cell in between
    fwd = (V > P) & (vis[:, 1:] == vis.gather(1, P + 1)) & same_count(taken_ahead, pos)
    bwd = (V < P) & same_count(vis, pos) & same_count(taken_behind, pos)
    g = state.tables.gap
    if g > 1:
        fwd &= shifted_same(taken_ahead, g) | ~ahead
        bwd &= shifted_same(taken_behind, -g) | ~F.pad(behind, (1, 0))[:, :N]
    return fwd, bwd


def turns(state: DecodeState, rows: torch.Tensor, s: int, lines=None):
    """(to the ahead side, to the behind side) (n, N): from an end position on the line, the
    next edge can leave towards the side that was ahead (its first cell free, its first point
    unvisited) or the side that was behind. `lines`: `sides` of the rows, where known."""
    line, _ = along(state, rows, s)
    ahead, behind = lines or sides(state, rows, s)
    to_ahead = F.pad(ahead, (1, 0))[:, :N] & ~points_line(state, rows, s, line + s)
    to_behind = behind & ~points_line(state, rows, s, line - s)
    return to_ahead, to_behind


def end_points(state: DecodeState, rows: torch.Tensor, s: int):
    """(x, y), each (n, N) or (n, 1): the point at each end position of an edge of kind s."""
    line, _ = along(state, rows, s)
    V = state.tables.v[None]
    return (V, line[:, None]) if s == HORIZONTAL else (line[:, None], V)


def edge_targets(state: DecodeState, rows: torch.Tensor, s: int) -> torch.Tensor:
    """(n, N): where an edge of kind s from the previous vertex of `rows` may end: a free run
    (`edge_ends`) to a point after the first vertex (x, then y: it stays the canonical start),
    from which the next edge can leave (`turns`). Of the directions it may leave in, only -x can
    fall before the first vertex, so a turn that way needs a step left of the first x; and at the
    first vertex's x a horizontal edge is followed by the close, whatever the turns."""
    lines = sides(state, rows, s)
    fwd, bwd = edge_ends(state, rows, s, lines)
    x, y = end_points(state, rows, s)
    fx, fy = state.path.first_x[rows, None], state.path.first_y[rows, None]
    after_first = (x > fx) | ((x == fx) & (y > fy))
    to_ahead, to_behind = turns(state, rows, s, lines)
    if s == HORIZONTAL:            # ahead is up, behind down: x stays, so both stay after the first
        go_on = to_ahead | to_behind | (x == fx)
    else:                          # ahead is left (-x), behind right
        go_on = to_behind | (to_ahead & (x - 1 >= fx))
    return (fwd | bwd) & after_first & go_on


def repeats(state: DecodeState, rows: torch.Tensor, s: int) -> torch.Tensor:
    """(n,) rows whose next edge, of kind s, may have no length: not the first edge, and the
    edge of the other kind after it has somewhere to end. Standing still leaves the path and
    the free cells as they are, so that edge's targets are the other kind's targets now."""
    ok = state.path.n_vertices[rows] >= (3 if s == HORIZONTAL else 2)
    if ok.any():
        sel = ok.nonzero().squeeze(1)
        ok[sel] = edge_targets(state, rows[sel], -s).any(1)
    return ok


def start_points(state: DecodeState, rows: torch.Tensor, free: torch.Tensor, window) -> torch.Tensor:
    """(n, y, x) on `window` (rows, columns of the grid; `free`: the free cells of `rows` there,
    a window holding all of them): lattice points where the room of each row may start: a free
    square of half its type's minimum width up-right of it, and not a start point that was
    rolled back."""
    half = (state.tables.min_width[state.path.room_type[rows]] // 2).clamp_min(1)
    ys, xs = window
    return per_width(square_corners, free, half) & ~state.retry.forbidden[rows, ys, xs]
