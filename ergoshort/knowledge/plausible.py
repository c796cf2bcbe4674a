"""A plausible programme: what real apartments of a similar size hold, learned from the training
split like the room sizes are (`python -m ergoshort plausible`), not typed by hand.

- **Always there**: the types that (almost) every real plan has (the living room).
- **At most**: per type, the count that real plans of a similar boundary area reach (a percentile
  per band of area): no plan of 70 m2 with three bathrooms.
- **On the boundary**: the types whose rooms (almost) always share a wall with the outline (the
  balcony): one inside the flat is not a balcony.
- **Usual**: the types most real plans have (a master room, a second bedroom): a plan that lacks
  one is not implausible, but the decoder keeps such a room when it gets stuck.
- **Rare**: the types few real plans have (storage, entrance, dining, ...): the model may write
  them, the decoder never picks them for it.

`problems(plan, programme)` names what a plan breaks; Table 1 counts the plans that break
nothing, and each check on its own (`metrics`). The constrained decoder keeps the same rules
(`decoding.rules.plausible`).
"""
from __future__ import annotations

import dataclasses
import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .livability import BEDROOMS
from ..core.plan import GRID, METRES_PER_UNIT, FloorPlan, RoomType

T = len(RoomType)
ALWAYS_SHARE = 0.995      # a type in at least this share of real plans is always there
OUTSIDE_SHARE = 0.999     # a type whose rooms touch the outline at least this often lies on it
RARE_SHARE = 0.05         # a type in fewer real plans than this is rare
USUAL_SHARE = 0.95        # a type in at least this share of real plans is usual
NO_LIMIT = GRID * GRID     # a count no plan reaches (more rooms than cells)
BEDROOM_TYPES = sorted(int(t) for t in BEDROOMS)
SMALL_ROOM_M2 = 1.0       # a room under this is no room (a Table 1 row of its own)


def area_m2(polygon) -> float:
    pts = np.asarray(polygon, float)
    x, y = pts[:, 0], pts[:, 1]
    return abs(float(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1)))) / 2 * METRES_PER_UNIT ** 2


def shared_wall(room, boundary) -> float:
    """Length (grid units) of the room's outline that runs along the boundary's."""
    import shapely
    return float(shapely.Polygon(room).exterior.intersection(shapely.Polygon(boundary).exterior).length)


@dataclass(frozen=True)
class PlausibleProgramme:
    """Learned per type: `always` (every plan has one), `maximum` per band of boundary area
    (band k holds areas in [edges[k-1], edges[k]) m2), `outside` (lies on the outline), `rare`,
    `usual` (most plans have one; the always-there types where a file does not say), and per
    band the median count of bedrooms (`bedrooms`: master, second, child, study, guest rooms),
    what an outline of that size is expected to hold."""
    band_edges_m2: tuple[float, ...]
    maximum: tuple[tuple[int, ...], ...]
    always: tuple[bool, ...]
    outside: tuple[bool, ...]
    rare: tuple[bool, ...]
    source: str = "default"
    area_range_m2: tuple[float, ...] = ()      # 1st and 99th percentile of boundary area
    usual: tuple[bool, ...] = ()
    bedrooms: tuple[int, ...] = ()             # per band; empty: not learned (an older file)
    smallest_m2: float | None = None           # the smallest boundary (None: not learned)

    def __post_init__(self):
        if not self.usual:
            object.__setattr__(self, "usual", self.always)

    def band(self, area: float) -> int:
        """The band of a boundary of `area` m2.

        >>> PlausibleProgramme((70.0, 90.0), ((1,) * T,) * 3, *(((False,) * T,) * 3)).band(80.0)
        1
        """
        return int(np.searchsorted(self.band_edges_m2, area, side="right"))

    def maximum_for(self, area: float) -> tuple[int, ...]:
        return self.maximum[self.band(area)]

    def bedrooms_for(self, area: float) -> int | None:
        """The median bedrooms of training plans of about `area` m2 (None: not learned)."""
        return self.bedrooms[self.band(area)] if self.bedrooms else None

    def leaving(self, named: tuple[bool, ...]) -> "PlausibleProgramme":
        """This programme without a say over the `named` types (a user's room programme names
        them, and wins): no count limit, not always or usually there.

        >>> p = PlausibleProgramme.default().leaving(tuple(t == RoomType.LIVING for t in RoomType))
        >>> p.always[RoomType.LIVING], p.outside[RoomType.BALCONY]
        (False, True)
        """
        free = lambda flags: tuple(f and not n for f, n in zip(flags, named))
        return dataclasses.replace(self, maximum=tuple(tuple(NO_LIMIT if n else m for m, n in zip(row, named))
                                                       for row in self.maximum),
                                   always=free(self.always), usual=free(self.usual))

    @classmethod
    def default(cls) -> "PlausibleProgramme":
        """No learned file: one living room, balconies outside, no limit on counts."""
        one = lambda *ts: tuple(t in ts for t in RoomType)
        return cls((), ((99,) * T,), one(RoomType.LIVING), one(RoomType.BALCONY), (False,) * T,
                   "default (no plausible.json)")

    def to_dict(self) -> dict:
        names = [t.name.lower() for t in RoomType]
        pick = lambda flags: [n for n, f in zip(names, flags) if f]
        return {"source": self.source, "band_edges_m2": list(self.band_edges_m2),
                "maximum": [dict(zip(names, m)) for m in self.maximum],
                "always": pick(self.always), "outside": pick(self.outside), "rare": pick(self.rare),
                "usual": pick(self.usual), "area_range_m2": list(self.area_range_m2),
                "bedrooms": list(self.bedrooms), "smallest_m2": self.smallest_m2}

    @classmethod
    def from_dict(cls, d: dict) -> "PlausibleProgramme":
        names = [t.name.lower() for t in RoomType]
        flags = lambda key: tuple(n in d[key] for n in names)
        return cls(tuple(float(e) for e in d["band_edges_m2"]),
                   tuple(tuple(int(m[n]) for n in names) for m in d["maximum"]),
                   flags("always"), flags("outside"), flags("rare"), str(d.get("source", "")),
                   tuple(float(v) for v in d.get("area_range_m2", ())),
                   flags("usual") if "usual" in d else (), tuple(int(b) for b in d.get("bedrooms", ())),
                   None if d.get("smallest_m2") is None else float(d["smallest_m2"]))

    @classmethod
    def load(cls, path: str | Path | None = None) -> "PlausibleProgramme":
        from ..core import paths
        path = Path(path) if path is not None else paths.PRETRAINED / "plausible.json"
        if not path.exists():
            return cls.default()
        return cls.from_dict(json.loads(path.read_text()))


def learn_plausible(plans, bands: int = 5, percentile: float = 99.0, progress: bool = True) -> PlausibleProgramme:
    """The programme of `plans` (a training split): band edges at the quantiles of boundary area,
    per band and type the `percentile` of the room count, per band the median bedrooms."""
    from tqdm.auto import tqdm
    areas, counts, touch = [], [], np.zeros((T, 2))
    for p in tqdm(plans, desc="plausible programme", disable=not progress):
        areas.append(area_m2(p.boundary))
        counts.append(np.bincount([int(r.type) for r in p.rooms], minlength=T))
        for r in p.rooms:
            touch[int(r.type)] += (shared_wall(r.polygon, p.boundary) > 0, 1)
    areas, counts = np.array(areas), np.array(counts)
    edges = np.quantile(areas, np.arange(1, bands) / bands)
    band = np.searchsorted(edges, areas, side="right")
    maximum = tuple(tuple(int(np.floor(np.percentile(counts[band == k], percentile, axis=0)[t]))
                          for t in range(T)) for k in range(bands))
    share = (counts > 0).mean(0)
    outside = touch[:, 1] > 0
    outside[outside] = touch[outside, 0] / touch[outside, 1] >= OUTSIDE_SHARE
    return PlausibleProgramme(tuple(round(float(e), 2) for e in edges), maximum,
                              tuple(bool(s >= ALWAYS_SHARE) for s in share), tuple(bool(o) for o in outside),
                              tuple(bool(s < RARE_SHARE) for s in share),
                              f"{len(plans)} training plans: {bands} bands of area, percentile {percentile:g}",
                              tuple(round(float(v), 2) for v in np.percentile(areas, [1, 99])),
                              tuple(bool(s >= USUAL_SHARE) for s in share),
                              tuple(int(np.median(counts[band == k][:, BEDROOM_TYPES].sum(1))) for k in range(bands)),
                              round(float(areas.min()), 2))


CHECKS = ("always", "outside", "counts")


def problems(plan: FloorPlan, programme: PlausibleProgramme) -> dict[str, list[str]]:
    """What makes `plan` implausible, per check of `CHECKS` (empty lists: a plausible plan).

    >>> from ..core.plan import FrontDoor, Room
    >>> box = ((0, 0), (100, 0), (100, 100), (0, 100))
    >>> plan = FloorPlan(box, FrontDoor((0, 0), (10, 0)), (Room(RoomType.BALCONY, ((40, 40), (50, 40), (50, 50), (40, 50))),))
    >>> problems(plan, PlausibleProgramme.default())
    {'always': ['no living room'], 'outside': ['balcony 0 has no outside wall'], 'counts': []}
    """
    have = np.bincount([int(r.type) for r in plan.rooms], minlength=T)
    limit = programme.maximum_for(area_m2(plan.boundary))
    out = {"always": [f"no {t.label.lower()}" for t in RoomType if programme.always[t] and not have[t]],
           "outside": [f"{r.type.label.lower()} {i} has no outside wall" for i, r in enumerate(plan.rooms)
                       if programme.outside[r.type] and shared_wall(r.polygon, plan.boundary) <= 0],
           "counts": [f"{t.label.lower()} x{have[t]} (at most {limit[t]} at this size)" for t in RoomType
                      if have[t] > limit[t]]}
    return out


def describe(found: dict[str, list[str]]) -> str:
    """One line for a check panel: 'yes' or 'no (no living room; balcony 8 has no outside wall)'."""
    all_ = [p for ps in found.values() for p in ps]
    return "yes" if not all_ else f"no ({'; '.join(all_)})"
