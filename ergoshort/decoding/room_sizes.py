"""The smallest and the largest plausible room of each type, learned from the training split: the
decoder lets a room close only when it is at least this large and this wide, and no larger than
its type's largest (`python -m ergoshort room-sizes`).
"""
from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Sequence

import numpy as np

from ..core.plan import RoomType


@dataclass
class RoomSizes:
    """Per room type: the smallest plausible area (cells = grid units^2) and width (the side of
    the largest square of cells the room holds, grid units), by default the 1st percentile of
    the training split, and the largest plausible area, the 99th (`python -m ergoshort
    room-sizes`); no `max_area`: no largest."""
    min_area: list[int]
    min_width: list[int]
    source: str = "default"
    max_area: list[int] | None = None

    @property
    def smallest_width(self) -> int:
        return min(self.min_width)

    def typical_area(self) -> list[int]:
        """Per type, the geometric mean of its smallest and largest plausible area: the middle of
        its spread on a log scale, the size a room of the type is given where the decoder, not
        the model, sizes it; without `max_area`, twice the smallest.

        >>> RoomSizes([100, 400], [5, 10], max_area=[400, 1600]).typical_area()
        [200, 800]
        """
        if self.max_area is None:
            return [2 * a for a in self.min_area]
        return [int(round((lo * hi) ** 0.5)) for lo, hi in zip(self.min_area, self.max_area)]

    def to_dict(self) -> dict:
        per_type = lambda values: {t.name.lower(): v for t, v in zip(RoomType, values)}
        out = {"source": self.source, "min_area": per_type(self.min_area), "min_width": per_type(self.min_width)}
        return out if self.max_area is None else {**out, "max_area": per_type(self.max_area)}

    @classmethod
    def from_dict(cls, d: dict) -> "RoomSizes":
        names = [t.name.lower() for t in RoomType]
        return cls([int(d["min_area"][n]) for n in names], [int(d["min_width"][n]) for n in names],
                   str(d.get("source", "")), [int(d["max_area"][n]) for n in names] if "max_area" in d else None)

    @classmethod
    def load(cls, path: str | Path | None = None) -> "RoomSizes":
        from ..core import paths
        path = Path(path) if path is not None else paths.PRETRAINED / "room_sizes.json"
        if not path.exists():
            return cls([16] * len(RoomType), [3] * len(RoomType), "default (no room_sizes.json)")
        return cls.from_dict(json.loads(path.read_text()))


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
    """Per room type, the `percentile` of room area (cells) and of width (`largest_square`), and
    the 100 - `percentile` of area."""
    from .grid import largest_square      # here: the decoder's configuration reads this module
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
    top = 100 - percentile
    return RoomSizes([pick(areas[int(t)], pick(all_a, 16)) for t in RoomType],
                     [max(1, pick(widths[int(t)], pick(all_w, 3))) for t in RoomType],
                     f"percentiles {percentile:g} and {top:g} of {len(plans)} training plans (seeded sample)",
                     [int(np.ceil(np.percentile(areas[int(t)] or all_a, top))) for t in RoomType])
