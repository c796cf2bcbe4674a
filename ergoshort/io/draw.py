"""Draw plans in the paper's colours: rooms, boundary, front door, optional labels."""
from __future__ import annotations

import math
from pathlib import Path
from typing import Sequence

import matplotlib
import matplotlib.pyplot as plt
from matplotlib.patches import Patch, Polygon as MplPolygon

from ..core.plan import GRID, FloorPlan, RoomType

DOOR_COLOR = "#D62728"


def draw_plan(plan: FloorPlan, ax=None, labels: bool = False, title: str | None = None,
              legend: bool = False, walls: bool = True, doors: bool = True):
    """Draw one plan on `ax` (a new figure if None), image orientation (y grows downwards);
    with `walls` and `doors`, its interior doors (`doors.interior_doors`) as gaps in the walls
    with their leaves swung open."""
    if ax is None:
        _, ax = plt.subplots(figsize=(3, 3))
    for r in plan.rooms:
        ax.add_patch(MplPolygon(r.polygon, closed=True, facecolor=RoomType(r.type).color,
                                edgecolor="#444444" if walls else "none", linewidth=0.8))
        if labels:
            from shapely.geometry import Polygon
            c = Polygon(r.polygon).representative_point() if len(r.polygon) >= 3 else None
            if c is not None and not c.is_empty:
                ax.text(c.x, c.y, RoomType(r.type).label, ha="center", va="center", fontsize=5)
    if len(plan.boundary) >= 2:
        ax.add_patch(MplPolygon(plan.boundary, closed=True, fill=False, edgecolor="black", linewidth=2.0))
    if walls and doors and plan.rooms:
        draw_doors(plan, ax)
    (x0, y0), (x1, y1) = plan.door.points
    ax.plot([x0, x1], [y0, y1], color=DOOR_COLOR, linewidth=4, solid_capstyle="butt")
    xs = [p[0] for p in plan.boundary] or [0, GRID]
    ys = [p[1] for p in plan.boundary] or [0, GRID]
    pad = 6
    ax.set_xlim(min(xs) - pad, max(xs) + pad)
    ax.set_ylim(max(ys) + pad, min(ys) - pad)
    ax.set_aspect("equal")
    ax.axis("off")
    if title:
        ax.set_title(title, fontsize=8)
    if legend:
        ax.legend(handles=legend_handles(sorted({r.type for r in plan.rooms})), fontsize=5,
                  loc="upper left", bbox_to_anchor=(1, 1), frameon=False)
    return ax


def draw_doors(plan: FloorPlan, ax) -> None:
    """Each interior door as a gap in the wall, its leaf open into the room it serves and the
    arc it swings through."""
    import numpy as np
    import shapely

    from ..knowledge.doors import interior_doors
    for d in interior_doors(plan):
        (ax_, ay), (bx, by) = d.a, d.b
        ax.plot([ax_, bx], [ay, by], color="white", linewidth=2.2, solid_capstyle="butt", zorder=3)
        w = float(np.hypot(bx - ax_, by - ay))
        nx, ny = -(by - ay) / w, (bx - ax_) / w
        # the leaf opens into the room it serves, or the other where that one is too shallow
        serves, other = (shapely.Polygon(plan.rooms[k].polygon).buffer(0.5) for k in (d.rooms[1], d.rooms[0]))
        side = lambda room, s: room.contains(shapely.Point(ax_ + s * nx * w, ay + s * ny * w))   # noqa: E731
        if not side(serves, 1) and (side(serves, -1) or side(other, -1)):
            nx, ny = -nx, -ny
        ax.plot([ax_, ax_ + nx * w], [ay, ay + ny * w], color="#444444", linewidth=0.6, zorder=4)
        start = np.arctan2(by - ay, bx - ax_)
        turn = np.arctan2(ny, nx) - start
        turn = (turn + np.pi) % (2 * np.pi) - np.pi
        t = start + np.linspace(0, turn, 12)
        ax.plot(ax_ + w * np.cos(t), ay + w * np.sin(t), color="#444444", linewidth=0.4, zorder=4)


def legend_handles(types: Sequence[RoomType] = tuple(RoomType)):
    return [Patch(facecolor=RoomType(t).color, edgecolor="#444444", label=RoomType(t).label) for t in types] + \
           [Patch(facecolor=DOOR_COLOR, label="front door")]


UNCOVERED = Patch(facecolor="white", edgecolor="#444444", label="not covered by a room")


def has_uncovered(plan: FloorPlan | None) -> bool:
    """Whether some of the boundary is in no room (drawn white)."""
    if plan is None or not plan.rooms:
        return False
    from shapely.ops import unary_union
    try:
        return plan.boundary_polygon().difference(unary_union(plan.room_polygons())).area > 1e-6
    except Exception:      # an invalid polygon (greedy plans can have them): nothing to name
        return False


LEGEND_ROW_IN = 0.3     # a legend row at font size 7, in inches: the axes stay above the legend


def add_legend(fig, plans: Sequence[FloorPlan | None], bottom: float = 0.06, ncol: int = 7):
    """A room-type legend (the types these plans use, the front door, and white for what no room
    covers where a plan leaves some) under the figure's axes."""
    types = sorted({r.type for p in plans if p is not None for r in p.rooms})
    handles = legend_handles(types) + ([UNCOVERED] if any(map(has_uncovered, plans)) else [])
    fig.legend(handles=handles, loc="lower center", ncol=min(len(handles), ncol), fontsize=7, frameon=False)
    rows = math.ceil(len(handles) / max(min(len(handles), ncol), 1))
    fig.tight_layout(rect=(0, max(bottom, rows * LEGEND_ROW_IN / fig.get_figheight()), 1, 1))


def draw_grid(plans: Sequence[FloorPlan | None], ncols: int = 4, titles: Sequence[str] | None = None,
              labels: bool = False, size: float = 2.4, legend: bool = True):
    """A grid of plans; None leaves a cell empty (e.g. an unparsable generation)."""
    n = max(len(plans), 1)
    ncols = min(ncols, n)
    nrows = math.ceil(n / ncols)
    fig, axes = plt.subplots(nrows, ncols, figsize=(size * ncols, size * nrows), squeeze=False)
    for i, ax in enumerate(axes.flat):
        if i < len(plans) and plans[i] is not None:
            draw_plan(plans[i], ax, labels=labels, title=titles[i] if titles else None)
        else:
            ax.axis("off")
            if titles and i < len(titles):
                ax.set_title(titles[i], fontsize=8)
    if legend:
        add_legend(fig, plans, bottom=min(0.3, 0.35 / nrows))
    else:
        fig.tight_layout()
    return fig


FIGURE_FORMATS = ("png", "svg", "pdf")


def figure_targets(path: str | Path) -> list[Path]:
    """The files `save_figure` writes for `path` (no suffix: PNG and SVG); a suffix matplotlib
    should not guess at is a ValueError naming it."""
    if not str(path).strip() or not Path(path).name:
        raise ValueError(f"{str(path)!r}: a figure needs a file name (e.g. plan.png)")
    path = Path(path)
    if not path.suffix:
        return [path.with_suffix(".png"), path.with_suffix(".svg")]
    if path.suffix.lower().lstrip(".") not in FIGURE_FORMATS:
        raise ValueError(f"{path}: a figure is .png, .svg or .pdf (or no suffix for PNG and SVG), "
                         f"not {path.suffix!r}")
    return [path]


def save_figure(fig, path: str | Path, dpi: int = 150) -> list[Path]:
    """Save to `path` (written whole, then renamed: `plan.atomic_write`); with no suffix, both
    PNG and SVG. Returns the written paths."""
    import io

    from ..core.plan import atomic_write
    targets = figure_targets(path)
    for t in targets:
        buf = io.BytesIO()
        fig.savefig(buf, format=t.suffix.lower().lstrip("."), dpi=dpi, bbox_inches="tight")
        atomic_write(t, [buf.getvalue()])
    return targets


def use_headless_backend():
    """Agg for scripts and CI (no display); notebooks keep their inline backend."""
    if "inline" not in matplotlib.get_backend().lower():
        matplotlib.use("Agg")


def draw_sources_and_plans(images: Sequence, plans: Sequence[FloorPlan | None], titles: Sequence[str],
                           ncols: int = 4, size: float = 2.0):
    """Pairs of (source image, vector plan) side by side, `ncols` pairs a row."""
    import numpy as np
    n = len(plans)
    nrows = math.ceil(n / ncols)
    fig, axes = plt.subplots(nrows, 2 * ncols, figsize=(size * 2 * ncols, size * nrows), squeeze=False)
    for ax in axes.flat:
        ax.axis("off")
    for k, (img, plan, title) in enumerate(zip(images, plans, titles)):
        r, c = divmod(k, ncols)
        a, b = axes[r, 2 * c], axes[r, 2 * c + 1]
        img = np.asarray(img)
        if plan is not None and plan.boundary:
            xs = [p[0] for p in plan.boundary]
            ys = [p[1] for p in plan.boundary]
            pad = 6
            a.imshow(img, extent=(0, img.shape[1], img.shape[0], 0), interpolation="nearest")
            a.set_xlim(min(xs) - pad, max(xs) + pad)
            a.set_ylim(max(ys) + pad, min(ys) - pad)
            draw_plan(plan, b)
        else:
            a.imshow(img, interpolation="nearest")
        a.set_title(title, fontsize=7)
        b.set_title("vector", fontsize=7)
    add_legend(fig, plans, bottom=min(0.3, 0.35 / max(nrows, 1)))
    return fig


def rule_edges() -> list[tuple]:
    """The desired proximities of the ergonomic rules as graph edges (room type or "front door"),
    taken from `ergonomics`' rule tables (the paper's text)."""
    from ..knowledge.ergonomics import BALCONY_NEIGHBOURS, BATHROOM_USERS, KITCHEN_USERS
    T = RoomType
    return ([(T.ENTRANCE, "front door")] + [(u, T.KITCHEN) for u in KITCHEN_USERS]
            + [(u, T.BATHROOM) for u in BATHROOM_USERS] + [(T.BALCONY, n) for n in BALCONY_NEIGHBOURS])


def draw_rule_graph(ax, title: str = "desired proximities"):
    """The rules as a graph: room types on a circle in their colours, an edge per desired proximity."""
    edges = rule_edges()
    nodes = sorted({n for e in edges for n in e}, key=str)
    xy = {n: (math.cos(2 * math.pi * k / len(nodes)), math.sin(2 * math.pi * k / len(nodes))) for k, n in enumerate(nodes)}
    for a, b in edges:
        ax.plot(*zip(xy[a], xy[b]), color="#777", lw=1.2, zorder=1)
    for n, (x, y) in xy.items():
        colour = DOOR_COLOR if n == "front door" else RoomType(n).color
        ax.scatter([x], [y], s=1500, color=colour, edgecolor="#333", zorder=2)
        label = "front\ndoor" if isinstance(n, str) else RoomType(n).label.replace(" room", "")
        ax.text(x, y, label, ha="center", va="center", fontsize=6.5, zorder=3)
    ax.set_xlim(-1.35, 1.35)
    ax.set_ylim(-1.35, 1.35)
    ax.set_aspect("equal")
    ax.axis("off")
    ax.set_title(title, fontsize=9)
    return ax


def draw_access(plan: FloorPlan, ax=None, title: str | None = None):
    """The plan with its access graph over it (`livability.access_graph`): a line between two
    rooms joined by a wall a door fits in, a ring on the front door's room (green: circulation,
    red: a private room); private rooms that
    border no circulation (en-suites aside) ringed in red."""
    ax = draw_plan(plan, ax, title=title)
    overlay_access(plan, ax)
    return ax


def overlay_access(plan: FloorPlan, ax) -> None:
    """`draw_access`'s marks on an axis the plan is drawn on."""
    from shapely.geometry import Polygon

    from ..knowledge.livability import CIRCULATION, access_graph, front_door_room, private_access
    graph = access_graph(plan)
    centre = [Polygon(r.polygon).representative_point() for r in plan.rooms]
    types = [r.type for r in plan.rooms]
    for i, near in graph.items():
        for j in near:
            if i < j:
                ax.plot([centre[i].x, centre[j].x], [centre[i].y, centre[j].y], color="#222222", linewidth=0.8,
                        alpha=0.7)
    private, reached, ensuite = private_access(types, graph)
    for i in range(len(types)):
        bad = i in private and i not in reached | ensuite
        ax.plot(centre[i].x, centre[i].y, "o", markersize=5 if bad else 3, markerfacecolor="white" if bad else "#222222",
                markeredgecolor="#c0392b" if bad else "#222222", markeredgewidth=1.5 if bad else 0.5)
    door = front_door_room(plan)
    if door is not None:
        ax.plot(centre[door].x, centre[door].y, "o", markersize=9, markerfacecolor="none",
                markeredgecolor="#1e8449" if types[door] in CIRCULATION else "#c0392b", markeredgewidth=1.5)
