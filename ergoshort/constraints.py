"""The decoder's geometry: masks that keep every generated plan valid and free of overlaps.

State per sequence, batched on the model's device (B sequences, the 256 grid):
- `free` (B, y, x) cells: unit squares [x, x+1] x [y, y+1] inside the boundary and not yet taken
  by a closed room;
- the room being written: its first and previous vertex, the lattice points its path has
  visited (`visited`, B, y, x), and the partial winding numbers of its vertical edges
  (`winding`), which give its interior the moment it closes.

Rules, all from the codec's fixed form of a room (canonical polygon: positive orientation, first
vertex the smallest (x, y), so the first edge runs +x and the interior lies left of every edge):
1. edges alternate horizontal / vertical, the first horizontal, so a room has an even number of
   vertices (at least 4) and its closing edge is vertical at the first vertex's x;
2. the cells on an edge's left (inside) must be free: an edge may run along the boundary or an
   earlier room's wall, never through an earlier room or outside the boundary;
2d. where it has another way on, the path avoids an edge that would make a narrow space as
   `metrics.narrow_spaces` finds one (a short edge between two like turns, long neighbours);
3. the path may not cross or touch itself (no lattice point twice), and no vertex lies left of the
   first one (or level with it and lower), so the first vertex stays the canonical start;
4. a room may close only when its closed polygon's interior (winding != 0) is all free (so it
   contains no earlier room) and it is plausible: area and narrowest width at least its type's
   minimum (`RoomSizes`: area, and the side of the largest square it holds);
5. a room that can no longer be completed is reported `stuck`; the decoding loop rolls it back,
   and the retry starts elsewhere and, where another type fits, with another type;
6. the plan may end (EOS) only when what is left free could not hold the smallest room: no
   free square of the smallest minimum width and too little free area (`end rule`);
7. a room programme (`Programme`: per type at least / at most / exactly N): a type that is used
   up is masked; while a minimum is unmet and its type fits, only missing types may start, and
   a room may close only if every other missing type still fits in what it leaves free.
"""
from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Sequence

import numpy as np
import torch
import torch.nn.functional as F

from . import tokens as tk
from .metrics import NARROW_DEPTH_M, NARROW_PASSAGE_M, REQUIRED
from .plan import GRID, METRES_PER_UNIT, RoomType

N = GRID
# Raised whenever a rule changes what the constrained decoder writes: cached generations
# (`experiment.generated`) are keyed by it. 2: rule 2d and the type ban; 3: a finished row takes
# up the next prompt (`generate.REFILL_BATCHES`): the same plans under `constrained`, but the
# random draws of `constrained-sample` and best of N come in another order, so they differ;
# 4: a plan that would end lacking a required room gives rooms back (`generate.CONSTRAINED`);
# 5: after giving rooms back, a retry, and a lacking room that got stuck is tried again first;
# 6: ... and tried again as a rectangle (`PlanState.rectangle`); 7: a row out of retries that can
# give no rooms back (best of N's draws) tries a lacking room once more, as a rectangle; 8: `reserve`
# keeps a free rectangle of a lacking required room's size where there was one (best of N only:
# constrained decoding, without `reserve`, writes the same plans as at 7).
DECODER_VERSION = 8
# a row that gives rooms back has at least this many rollbacks left for the lacking rooms (more
# lifted the required rooms less than retrying a stuck lacking room as a rectangle, and cost speed)
RETRIES_ON_GIVE_BACK = 1
# the narrow-space test of `metrics.narrow_spaces` in grid units: an edge shorter than this ...
NARROW_EDGE = NARROW_PASSAGE_M / METRES_PER_UNIT
NARROW_DEPTH = NARROW_DEPTH_M / METRES_PER_UNIT     # ... between two edges longer than this



# --- room programmes -------------------------------------------------------------------------

class ProgrammeError(ValueError):
    """A programme string that does not parse; the message names the bad part."""


@dataclass(frozen=True)
class Programme:
    """How many rooms of each type a plan must have: per type a minimum and a maximum (None for
    no limit). Written as `bathroom=2,second>=2,balcony<=1` with the names of `RoomType` in lower
    case (living, master, kitchen, bathroom, dining, child, study, second, guest, balcony,
    entrance, storage, wall_in).

    >>> p = Programme.parse("bathroom=2, second>=2,balcony<=1")
    >>> p.minimum[RoomType.BATHROOM], p.maximum[RoomType.BATHROOM], p.minimum[RoomType.SECOND], p.maximum[RoomType.BALCONY]
    (2, 2, 2, 1)
    >>> str(p)
    'bathroom=2,second>=2,balcony<=1'
    >>> Programme.parse("bathroom=two")
    Traceback (most recent call last):
    ...
    ergoshort.constraints.ProgrammeError: programme part 'bathroom=two': the count must be a whole number 0 or more
    """
    minimum: tuple[int, ...] = (0,) * len(RoomType)
    maximum: tuple[int | None, ...] = (None,) * len(RoomType)

    NAMES = {t.name.lower(): t for t in RoomType}

    @classmethod
    def parse(cls, text: str | None) -> "Programme":
        lo, hi = [0] * len(RoomType), [None] * len(RoomType)
        import re
        for part in (p.strip() for p in (text or "").split(",")):
            if not part:
                continue
            m = re.fullmatch(r"([a-z_ ]+?)\s*(>=|<=|=)\s*(\S+)", part.lower())
            if not m:
                raise ProgrammeError(f"programme part {part!r}: write type=N, type>=N or type<=N")
            name, op, count = m.group(1).strip().replace(" ", "_"), m.group(2), m.group(3)
            if name not in cls.NAMES:
                raise ProgrammeError(f"programme part {part!r}: unknown room type {name!r}; "
                                     f"types: {', '.join(cls.NAMES)}")
            if not count.isdigit():
                raise ProgrammeError(f"programme part {part!r}: the count must be a whole number 0 or more")
            t, n = cls.NAMES[name], int(count)
            if op in ("=", ">="):
                lo[t] = n
            if op in ("=", "<="):
                hi[t] = n
            if hi[t] is not None and lo[t] > hi[t]:
                raise ProgrammeError(f"programme part {part!r}: at least {lo[t]} and at most {hi[t]} {name} "
                                     "cannot both hold")
        return cls(tuple(lo), tuple(hi))

    def __str__(self) -> str:
        out = []
        for t in RoomType:
            lo, hi = self.minimum[t], self.maximum[t]
            name = t.name.lower()
            if hi is not None and lo == hi:
                out.append(f"{name}={lo}")
            else:
                if lo:
                    out.append(f"{name}>={lo}")
                if hi is not None:
                    out.append(f"{name}<={hi}")
        return ",".join(out)

    def __bool__(self) -> bool:
        return any(self.minimum) or any(h is not None for h in self.maximum)

    def satisfied_by(self, types) -> bool:
        """Does a plan with rooms of these types meet the programme?"""
        return not self.shortfall(types)

    def shortfall(self, types) -> str:
        """What a plan with rooms of these types lacks (or has too many of), "" when it meets the
        programme.

        >>> Programme.parse("bathroom=2,second>=1").shortfall([RoomType.BATHROOM, RoomType.LIVING])
        'bathroom 1 of 2, second 0 of at least 1'
        """
        counts = np.bincount([int(t) for t in types], minlength=len(RoomType))
        out = []
        for t in RoomType:
            c, lo, hi = int(counts[t]), self.minimum[t], self.maximum[t]
            if c < lo or (hi is not None and c > hi):
                want = f"{lo}" if hi == lo else f"at least {lo}" if c < lo else f"at most {hi}"
                out.append(f"{t.name.lower()} {c} of {want}")
        return ", ".join(out)


# --- room sizes ---------------------------------------------------------------------------

@dataclass
class RoomSizes:
    """Per room type: the smallest plausible area (cells = grid units^2) and width (the side of
    the largest square of cells the room holds, grid units): by default the 1st percentile of
    the training split (`python -m ergoshort room-sizes`)."""
    min_area: list[int]
    min_width: list[int]
    source: str = "default"

    @property
    def smallest_width(self) -> int:
        return min(self.min_width)

    def to_dict(self) -> dict:
        return {"source": self.source,
                "min_area": {t.name.lower(): a for t, a in zip(RoomType, self.min_area)},
                "min_width": {t.name.lower(): w for t, w in zip(RoomType, self.min_width)}}

    @classmethod
    def from_dict(cls, d: dict) -> "RoomSizes":
        names = [t.name.lower() for t in RoomType]
        return cls([int(d["min_area"][n]) for n in names], [int(d["min_width"][n]) for n in names],
                   str(d.get("source", "")))

    @classmethod
    def load(cls, path: str | Path | None = None) -> "RoomSizes":
        from . import paths
        path = Path(path) if path is not None else paths.PRETRAINED / "room_sizes.json"
        if not path.exists():
            return cls([16] * len(RoomType), [3] * len(RoomType), "default (no room_sizes.json)")
        return cls.from_dict(json.loads(path.read_text()))


def largest_square(mask: np.ndarray | torch.Tensor) -> int:
    """Side of the largest square of cells inside `mask` (0 for an empty mask): a room's width
    in the sense that a sliver, however long, has a small one.

    >>> m = np.zeros((20, 20), bool); m[2:8, 2:12] = True        # 6 x 10 rectangle
    >>> largest_square(m)
    6
    >>> m[8:18, 2:4] = True                                       # plus a 2-wide arm: still 6
    >>> largest_square(m)
    6
    >>> largest_square(np.zeros((4, 4), bool))
    0
    """
    t = torch.as_tensor(np.asarray(mask) if not torch.is_tensor(mask) else mask).bool()[None]
    if not t.any():
        return 0
    ys, xs = t[0].any(1).nonzero(), t[0].any(0).nonzero()
    lo, hi = 1, min(int(ys.max() - ys.min()) + 1, int(xs.max() - xs.min()) + 1)
    while lo < hi:                              # holding a w-square is monotone in w: binary search
        mid = (lo + hi + 1) // 2
        if bool(holds_square(t, mid)[0]):
            lo = mid
        else:
            hi = mid - 1
    return lo


def _per_width(fn, masks: torch.Tensor, widths: torch.Tensor) -> torch.Tensor:
    """fn(masks[i], widths[i]) for every i, one call per distinct width."""
    out = None
    for w in widths.unique().tolist():
        sel = (widths == w).nonzero().squeeze(1)
        part = fn(masks[sel], int(w))
        out = part.new_zeros((masks.shape[0],) + part.shape[1:]) if out is None else out
        out[sel] = part
    return out


def holds_squares(masks: torch.Tensor, widths: torch.Tensor) -> torch.Tensor:
    """(n,) bool: mask i holds a widths[i] x widths[i] square of cells."""
    return _per_width(holds_square, masks, widths)


def _shifted(e: torch.Tensor, dx: int, dy: int) -> torch.Tensor:
    """e moved so that (y, x) reads (y + dy, x + dx); False beyond the grid."""
    return F.pad(e[:, dy:, dx:], (0, dx, 0, dy))


def square_corners(free: torch.Tensor, w: int) -> torch.Tensor:
    """(n, y, x): the w x w square of cells with lower-left cell (x, y) is all free. Grown by
    steps: four s-squares at offsets 0 and t (t <= s) cover an (s + t)-square, so log2(w) rounds
    of four shifted ANDs.

    >>> f = torch.zeros(1, 8, 8, dtype=torch.bool); f[0, 1:6, 2:7] = True     # a 5 x 5 block
    >>> square_corners(f, 5)[0].nonzero().tolist(), bool(square_corners(f, 6).any())
    ([[1, 2]], False)
    """
    e, size = free.clone(), 1
    while size < w:
        t = min(size, w - size)
        e = e & _shifted(e, t, 0) & _shifted(e, 0, t) & _shifted(e, t, t)
        size += t
    return e


def holds_square(free: torch.Tensor, w: int) -> torch.Tensor:
    """(n,) bool: some w x w square of cells is all free."""
    return square_corners(free, w).flatten(1).any(1)


def free_above(free: torch.Tensor) -> torch.Tensor:
    """(n, y, x): how many cells from cell (x, y) upwards (y, y + 1, ...) are free in a row.

    >>> f = torch.zeros(1, 4, 1, dtype=torch.bool); f[0, [0, 1, 3], 0] = True
    >>> free_above(f)[0, :, 0].tolist()
    [2, 1, 0, 1]
    """
    y = torch.arange(free.shape[1], device=free.device)[None, :, None]
    taken = torch.where(free, free.shape[1], y)                      # the taken cells' own y
    above = taken.flip(1).cummin(1).values.flip(1)                    # the first taken cell from y up
    return above - y


def rectangle_widths(up: torch.Tensor, width: int, area: int) -> torch.Tensor:
    """(n, w): for the cells along a line from a lower-left corner (`up`: `free_above` of that
    row from the corner's x on), whether a free rectangle w + 1 cells wide fits there that is at
    least `width` wide and high and of at least `area` cells (its height then is free to go up
    to the lowest of `up` under it)."""
    reach = up.cummin(1).values                                       # the tallest rectangle, per width
    w = torch.arange(1, up.shape[1] + 1, device=up.device)[None]
    need = torch.maximum(torch.full_like(w, width), -(-area // w))
    return (w >= width) & (reach >= need)


def _reach_by_width(up: torch.Tensor, widest: int):
    """(w, reach) for w = 1 .. widest: reach (n, y, x) is the height of the tallest free
    rectangle w cells wide with lower-left cell (x, y) (`up`: `free_above` of the free cells)."""
    reach = up
    for w in range(1, widest + 1):
        if w > 1:
            reach = torch.minimum(reach, F.pad(up[:, :, w - 1:], (0, w - 1)))
        yield w, reach


def holds_rectangles(free: torch.Tensor, widths: Sequence[int], areas: Sequence[int]) -> torch.Tensor:
    """(n, k): free cells (n, y, x) hold a free rectangle at least widths[j] wide and high and of
    at least areas[j] cells (the rectangle test of `rectangle_corners`, for k sizes at once: a
    size fits where, for some width w, the tallest free rectangle w wide is tall enough)."""
    spans = [(w, max(w, -(-a // w))) for w, a in zip(widths, areas)]
    out = torch.zeros(free.shape[0], len(spans), dtype=torch.bool, device=free.device)
    for w, reach in _reach_by_width(free_above(free), max(hi for _, hi in spans)):
        tallest = reach.flatten(1).amax(1)
        for j, ((width, hi), area) in enumerate(zip(spans, areas)):
            if width <= w <= hi:
                out[:, j] |= tallest >= max(width, -(-area // w))
    return out


def rectangle_corners(up: torch.Tensor, width: int, area: int) -> torch.Tensor:
    """(n, y, x): a free rectangle of cells with lower-left cell (x, y), at least `width` wide and
    high and of at least `area` cells, fits (`up`: `free_above` of the free cells). Wider than
    area / width need not be tried: such a rectangle holds one that is exactly that wide."""
    ok = torch.zeros_like(up, dtype=torch.bool)
    for w, reach in _reach_by_width(up, max(width, -(-area // width))):
        if w >= width:
            ok |= reach >= max(width, -(-area // w))
    return ok


# --- grids --------------------------------------------------------------------------------

def boundary_cells(boundary: Sequence[tuple[int, int]]) -> np.ndarray:
    """(y, x) cells whose centre lies inside the boundary polygon.

    >>> boundary_cells([(0, 0), (2, 0), (2, 1), (0, 1)])[:2, :3].astype(int).tolist()
    [[1, 1, 0], [0, 0, 0]]
    """
    from matplotlib.path import Path as MplPath
    yy, xx = np.mgrid[0:N, 0:N]
    return MplPath(np.asarray(boundary, float)).contains_points(
        np.stack([xx.ravel() + 0.5, yy.ravel() + 0.5], 1)).reshape(N, N)


def _between(lo: torch.Tensor, hi: torch.Tensor, v: torch.Tensor) -> torch.Tensor:
    """(B, N): lo[b] <= v < hi[b]."""
    return (v[None] >= lo[:, None]) & (v[None] < hi[:, None])


def _range_count(prefix: torch.Tensor, a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
    """Count of bad entries in [a, b) per (row, candidate) from an exclusive prefix sum (B, N+1)."""
    return prefix.gather(1, b.clamp(0, N)) - prefix.gather(1, a.clamp(0, N))


def _prefix(bad: torch.Tensor) -> torch.Tensor:
    return F.pad(bad.long().cumsum(1), (1, 0))


class PlanState:
    """Decoding state of B plans after their prompt (boundary + door). `allowed()` gives the
    next-token mask, `update(tok)` advances; rows whose room is stuck are listed by `allowed()`
    and must be rolled back with `rollback(rows)` (the loop restores the model's side)."""

    def __init__(self, boundaries: list, device, sizes: RoomSizes | None = None, max_retries: int = 8,
                 max_vertices: int = 40, gap: int | None = None, programme: Programme | None = None,
                 kept: list | None = None, reserve: bool = False, avoid_slivers: bool = False,
                 required_first: bool = False, backtrack: int = 0):
        B = len(boundaries)
        self.device = device
        prog = programme or Programme()
        self.prog_min = torch.tensor(prog.minimum, device=device)
        self.prog_max = torch.tensor([N * N if h is None else h for h in prog.maximum], device=device)
        self.has_minimum = bool(any(prog.minimum))
        # rooms a closing room must leave space for (rows: groups of types, one room of any type
        # meets a group): the programme's minimums, always; the required rooms (`reserve`), only
        # where they still fit before the closing room, so a boundary too small for one is no trap
        T = len(RoomType)
        # the required rooms' groups (rows: kitchen, bathroom, sleeping room), for `reserve`,
        # `required_first` and `give_back`
        self.required = torch.zeros(len(REQUIRED), T, dtype=torch.long, device=device)
        for i, g in enumerate(REQUIRED):
            self.required[i, [int(t) for t in g]] = 1
        minimums = [(t, n) for t, n in enumerate(prog.minimum) if n]
        self.groups = torch.zeros(len(minimums), T, dtype=torch.long, device=device)
        for i, (t, _) in enumerate(minimums):
            self.groups[i, t] = 1
        self.groups = torch.cat([self.groups, self.required]) if reserve else self.groups
        self.group_min = torch.tensor([n for _, n in minimums] + [1] * (len(self.groups) - len(minimums)),
                                      dtype=torch.long, device=device)
        self.group_strict = torch.arange(len(self.groups), device=device) < len(minimums)
        # `required_first`: while a required group is lacking and fits, a new room is of a lacking
        # group's type, or the living room (the hub the model writes early, which the other rooms
        # are placed around)
        self.hub = torch.zeros(T, dtype=torch.bool, device=device)
        self.hub[int(RoomType.LIVING)] = True
        self.required_first = required_first
        # `backtrack`: rooms a plan may give back (in all) when it would end lacking a required
        # room; a row that gave rooms back writes its lacking rooms first (`give_back`)
        self.backtrack_left = torch.full((B,), backtrack, dtype=torch.long, device=device)
        self.lacking_first = torch.zeros(B, dtype=torch.bool, device=device)
        self.given_back = torch.zeros(B, dtype=torch.long, device=device)
        self.history: list[list] = [[] for _ in range(B)]    # (interior, type, serial) of each room closed so far
        self.tried: list[set] = [set() for _ in range(B)]    # the rooms (serials) gone back to before
        self.serial = 0
        self.counts = torch.zeros(B, len(RoomType), dtype=torch.long, device=device)   # closed rooms per type
        self.sizes = sizes or RoomSizes.load()
        self.min_area = torch.tensor(self.sizes.min_area, device=device)
        self.min_width = torch.tensor(self.sizes.min_width, device=device)
        self.max_vertices = max_vertices
        self.steer_vertices = 12          # 90th percentile of real rooms' vertex counts: 10
        self.gap = self.sizes.smallest_width if gap is None else gap   # the narrowest leftover an edge may leave
        self.avoid_slivers = avoid_slivers     # rule 2e: prefer edges that leave no sliver beside them
        self.free = torch.from_numpy(np.stack([boundary_cells(b) for b in boundaries])).to(device)
        self.area = self.free.flatten(1).sum(1)          # the boundary's cells
        self.visited = torch.zeros(B, N, N, dtype=torch.bool, device=device)
        self.forbidden = torch.zeros(B, N, N, dtype=torch.bool, device=device)   # start points rolled back
        self.winding = torch.zeros(B, N, N, dtype=torch.int16, device=device)
        z = lambda: torch.zeros(B, dtype=torch.long, device=device)
        self.in_room = torch.zeros(B, dtype=torch.bool, device=device)
        self.n_coord, self.n_rooms, self.room_type = z(), z(), z()
        self.first_x, self.first_y, self.prev_x, self.prev_y, self.pending_x = z(), z(), z(), z(), z()
        # the two vertices before the previous one and the first edge's length (rule 2d looks back)
        self.back_x, self.back_y, self.back2_x, self.back2_y, self.first_edge = z(), z(), z(), z(), z()
        self.banned = torch.zeros(B, len(RoomType), dtype=torch.bool, device=device)   # types rolled back
        self.given_type = torch.zeros(B, len(RoomType), dtype=torch.bool, device=device)   # the type given back last
        # a row that gave rooms back and whose lacking room then got stuck draws its next lacking
        # room as a rectangle (the model picks its corner, width and height among those that fit)
        self.rectangle = torch.zeros(B, dtype=torch.bool, device=device)
        if kept:   # rooms already written in the prompt (lock and complete): their cells are taken
            for r, rooms in enumerate(kept):
                for t, polygon in rooms or ():
                    self.free[r] &= ~torch.from_numpy(boundary_cells(polygon)).to(device)
                    self.counts[r, int(t)] += 1
                self.n_rooms[r] = len(rooms or ())
        self.retries_left = torch.full((B,), max_retries, dtype=torch.long, device=device)
        # the best plan a row had before it gave rooms back: (required groups met, covered cells)
        self.best_kept = [(-1, -1)] * B
        self.rolled_back = z()
        self.done = torch.zeros(B, dtype=torch.bool, device=device)
        self.ar = torch.arange(B, device=device)
        self.v = torch.arange(N, device=device)
        self.closable = torch.zeros(B, dtype=torch.bool, device=device)
        self.close_interior: dict[int, torch.Tensor] = {}
        self._starts: dict[int, torch.Tensor] = {}    # start points of rows whose next token is the start's y
        # `types_that_fit`, per row, of what it has free (kept until that changes) and of what it
        # would have free with the room it is closing now (this step's, with `close_interior`)
        self._fit_now: dict[int, torch.Tensor] = {}
        self._fit_closing: dict[int, torch.Tensor] = {}
        self._rect_now: dict[int, torch.Tensor] = {}  # `_rectangle_groups` of what a row has free

    # a row out of retries that can give no rooms back and lacks a required room tries it once
    # more, as a rectangle (`rollback`; decoder version 7); False turns that off, for comparisons
    last_try = True

    # tensors shared by every row (the rest have one entry per row along their first dimension)
    SHARED = ("prog_min", "prog_max", "min_area", "min_width", "ar", "v", "groups", "group_min", "group_strict",
              "required", "hub")

    def replace_rows(self, rows: torch.Tensor, fresh: "PlanState") -> None:
        """Start `rows` over as the rows of `fresh` (a state of len(rows) new prompts made with the
        same sizes, programme and retries): a decoder that keeps its batch full hands a finished
        row's place to the next prompt."""
        for name, value in vars(fresh).items():
            if isinstance(value, torch.Tensor) and name not in self.SHARED:
                getattr(self, name)[rows] = value
        for i, r in enumerate(rows.tolist()):
            self.close_interior.pop(r, None)
            self._starts.pop(r, None)
            self._free_changed(r)
            self.history[r], self.tried[r] = fresh.history[i], fresh.tried[i]
            self.best_kept[r] = fresh.best_kept[i]

    # --- what may come next ---------------------------------------------------------------
    def _cells_row(self, rows, y):   # free cells of row y (n, x) of `rows`; rows outside the grid are not free
        return torch.where(((y >= 0) & (y < N))[:, None], self.free[rows, y.clamp(0, N - 1)], False)

    def _cells_col(self, rows, x):   # free cells of column x (n, y)
        return torch.where(((x >= 0) & (x < N))[:, None], self.free[rows, :, x.clamp(0, N - 1)], False)

    def _pts_row(self, rows, y):
        return torch.where(((y >= 0) & (y < N))[:, None], self.visited[rows, y.clamp(0, N - 1)], True)

    def _pts_col(self, rows, x):
        return torch.where(((x >= 0) & (x < N))[:, None], self.visited[rows, :, x.clamp(0, N - 1)], True)

    def horizontal_targets(self, rows):
        """(n, x): end points of a horizontal edge from the previous vertex of `rows` (rules 2, 3)
        that leave a vertical move (or the close) open afterwards."""
        px, py, fx, fy, v = self.prev_x[rows], self.prev_y[rows], self.first_x[rows], self.first_y[rows], self.v
        row_up, row_dn = self._cells_row(rows, py), self._cells_row(rows, py - 1)
        vis = _prefix(self._pts_row(rows, py))
        cells_up = _prefix(~row_up)                       # moving +x: inside is row py
        cells_dn = _prefix(~row_dn)                       # moving -x: inside is row py - 1
        X = v[None].expand(len(px), N)
        pxe = px[:, None].expand_as(X)
        right = (X > pxe) & (_range_count(vis, pxe + 1, X + 1) == 0) & (_range_count(cells_up, pxe, X) == 0)
        left = (X < pxe) & (_range_count(vis, X, pxe) == 0) & (_range_count(cells_dn, X, pxe) == 0)
        g = self.gap
        if g > 1:   # no sliver: stop at the wall or at least `gap` cells before it (rule 2b)
            right &= (_range_count(cells_up, X, (X + g).clamp_max(N)) == 0) | ~row_up
            left &= (_range_count(cells_dn, (X - g).clamp_min(0), X) == 0) | ~F.pad(row_dn, (1, 0))[:, :N]
        at_first = X == fx[:, None]
        ok = (right | left) & (X >= fx[:, None]) & ~(at_first & (py <= fy)[:, None])
        # look-ahead: from (x, py) some vertical move must exist (up: cell (x-1, py) free, down: cell (x, py-1))
        up = F.pad(row_up, (1, 0))[:, :N] & ~self._pts_row(rows, py + 1)
        dn = row_dn & ~self._pts_row(rows, py - 1)
        return ok & (up | dn | at_first)

    def vertical_targets(self, rows):
        """(n, y): end points of a vertical edge from the previous vertex of `rows` that leave a
        horizontal move open afterwards; at the first vertex's x, only above it."""
        px, py, fx, fy, v = self.prev_x[rows], self.prev_y[rows], self.first_x[rows], self.first_y[rows], self.v
        col_r, col_l = self._cells_col(rows, px), self._cells_col(rows, px - 1)
        vis = _prefix(self._pts_col(rows, px))
        cells_up = _prefix(~col_l)                        # moving +y: inside is column px - 1
        cells_dn = _prefix(~col_r)                        # moving -y: inside is column px
        Y = v[None].expand(len(px), N)
        pye = py[:, None].expand_as(Y)
        up = (Y > pye) & (_range_count(vis, pye + 1, Y + 1) == 0) & (_range_count(cells_up, pye, Y) == 0)
        dn = (Y < pye) & (_range_count(vis, Y, pye) == 0) & (_range_count(cells_dn, Y, pye) == 0)
        g = self.gap
        if g > 1:
            up &= (_range_count(cells_up, Y, (Y + g).clamp_max(N)) == 0) | ~col_l
            dn &= (_range_count(cells_dn, (Y - g).clamp_min(0), Y) == 0) | ~F.pad(col_r, (1, 0))[:, :N]
        ok = (up | dn) & ~((px == fx)[:, None] & (Y <= fy[:, None]))
        right = col_r & ~self._pts_col(rows, px + 1)
        left = F.pad(col_l, (1, 0))[:, :N] & ~self._pts_col(rows, px - 1) & (px - 1 >= fx)[:, None]
        return ok & (right | left)

    def _short_run(self, line, rows, start, step):
        """(n, N): per position along lines of cells, whether the free run from line `start`
        going `step` (+1 / -1) lines on is 1 to gap - 1 cells long, a wall or room beyond it: an
        edge along line `start - step` there would leave a sliver on its outside (rule 2e)."""
        alive = torch.ones(len(rows), N, dtype=torch.bool, device=self.device)
        count = torch.zeros(len(rows), N, dtype=torch.long, device=self.device)
        for k in range(self.gap):
            alive = alive & line(rows, start + k * step)
            count += alive
        return (count > 0) & (count < self.gap)

    def _sliver_horizontal(self, rows):
        """(n, x): a horizontal edge to x would run beside a wall 1 to gap - 1 cells off its
        outside (below when moving +x, above when moving -x)."""
        px, py = self.prev_x[rows], self.prev_y[rows]
        X = self.v[None].expand(len(px), N)
        pxe = px[:, None].expand_as(X)
        below = _prefix(self._short_run(self._cells_row, rows, py - 1, -1))
        above = _prefix(self._short_run(self._cells_row, rows, py, 1))
        return ((X > pxe) & (_range_count(below, pxe, X) > 0)) | ((X < pxe) & (_range_count(above, X, pxe) > 0))

    def _sliver_vertical(self, rows):
        """(n, y): a vertical edge to y would run beside a wall 1 to gap - 1 cells off its
        outside (right when moving +y, left when moving -y)."""
        px, py = self.prev_x[rows], self.prev_y[rows]
        Y = self.v[None].expand(len(py), N)
        pye = py[:, None].expand_as(Y)
        right = _prefix(self._short_run(self._cells_col, rows, px, 1))
        left = _prefix(self._short_run(self._cells_col, rows, px - 1, -1))
        return ((Y > pye) & (_range_count(right, pye, Y) > 0)) | ((Y < pye) & (_range_count(left, Y, pye) > 0))

    def start_points(self, rows: torch.Tensor, rectangle: torch.Tensor | None = None) -> torch.Tensor:
        """(n, y, x) lattice points where the room of each row may start: a free square of half
        its type's minimum width up-right of it, and not a start that was rolled back; for the
        rows marked in `rectangle`, the lower-left corners of rectangles that fit the type."""
        free = self.free[rows]
        half = (self.min_width[self.room_type[rows]] // 2).clamp_min(1)
        out = _per_width(square_corners, free, half) & ~self.forbidden[rows]
        if rectangle is not None:
            for i in rectangle.nonzero().squeeze(1).tolist():
                out[i] &= self._rectangle_mask(int(rows[i]), "start")
        return out

    def _writing_lacking(self, rows: torch.Tensor) -> torch.Tensor:
        """(n,) the room `rows` are writing is of a required type their plan still lacks."""
        return self._lacking_types(self.counts[rows]).gather(1, self.room_type[rows, None])[:, 0]

    def _rectangle_rows(self) -> torch.Tensor:
        """(B,) rows writing a room of a lacking type as a rectangle (`rectangle`)."""
        return self.rectangle & self.in_room & self._writing_lacking(self.ar)

    def _rectangle_mask(self, r: int, step: str) -> torch.Tensor:
        """(N,) or, for `step` "start", (y, x): where row r, writing its room as a rectangle of at
        least its type's minimum width and area, may put its start ("start"), its second vertex's
        x ("width") or its third vertex's y ("height")."""
        t = int(self.room_type[r])
        width, area = int(self.min_width[t]), int(self.min_area[t])
        up = free_above(self.free[r][None])[0]
        fx, fy, v = int(self.first_x[r]), int(self.first_y[r]), self.v
        if step == "start":
            return rectangle_corners(up[None], width, area)[0]
        out = torch.zeros(N, dtype=torch.bool, device=self.device)
        if step == "width":
            out[fx + 1:] = rectangle_widths(up[fy, fx:][None], width, area)[0][:N - fx - 1]
            return out
        w = int(self.prev_x[r]) - fx
        reach = int(up[fy, fx:fx + w].min())
        return (v >= fy + max(width, -(-area // w))) & (v <= fy + reach)

    def _close_check(self, rows: torch.Tensor) -> torch.Tensor:
        """For rows whose path stands at the first vertex's x after an even number (>= 4) of
        vertices: may the polygon close here (closing edge, interior, size)?"""
        if rows.numel() == 0:
            return torch.zeros(0, dtype=torch.bool, device=self.device)
        px, py, fy = self.prev_x[rows], self.prev_y[rows], self.first_y[rows]
        v = self.v
        col_pts = self.visited[rows, :, px]                    # (n, y) lattice points of column px
        col_cells = self.free[rows, :, px]                     # (n, y) cells right of column px
        inner = _between(fy + 1, py, v)
        edge_ok = (py > fy) & ~(col_pts & inner).any(1) & ~(~col_cells & _between(fy, py, v)).any(1)
        # interior: the closing edge (downwards at x = first_x) adds -1 left of it over [fy, py)
        close_w = -(_between(fy, py, v)[:, :, None] & (v[None, None, :] < px[:, None, None])).to(torch.int16)
        interior = (self.winding[rows] + close_w) != 0
        ok = edge_ok & ~(interior & ~self.free[rows]).flatten(1).any(1)
        t = self.room_type[rows]
        area = interior.flatten(1).sum(1)
        ok = ok & (area >= self.min_area[t])
        if ok.any():
            sel = ok.nonzero().squeeze(1)
            ok[sel] = holds_squares(interior[sel], self.min_width[t[sel]])
        if len(self.group_min) and ok.any():
            # the rooms still missing (programme, required rooms) must fit in what this room leaves free
            sel = ok.nonzero().squeeze(1)
            counts = self.counts[rows[sel]].clone()
            counts[torch.arange(len(sel), device=self.device), t[sel]] += 1
            missing = (counts @ self.groups.T) < self.group_min[None]          # (n, groups)
            need = missing.any(1)
            if need.any():
                s2, missing = sel[need], missing[need]
                fit = self.types_that_fit(self.free[rows[s2]] & ~interior[s2])
                self._fit_closing.update(zip(rows[s2].tolist(), fit))
                after = (fit.long() @ self.groups.T) > 0
                binding = missing & self.group_strict[None]
                soft = missing & ~self.group_strict[None]
                if soft.any():
                    binding |= soft & self._groups_fit_before(rows[s2])
                    # a required room that had a free rectangle of its size keeps one (`reserve`)
                    held = soft & self._rectangles_now(rows[s2])
                    if held.any():
                        h = held.any(1).nonzero().squeeze(1)
                        after[h] &= ~held[h] | self._rectangle_groups(self.free[rows[s2[h]]] & ~interior[s2[h]])
                ok[s2] = ~(binding & ~after).any(1)
        for i, r in enumerate(rows.tolist()):
            if ok[i]:
                self.close_interior[r] = interior[i]
        return ok

    def _free_changed(self, r: int) -> None:
        """Row r's free cells changed: what was worked out from them goes."""
        self._fit_now.pop(r, None)
        self._rect_now.pop(r, None)

    def _rectangles_now(self, rows: torch.Tensor) -> torch.Tensor:
        """`_rectangle_groups` of what `rows` have free, worked out once per free state."""
        todo = [r for r in rows.tolist() if r not in self._rect_now]
        if todo:
            fit = self._rectangle_groups(self.free[torch.tensor(todo, device=self.device)])
            self._rect_now.update(zip(todo, fit))
        return torch.stack([self._rect_now[r] for r in rows.tolist()])

    def _rectangle_groups(self, free: torch.Tensor) -> torch.Tensor:
        """(n, groups): the required groups with a type that has a free rectangle of its minimum
        width and area in `free` (n, y, x); the programme's groups are left False."""
        types = self.required.any(0).nonzero().squeeze(1)
        fit = torch.zeros(free.shape[0], len(RoomType), dtype=torch.long, device=self.device)
        fit[:, types] = holds_rectangles(free, self.min_width[types].tolist(), self.min_area[types].tolist()).long()
        return ((fit @ self.groups.T) > 0) & ~self.group_strict[None]

    def _groups_fit_before(self, rows: torch.Tensor) -> torch.Tensor:
        """(n, groups): the groups with a type that fits in what `rows` have free before the room
        they are closing."""
        return (self._fits(rows, closing=False).long() @ self.groups.T) > 0

    def _fits(self, rows: torch.Tensor, closing: bool = True) -> torch.Tensor:
        """(n, room types): `types_that_fit` of what `rows` have free -- with `closing`, less the
        room each is closing now, where it has one (`close_interior`). Worked out once per free
        state of a row: a row's free cells change only when a room closes or is given back."""
        keys = [(r, closing and r in self.close_interior) for r in rows.tolist()]
        todo = [k for k in keys if (self._fit_closing if k[1] else self._fit_now).get(k[0]) is None]
        if todo:
            free = self.free[torch.tensor([r for r, _ in todo], device=self.device)]
            for i, (r, c) in enumerate(todo):
                if c:
                    free[i] &= ~self.close_interior[r]
            for (r, c), fit in zip(todo, self.types_that_fit(free)):
                (self._fit_closing if c else self._fit_now)[r] = fit
        return torch.stack([(self._fit_closing if c else self._fit_now)[r] for r, c in keys])

    def types_that_fit(self, free: torch.Tensor) -> torch.Tensor:
        """(n, room types): free cells (n, y, x) hold a room of the type: at least its minimum
        area in all, and a free square of its minimum width. The end rule is that none fits."""
        area = free.flatten(1).sum(1)
        out = area[:, None] >= self.min_area[None]
        widths = sorted(self.min_width.unique().tolist())
        # a row that holds the widest square holds every smaller one; the others grow their
        # squares through the widths in turn (one round of shifts per width, mostly), and
        # drop out at the first they do not hold, and so hold no wider one
        todo = (~holds_square(free, widths[-1])).nonzero().squeeze(1)
        e, size = free[todo], 1
        for w in widths[:-1]:
            if todo.numel() == 0:
                break
            while size < w:
                t = min(size, w - size)
                e = e & _shifted(e, t, 0) & _shifted(e, 0, t) & _shifted(e, t, t)
                size += t
            held = e.flatten(1).any(1)
            out[todo[~held][:, None], (self.min_width >= w).nonzero().squeeze(1)[None]] = False
            todo, e = todo[held], e[held]
        out[todo[:, None], (self.min_width == widths[-1]).nonzero().squeeze(1)[None]] = False
        return out

    def _lacking_groups(self, counts: torch.Tensor) -> torch.Tensor:
        """(n, required groups): the groups that room counts (n, types) have no room of."""
        return (counts @ self.required.T) < 1

    def _lacking_types(self, counts: torch.Tensor) -> torch.Tensor:
        """(n, room types): the types of the required groups that `counts` (n, types) lack."""
        return (self._lacking_groups(counts).long() @ self.required) > 0

    @staticmethod
    def _prefer(ok, better):
        """Per row, the entries of `ok` that are also in `better` where there are any, else `ok`."""
        both = ok & better
        return torch.where(both.any(1, keepdim=True), both, ok)

    @staticmethod
    def _narrow(la, lb, lnew, same_turn):
        """A narrow space (as `metrics.narrow_spaces` finds one) at edge a, between edges b and new."""
        return (la < NARROW_EDGE) & (lb > NARROW_DEPTH) & (lnew > NARROW_DEPTH) & same_turn

    def _narrow_after(self, rows, nx, ny, n_v):
        """(n, N): a new edge (nx, ny) from the previous vertex of `rows` would make the edge
        before it (a) a narrow space, between the edge before that (b) and the new one: like
        turns are like signs of the cross products b x a and a x new."""
        px, py, qx, qy = self.prev_x[rows], self.prev_y[rows], self.back_x[rows], self.back_y[rows]
        ax, ay = (px - qx)[:, None], (py - qy)[:, None]
        bx, by = (qx - self.back2_x[rows])[:, None], (qy - self.back2_y[rows])[:, None]
        same_turn = torch.sign(bx * ay - by * ax) == torch.sign(ax * ny - ay * nx)
        return (n_v >= 3)[:, None] & self._narrow(ax.abs() + ay.abs(), bx.abs() + by.abs(),
                                                 nx.abs() + ny.abs(), same_turn)

    def _narrow_horizontal(self, rows, n_v):
        """(n, x): a horizontal edge to x would make the edge before it a narrow space, or, at
        the first vertex's x, itself or the closing edge (rule 2d). `n_v`: vertices of `rows`."""
        X = self.v[None]
        dx = X - self.prev_x[rows, None]
        ay = (self.prev_y[rows] - self.back_y[rows])[:, None]
        # at the first vertex's x the closing edge follows (down: a left turn), then the first edge
        close = self.prev_y[rows, None] - self.first_y[rows, None]
        wrap = self._narrow(dx.abs(), ay.abs(), close, ay > 0) | \
            self._narrow(close, dx.abs(), self.first_edge[rows, None], torch.ones_like(X, dtype=torch.bool))
        return self._narrow_after(rows, dx, torch.zeros_like(dx), n_v) | ((X == self.first_x[rows, None]) & wrap)

    def _narrow_vertical(self, rows, n_v):
        """(n, y): a vertical edge to y would make the edge before it a narrow space."""
        dy = self.v[None] - self.prev_y[rows, None]
        return self._narrow_after(rows, torch.zeros_like(dy), dy, n_v)

    def _steer(self, wants_end, remaining, n_v):
        steer = (remaining < 8) | (n_v >= self.steer_vertices)
        return steer if wants_end is None else steer | wants_end

    def _room_types(self, rows: torch.Tensor, remaining: torch.Tensor) -> torch.Tensor:
        """(n, room types): the types a new room in `rows` may have, the room they are closing
        (where `allowed` found it closable) counted: those that fit in what stays free, while
        the context holds a room (type token, 4 vertices, EOS), within the programme, with the
        preferences (lacking required rooms first, not a type just rolled back)."""
        counts = self.counts[rows].clone()
        for i, r in enumerate(rows.tolist()):
            if r in self.close_interior:                 # the room closing now: its count
                counts[i, self.room_type[r]] += 1
        fits = self._fits(rows) & (remaining[rows] >= 10)[:, None]
        fits &= counts < self.prog_max[None]             # a type that is used up is masked
        if self.has_minimum:
            # while a minimum is unmet and its type fits, only the missing types may start
            missing = (counts < self.prog_min[None]) & fits
            fits &= missing | ~missing.any(1, keepdim=True)
        banned = self.banned[rows]
        forced = self.lacking_first[rows]
        if self.required_first or bool(forced.any()):
            # a row that gave rooms back retries a lacking type that got stuck (elsewhere: its start
            # point is forbidden) rather than fill the place it made with another
            first = self._lacking_types(counts) & fits & (~banned | forced[:, None]) & ~self.given_type[rows]
            # the living room may come first too, except in a row that gave rooms back for them
            hub = first.any(1, keepdim=True) & self.hub[None] & ~banned & ~forced[:, None]
            fits = torch.where((forced | self.required_first)[:, None], self._prefer(fits, first | hub), fits)
        # after a rollback, another type than the one that got stuck, where another may start
        return self._prefer(fits, ~banned)

    def between_rooms(self, rows: torch.Tensor, remaining: torch.Tensor) -> torch.Tensor:
        """(n, V) next-token mask of `rows`, which stand between rooms (the room they were
        writing rolled back or given back): a room type that fits, else EOS. The same as
        `allowed` gives them, without working out every other row again."""
        ok = torch.zeros(len(rows), tk.VOCAB_SIZE, dtype=torch.bool, device=self.device)
        fits = self._room_types(rows, remaining)
        ok[:, tk.ROOM_BASE:tk.COORD_BASE] = fits
        ok[:, tk.EOS] = ~fits.any(1) & (self.n_rooms[rows] > 0)
        return ok

    def allowed(self, remaining: torch.Tensor, wants_end: torch.Tensor | None = None):
        """(mask (B, V) of allowed tokens, stuck rows). `remaining`: tokens left before the
        context ends. `wants_end`: rows where the model's top token ends the room; there, a
        horizontal edge to the first vertex's x (which makes the room closable) is preferred."""
        B, dev = self.ar.shape[0], self.device
        ok = torch.zeros(B, tk.VOCAB_SIZE, dtype=torch.bool, device=dev)
        coords = slice(tk.COORD_BASE, tk.VOCAB_SIZE)
        live = ~self.done
        n_v = self.n_coord // 2
        pick_x = live & self.in_room & (self.n_coord % 2 == 0)
        pick_y = live & self.in_room & (self.n_coord % 2 == 1)
        start_x = pick_x & (n_v == 0)
        start_y = pick_y & (n_v == 0)
        horiz_x = pick_x & (n_v > 0) & (n_v % 2 == 1)     # after vertex k (odd): edge k horizontal
        vert_x = pick_x & (n_v > 0) & (n_v % 2 == 0)      # after vertex k (even): edge k vertical
        horiz_y = pick_y & (n_v > 0) & (n_v % 2 == 1)     # y of the vertex after a horizontal edge
        vert_y = pick_y & (n_v > 0) & (n_v % 2 == 0)

        # closing (rule 4) at an even vertex count >= 4 standing at the first vertex's x
        self.closable = torch.zeros(B, dtype=torch.bool, device=dev)
        rect = self._rectangle_rows() if bool(self.rectangle.any()) else torch.zeros_like(live)
        self.close_interior, self._fit_closing = {}, {}
        cand = (vert_x & (n_v >= 4) & (self.prev_x == self.first_x)).nonzero().squeeze(1)
        if cand.numel():
            self.closable[cand] = self._close_check(cand)
        between = live & ~self.in_room                          # after a rollback: ROOM or EOS
        seg_end = between | self.closable
        # ROOM<t> only where a room of type t still fits in what stays free; EOS where none does
        # (the end rule), or where no further room fits in the context
        eos = torch.zeros(B, dtype=torch.bool, device=dev)
        rows = seg_end.nonzero().squeeze(1)
        if rows.numel():
            fits = self._room_types(rows, remaining)
            ok[rows, tk.ROOM_BASE:tk.COORD_BASE] = fits
            eos[rows] = ~fits.any(1)
        eos = eos & seg_end & ((self.n_rooms > 0) | self.closable)
        ok[:, tk.EOS] = eos

        cx = torch.zeros(B, N, dtype=torch.bool, device=dev)
        prev_starts, self._starts = self._starts, {}
        budget = remaining >= 4                                  # a vertex and the close still fit
        if start_x.any():
            r = start_x.nonzero().squeeze(1)
            sp = self.start_points(r, rect[r])
            cx[r] = sp.any(1)
            # kept for the y that follows: nothing the x changes is in them
            self._starts = {row: sp[i] for i, row in enumerate(r.tolist())}
        if horiz_x.any():
            r = (horiz_x & budget).nonzero().squeeze(1)
            raw = self.horizontal_targets(r)
            for i in rect[r].nonzero().squeeze(1).tolist():
                # a rectangle: its width, then back to the start (along cells the rectangle's
                # masks made sure are free; a start beside a sliver has left it already)
                row = int(r[i])
                if n_v[row] == 1:
                    raw[i] &= self._rectangle_mask(row, "width")
                else:
                    raw[i] = self.v == self.first_x[row]
            h = self._prefer(raw, ~self._narrow_horizontal(r, n_v[r]))
            if self.avoid_slivers:
                h = self._prefer(h, ~self._sliver_horizontal(r))
            at_first = self.v[None] == self.first_x[r, None]
            steer = self._steer(wants_end, remaining, n_v)[r]
            prefer = steer[:, None] & (h & at_first).any(1, keepdim=True)
            cx[r] = torch.where(prefer, h & at_first, h)
        vt = torch.zeros(B, N, dtype=torch.bool, device=dev)
        if (vert_x | vert_y).any():
            r = (vert_x | vert_y).nonzero().squeeze(1)
            raw = self.vertical_targets(r)
            for i in rect[r].nonzero().squeeze(1).tolist():   # a rectangle: its height, then closed
                row = int(r[i])
                raw[i] &= self._rectangle_mask(row, "height") if n_v[row] == 2 else False
            vt[r] = self._prefer(raw, ~self._narrow_vertical(r, n_v[r]))
            if self.avoid_slivers:
                vt[r] = self._prefer(vt[r], ~self._sliver_vertical(r))
        if vert_x.any():
            # a vertical edge repeats the previous x; offered only where some y can follow
            cx |= (vert_x & vt.any(1) & budget)[:, None] & (self.v[None] == self.prev_x[:, None])
        cy = torch.zeros(B, N, dtype=torch.bool, device=dev)
        if start_y.any():
            r = start_y.nonzero().squeeze(1)
            cached = [prev_starts.get(row) for row in r.tolist()]
            sp = torch.stack(cached) if all(c is not None for c in cached) else self.start_points(r, rect[r])
            cy[r] = sp[torch.arange(len(r), device=dev), :, self.pending_x[r]]
        if horiz_y.any():
            cy |= horiz_y[:, None] & (self.v[None] == self.prev_y[:, None])
        if vert_y.any():
            cy |= vert_y[:, None] & vt
        ok[:, coords] = cx | cy
        # closing autopilot: a room the model wants to end, that is long, or short of context,
        # closes the moment it can
        close_now = self.closable & (self._steer(wants_end, remaining, n_v) | rect)
        ok[close_now, tk.COORD_BASE:] = False
        stuck = live & ~ok.any(1)
        if wants_end is not None:   # the model ends the room where it cannot close: a dead end
            stuck |= live & wants_end & vert_x & (n_v >= 4) & (self.prev_x == self.first_x) & ~self.closable
        stuck |= live & self.in_room & (n_v >= self.max_vertices) & ~self.closable
        ok[self.done, tk.PAD] = True
        return ok, stuck

    # --- advancing ------------------------------------------------------------------------
    def update(self, tok: torch.Tensor) -> None:
        """Advance every row by its chosen token (PAD on finished rows)."""
        is_coord = tk.is_coord(tok)
        is_room = tk.is_room_type(tok)
        ends_seg = (is_room | (tok == tk.EOS)) & self.in_room
        # close the room: its interior is taken
        for r in ends_seg.nonzero().squeeze(1).tolist():
            self.free[r] &= ~self.close_interior[r]
            self._free_changed(r)
            if r in self._fit_closing:
                self._fit_now[r] = self._fit_closing[r]
            self.counts[r, self.room_type[r]] += 1
            self.banned[r] = False
            self.given_type[r] = False
            self.rectangle[r] = False
            self.history[r].append((self.close_interior[r], int(self.room_type[r]), self.serial))
            self.serial += 1
        self.n_rooms = self.n_rooms + ends_seg.long()
        val = (tok - tk.COORD_BASE).clamp(0, N - 1)
        x_step = is_coord & (self.n_coord % 2 == 0)
        y_step = is_coord & (self.n_coord % 2 == 1)
        self.pending_x = torch.where(x_step, val, self.pending_x)
        n_v = self.n_coord // 2
        first = y_step & (n_v == 0)
        self.first_x = torch.where(first, self.pending_x, self.first_x)
        self.first_y = torch.where(first, val, self.first_y)
        # record the new edge's lattice points and, for vertical edges, its winding
        later = y_step & (n_v > 0)
        rows = later.nonzero().squeeze(1)
        if rows.numel():
            nx, ny = self.pending_x[rows], val[rows]
            ox, oy = self.prev_x[rows], self.prev_y[rows]
            v = self.v
            vertical = nx == ox
            lo_y, hi_y = torch.minimum(oy, ny), torch.maximum(oy, ny)
            lo_x, hi_x = torch.minimum(ox, nx), torch.maximum(ox, nx)
            span_y = _between(lo_y, hi_y + 1, v)
            span_x = _between(lo_x, hi_x + 1, v)
            vrows = vertical.nonzero().squeeze(1)
            hrows = (~vertical).nonzero().squeeze(1)
            if vrows.numel():
                self.visited[rows[vrows], :, nx[vrows]] |= span_y[vrows]
                sign = torch.where(ny[vrows] > oy[vrows], 1, -1).to(torch.int16)
                band = _between(lo_y[vrows], hi_y[vrows], v)[:, :, None] & (v[None, None, :] < nx[vrows, None, None])
                self.winding[rows[vrows]] += band.to(torch.int16) * sign[:, None, None]
            if hrows.numel():
                self.visited[rows[hrows], ny[hrows], :] |= span_x[hrows]
        if first.any():
            fr = first.nonzero().squeeze(1)
            self.visited[fr, val[fr], self.pending_x[fr]] = True
        self.back2_x = torch.where(later, self.back_x, torch.where(first, self.pending_x, self.back2_x))
        self.back2_y = torch.where(later, self.back_y, torch.where(first, val, self.back2_y))
        self.back_x = torch.where(later, self.prev_x, torch.where(first, self.pending_x, self.back_x))
        self.back_y = torch.where(later, self.prev_y, torch.where(first, val, self.back_y))
        self.first_edge = torch.where(later & (n_v == 1), self.pending_x - self.first_x, self.first_edge)
        self.prev_x = torch.where(y_step, self.pending_x, self.prev_x)
        self.prev_y = torch.where(y_step, val, self.prev_y)
        self.n_coord = torch.where(is_coord, self.n_coord + 1, torch.where(is_room, 0, self.n_coord))
        starts = is_room
        if starts.any():
            sr = starts.nonzero().squeeze(1)
            self.visited[sr] = False
            self.winding[sr] = 0
        self.room_type = torch.where(is_room, tok - tk.ROOM_BASE, self.room_type)
        self.in_room = (self.in_room | is_room) & ~(tok == tk.EOS)
        self.done = self.done | (tok == tk.EOS) | (tok == tk.PAD)

    def score(self, r: int) -> tuple[int, int]:
        """Row r's plan as it would end now (the room being written closing, where it can):
        (required groups met, cells covered). Giving rooms back may not leave a plan worse."""
        counts, free = self.counts[r].clone(), self.free[r]
        if self.in_room[r] and r in self.close_interior:
            counts[self.room_type[r]] += 1
            free = free & ~self.close_interior[r]
        return int((~self._lacking_groups(counts)).sum()), int(self.area[r] - free.sum())

    def give_back(self, rows: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """Rows about to end (their next token is EOS) that would lack a required room: drop
        their last rooms -- the room being written counts as one -- as few as free a place where
        each required group they would then lack has a type that fits, at most the rooms the row may still give back; that row then
        writes its lacking rooms first. Returns the rooms each row gave back (0: it ends as it is),
        and the rows whose plan, as it would have ended, is the best they have had (the caller
        keeps it, and ends with it where what follows is worse: `score`)."""
        depth = torch.zeros(len(rows), dtype=torch.long, device=self.device)
        best = torch.zeros(len(rows), dtype=torch.bool, device=self.device)
        for i, r in enumerate(rows.tolist()):
            counts, current = self.counts[r].clone(), int(self.in_room[r])
            if not self._lacking_groups(counts[None] + current * self._one_hot(r))[0].any():
                continue                                 # (EOS would close the room being written)
            free, hist = self.free[r].clone(), self.history[r]
            for d in range(1, int(self.backtrack_left[r]) + 1):
                j = d - current                          # closed rooms dropped
                if j > len(hist):
                    break
                if j >= 1:
                    interior, t, _ = hist[-j]
                    free |= interior
                    counts[t] -= 1
                # not back to where the row went back to before (it would write the same again),
                # and every group it would lack has a type that fits in what is free
                if self._point(r, j) in self.tried[r]:
                    continue
                fits = (self.types_that_fit(free[None]).long() @ self.required.T) > 0      # (1, groups)
                if bool(fits[self._lacking_groups(counts[None])].all()):
                    depth[i] = d
                    break
        for i, (r, d) in enumerate(zip(rows.tolist(), depth.tolist())):
            if d == 0:
                continue
            now = self.score(r)
            if now > self.best_kept[r]:
                self.best_kept[r], best[i] = now, True
            last = int(self.room_type[r]) if self.in_room[r] else self.history[r][-1][1]
            d_closed = d - int(self.in_room[r])
            self.tried[r].add(self._point(r, d_closed))
            if self.in_room[r]:
                self._leave_room(torch.tensor([r], device=self.device))
            self._free_changed(r)
            for _ in range(d_closed):
                interior, t, _ = self.history[r].pop()
                self.free[r] |= interior
                self.counts[r, t] -= 1
                self.n_rooms[r] -= 1
            # the last room given back comes back later, not next (a greedy decoder would write
            # it again, the same), where another lacking type can come first
            self.banned[r] = False
            self.given_type[r] = False
            lacking = self._lacking_types(self.counts[r][None])[0]
            if lacking.sum() > int(lacking[last]):
                self.given_type[r, last] = True
            self.lacking_first[r] = True
            self.rectangle[r] = False
            # a retry for the lacking rooms, where the row had used its up
            self.retries_left[r] = max(int(self.retries_left[r]), RETRIES_ON_GIVE_BACK)
            self.backtrack_left[r] -= d
            self.given_back[r] += d
        return depth, best

    def _one_hot(self, r: int) -> torch.Tensor:
        """(1, types): one room of the type row r is writing."""
        return (torch.arange(len(RoomType), device=self.device) == self.room_type[r]).long()[None]

    def _point(self, r: int, j: int) -> int:
        """Where row r stands with its last j closed rooms dropped: the serial of the last room
        kept (-1: none), which names everything before it too."""
        hist = self.history[r]
        return hist[-j - 1][2] if j < len(hist) else -1

    def _leave_room(self, rows: torch.Tensor) -> None:
        """`rows` drop the room they are writing and stand between rooms."""
        self.visited[rows] = False
        self.winding[rows] = 0
        self.in_room[rows] = False
        self.n_coord[rows] = 0
        self.closable[rows] = False
        for r in rows.tolist():
            self.close_interior.pop(r, None)
            self._starts.pop(r, None)

    def rollback(self, rows: torch.Tensor) -> torch.Tensor:
        """Drop the room being written in `rows` (back to the end of the previous room) and
        forbid its start point on the retry. Returns, per row, whether retries are left (or, for
        a row that can give no rooms back and still lacks a required room, one last try)."""
        if rows.numel() == 0:
            return torch.zeros(0, dtype=torch.bool, device=self.device)
        started = rows[self.n_coord[rows] >= 2]
        for d in range(-2, 3):      # the start and its near neighbours: a retry one unit off fails alike
            self.forbidden[started, (self.first_y[started] + d).clamp(0, N - 1), self.first_x[started]] = True
            self.forbidden[started, self.first_y[started], (self.first_x[started] + d).clamp(0, N - 1)] = True
        lacking_room = self._writing_lacking(rows)
        was_rectangle = self.rectangle[rows] & lacking_room
        self._leave_room(rows)
        self.rolled_back[rows] += 1
        # a lacking room stuck after rooms were given back for it: its retry is a rectangle
        self.rectangle[rows] |= self.lacking_first[rows] & lacking_room
        self.banned[rows, self.room_type[rows]] = True
        self.retries_left[rows] -= 1
        left = self.retries_left[rows] >= 0
        # a row out of retries that can give no rooms back (best of N's draws) and still lacks a
        # required room of a type that fits: one last try, that room as a rectangle (it comes
        # first: `lacking_first`), unless the room that got stuck was such a try
        last = ~left & ~was_rectangle & (self.backtrack_left[rows] == 0) & self.last_try
        if bool(last.any()):
            lacking = self._lacking_types(self.counts[rows]) & self._fits(rows, closing=False)
            last &= lacking.any(1)
            self.rectangle[rows[last]] = self.lacking_first[rows[last]] = True
            self.retries_left[rows[last]] = 0
            left |= last
        return left


# --- learning the sizes from a training split ------------------------------------------------

def room_cells(polygon: Sequence[tuple[int, int]]) -> np.ndarray:
    """Cells of one room, cropped to its bounding box (y, x)."""
    from matplotlib.path import Path as MplPath
    pts = np.asarray(polygon, float)
    x0, y0 = pts.min(0).astype(int)
    x1, y1 = pts.max(0).astype(int)
    yy, xx = np.mgrid[y0:y1, x0:x1]
    inside = MplPath(pts).contains_points(np.stack([xx.ravel() + 0.5, yy.ravel() + 0.5], 1))
    return inside.reshape(y1 - y0, x1 - x0)


def learn_room_sizes(plans, percentile: float = 1.0, progress: bool = True) -> RoomSizes:
    """Per room type, the `percentile` of room area (cells) and of width (`largest_square`)."""
    from tqdm.auto import tqdm
    areas: dict[int, list[int]] = {int(t): [] for t in RoomType}
    widths: dict[int, list[int]] = {int(t): [] for t in RoomType}
    for p in tqdm(plans, desc="room sizes", disable=not progress):
        for r in p.rooms:
            cells = room_cells(r.polygon)
            areas[int(r.type)].append(int(cells.sum()))
            widths[int(r.type)].append(largest_square(cells))
    pick = lambda v, default: int(np.floor(np.percentile(v, percentile))) if v else default
    all_a = [a for v in areas.values() for a in v]
    all_w = [w for v in widths.values() for w in v]
    return RoomSizes([pick(areas[int(t)], pick(all_a, 16)) for t in RoomType],
                     [max(1, pick(widths[int(t)], pick(all_w, 3))) for t in RoomType],
                     f"percentile {percentile:g} of {len(plans)} training plans (seeded sample)")
