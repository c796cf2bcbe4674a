"""Soft rules: they narrow a mask where something else stays allowed, and never leave a row
with nothing (`prefer`).

- No narrow space: an edge that would make the edge before it a narrow space as
  `metrics.narrow_spaces` finds one (a short edge between two long ones that turn alike) is
  avoided while another end is allowed.
- No sliver (`avoid_slivers`): an edge that would run 1 to gap - 1 cells beside a wall on its
  outside is avoided.
- No sliver at the start (`sliver_starts`): a room does not start 1 to gap - 1 cells right of a
  wall or above one, while it has another start: its closing edge or its first edge would run
  beside that wall with a sliver between. Left there, the sliver is taken by the room that closes
  beside it, as a finger: a narrow space.
- Steering to the close: a room the model wants to end (its top token ends the room), that has
  many vertices, or that is short of context, prefers the edge that makes it closable.
"""
from __future__ import annotations

import torch

from ...evaluation.metrics import NARROW_DEPTH_M, NARROW_PASSAGE_M
from ...core.plan import METRES_PER_UNIT
from ..grid import N, prefix_count, same_count, short_runs_before
from ..state import STEER_VERTICES, DecodeState
from .path import VERTICAL, along, cells_line, end_points

NARROW_EDGE = NARROW_PASSAGE_M / METRES_PER_UNIT     # an edge shorter than this ...
NARROW_DEPTH = NARROW_DEPTH_M / METRES_PER_UNIT      # ... between two edges longer than this


def prefer(ok: torch.Tensor, better: torch.Tensor) -> torch.Tensor:
    """Per row, the entries of `ok` that are also in `better` where there are any, else `ok`.

    >>> prefer(torch.tensor([[True, True], [True, False]]), torch.tensor([[False, True], [False, True]])).tolist()
    [[False, True], [True, False]]
    """
    if ok.shape[1] < 64:                        # a few entries (room types): fewer calls win
        kept = ok & better
        return torch.where(kept.any(1, keepdim=True), kept, ok)
    # on the bytes: torch's boolean `where` and `any` over a row cost several times more
    ok, kept = ok.view(torch.uint8), ok.view(torch.uint8) & better.view(torch.uint8)
    return (kept | (ok & (kept.amax(1, keepdim=True) ^ 1))).view(torch.bool)


def narrow(la, lb, lnew, same_turn):
    """A narrow space at edge a (length la), between edges b and new."""
    return (la < NARROW_EDGE) & (lb > NARROW_DEPTH) & (lnew > NARROW_DEPTH) & same_turn


def narrow_after(state: DecodeState, rows, nx, ny) -> torch.Tensor:
    """(n, N): a new edge (nx, ny) from the previous vertex would make the edge before it (a) a
    narrow space, between the edge before that (b) and the new one: like turns are like signs of
    the cross products b x a and a x new."""
    p = state.path
    ax, ay = (p.prev_x[rows] - p.back_x[rows])[:, None], (p.prev_y[rows] - p.back_y[rows])[:, None]
    bx, by = (p.back_x[rows] - p.back2_x[rows])[:, None], (p.back_y[rows] - p.back2_y[rows])[:, None]
    same_turn = torch.sign(bx * ay - by * ax) == torch.sign(ax * ny - ay * nx)
    return (p.n_vertices[rows] >= 3)[:, None] & narrow(ax.abs() + ay.abs(), bx.abs() + by.abs(),
                                                       nx.abs() + ny.abs(), same_turn)


def narrow_edges(state: DecodeState, rows, s: int) -> torch.Tensor:
    """(n, N): an edge of kind s to each position would make the edge before it a narrow space;
    a horizontal edge to the first vertex's x also makes the closing edge after it (a left
    turn) or itself one, between the edges on either side (the close, then the first edge)."""
    p = state.path
    x, y = end_points(state, rows, s)
    dx, dy = x - p.prev_x[rows, None], y - p.prev_y[rows, None]
    out = narrow_after(state, rows, *torch.broadcast_tensors(dx, dy))
    if s == VERTICAL:
        return out
    ay = (p.prev_y[rows] - p.back_y[rows])[:, None]
    close = p.prev_y[rows, None] - p.first_y[rows, None]
    wrap = narrow(dx.abs(), ay.abs(), close, ay > 0) | \
        narrow(close, dx.abs(), p.first_edge[rows, None], torch.ones_like(x, dtype=torch.bool))
    return out | ((x == p.first_x[rows, None]) & wrap)


def _short_run(state: DecodeState, rows, s: int, start, step: int) -> torch.Tensor:
    """(n, N): per position along lines of kind s, whether the free run from line `start` going
    `step` lines on is 1 to gap - 1 cells long: an edge beside it leaves a sliver."""
    gap = state.tables.gap
    alive = torch.ones(len(rows), N, dtype=torch.bool, device=state.free.device)
    count = torch.zeros(len(rows), N, dtype=torch.long, device=state.free.device)
    for k in range(gap):
        alive = alive & cells_line(state, rows, s, start + k * step)
        count += alive
    return (count > 0) & (count < gap)


def sliver(state: DecodeState, rows, s: int) -> torch.Tensor:
    """(n, N): an edge of kind s to each position would run beside a wall 1 to gap - 1 cells off
    its outside (the behind side when moving +, the ahead side when moving -)."""
    line, pos = along(state, rows, s)
    V, P = state.tables.v[None], pos[:, None]
    out_fwd = prefix_count(_short_run(state, rows, s, line - (1 + s) // 2, -s))
    out_bwd = prefix_count(_short_run(state, rows, s, line - (1 - s) // 2, s))
    return ((V > P) & ~same_count(out_fwd, pos)) | ((V < P) & ~same_count(out_bwd, pos))


def sliver_starts(free: torch.Tensor, gap: int) -> torch.Tensor:
    """(n, y, x): lattice point (x, y) has 1 to gap - 1 free cells left of it on its row, or
    below it in its column, before a taken cell. `free` may be cut to a window holding every
    free cell (the window's edge then stands for the taken cells beyond it).

    >>> f = torch.zeros(1, 6, 8, dtype=torch.bool); f[0, 1:5, 1:7] = True       # a 6 x 4 room
    >>> sliver_starts(f, 3)[0, 1].int().tolist()                                 # row y = 1
    [0, 0, 1, 1, 0, 0, 0, 0]
    """
    return short_runs_before(free, gap, 2) | short_runs_before(free, gap, 1)


def steer(state: DecodeState, wants_end, remaining) -> torch.Tensor:
    """(B,) rows steered to close their room the moment they can."""
    out = (remaining < 8) | (state.path.n_vertices >= STEER_VERTICES)
    return out if wants_end is None else out | wants_end


def edge_preferences(state: DecodeState, rows, raw: torch.Tensor, s: int) -> torch.Tensor:
    """The soft rules on edge ends `raw` (n, N) of kind s: no narrow space, then no sliver."""
    out = prefer(raw, ~narrow_edges(state, rows, s))
    if state.tables.config.avoid_slivers:
        out = prefer(out, ~sliver(state, rows, s))
    return out
