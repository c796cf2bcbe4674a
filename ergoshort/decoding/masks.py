"""The next-token mask of every row, from the rules, per phase of the grammar. Reads the state,
writes none of it: what a step found (which rooms may close, and their interiors) is returned
in `StepMasks`, and `state.advance` takes it from there.

Phases (a room's k-th vertex is its k-th (x, y) pair): between rooms or at a closable room, a
room type or EOS (capacity, programme, type preferences); a start's x and y (path); after a
horizontal edge's x, the y repeats; a vertical edge repeats the x and picks a y. A room the
model wants to end, that is long, or short of context closes the moment it can. A live row with
nothing allowed, or whose room cannot be completed, is `stuck`; the retry policy
(`backtrack.py`) decides what happens to it.
"""
from __future__ import annotations

from dataclasses import dataclass

import torch

from ..core import tokens as tk
from .grid import N, any_cell, both, bounds
from .rules import capacity, closing, path, plausible, preferences, programme, rectangle
from .state import DecodeState


@dataclass
class StepMasks:
    ok: torch.Tensor                # (B, V) allowed tokens
    stuck: torch.Tensor             # (B,) rows that must be rolled back
    closable: torch.Tensor          # (B,) rows whose room may close now
    close_interior: dict            # {row: (y, x) interior} of the closable rows

    def leave(self, rows: torch.Tensor) -> None:
        """`rows` left their room (rolled back or given back): nothing of theirs closes."""
        self.closable[rows] = False
        for r in rows.tolist():
            self.close_interior.pop(r, None)


def room_types(state: DecodeState, memo: capacity.Memo, rows: torch.Tensor, remaining: torch.Tensor,
               close_interior: dict, top: torch.Tensor | None = None) -> torch.Tensor:
    """(n, room types): the types a new room in `rows` may have, the room they are closing now
    counted: those that fit in what stays free, while the context holds a room (type token, 4
    vertices, EOS), within the programme and the plausible one, with the type preferences.
    `top` (n,): the model's top token of each row (None: no model)."""
    counts = state.counts[rows].clone()
    for i, r in enumerate(rows.tolist()):
        if r in close_interior:
            counts[i, state.path.room_type[r]] += 1
    fits = capacity.fits(state, memo, rows, close_interior) & (remaining[rows] >= 10)[:, None]
    fits = programme.programme_types(state.tables, counts, fits)
    fits = plausible.plausible_types(state, rows, counts, fits, top)
    fits = plausible.usual_first(state, rows, counts, fits, top)
    return type_preferences(state, rows, counts, fits)


def type_preferences(state: DecodeState, rows: torch.Tensor, counts: torch.Tensor, fits: torch.Tensor) -> torch.Tensor:
    """Which of the types that may come next are preferred: with `required_first` (and in a row
    that gave rooms back) a lacking required type, or the living room, the hub the others are
    placed around; in a row that gave rooms back and has its required rooms, a lacking
    always-there type; after a rollback, another type than the one that got stuck."""
    retry = state.retry
    banned, forced = retry.banned[rows], retry.lacking_first[rows]
    required_first = state.tables.config.required_first
    if required_first or bool(forced.any()):
        # a row that gave rooms back retries a lacking type that got stuck (elsewhere: its start
        # is forbidden) rather than fill the place it made with another
        lacking = capacity.lacking_types(counts, state.tables)
        first = lacking & fits & (~banned | forced[:, None]) & ~retry.given_type[rows]
        # with its required rooms there, a row that gave rooms back writes the always-there room
        # it gave them back for (left to the model, it fills the place with another room again)
        always = forced[:, None] & ~first.any(1, keepdim=True) & state.tables.always[None] & (counts == 0) & fits
        first = first | always
        hub = first.any(1, keepdim=True) & state.tables.hub[None] & ~banned & ~forced[:, None]
        fits = torch.where((forced | required_first)[:, None], preferences.prefer(fits, first | hub), fits)
    return preferences.prefer(fits, ~banned)


def between_rooms(state: DecodeState, memo: capacity.Memo, rows: torch.Tensor, remaining: torch.Tensor,
                  top: torch.Tensor | None = None) -> torch.Tensor:
    """(n, V) mask of `rows`, which stand between rooms (their room was rolled back or given
    back): a room type that fits, else EOS. `top` (n,): the model's top token there."""
    ok = torch.zeros(len(rows), tk.VOCAB_SIZE, dtype=torch.bool, device=state.free.device)
    fits = room_types(state, memo, rows, remaining, {}, top)
    ok[:, tk.ROOM_BASE:tk.COORD_BASE] = fits
    ok[:, tk.EOS] = ~fits.any(1) & (state.n_rooms[rows] > 0)
    return ok


@dataclass
class _Phase:
    """Which rows are at which point of a room (B,) each."""
    live: torch.Tensor
    n_v: torch.Tensor
    start_x: torch.Tensor
    start_y: torch.Tensor
    horiz_x: torch.Tensor           # after vertex k (odd): edge k is horizontal
    vert_x: torch.Tensor            # after vertex k (even): edge k is vertical
    horiz_y: torch.Tensor           # the y of the vertex after a horizontal edge
    vert_y: torch.Tensor

    @classmethod
    def of(cls, state: DecodeState) -> "_Phase":
        p = state.path
        live, n_v = ~state.done, p.n_vertices
        writing, next_x = live & p.in_room, p.next_is_x()
        pick_x, pick_y = writing & next_x, writing & ~next_x
        odd, even = (n_v > 0) & (n_v % 2 == 1), (n_v > 0) & (n_v % 2 == 0)
        return cls(live, n_v, pick_x & (n_v == 0), pick_y & (n_v == 0), pick_x & odd, pick_x & even,
                   pick_y & odd, pick_y & even)


def step_masks(state: DecodeState, memo: capacity.Memo, remaining: torch.Tensor,
               top: torch.Tensor | None = None) -> StepMasks:
    """Every row's mask for the next token. `remaining`: tokens left before the context ends.
    `top`: each row's top token by the model (None: no model); rows whose top token ends the
    room are steered to the close."""
    B, dev = state.B, state.free.device
    wants_end = None if top is None else (top == tk.EOS) | tk.is_room_type(top)
    ph = _Phase.of(state)
    rect = rectangle.rectangle_rows(state)
    memo.fit_closing = {}
    closable = torch.zeros(B, dtype=torch.bool, device=dev)
    cand = (ph.vert_x & (ph.n_v >= 4) & (state.path.prev_x == state.path.first_x)).nonzero().squeeze(1)
    closable[cand], interiors = closing.close_check(state, memo, cand)
    ok = torch.zeros(B, tk.VOCAB_SIZE, dtype=torch.bool, device=dev)
    _segment_end(state, memo, ok, ph.live & ~state.path.in_room, closable, remaining, interiors, top)
    budget = remaining >= 4                                  # a vertex and the close still fit
    vt = _vertical_ends(state, ph, rect, top)
    prev_starts, memo.starts = memo.starts, {}
    cx = _x_mask(state, memo, ph, rect, vt, budget, preferences.steer(state, wants_end, remaining), top)
    cy = _y_mask(state, prev_starts, ph, rect, vt)
    ok[:, tk.COORD_BASE:] = cx | cy
    close_now = closable & (preferences.steer(state, wants_end, remaining) | rect)
    ok[close_now, tk.COORD_BASE:] = False
    stuck = ph.live & ~ok.any(1)
    at_close = ph.vert_x & (ph.n_v >= 4) & (state.path.prev_x == state.path.first_x)
    if wants_end is not None:   # the model ends the room where it cannot close: a dead end
        stuck |= ph.live & wants_end & at_close & ~closable
    stuck |= ph.live & state.path.in_room & (ph.n_v >= state.tables.config.max_vertices) & ~closable
    ok[state.done, tk.PAD] = True
    return StepMasks(ok, stuck, closable, interiors)


def _segment_end(state, memo, ok, between, closable, remaining, interiors, top) -> None:
    """Rows between rooms or at a closable room: a room type that fits in what stays free, EOS
    where none does (the end rule) or the context holds no further room."""
    seg_end = between | closable
    eos = torch.zeros_like(seg_end)
    rows = seg_end.nonzero().squeeze(1)
    if rows.numel():
        fits = room_types(state, memo, rows, remaining, interiors, None if top is None else top[rows])
        ok[rows, tk.ROOM_BASE:tk.COORD_BASE] = fits
        eos[rows] = ~fits.any(1)
    ok[:, tk.EOS] = eos & seg_end & ((state.n_rooms > 0) | closable)


def _vertical_ends(state, ph: _Phase, rect, top) -> torch.Tensor:
    """(B, N): where a vertical edge may end, for the rows about to write one (x or y)."""
    vt = torch.zeros(state.B, N, dtype=torch.bool, device=state.free.device)
    if not (ph.vert_x | ph.vert_y).any():
        return vt
    r = (ph.vert_x | ph.vert_y).nonzero().squeeze(1)
    vt[r] = _edge_ends(state, r, path.VERTICAL, rect, top, ph.vert_y[r] & ~rect[r])
    return vt


def _edge_ends(state, rows, s: int, rect, top, repeat) -> torch.Tensor:
    """(n, N): where an edge of kind s from `rows` may end: the path rules, a rectangle's side
    for rows in rectangle mode, the soft rules, and an edge of no length where `repeat` (n,)
    and the model writes one (`_allow_repeat`)."""
    raw = path.edge_targets(state, rows, s)
    for i in rect[rows].nonzero().squeeze(1).tolist():
        raw[i] = rectangle.rectangle_end(state, int(rows[i]), s, raw[i])
    return _allow_repeat(state, preferences.edge_preferences(state, rows, raw, s), rows, repeat, top, s)


def _allow_repeat(state, ends, rows, want, top, s) -> torch.Tensor:
    """`ends` (n, N) of edges of kind s from `rows` (n,), with an edge of no length added where
    `want` (n,) and the model's top token (with no model: any) writes the previous vertex
    again, if the wall goes on after it (`path.repeats`)."""
    prev = (state.path.prev_x if s == path.HORIZONTAL else state.path.prev_y)[rows]
    if top is not None:
        want = want & (top[rows] == tk.COORD_BASE + prev)
    i = want.nonzero().squeeze(1)
    if i.numel():
        i = i[path.repeats(state, rows[i], s)]
        ends[i, prev[i]] = True
    return ends


def _x_mask(state, memo, ph: _Phase, rect, vt, budget, steer, top) -> torch.Tensor:
    """(B, N): allowed x coordinates: a start's x, a horizontal edge's end, or the previous x
    repeated for a vertical edge (where some y can follow)."""
    p, v = state.path, state.tables.v
    cx = torch.zeros(state.B, N, dtype=torch.bool, device=state.free.device)
    if ph.start_x.any():
        r = ph.start_x.nonzero().squeeze(1)
        sp = _starts(state, r, rect)
        cx[r] = any_cell(sp, 1)
        memo.starts = {row: sp[i] for i, row in enumerate(r.tolist())}   # for the y that follows
    if ph.horiz_x.any():
        r = (ph.horiz_x & budget).nonzero().squeeze(1)
        h = _edge_ends(state, r, path.HORIZONTAL, rect, top, ~rect[r])
        closing = h & (v[None] == p.first_x[r, None])
        prefer_close = both(steer[r][:, None], any_cell(closing, 1)[:, None])
        cx[r] = torch.where(prefer_close, closing, h)
    if ph.vert_x.any():
        cx |= both((ph.vert_x & any_cell(vt, 1) & budget)[:, None], v[None] == p.prev_x[:, None])
    return cx


def _y_mask(state, prev_starts: dict, ph: _Phase, rect, vt) -> torch.Tensor:
    """(B, N): allowed y coordinates: a start's y (of the starts at the chosen x), the previous
    y repeated after a horizontal edge, a vertical edge's end."""
    p, v = state.path, state.tables.v
    cy = torch.zeros(state.B, N, dtype=torch.bool, device=state.free.device)
    if ph.start_y.any():
        r = ph.start_y.nonzero().squeeze(1)
        cached = [prev_starts.get(row) for row in r.tolist()]
        xs = p.pending_x[r]
        if all(c is not None for c in cached):      # the column at the chosen x of each, not the grids
            cy[r] = torch.stack([c[:, x] for c, x in zip(cached, xs.tolist())])
        else:
            cy[r] = _starts(state, r, rect)[torch.arange(len(r), device=cy.device), :, xs]
    if ph.horiz_y.any():
        cy |= both(ph.horiz_y[:, None], v[None] == p.prev_y[:, None])
    if ph.vert_y.any():
        cy |= both(ph.vert_y[:, None], vt)
    return cy


def _starts(state, rows, rect) -> torch.Tensor:
    """(n, y, x) start points of `rows`; for rows in rectangle mode, rectangles' corners; those
    that leave no sliver beside the room's first edges where a row has any. Worked out on the
    window of the rows' free cells: no start lies outside it."""
    free = state.free[rows]
    ys, xs = bounds(free)
    win = free[:, ys, xs]
    pts = path.start_points(state, rows, win, (ys, xs))
    for i in rect[rows].nonzero().squeeze(1).tolist():
        pts[i] &= rectangle.rectangle_starts(state, int(rows[i]))[ys, xs]
    n, bad = len(rows), preferences.sliver_starts(win, state.tables.gap)
    out = torch.zeros_like(free)
    out[:, ys, xs] = preferences.prefer(pts.reshape(n, -1), ~bad.reshape(n, -1)).reshape(pts.shape)
    return out
