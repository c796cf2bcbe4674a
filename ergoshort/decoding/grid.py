"""Free space on the 256 grid, batched: squares, rectangles and runs of cells, as pure functions
of boolean cell masks (n, y, x). Cell (x, y) is the unit square [x, x+1] x [y, y+1]. The decoder's
rules ask these questions; nothing here knows about rooms being written.
"""
from __future__ import annotations

import functools
from typing import Sequence

import numpy as np
import torch
import torch.nn.functional as F

from ..core.plan import GRID

N = GRID


def any_cell(masks: torch.Tensor, dim=None) -> torch.Tensor:
    """`masks.any(dim)` of boolean cell masks (dim None: of all cells), as the largest of their
    bytes: on the CPU, torch's boolean `any` runs many times slower than a byte maximum.

    >>> m = torch.zeros(2, 3, 4, dtype=torch.bool); m[1, 2, 0] = True
    >>> any_cell(m).item(), any_cell(m, (1, 2)).tolist(), any_cell(m[1], 0).tolist()
    (True, [False, True], [True, False, False, False])
    """
    if masks.numel() == 0:
        return masks.any() if dim is None else masks.any(dim)
    b = masks.view(torch.uint8)
    return (b.max() if dim is None else b.amax(dim)).bool()


def both(a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
    """`a & b` of boolean masks, where one broadcasts, worked on their bytes: torch's boolean
    `&` is several times slower than the bytes' where an operand broadcasts along the last axis,
    and far slower across axes ((n, y, 1) with (1, 1, x)).

    >>> both(torch.tensor([[True], [False]]), torch.tensor([[True, False]])).tolist()
    [[True, False], [False, False]]
    """
    return (a.view(torch.uint8) & b.view(torch.uint8)).view(torch.bool)


def either(a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
    """`a | b` of boolean masks, where one broadcasts, on their bytes (see `both`)."""
    return (a.view(torch.uint8) | b.view(torch.uint8)).view(torch.bool)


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
    if not any_cell(t):
        return 0
    ys, xs = any_cell(t[0], 1).nonzero(), any_cell(t[0], 0).nonzero()
    lo, hi = 1, min(int(ys.max() - ys.min()) + 1, int(xs.max() - xs.min()) + 1)
    while lo < hi:                              # holding a w-square is monotone in w: binary search
        mid = (lo + hi + 1) // 2
        if bool(holds_square(t, mid)[0]):
            lo = mid
        else:
            hi = mid - 1
    return lo


def bounds(masks: torch.Tensor) -> tuple[slice, slice]:
    """(rows, columns): the smallest window (y, x) holding every True cell of every mask (n, y, x);
    a question about free cells has the same answer on that window, at a fraction of the cost.

    >>> m = torch.zeros(2, 8, 8, dtype=torch.bool); m[0, 2, 3] = m[1, 5, 1] = True
    >>> bounds(m)
    (slice(2, 6, None), slice(1, 4, None))
    >>> bounds(torch.zeros(1, 4, 4, dtype=torch.bool))
    (slice(0, 1, None), slice(0, 1, None))
    """
    union = any_cell(masks, 0)                          # one pass over the masks, then (y, x) only
    rows, cols = any_cell(union, 1).nonzero().squeeze(1), any_cell(union, 0).nonzero().squeeze(1)
    if rows.numel() == 0:
        return slice(0, 1), slice(0, 1)
    return slice(int(rows[0]), int(rows[-1]) + 1), slice(int(cols[0]), int(cols[-1]) + 1)


def regions(mask: np.ndarray) -> tuple[np.ndarray, int]:
    """The 4-connected regions of a 2-D mask: (labels, how many), as `scipy.ndimage.label`
    gives them, with its structuring element made once rather than at every call.

    >>> m = np.zeros((3, 3), bool); m[0, 0] = m[2, 2] = m[1, 2] = True
    >>> regions(m)[1]
    2
    """
    from scipy import ndimage
    return ndimage.label(mask, _cross())


@functools.lru_cache(maxsize=1)
def _cross() -> np.ndarray:
    from scipy import ndimage
    return ndimage.generate_binary_structure(2, 1)


def largest_region(free: np.ndarray) -> np.ndarray:
    """The largest 4-connected region of `free` cells (the slivers elsewhere stay free).

    >>> f = np.zeros((4, 4), bool); f[0, 0] = True; f[2:, 1:] = True
    >>> int(largest_region(f).sum())
    6
    """
    labels, n = regions(free)
    if n <= 1:
        return free
    return labels == 1 + int(np.argmax(np.bincount(labels.ravel())[1:]))


def large_regions(free: torch.Tensor, smallest: int) -> list[list[tuple[np.ndarray | None, int]]]:
    """Per mask (n, y, x): its connected regions of at least `smallest` cells, as (cells, area);
    a mask that is one region gives (None, its area): the mask itself answers for it.

    >>> m = torch.zeros(2, 4, 6, dtype=torch.bool); m[0, :, :2] = m[0, :, 4:] = True; m[1, 0, 0] = True
    >>> [[(c is None, a) for c, a in r] for r in large_regions(m, 2)]
    [[(False, 8), (False, 8)], [(True, 1)]]
    """
    out = []
    for m in free.cpu().numpy():
        labels, n = regions(m)
        if n <= 1:
            out.append([(None, int(m.sum()))] if n else [])
            continue
        area = np.bincount(labels.ravel())[1:]
        out.append([(labels == 1 + k, int(area[k])) for k in np.flatnonzero(area >= smallest)])
    return out


def windowed(masks: torch.Tensor) -> torch.Tensor:
    """The masks cut to `bounds`."""
    ys, xs = bounds(masks)
    return masks[:, ys, xs]


def per_width(fn, masks: torch.Tensor, widths: torch.Tensor) -> torch.Tensor:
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
    return per_width(holds_square, masks, widths)


def grown(e: torch.Tensor, t: int) -> torch.Tensor:
    """(n, y - t, x - t): e[y, x] & e[y, x + t] & e[y + t, x] & e[y + t, x + t]: where e marks
    the lower-left cells of free s-squares, the lower-left cells of free (s + t)-squares
    (t <= s), by two ANDs of overlapping views. The cells dropped at the top and right could
    not be corners (their squares leave the grid), so the result is not padded back.

    >>> grown(torch.ones(1, 3, 3, dtype=torch.bool), 1)[0].int().tolist()
    [[1, 1], [1, 1]]
    >>> grown(torch.ones(1, 2, 2, dtype=torch.bool), 3).any().item()       # moved off the grid
    False
    """
    H, W = e.shape[1], e.shape[2]
    if t >= H or t >= W:
        return e.new_zeros(e.shape[0], 0, 0)
    pair = e[:, :, :W - t] & e[:, :, t:]
    return pair[:, :H - t] & pair[:, t:]


def square_corners(free: torch.Tensor, w: int) -> torch.Tensor:
    """(n, y, x): the w x w square of cells with lower-left cell (x, y) is all free. Grown by
    steps: four s-squares at offsets 0 and t (t <= s) cover an (s + t)-square, so log2(w) rounds
    of `grown`.

    >>> f = torch.zeros(1, 8, 8, dtype=torch.bool); f[0, 1:6, 2:7] = True     # a 5 x 5 block
    >>> square_corners(f, 5)[0].nonzero().tolist(), bool(square_corners(f, 6).any())
    ([[1, 2]], False)
    """
    e = _corners(free, w)
    if e is free:
        return free.clone()
    out = torch.zeros_like(free)
    out[:, :e.shape[1], :e.shape[2]] = e
    return out


def _corners(free: torch.Tensor, w: int) -> torch.Tensor:
    """`square_corners` without the cells that cannot be corners (top and right), unpadded."""
    e, size = free, 1
    while size < w:
        t = min(size, w - size)
        e = grown(e, t)
        size += t
    return e


def holds_square(free: torch.Tensor, w: int) -> torch.Tensor:
    """(n,) bool: some w x w square of cells is all free."""
    return any_cell(_corners(windowed(free), w), (1, 2))


def free_above(free: torch.Tensor) -> torch.Tensor:
    """(n, y, x): how many cells from cell (x, y) upwards (y, y + 1, ...) are free in a row.

    >>> f = torch.zeros(1, 4, 1, dtype=torch.bool); f[0, [0, 1, 3], 0] = True
    >>> free_above(f)[0, :, 0].tolist()
    [2, 1, 0, 1]
    """
    H = free.shape[1]
    y = torch.arange(H, dtype=torch.int16, device=free.device)      # heights <= 256: int16 is exact
    # the scan runs along the last, contiguous axis, from the top down: each column's y reversed
    top_down = free.transpose(1, 2).flip(2)
    taken = torch.where(top_down, H, y.flip(0))                       # a Python scalar keeps int16
    above = taken.contiguous().cummin(2).values.flip(2).transpose(1, 2)   # the first taken cell from y up
    return (above - y[None, :, None]).contiguous()


def short_runs_before(free: torch.Tensor, gap: int, dim: int) -> torch.Tensor:
    """(n, y, x): the cells just before lattice point p along `dim` (2: left of it on its row,
    1: below it in its column) are a run of 1 to gap - 1 free cells, ended by a taken cell or
    the grid's edge. Boolean shifts only: no run lengths are counted.

    >>> f = torch.tensor([[[1, 1, 0, 1, 1, 1, 1]]], dtype=torch.bool)
    >>> short_runs_before(f, 3, 2)[0, 0].int().tolist()
    [0, 1, 1, 0, 1, 1, 0]
    """
    n = free.shape[dim]
    edge = torch.ones_like(free.narrow(dim, 0, 1))
    taken = torch.cat([edge, ~free.narrow(dim, 0, n - 1)], dim)     # at p: cell p - 1 is taken
    near, k = taken, 1                                                # near: taken within k cells before p
    while k < gap and k < n:
        s = min(k, gap - k)
        grown_ = near.clone()
        grown_.narrow(dim, s, n - s).logical_or_(near.narrow(dim, 0, n - s))
        grown_.narrow(dim, 0, s).fill_(True)
        near, k = grown_, k + s
    return ~taken & (near | (k < gap))            # k >= n: every point has the edge within reach


def rectangle_widths(up: torch.Tensor, width: int, area: int) -> torch.Tensor:
    """(n, w): for the cells along a line from a lower-left corner (`up`: `free_above` of that
    row from the corner's x on), whether a free rectangle w + 1 cells wide fits there that is at
    least `width` wide and high and of at least `area` cells (its height then is free to go up
    to the lowest of `up` under it)."""
    reach = up.cummin(1).values                                       # the tallest rectangle, per width
    w = torch.arange(1, up.shape[1] + 1, device=up.device)[None]
    need = torch.maximum(torch.full_like(w, width), -(-area // w))
    return (w >= width) & (reach >= need)


def reach_by_width(up: torch.Tensor, widest: int):
    """(w, reach) for w = 1 .. widest: reach (n, y, x) is the height of the tallest free
    rectangle w cells wide with lower-left cell (x, y) (`up`: `free_above` of the free cells).
    One tensor, updated in place from width to width: use each before taking the next."""
    reach, W = up.clone(), up.shape[2]
    for w in range(1, widest + 1):
        if w > 1:
            k = max(W - w + 1, 0)
            torch.minimum(reach[:, :, :k], up[:, :, w - 1:w - 1 + k], out=reach[:, :, :k])
            reach[:, :, k:] = 0
        yield w, reach


def holds_rectangles(free: torch.Tensor, widths: Sequence[int], areas: Sequence[int]) -> torch.Tensor:
    """(n, k): free cells (n, y, x) hold a free rectangle at least widths[j] wide and high and of
    at least areas[j] cells (the rectangle test of `rectangle_corners`, for k sizes at once: a
    size fits where, for some width w, the tallest free rectangle w wide is tall enough). Widths
    are tried narrowest first, until every size is found or no rectangle is that wide."""
    spans = [(w, max(w, -(-a // w)), a) for w, a in zip(widths, areas)]
    up = free_above(windowed(free))
    found = torch.zeros(free.shape[0], len(spans), dtype=torch.bool, device=free.device)
    narrowest = min(lo for lo, _, _ in spans)
    for w, reach in reach_by_width(up, min(max(hi for _, hi, _ in spans), up.shape[2])):
        if w < narrowest:
            continue
        tallest = reach.flatten(1).amax(1)              # (n,) the tallest rectangle w wide
        if not bool(tallest.any()):
            break                                       # no rectangle this wide, so none wider
        for j, (lo, hi, area) in enumerate(spans):
            if lo <= w <= hi:
                found[:, j] |= tallest >= max(lo, -(-area // w))
        if bool(found.all()):
            break
    return found


def rectangle_corners(up: torch.Tensor, width: int, area: int) -> torch.Tensor:
    """(n, y, x): a free rectangle of cells with lower-left cell (x, y), at least `width` wide and
    high and of at least `area` cells, fits (`up`: `free_above` of the free cells). Wider than
    area / width need not be tried: such a rectangle holds one that is exactly that wide."""
    ok = torch.zeros_like(up, dtype=torch.bool)
    for w, reach in reach_by_width(up, max(width, -(-area // width))):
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
    pts = np.asarray(boundary, float)
    # only the cells of the polygon's bounding box can be inside it
    x0, y0 = np.clip(np.floor(pts.min(0)).astype(int), 0, N)
    x1, y1 = np.clip(np.ceil(pts.max(0)).astype(int), 0, N)
    yy, xx = np.mgrid[y0:y1, x0:x1]
    out = np.zeros((N, N), bool)
    out[y0:y1, x0:x1] = MplPath(pts).contains_points(
        np.stack([xx.ravel() + 0.5, yy.ravel() + 0.5], 1)).reshape(yy.shape)
    return out


def between(lo: torch.Tensor, hi: torch.Tensor, v: torch.Tensor) -> torch.Tensor:
    """(B, N): lo[b] <= v < hi[b]."""
    return (v[None] >= lo[:, None]) & (v[None] < hi[:, None])


def same_count(prefix: torch.Tensor, at: torch.Tensor) -> torch.Tensor:
    """(B, N): no bad entry lies between each v and the row's own index at[b] (in [at, v) for
    v >= at, in [v, at) below it), from an exclusive prefix count (B, N + 1) (`prefix_count`):
    the two prefix counts agree. One column per row is gathered; the rest are slices.

    >>> pc = prefix_count(torch.tensor([[0, 1, 0, 0, 1]], dtype=torch.bool))
    >>> same_count(pc, torch.tensor([3])).int().tolist()
    [[0, 0, 1, 1, 1]]
    """
    return prefix[:, :-1] == prefix.gather(1, at[:, None])


def shifted_same(prefix: torch.Tensor, k: int) -> torch.Tensor:
    """(B, N): no bad entry in [v, v + k) (k > 0) or in [v + k, v) (k < 0), clipped to the grid,
    from an exclusive prefix count (B, N + 1).

    >>> pc = prefix_count(torch.tensor([[0, 1, 0, 0, 1]], dtype=torch.bool))
    >>> shifted_same(pc, 2).int().tolist(), shifted_same(pc, -2).int().tolist()
    ([[0, 0, 1, 0, 0]], [[1, 1, 0, 0, 1]])
    """
    n = prefix.shape[1] - 1
    idx = (torch.arange(n, device=prefix.device) + k).clamp(0, n)
    return prefix[:, :-1] == prefix[:, idx]


def prefix_count(bad: torch.Tensor) -> torch.Tensor:
    return F.pad(bad.long().cumsum(1), (1, 0))


def door_cells(door, inside: np.ndarray, depth: int) -> np.ndarray:
    """(y, x) cells of `inside` within `depth` cells of the front door `door` ((x1, y1),
    (x2, y2), on the boundary), across its width: the place just inside the door. A door off
    the grid's axes, or `depth` 0, has none.

    >>> inside = boundary_cells([(0, 0), (10, 0), (10, 10), (0, 10)])
    >>> cells = door_cells(((2, 0), (5, 0)), inside, 2)
    >>> int(cells.sum()), bool(cells[1, 4]), bool(cells[2, 4])
    (6, True, False)
    """
    out = np.zeros((N, N), bool)
    if door is None or depth <= 0:
        return out
    (x1, y1), (x2, y2) = door
    if y1 == y2:
        a, b = sorted((x1, x2))
        out[max(y1 - depth, 0):y1 + depth, a:b] = True
    elif x1 == x2:
        a, b = sorted((y1, y2))
        out[a:b, max(x1 - depth, 0):x1 + depth] = True
    return out & inside
