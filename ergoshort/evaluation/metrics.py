"""The paper's Table 1 metrics over a set of plans (generated or ground truth).

Cascade of denominators (the paper's protocol): parsability over all plans; validity over the
parsed ones; coverage, overlap and the ergonomic figures over the valid ones.

`protocol` (docs/evaluation.md): `paper` (the default) computes Table 1 as the paper's evaluation
code does: sequences cut off at the context length without EOS are parsed as far as they go,
and the ergonomic cost uses that code's assignment and divisor (`ergonomics`). Two things the
code gets wrong are fixed: its mean cost and perfect share divide by every valid plan, also the
plans that have no cost (they add nothing to the sum); here both divide by the plans that have a
cost, as under `strict`. And a cut-off last room of one or two vertices makes that code raise;
here the plan is unparsable. `strict` keeps the paper's text: nearest kitchen or bathroom by
polygon distance, only assigned ones in the mean, cut-off sequences unparsable.
"""
from __future__ import annotations

import json
import math
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Sequence

import numpy as np
import shapely

from ..knowledge.ergonomics import check_protocol, ergonomic_costs
from ..knowledge.livability import livability
from ..core.plan import METRES_PER_UNIT, FloorPlan, Generated, RoomType, read_generated, without_collinear

DEFAULT_PROTOCOL = "paper"   # Table 1 is there to be set beside the paper's: computed as its code does

AREA_EPS = 1e-6   # grid units^2; integer vertices make exact areas, this only absorbs float noise


def polygons(rings: Sequence[Sequence[tuple[int, int]]]) -> np.ndarray:
    """Many shapely polygons from vertex lists in one vectorised call (rings close themselves)."""
    if not rings:
        return np.empty(0, dtype=object)
    coords = np.concatenate([np.asarray(r, float).reshape(-1, 2) for r in rings])
    idx = np.repeat(np.arange(len(rings)), [len(r) for r in rings])
    return shapely.polygons(shapely.linearrings(coords, indices=idx))


@dataclass
class PlanGeometry:
    valid: bool
    coverage: float      # area(boundary & union of rooms) / area(boundary)
    overlap: float       # (sum of room areas - area of their union) / sum of room areas
    fully_covered: bool
    no_overlap: bool


def plan_geometry(plans: Sequence[FloorPlan]) -> list[PlanGeometry]:
    if not plans:
        return []
    boundaries = polygons([p.boundary for p in plans])
    counts = [len(p.rooms) for p in plans]
    rooms = polygons([r.polygon for p in plans for r in p.rooms])
    valid_rooms = shapely.is_valid(rooms)
    valid_b = shapely.is_valid(boundaries)
    areas = shapely.area(rooms)
    out, k = [], 0
    for i, n in enumerate(counts):
        rs = rooms[k:k + n]
        valid = bool(valid_b[i] and valid_rooms[k:k + n].all()) and n > 0
        if valid:
            union = shapely.union_all(rs)
            b = boundaries[i]
            ba, ua, sa = b.area, union.area, float(areas[k:k + n].sum())
            inter = shapely.intersection(b, union).area
            cov = inter / ba if ba > 0 else 0.0
            ov = (sa - ua) / sa if sa > 0 else 0.0
            full = (ba - inter) <= AREA_EPS and (ua - inter) <= AREA_EPS
            out.append(PlanGeometry(True, cov, ov, full, (sa - ua) <= AREA_EPS))
        else:
            out.append(PlanGeometry(False, math.nan, math.nan, False, False))
        k += n
    return out


# Usability checks beside Table 1 (the paper's code has them; not in its table).
NARROW_PASSAGE_M = 0.9      # a passage narrower than this between two corners that turn alike ...
NARROW_DEPTH_M = 0.6        # ... whose neighbouring walls are longer than this is a narrow space
SLEEPING = (RoomType.MASTER, RoomType.CHILD, RoomType.SECOND, RoomType.GUEST)
# the rooms a plan needs, each group met by one room of any of its types
REQUIRED = ((RoomType.KITCHEN,), (RoomType.BATHROOM,), SLEEPING)


def narrow_spaces(polygon, passage_m: float = NARROW_PASSAGE_M, depth_m: float = NARROW_DEPTH_M) -> list[int]:
    """Edges (by index of their first vertex, once collinear vertices are dropped) of a room that
    are narrow spaces: shorter than
    `passage_m`, between two corners that turn the same way (a niche or a narrow strip), with
    both neighbouring edges longer than `depth_m`. Metres at RPLAN's scale.

    >>> narrow_spaces([(0, 0), (10, 0), (10, 100), (0, 100)])      # 0.7 m x 7 m strip: both ends
    [0, 2]
    >>> narrow_spaces([(0, 0), (100, 0), (100, 100), (0, 100)])
    []
    """
    pts = np.asarray(without_collinear(polygon), float)    # a wall is one edge however it was written
    n = len(pts)
    if n < 4:
        return []
    edge = np.roll(pts, -1, 0) - pts                      # edge i: vertex i -> i + 1
    length = np.hypot(edge[:, 0], edge[:, 1]) * METRES_PER_UNIT
    prev = np.roll(edge, 1, 0)
    turn = np.sign(prev[:, 0] * edge[:, 1] - prev[:, 1] * edge[:, 0])   # turn at vertex i
    out = []
    for i in range(n):
        j = (i + 1) % n
        if length[i] < passage_m and turn[i] == turn[j] != 0 and length[i - 1] > depth_m and length[j] > depth_m:
            out.append(i)
    return out


def has_required_rooms(plan: FloorPlan) -> bool:
    """A kitchen, a bathroom and a sleeping room (master, child, second or guest)."""
    return not missing_required(plan)


def missing_required(plan: FloorPlan, named: tuple[bool, ...] | None = None) -> list[str]:
    """The groups of `REQUIRED` that `plan` lacks, as 'no kitchen' or 'no sleeping room'; a group
    with a type that `named` (per type) marks is left out (a user's programme settles it).

    >>> from ..core.plan import FrontDoor, Room
    >>> box = ((0, 0), (100, 0), (100, 100), (0, 100))
    >>> missing_required(FloorPlan(box, FrontDoor((0, 0), (10, 0)), (Room(RoomType.KITCHEN, box),)))
    ['no bathroom', 'no sleeping room']
    """
    types = {r.type for r in plan.rooms}
    named = named or (False,) * len(RoomType)
    return [f"no {group[0].label.lower() if len(group) == 1 else 'sleeping room'}" for group in REQUIRED
            if not types & set(group) and not any(named[t] for t in group)]


@dataclass
class Table:
    plans: int
    parsability: float
    validity: float
    fully_covered: float
    no_overlap: float
    ergonomic_cost_m: float
    perfect_ergonomic_pct: float
    no_cost_plans: int
    mean_coverage: float
    mean_overlap: float
    parsed: int
    valid: int
    no_narrow_pct: float = math.nan        # of valid plans: no room has a narrow space
    required_rooms_pct: float = math.nan   # of valid plans: kitchen, bathroom and a sleeping room
    plausible_pct: float = math.nan        # of valid plans: no `plausible.problems`
    plausible_always_pct: float = math.nan     # ... each check on its own: the rooms always there
    plausible_outside_pct: float = math.nan    # rooms that lie on the outline do
    plausible_counts_pct: float = math.nan     # no type above its count at the plan's size
    living_room_pct: float = math.nan          # of valid plans: a living room
    balcony_outside_pct: float = math.nan      # of valid plans with a balcony: every balcony on the outline
    three_bathrooms_pct: float = math.nan      # of valid plans: 3 or more bathrooms
    master_per_plan: float = math.nan
    small_rooms_pct: float = math.nan      # of the rooms of valid plans: under `plausible.SMALL_ROOM_M2`
    door_in_circulation_pct: float = math.nan      # of valid plans: the front door opens into circulation (`livability`)
    private_reached_pct: float = math.nan          # of their bedrooms, kitchens, bathrooms: border circulation
    private_reached_ensuite_pct: float = math.nan  # ... an en-suite through its bedroom counted as reached
    all_reachable_pct: float = math.nan            # of valid plans: every room reachable from the door's room
    habitable_outside_pct: float = math.nan        # of their habitable rooms: a window's wall on the outline
    bedrooms_per_plan: float = math.nan
    protocol: str = DEFAULT_PROTOCOL

    def as_dict(self) -> dict:
        return {k: (None if isinstance(v, float) and math.isnan(v) else v) for k, v in asdict(self).items()}


def _pct(a: int, b: int) -> float:
    return 100.0 * a / b if b else math.nan


def evaluate(plans: Sequence[FloorPlan | None], protocol: str = DEFAULT_PROTOCOL) -> Table:
    """None entries stand for unparsable sequences (read them with `as_plans` for the protocol's
    parsing rule)."""
    check_protocol(protocol)
    parsed = [p for p in plans if p is not None]
    geo = plan_geometry(parsed)
    valid = [p for p, g in zip(parsed, geo) if g.valid]
    vgeo = [g for g in geo if g.valid]
    costs = [c.total for c in ergonomic_costs(valid, protocol)]
    defined = [c for c in costs if not math.isnan(c)]
    return Table(
        plans=len(plans),
        parsability=_pct(len(parsed), len(plans)),
        validity=_pct(len(valid), len(parsed)),
        fully_covered=_pct(sum(g.fully_covered for g in vgeo), len(vgeo)),
        no_overlap=_pct(sum(g.no_overlap for g in vgeo), len(vgeo)),
        ergonomic_cost_m=float(np.mean(defined)) if defined else math.nan,
        perfect_ergonomic_pct=_pct(sum(c == 0.0 for c in defined), len(defined)),
        no_cost_plans=len(costs) - len(defined),
        mean_coverage=float(np.mean([g.coverage for g in vgeo])) if vgeo else math.nan,
        mean_overlap=float(np.mean([g.overlap for g in vgeo])) if vgeo else math.nan,
        parsed=len(parsed), valid=len(valid),
        no_narrow_pct=_pct(sum(not any(narrow_spaces(r.polygon) for r in p.rooms) for p in valid), len(valid)),
        required_rooms_pct=_pct(sum(has_required_rooms(p) for p in valid), len(valid)),
        **plausibility(valid),
        **livability(valid),
        protocol=protocol,
    )


def plausibility(valid: Sequence[FloorPlan]) -> dict:
    """The plausible-programme fields of `Table` over valid plans."""
    from ..knowledge.plausible import (CHECKS, SMALL_ROOM_M2, PlausibleProgramme, area_m2, problems,
                                       shared_wall)
    programme = PlausibleProgramme.load()
    found = [problems(p, programme) for p in valid]
    count = lambda p, t: sum(r.type == t for r in p.rooms)
    with_balcony = [p for p in valid if count(p, RoomType.BALCONY)]
    areas = [area_m2(r.polygon) for p in valid for r in p.rooms]
    out = {f"plausible_{c}_pct": _pct(sum(not f[c] for f in found), len(valid)) for c in CHECKS}
    return out | dict(
        plausible_pct=_pct(sum(not any(f.values()) for f in found), len(valid)),
        living_room_pct=_pct(sum(count(p, RoomType.LIVING) > 0 for p in valid), len(valid)),
        balcony_outside_pct=_pct(sum(all(shared_wall(r.polygon, p.boundary) > 0 for r in p.rooms_of(RoomType.BALCONY))
                                     for p in with_balcony), len(with_balcony)),
        three_bathrooms_pct=_pct(sum(count(p, RoomType.BATHROOM) >= 3 for p in valid), len(valid)),
        master_per_plan=float(np.mean([count(p, RoomType.MASTER) for p in valid])) if valid else math.nan,
        small_rooms_pct=_pct(sum(a < SMALL_ROOM_M2 for a in areas), len(areas)))


def as_plans(records: Sequence[Generated], protocol: str = DEFAULT_PROTOCOL) -> list[FloorPlan | None]:
    """The plan of each record, None where there is none under the protocol's parsing rule:
    `paper` reads a sequence cut off without EOS as far as it goes (from the ids the record kept)."""
    from ..core.tokens import ParseError, decode
    check_protocol(protocol)
    out: list[FloorPlan | None] = []
    for r in records:
        plan = r.plan
        if plan is None and protocol == "paper" and r.code == "missing_eos" and r.ids:
            try:
                plan = decode(r.ids, r.id, cut_off=True)
            except ParseError:
                pass
        out.append(plan)
    return out


def load_for_evaluation(path: str | Path, problems: list[str] | None = None,
                        protocol: str = DEFAULT_PROTOCOL) -> list[FloorPlan | None]:
    """Plans of a JSONL file for `evaluate`: error lines become None (unparsable) unless the
    protocol parses them; a malformed line is reported in `problems` with its line number and
    also counted as unparsable."""
    return as_plans(read_generated(path, problems), protocol)


ROWS = [("parsability", "Parsability [%]"), ("validity", "Validity [%]"), ("fully_covered", "Fully covered [%]"),
        ("no_overlap", "No room overlapping [%]"), ("ergonomic_cost_m", "Ergonomic cost [m]"),
        ("perfect_ergonomic_pct", "Perfect ergonomic cost [%]")]


EXTRA_ROWS = [("no_narrow_pct", "No narrow spaces [%]"), ("required_rooms_pct", "Required rooms [%]"),
              ("plausible_pct", "Plausible programme [%]"), ("small_rooms_pct", "Rooms under 1 m² [%]"),
              ("door_in_circulation_pct", "Front door into circulation [%]"),
              ("private_reached_pct", "Private rooms off circulation [%]"),
              ("private_reached_ensuite_pct", "... en-suites through their bedroom [%]"),
              ("all_reachable_pct", "Every room reachable [%]"),
              ("habitable_outside_pct", "Habitable rooms with a window wall [%]"),
              ("bedrooms_per_plan", "Bedrooms per plan")]


def format_table(tables: dict[str, Table], fmt: str = "text") -> str:
    """Metric rows x one column per named table (text or Markdown); a row beside the paper's
    that no table has (read from a results file older than the row) is left out."""
    names = list(tables)
    head = ["Metric"] + names
    body = []
    missing = lambda key: all(isinstance(getattr(t, key), float) and math.isnan(getattr(t, key))  # noqa: E731
                              for t in tables.values())
    extra = [(k, label) for k, label in EXTRA_ROWS if not missing(k)]   # a row no column measured
    for key, label in ROWS + extra + [("plans", "Plans"), ("no_cost_plans", "Plans with no cost")]:
        vals = []
        for n in names:
            v = getattr(tables[n], key)
            vals.append("-" if isinstance(v, float) and math.isnan(v) else
                        (f"{v:.3f}" if key in ("ergonomic_cost_m", "master_per_plan") else f"{v:.2f}" if key == "bedrooms_per_plan" else f"{v:.2f}" if key == "small_rooms_pct" else f"{v:.1f}" if isinstance(v, float) else str(v)))
        body.append([label] + vals)
    if fmt == "markdown":
        lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
        lines += ["| " + " | ".join(r) + " |" for r in body]
        return "\n".join(lines)
    w = [max(len(r[i]) for r in [head] + body) for i in range(len(head))]
    return "\n".join("  ".join(c.ljust(w[i]) if i == 0 else c.rjust(w[i]) for i, c in enumerate(r)) for r in [head] + body)


def write_table_json(path: str | Path, tables: dict[str, Table]) -> None:
    from ..core.plan import atomic_write
    atomic_write(path, [json.dumps({k: t.as_dict() for k, t in tables.items()}, indent=2) + "\n"])
