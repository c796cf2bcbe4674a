"""The last region becomes the last room. A plan about to end (EOS, or out of retries) whose
largest free region has no holes and can be taken by a room of a plausible type writes that region
as its last room, token by token, before it ends: the leftover the model could not write (most often
the living room, the irregular region between the rooms around it) is not left uncovered.

The type: a type the plan lacks that must always be there (the living room), else a lacking
required room, else the model's most likely type; always one that fits the region (its minimum
area and width, its count limit, the programme's maximum, on the outline where it must be).
"""
from __future__ import annotations

import numpy as np
import torch

from ... import tokens as tk
from ...metrics import narrow_spaces
from ..grid import largest_region, largest_square
from ..state import CLOSE_LAST, DecodeState
from .capacity import lacking_types
from .plausible import borders, count_limits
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


def last_room_tokens(state: DecodeState, r: int, free: torch.Tensor, logits: torch.Tensor,
                     counts: torch.Tensor, remaining: int) -> list[int] | None:
    """Row r's last room over its `free` cells (y, x), as tokens (its type, its vertices,
    `CLOSE_LAST`: then the plan ends, or writes its next region),
    with the room counts `counts` (T,) it has and `logits` (V,) the model's scores now; None where
    no type takes the region, the context cannot hold it, or it has a narrow space and the room
    would be none the plan lacks."""
    t = state.tables
    cells = largest_region(free.cpu().numpy())
    free = torch.from_numpy(cells).to(free.device)
    area = int(free.sum())
    row = torch.tensor([r], device=free.device)
    ok = (area >= t.min_area) & (counts < t.prog_max) & (counts < count_limits(state, row)[0])
    if not ok.any():
        return None
    ok &= largest_square(free) >= t.min_width
    ok = prefer(ok[None], (area <= t.max_area)[None])[0]      # a large region is a large room's
    if t.outside.any() and not bool(borders(free[None], state.outside[r][None])[0]):
        ok &= ~t.outside
    if not ok.any():
        return None
    outline = region_outline(cells)
    if outline is None or len(outline) > t.config.max_vertices or 2 * len(outline) + 2 > remaining:
        return None
    needed = (t.always & (counts == 0)) | lacking_types(counts[None], t)[0]
    score = logits[tk.ROOM_BASE:tk.COORD_BASE].float().clone()
    score += 1e4 * (t.always & (counts == 0)) + 1e3 * needed + 1e2 * (t.usual & (counts == 0))
    kind = int(score.masked_fill(~ok, float("-inf")).argmax())
    if narrow_spaces(outline) and not bool(needed[kind]):
        return None                 # a narrow space is taken only for a room the plan needs
    return [tk.ROOM_BASE + kind] + [tk.COORD_BASE + c for v in outline for c in v] + [CLOSE_LAST]
