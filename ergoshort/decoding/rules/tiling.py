"""Tiling rules: a plan leaves nothing free that it could have covered.

- A closing room takes the leftovers it makes (`grown_outline`). Where a room's closing (or the
  plan's end, for its last room) would leave free regions beside it that no room of a type the
  plan may still add can take (under every such type's minimum area or width, on the outline
  where the type must be, or a strip narrower than a passage), the room is written again as
  itself and those regions, one outline: no hole, at most `max_vertices`, and no narrow space it
  did not have, unless what it takes is a sliver thinner than `gap`. The model wrote the room
  and chose to end it; the decoder only moves its walls on to the walls that bound the leftover.
- Where the closing room cannot take them (it would have a narrow space, a hole, too many
  vertices), a room before it that they border does (`grown_neighbour`): it is written again
  grown, and the rooms after it as they were. A strip the closing room cuts off beside an
  earlier room is most often that room's to take without a narrow space.
- A plan about to end, lacking no room, with a free region that a last room could take only
  with a narrow space (`narrow_last_regions`) gives it to the latest room beside it that takes
  it without one (`grown_room_of`, any room of the plan), written again the same way.
- The last regions become the last rooms (`rules/last_room.py`): a plan about to end writes each
  free region a plausible room can take as one, the largest first.
A region that neither rule can take stays free; the record then says the plan is not covered
(`generate`'s `uncovered` error code).
"""
from __future__ import annotations

import math

import numpy as np
import torch

from ...core import tokens as tk
from ...evaluation.metrics import NARROW_PASSAGE_M, narrow_spaces
from ...core.plan import METRES_PER_UNIT
from ..grid import largest_square, regions
from ..state import CLOSE, DecodeState
from .last_room import needed_types, region_outline
from .plausible import below_counts

# a region narrower than a passage (`metrics.NARROW_PASSAGE_M`) is a strip, not a room
PASSAGE = math.ceil(NARROW_PASSAGE_M / METRES_PER_UNIT)
# a leftover the closing room cannot take goes to one of this many rooms before it: each more
# is written again, as it was, for every leftover it takes
NEIGHBOUR_DEPTH = 3


def beside(cells: np.ndarray) -> np.ndarray:
    """`cells` (y, x) and their 4-neighbours.

    >>> beside(np.eye(3, dtype=bool)).astype(int).tolist()
    [[1, 1, 0], [1, 1, 1], [0, 1, 1]]
    """
    out = cells.copy()
    out[1:] |= cells[:-1]
    out[:-1] |= cells[1:]
    out[:, 1:] |= cells[:, :-1]
    out[:, :-1] |= cells[:, 1:]
    return out


def takeable(cells: np.ndarray, outside: np.ndarray, ok: torch.Tensor, tables) -> bool:
    """Region `cells` (y, x; `outside`: the cells outside the boundary, same window, with a
    cell's margin round the region) could be a room of one of the types `ok` (T,) may still
    add: its minimum area and width, on the outline where it must be, and the region no strip
    narrower than a passage (a room there would be a narrow space).

    >>> from ergoshort.decoding.state import Tables
    >>> from ergoshort.decoding.config import DecoderConfig
    >>> t = Tables.build(DecoderConfig(), "cpu"); every = torch.ones(len(t.min_area), dtype=torch.bool)
    >>> strip = np.zeros((30, 100), bool); strip[1:11, 1:99] = True          # 0.7 m x 6.9 m
    >>> room = np.zeros((30, 100), bool); room[1:29, 1:40] = True            # 2 m x 2.7 m
    >>> takeable(strip, ~strip, every, t), takeable(room, np.zeros_like(room), every, t)
    (False, True)
    """
    ok = ok & (int(cells.sum()) >= tables.min_area)
    if not bool(ok.any()):
        return False
    if bool((ok & tables.outside).any()) and not (beside(cells) & outside).any():
        ok = ok & ~tables.outside
    widths = tables.min_width.clamp_min(PASSAGE)[ok]
    return widths.numel() > 0 and holds(cells, int(widths.min()))


def holds(cells: np.ndarray, w: int) -> bool:
    """`cells` (y, x) hold a free w x w square (`grid.square_corners`'s growth, on one small
    array in numpy, where a tensor's overhead would dominate).

    >>> c = np.zeros((9, 9), bool); c[1:7, 2:8] = True
    >>> holds(c, 6), holds(c, 7)
    (True, False)
    """
    e, size = cells, 1
    while size < w:
        t = min(size, w - size)
        if t >= e.shape[0] or t >= e.shape[1]:
            return False
        pair = e[:, :-t] & e[:, t:]
        e = pair[:-t] & pair[t:]
        size += t
    return bool(e.any())


def leftovers_beside(state: DecodeState, r: int, inside: np.ndarray, left: np.ndarray,
                     counts: torch.Tensor) -> np.ndarray | None:
    """The cells of `left` (y, x: what row r has free with its room of `inside` in place) in
    regions beside that room that no room can take (None: none). `counts`: the plan's rooms."""
    if not left.any():
        return None
    # the free cells' window with a cell's margin: the regions, what borders them and the
    # outside cells beside them are all in it
    ys, xs = (np.flatnonzero(left.any(a)) for a in (1, 0))
    win = slice(max(ys[0] - 1, 0), ys[-1] + 2), slice(max(xs[0] - 1, 0), xs[-1] + 2)
    t = state.tables
    ok = below_counts(state, r, counts)
    out = np.zeros_like(left)
    out[win] = _untakeable(inside[win], left[win], state.outside[r][win].cpu().numpy(), ok, t)
    return out if out.any() else None


def _untakeable(inside: np.ndarray, left: np.ndarray, outside: np.ndarray, ok: torch.Tensor, tables) -> np.ndarray:
    """The regions of `left` beside `inside` that `takeable` refuses, on one window."""
    from scipy import ndimage
    labels, _ = regions(left)
    touching = np.unique(labels[beside(inside) & left])
    boxes = ndimage.find_objects(labels)
    out = np.zeros_like(left)
    for k in touching[touching > 0].tolist():
        ys, xs = boxes[k - 1]
        win = slice(max(ys.start - 1, 0), ys.stop + 1), slice(max(xs.start - 1, 0), xs.stop + 1)
        region = labels[win] == k
        if not takeable(region, outside[win], ok, tables):
            out[win] |= region
    return out


def leftovers_of(state: DecodeState, r: int, t: int, own: np.ndarray, closed: bool) -> np.ndarray | None:
    """The leftovers no room can take beside row r's room of type t and cells `own` (about to
    close, or closed with `closed`); None: none."""
    counts = state.counts[r].clone()
    if not closed:
        counts[t] += 1
    return leftovers_beside(state, r, own, state.free[r].cpu().numpy() & ~own, counts)


def grown_outline(state: DecodeState, own: np.ndarray, extra: np.ndarray,
                  remaining: int) -> list[tuple[int, int]] | None:
    """The outline of a room of cells `own` grown into `extra`, where that is a room
    it may have: one region without holes, at most `max_vertices`, its tokens within
    `remaining`, and no narrow space it did not have, unless what it takes is a sliver thinner
    than `gap`; else None. It may pass its type's largest area (`largest`): no other room can
    take what it takes."""
    tables = state.tables
    outline = region_outline(own | extra)
    if outline is None or len(outline) > tables.config.max_vertices or 2 * len(outline) + 3 > remaining:
        return None
    # a sliver thinner than the narrowest leftover an edge may leave (`gap`) is taken even where
    # that makes a narrow space: left free, it would be a gap in the plan the same width
    if narrow_spaces(outline) and largest_square(extra) >= tables.gap:
        before = region_outline(own)
        if before is None or len(narrow_spaces(outline)) > len(narrow_spaces(before)):
            return None
    return outline


def grown_neighbour(state: DecodeState, r: int, rooms: list, written: list, extra: np.ndarray,
                    remaining: int) -> tuple[int, list[int]] | None:
    """Where the last of row r's `rooms` ((interior, type) of each room in its sequence, the
    last one closing or closed) cannot take the leftovers `extra` beside it, the latest of the
    `NEIGHBOUR_DEPTH` rooms before it that can, grown into them: (its index in `rooms`, the
    tokens from it on: it grown, the rooms after it as `written` (their tokens, the last one's
    without its close), `CLOSE`). None where none can. The rooms after it keep their outlines:
    what it takes is free and no room's."""
    if len(written) != len(rooms):
        return None
    return grown_room_of(state, rooms, written, extra, remaining, len(rooms) - 2, NEIGHBOUR_DEPTH)


def grown_room_of(state: DecodeState, rooms: list, written: list, extra: np.ndarray, remaining: int,
                  latest: int, depth: int) -> tuple[int, list[int]] | None:
    """The latest room, from index `latest` back over `depth` rooms, that `extra` borders and
    that can be grown into it (`grown_outline`): its index and the tokens from it on, as
    `grown_neighbour` gives them; None where none can."""
    for i in range(latest, max(latest - depth, -1), -1):
        interior, t = rooms[i]
        own = interior.cpu().numpy()
        if not (beside(own) & extra).any():
            continue
        after = [tok for toks in written[i + 1:] for tok in toks]
        outline = grown_outline(state, own, extra, remaining - len(after))
        if outline is not None:
            return i, room_tokens(t, outline) + after + [CLOSE]
    return None


def narrow_last_regions(state: DecodeState, free: torch.Tensor, counts: torch.Tensor) -> list[np.ndarray]:
    """The regions of `free` (y, x) of a plan about to end with room counts `counts` (T,) that
    a last room could take only with a narrow space, or not as one outline (`region_outline`),
    largest first; none while the plan lacks a room (the last-room rules and the give-back are
    for that). A room beside such a region takes it (`grown_room_of`) rather than leave it free,
    where it can without a narrow space of its own."""
    if bool(needed_types(state.tables, counts).any()):
        return []
    labels, n = regions(free.cpu().numpy())
    out = []
    for k in range(1, n + 1):
        region = labels == k
        outline = region_outline(region)
        if outline is None or len(outline) > state.tables.config.max_vertices or narrow_spaces(outline):
            out.append(region)
    return sorted(out, key=lambda c: -int(c.sum()))


def room_tokens(t: int, outline: list[tuple[int, int]]) -> list[int]:
    """A room's tokens without its close: its type's, then its outline's coordinates."""
    return [tk.room_token(t)] + [tk.coord_token(c) for v in outline for c in v]
