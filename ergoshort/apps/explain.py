"""Where a plan's ergonomic cost comes from: per rule, which rooms were assigned to which, how far
apart they are (metres) and the two closest points, so the cost can be read off the drawing.

The assignments are exactly those `ergoshort.knowledge.ergonomics` uses for the cost (one owner for the
rules); this module only adds the closest points and puts them in words and pictures.
"""
from __future__ import annotations

import json
import math
from dataclasses import asdict, dataclass, field
from pathlib import Path

from ..knowledge.ergonomics import TERMS, ergonomic_cost
from ..core.plan import METRES_PER_UNIT, FloorPlan, RoomType

TERM_COLOURS = {"entrance": "#d62728", "kitchen": "#2ca02c", "bathroom": "#1f77b4", "balcony": "#9467bd"}
RULES = {
    "entrance": "an entrance room's distance to the front door",
    "kitchen": "each entrance and dining room goes to its nearest kitchen; a kitchen costs the mean distance of those",
    "bathroom": "each entrance, living, master and second room goes to its nearest bathroom; a bathroom costs the mean",
    "balcony": "a balcony's distance to the nearest kitchen, dining, living, master, second or study room",
}


@dataclass
class Pair:
    """One assignment: room `room` (index in the plan) was assigned `target` (index, or -1 for
    the front door) under `term`, `distance_m` apart; `points` are the two closest points, in
    grid units (x 18/256 for metres)."""
    term: str
    room: int
    room_type: str
    target: int
    target_type: str
    distance_m: float
    points: tuple[tuple[float, float], tuple[float, float]]


@dataclass
class Explanation:
    plan_id: str
    total_m: float                      # the plan's ergonomic cost (NaN: no rule applies)
    terms: dict[str, float]             # mean per rule, metres (NaN: the rule does not apply)
    room_costs: list[tuple[int, str, str, float]] = field(default_factory=list)   # (room, type, term, metres)
    pairs: list[Pair] = field(default_factory=list)

    def to_dict(self) -> dict:
        nan = lambda v: None if isinstance(v, float) and math.isnan(v) else v  # noqa: E731  (JSON has no NaN)
        d = asdict(self)
        d["total_m"] = nan(self.total_m)
        d["terms"] = {k: nan(v) for k, v in self.terms.items()}
        d["rules"] = RULES
        return d

    def lines(self) -> list[str]:
        """The explanation in words, one line per assignment."""
        total = "no rule applies" if math.isnan(self.total_m) else f"{self.total_m:.2f} m"
        out = [f"plan {self.plan_id}: ergonomic cost {total}"]
        for p in self.pairs:
            target = "the front door" if p.target < 0 else f"room {p.target} ({p.target_type})"
            out.append(f"  {p.term}: room {p.room} ({p.room_type}) -> {target}: {p.distance_m:.2f} m")
        return out


def explain(plan: FloorPlan) -> Explanation:
    """The plan's ergonomic cost broken down into its rules, assignments and closest points.

    >>> from ergoshort.core.plan import FrontDoor, Room
    >>> sq = lambda x, y, w: ((x, y), (x + w, y), (x + w, y + w), (x, y + w))
    >>> p = FloorPlan(sq(0, 0, 100), FrontDoor((0, 0), (0, 10)),
    ...               (Room(RoomType.LIVING, sq(0, 0, 40)), Room(RoomType.BATHROOM, sq(60, 0, 20))), "x")
    >>> e = explain(p)
    >>> [(q.term, q.room, q.target, round(q.distance_m, 4)) for q in e.pairs]
    [('bathroom', 0, 1, 1.4062)]
    >>> e.pairs[0].points
    ((40.0, 0.0), (60.0, 0.0))
    """
    from shapely.ops import nearest_points
    cost = ergonomic_cost(plan)
    polys = plan.room_polygons()
    door = plan.door_segment()
    label = lambda i: "front door" if i < 0 else RoomType(plan.rooms[i].type).label  # noqa: E731
    pairs = []
    for i, j, d, term in cost.assignments:
        a, b = nearest_points(polys[i], door if j < 0 else polys[j])
        pairs.append(Pair(term, i, label(i), j, label(j), d, ((a.x, a.y), (b.x, b.y))))
    order = {t: k for k, t in enumerate(TERMS)}
    pairs.sort(key=lambda p: (order[p.term], p.room, p.target))
    rooms = [(i, label(i), term, c) for i, term, c in cost.rooms]
    return Explanation(plan.id, cost.total, dict(cost.terms), rooms, pairs)


def draw_explanation(plan: FloorPlan, ax=None, title: str | None = None, explanation: Explanation | None = None):
    """The plan with each assignment drawn between its closest points, labelled in metres."""
    from ..io.draw import draw_plan
    e = explanation or explain(plan)
    ax = draw_plan(plan, ax, title=title)
    for i, poly in enumerate(plan.room_polygons()):      # room indices as the table names them, names, areas
        c = poly.representative_point()
        if not c.is_empty:
            name = RoomType(plan.rooms[i].type).label.replace(" room", "")
            ax.text(c.x, c.y, f"{i} {name}\n{poly.area * METRES_PER_UNIT ** 2:.1f} m²", fontsize=5.5,
                    ha="center", va="top", color="#222222", linespacing=1.1,
                    bbox=dict(facecolor="white", alpha=0.6, lw=0, pad=0.4))
    for p in e.pairs:
        (x0, y0), (x1, y1) = p.points
        col = TERM_COLOURS[p.term]
        ax.plot([x0, x1], [y0, y1], color=col, linewidth=1.5, marker="o", markersize=2)
        if p.distance_m > 0:
            ax.text((x0 + x1) / 2, (y0 + y1) / 2, f"{p.distance_m:.1f} m", color=col, fontsize=6,
                    ha="center", va="bottom", bbox=dict(facecolor="white", alpha=0.7, lw=0, pad=0.5))
    total = "no cost" if math.isnan(e.total_m) else f"cost {e.total_m:.2f} m"
    ax.set_title((title + "\n" if title else "") + total, fontsize=8)
    return ax


def explanation_figure(plan: FloorPlan, explanation: Explanation | None = None):
    """One plan: the drawing with the assignments, a legend of the rules, the per-rule means."""
    import matplotlib.pyplot as plt
    from matplotlib.lines import Line2D

    from ..io.draw import legend_handles
    e = explanation or explain(plan)
    fig, (ax, side) = plt.subplots(1, 2, figsize=(7.6, 4.2), gridspec_kw={"width_ratios": [1.4, 1]})
    draw_explanation(plan, ax, title=f"plan {plan.id}", explanation=e)
    side.axis("off")
    rows = [f"{t}: " + ("does not apply" if math.isnan(e.terms[t]) else f"{e.terms[t]:.2f} m") for t in TERMS]
    side.text(0, 1, "mean per rule\n" + "\n".join(rows), va="top", fontsize=8, family="monospace")
    rules = [Line2D([0], [0], color=TERM_COLOURS[t], lw=2, label=f"{t} rule") for t in TERMS]
    side.legend(handles=rules + legend_handles(sorted({r.type for r in plan.rooms})), loc="lower left",
                fontsize=6.5, frameon=False)
    fig.tight_layout()
    return fig


def write_explanations(plans, out, force: bool = False) -> tuple[list, Path]:
    """A PNG per plan and explanations.json (every plan's table) in `out`."""
    import matplotlib.pyplot as plt

    from ..io.draw import save_figure, use_headless_backend
    from ..io.export import file_stems, refuse_existing
    from ..core.plan import atomic_write
    use_headless_backend()
    out = Path(out)
    names = [out / f"{stem}.png" for stem in file_stems(plans)]
    table = out / "explanations.json"
    refuse_existing(names + [table], force)       # an ExportError: the CLI prints it as one line
    out.mkdir(parents=True, exist_ok=True)
    exps = []
    for p, png in zip(plans, names):
        e = explain(p)
        fig = explanation_figure(p, e)
        save_figure(fig, png, dpi=130)
        plt.close(fig)
        exps.append(e)
    atomic_write(table, [json.dumps([e.to_dict() for e in exps], indent=1) + "\n"])
    return names, table


__all__ = ["Pair", "Explanation", "explain", "draw_explanation", "explanation_figure", "write_explanations",
           "METRES_PER_UNIT"]
