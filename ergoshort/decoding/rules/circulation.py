"""Circulation (living rooms, dining rooms, entrances) as the front door and access rules see it
on the grid: shared walls between rooms, the circulation type a room may be instead, and where
a circulation room may still come (`Openings`).
"""
from __future__ import annotations

import math
import weakref

import numpy as np
import torch

from ...knowledge.livability import DOOR_M
from ...core.plan import METRES_PER_UNIT, RoomType
from ..grid import holds_square, holds_squares, regions
from ..state import DecodeState
from .plausible import below_counts

# the shared wall (unit cell edges) a door needs: what `livability.access_graph` counts as joined
DOOR_CELLS = math.ceil(DOOR_M / METRES_PER_UNIT - 1e-6)
# the circulation type a room is written again as: the first of these that fits
ORDER = (RoomType.LIVING, RoomType.DINING, RoomType.ENTRANCE)
# boxes of closed rooms' interiors, computed once a room: its tensor is never written after it
# closes, and the weak reference tells a reused id from the room it was computed for
_BOXES: dict[int, tuple] = {}


def _cells_box(a: np.ndarray) -> tuple[int, int, int, int]:
    """y0, y1, x0, x1 of the true cells of `a` (some)."""
    rows, cols = a.any(1), a.any(0)
    return (int(rows.argmax()), len(rows) - int(rows[::-1].argmax()), int(cols.argmax()),
            len(cols) - int(cols[::-1].argmax()))


def box(cells: torch.Tensor) -> tuple[int, int, int, int]:
    """y0, y1, x0, x1 of a room's cells (a closed room's, cached)."""
    hit = _BOXES.get(id(cells))
    if hit is not None and hit[0]() is cells:
        return hit[1]
    found = _cells_box(cells.cpu().numpy())
    if len(_BOXES) > 50_000:
        _BOXES.clear()
    _BOXES[id(cells)] = (weakref.ref(cells), found)
    return found


def near(a: tuple, b: tuple) -> bool:
    """Two boxes overlap or touch."""
    return a[0] <= b[1] and b[0] <= a[1] and a[2] <= b[3] and b[2] <= a[3]


def wall(cells: torch.Tensor, b: torch.Tensor) -> int:
    """Unit edges between the cells of `cells` (a room) and those of `b`: their shared wall."""
    y0, y1, x0, x1 = box(cells)
    n = cells.shape[0]
    win = (slice(max(y0 - 1, 0), min(y1 + 1, n)), slice(max(x0 - 1, 0), min(x1 + 1, n)))
    a, o = cells[win].cpu().numpy(), b[win].cpu().numpy()
    return int(np.count_nonzero(a[:, :-1] & o[:, 1:]) + np.count_nonzero(a[:, 1:] & o[:, :-1])
               + np.count_nonzero(a[:-1] & o[1:]) + np.count_nonzero(a[1:] & o[:-1]))


def window(cells: torch.Tensor) -> tuple[slice, slice]:
    """The box of a room's cells grown by one cell: where its walls are."""
    y0, y1, x0, x1 = box(cells)
    n = cells.shape[0]
    return slice(max(y0 - 1, 0), min(y1 + 1, n)), slice(max(x0 - 1, 0), min(x1 + 1, n))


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


class Openings:
    """Where a circulation room may still come in row r with free cells `free` and room counts
    `counts` (T,): the free regions that hold the smallest circulation type the plan may still
    have (its count limits), worked out when first asked."""

    def __init__(self, state: DecodeState, r: int, free: torch.Tensor, counts: torch.Tensor):
        self.tables, self.free = state.tables, free
        may = state.tables.circulation & below_counts(state, r, counts)
        self.types = may.nonzero().squeeze(1).tolist()
        self._labels, self._held = None, {}

    @classmethod
    def after(cls, state: DecodeState, r: int, interior: torch.Tensor, t: int) -> "Openings":
        """Row r's openings once its closing room (of `interior`, type t) is taken."""
        counts = state.counts[r].clone()
        counts[t] += 1
        return cls(state, r, state.free[r] & ~interior, counts)

    @classmethod
    def now(cls, state: DecodeState, r: int) -> "Openings":
        return cls(state, r, state.free[r], state.counts[r])

    def labels(self) -> np.ndarray:
        """The free regions' labels (y, x), worked out on the free cells' box alone."""
        if self._labels is None:
            free = self.free.cpu().numpy()
            self._labels, self._win = np.zeros(free.shape, np.int32), (slice(0, 0), slice(0, 0))
            if free.any():
                y0, y1, x0, x1 = _cells_box(free)
                self._win = (slice(y0, y1), slice(x0, x1))
                self._labels[self._win] = regions(free[self._win])[0]
        return self._labels

    def beside(self, cells: torch.Tensor) -> bool:
        """A circulation room may still come beside the room of `cells`: a free region it
        borders with a door's width of wall holds one of the types the plan may still have."""
        if not self.types or wall(cells, self.free) < DOOR_CELLS:
            return False
        win = window(cells)
        a = cells[win].cpu().numpy()
        ring = np.zeros_like(a)
        ring[1:] |= a[:-1]
        ring[:-1] |= a[1:]
        ring[:, 1:] |= a[:, :-1]
        ring[:, :-1] |= a[:, 1:]
        found = np.bincount(self.labels()[win][ring & ~a].ravel())
        return any(self._holds(int(k)) for k in np.nonzero(found >= DOOR_CELLS)[0] if k)

    def over(self, cells: torch.Tensor) -> bool:
        """A circulation room may still come over some of `cells` (free ones)."""
        if not self.types:
            return False
        hit = np.unique(self.labels()[(cells & self.free).cpu().numpy()])
        return any(self._holds(int(k)) for k in hit if k)

    def _holds(self, label: int) -> bool:
        if label not in self._held:
            region = self.labels()[self._win] == label
            area, t, cells = int(region.sum()), self.tables, torch.from_numpy(region)[None]
            self._held[label] = any(area >= int(t.min_area[c]) and bool(holds_square(cells, int(t.min_width[c]))[0])
                                    for c in self.types)
        return self._held[label]
