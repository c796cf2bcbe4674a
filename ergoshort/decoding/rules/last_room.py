"""The last region becomes the last room. A plan about to end (EOS, or out of retries) whose
largest free region has no holes and can be taken by a room of a plausible type writes that region
as its last room, token by token, before it ends: the leftover the model could not write (most often
the living room, the irregular region between the rooms around it) is not left uncovered.

The type: of the types the plan lacks (an always-there room: the living room, a bathroom; a
required one), the one whose typical area is nearest the region's; else the model's most likely
type; always one that fits the region (its minimum area and width, its count limit, the
programme's maximum, on the outline where it must be).

Carving: where the plan would still lack another of those rooms after that one, the region first
gives it a rectangle of its typical area in one of its corners (its own room), so long as what is
left stays one region that holds the rooms still to come; the next end writes the rest. A region
one room cannot take alone is not forced on one whose close would lose the place of another.
"""
from __future__ import annotations

import math

import numpy as np
import torch

from ...core import tokens as tk
from ...evaluation.metrics import narrow_spaces
from ..grid import holds_rectangles, largest_region, largest_square
from ..state import CLOSE_LAST, DecodeState, always_groups
from . import access, front_door
from .capacity import lacking_types, types_that_fit
from .plausible import below_counts, borders
from .preferences import prefer


def region_outline(free: np.ndarray) -> list[tuple[int, int]] | None:
    """The vertices of the one region of `free` cells (y, x), counter-clockwise from its lowest
    leftmost vertex (so the first edge runs along x and the last comes down to it, as the
    grammar writes a room), or None where the cells are not one region without holes.

    >>> f = np.zeros((6, 6), bool); f[1:3, 1:5] = True; f[3:5, 1:3] = True     # an L
    >>> region_outline(f)
    [(1, 1), (5, 1), (5, 3), (3, 3), (3, 5), (1, 5)]
    >>> f[4, 4] = True; region_outline(f) is None                                 # two regions
    True
    """
    import shapely
    if not free.any():
        return None
    # one box per run of cells along a row: far fewer boxes to unite than cells
    pad = np.pad(free, ((0, 0), (1, 1))).astype(np.int8)
    ry, rx0 = np.nonzero(np.diff(pad, axis=1) == 1)
    _, rx1 = np.nonzero(np.diff(pad, axis=1) == -1)
    shape = shapely.union_all(shapely.box(rx0, ry, rx1, ry + 1))
    if shape.geom_type != "Polygon" or len(shape.interiors) or not shape.is_valid:
        return None
    ring = shapely.orient_polygons(shapely.simplify(shape, 0), exterior_cw=False).exterior
    pts = [(int(round(x)), int(round(y))) for x, y in ring.coords[:-1]]
    if len(set(pts)) != len(pts):
        return None                 # cells that meet at a corner only: not a simple outline
    k = min(range(len(pts)), key=lambda i: pts[i])
    pts = pts[k:] + pts[:k]
    return pts if pts[1][1] == pts[0][1] and pts[-1][0] == pts[0][0] else None


def needed_types(tables, counts: torch.Tensor) -> torch.Tensor:
    """(T,) the types a plan with room counts `counts` (T,) lacks: always-there ones it has none
    of, and those of the required groups it lacks."""
    return (tables.always & (counts == 0)) | lacking_types(counts[None], tables)[0]


def lacking_after(tables, counts: torch.Tensor, kind: int) -> list[torch.Tensor]:
    """The groups (each a (T,) mask) a plan with `counts` would still lack after a room of type
    `kind`: its always-there types one by one, then its required groups, each once."""
    counts = counts.clone()
    counts[kind] += 1
    groups = list(always_groups(tables.always & (counts == 0)).bool())
    for g in tables.required[(counts @ tables.required.T) < 1].bool():
        if not any(bool((g == h).all()) for h in groups):
            groups.append(g)
    return groups


def region_types(state: DecodeState, r: int, region: torch.Tensor, counts: torch.Tensor) -> torch.Tensor:
    """(T,) the types a last room over `region` (y, x) may be in row r with `counts` (T,)."""
    t = state.tables
    area = int(region.sum())
    ok = (area >= t.min_area) & below_counts(state, r, counts)
    if not ok.any():
        return ok
    ok &= largest_square(region) >= t.min_width
    ok = prefer(ok[None], (area <= t.max_area)[None])[0]      # a large region is a large room's
    if t.outside.any() and not bool(borders(region[None], state.outside[r][None])[0]):
        ok &= ~t.outside
    if t.config.access:
        ok = prefer(ok[None], access.region_types(state, r, region)[None])[0]
    ok = prefer(ok[None], front_door.region_types(state, r, region)[None])[0]
    return ok


def last_type(tables, ok: torch.Tensor, needed: torch.Tensor, area: int, counts: torch.Tensor,
              logits: torch.Tensor) -> int:
    """The type of a last room of `area` cells among `ok` (T,): a `needed` one, the one whose
    typical area is nearest; else a usual one the plan lacks; else the model's most likely."""
    score = logits[tk.ROOM_BASE:tk.COORD_BASE].float().clone()
    near = (torch.log(tables.typical_area.float()) - math.log(area)).abs()
    score += 1e4 * needed - 1e2 * near * needed + 1e2 * ((tables.usual & (counts == 0)) & ~needed)
    return int(score.masked_fill(~ok, float("-inf")).argmax())


def last_room_tokens(state: DecodeState, r: int, free: torch.Tensor, logits: torch.Tensor,
                     counts: torch.Tensor, remaining: int, clean: bool = False) -> list[int] | None:
    """Row r's last room over its `free` cells (y, x), as tokens (its type, its vertices,
    `CLOSE_LAST`: then the plan ends, or writes its next region), or a room carved from it first
    (`carved_room`), with the room counts `counts` (T,) it has and `logits` (V,) the model's scores
    now; None where no type takes the region, the context cannot hold it, it has a narrow space and
    the room would be none the plan lacks (`clean`: whatever it lacks), or its close would take the
    place of a room still lacking."""
    t = state.tables
    cells = largest_region(free.cpu().numpy())
    region = torch.from_numpy(cells).to(free.device)
    ok = region_types(state, r, region, counts)
    if not ok.any():
        return None
    outline = region_outline(cells)
    if outline is None or len(outline) > t.config.max_vertices or 2 * len(outline) + 2 > remaining:
        return None
    needed = needed_types(t, counts)
    kind = last_type(t, ok, needed, int(region.sum()), counts, logits)
    still = lacking_after(t, counts, kind)
    if still:
        carved = carved_room(state, r, cells, kind, still, counts, logits, remaining - 2 * len(outline) - 6)
        if carved:
            return carved
        if place_lost(t, free, region, still):
            return None
    if narrow_spaces(outline) and (clean or not bool(needed[kind])):
        return None                 # a narrow space is taken only for a room the plan needs
    return [tk.ROOM_BASE + kind] + [tk.COORD_BASE + c for v in outline for c in v] + [CLOSE_LAST]


def place_lost(tables, free: torch.Tensor, region: torch.Tensor, groups: list[torch.Tensor]) -> bool:
    """A kept group (`keep_always`, `reserve`: the closing rule keeps a place for it) of `groups`
    fits in `free` (y, x) but not once `region` is taken: the close would be refused."""
    kept = [g for g in groups if any(bool((g & h.bool()).any()) for h in tables.groups)]
    if not kept:
        return False
    before, after = types_that_fit(torch.stack([free, free & ~region]), tables)
    return any(bool((g & before).any()) and not bool((g & after).any()) for g in kept)


def carved_room(state: DecodeState, r: int, cells: np.ndarray, kind: int, groups: list[torch.Tensor],
                counts: torch.Tensor, logits: torch.Tensor, budget: int) -> list[int] | None:
    """A rectangle room for the first of `groups` in a corner of the region `cells` (y, x) whose
    last room is to be of type `kind`, as tokens, or None: where no type of the group may come,
    the context cannot hold it, or no corner leaves the rest one region that holds `kind` and the
    other groups. The largest of its typical, middle and smallest areas that does, square or 4:3."""
    t = state.tables
    may = groups[0] & below_counts(state, r, counts)
    if budget < 10 or not may.any():
        return None
    score = logits[tk.ROOM_BASE:tk.COORD_BASE].float() + 1e2 * (t.usual & (counts == 0))
    c = int(score.masked_fill(~may, float("-inf")).argmax())
    width, lo, typical = int(t.min_width[c]), int(t.min_area[c]), int(t.typical_area[c])
    outside = state.outside[r].cpu() if bool(t.outside[c]) else None
    for area in (typical, (lo + typical) // 2, lo):
        side = max(width, math.ceil(area ** 0.5))
        long = max(width, math.ceil(area / max(width, round(side * 0.87))))
        dims = {(side, side), (long, max(width, math.ceil(area / long))), (max(width, math.ceil(area / long)), long)}
        rect = best_corner(t, cells, dims, kind, groups[1:], outside)
        if rect is not None:
            x0, y0, x1, y1 = rect
            return [tk.ROOM_BASE + c] + [tk.COORD_BASE + v for v in (x0, y0, x1, y0, x1, y1, x0, y1)] + [CLOSE_LAST]
    return None


def best_corner(tables, cells: np.ndarray, dims, kind: int, groups: list[torch.Tensor],
                outside: torch.Tensor | None) -> tuple[int, int, int, int] | None:
    """Of the rectangles of `dims` (w, h) at a vertex of the region `cells` and inside it (on the
    outline where `outside` is given), the one whose rest is one region without holes that holds
    `kind` and a type of each of `groups`, with no narrow space and then the fewest vertices:
    (x0, y0, x1, y1), or None."""
    best, best_key = None, None
    for x0, y0, x1, y1 in corner_rectangles(cells, dims):
        rest = cells.copy()
        rest[y0:y1, x0:x1] = False
        if outside is not None and not bool(borders(torch.from_numpy(cells & ~rest)[None], outside[None])[0]):
            continue
        outline = region_outline(rest)
        if outline is None or len(outline) > tables.config.max_vertices:
            continue
        key = (bool(narrow_spaces(outline)), len(outline))
        if best_key is not None and key >= best_key:
            continue
        free = torch.from_numpy(rest)[None]
        fit = types_that_fit(free, tables)[0]
        held = torch.zeros_like(fit)
        if groups:                  # a free rectangle for the rooms still to be carved
            types = torch.stack(groups).any(0).nonzero().squeeze(1)
            held[types] = holds_rectangles(free, tables.min_width[types].tolist(), tables.min_area[types].tolist())[0]
        if fit[kind] and all(bool((g & fit & held).any()) for g in groups):
            best, best_key = (x0, y0, x1, y1), key
    return best


def corner_rectangles(cells: np.ndarray, dims):
    """(x0, y0, x1, y1) of each w x h rectangle of `dims` with a corner at a vertex of the region
    `cells` (y, x) and every cell inside it.

    >>> c = np.zeros((8, 8), bool); c[1:7, 1:5] = True
    >>> sorted(corner_rectangles(c, {(2, 3)}))
    [(1, 1, 3, 4), (1, 4, 3, 7), (3, 1, 5, 4), (3, 4, 5, 7)]
    """
    outline = region_outline(cells)
    if outline is None:
        return
    ii = np.pad(cells.astype(np.int32), ((1, 0), (1, 0))).cumsum(0).cumsum(1)
    seen = set()
    for x, y in outline:
        for w, h in dims:
            for x0 in (x, x - w):
                for y0 in (y, y - h):
                    x1, y1 = x0 + w, y0 + h
                    if x0 < 0 or y0 < 0 or x1 > cells.shape[1] or y1 > cells.shape[0] or (x0, y0, x1, y1) in seen:
                        continue
                    seen.add((x0, y0, x1, y1))
                    if ii[y1, x1] - ii[y0, x1] - ii[y1, x0] + ii[y0, x0] == w * h:
                        yield x0, y0, x1, y1

