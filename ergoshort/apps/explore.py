"""What the notebooks show beyond plain drawing: rule annotations, the loss explorer, curves."""
from __future__ import annotations

import math

import matplotlib.pyplot as plt
import numpy as np
import torch

from ..core import tokens as tk
from ..io.draw import draw_plan, legend_handles
from .explain import TERM_COLOURS
from ..core.plan import METRES_PER_UNIT, FloorPlan, Room

def vertex_gradients(plan: FloorPlan, beta: float = 10.0):
    """L_E of a plan (grid units), its four terms, and dL_E / d(vertex) for every room vertex."""
    from ..training.loss import distance_matrix, loss_from_distances, unpack
    ids = torch.tensor([tk.encode_ids(plan)])
    pt = unpack(ids, torch.float64)
    pt.verts.requires_grad_(True)
    D, _ = distance_matrix(pt, beta)
    le, terms, ok = loss_from_distances(D, pt.types, beta)
    if bool(ok.any()):
        le.sum().backward()
        grad = pt.verts.grad[0]
    else:
        grad = torch.zeros_like(pt.verts[0])
    names = ("entrance", "kitchen", "bathroom", "balcony")
    term_vals = {n: (float(terms[0, k].detach()) if ok[0, k] else math.nan) for k, n in enumerate(names)}
    per_room = [grad[r, :len(room.polygon)].numpy() for r, room in enumerate(plan.rooms)]
    return (float(le[0].detach()) if ok.any() else math.nan), term_vals, per_room


def moved(plan: FloorPlan, room: int, dx: int, dy: int) -> FloorPlan:
    rooms = list(plan.rooms)
    r = rooms[room]
    rooms[room] = Room(r.type, tuple((min(max(x + dx, 0), 255), min(max(y + dy, 0), 255)) for x, y in r.polygon))
    return plan.replace(rooms=tuple(rooms))


TERM_NAMES = ("entrance", "kitchen", "bathroom", "balcony")


def overlaps(plan: FloorPlan, room: int) -> list[tuple[int, float]]:
    """(other room, shared area in m2) for each room that `room` overlaps."""
    polys = plan.room_polygons()
    out = []
    for k, other in enumerate(polys):
        if k != room and polys[room].is_valid and other.is_valid:
            area = polys[room].intersection(other).area * METRES_PER_UNIT ** 2
            if area > 1e-9:
                out.append((k, area))
    return out


def auto_arrow_scale(plan: FloorPlan, grads, share: float = 0.12) -> float:
    """Grid units per unit of gradient that draw the strongest pull `share` of the plan's size."""
    xs, ys = [x for x, _ in plan.boundary], [y for _, y in plan.boundary]
    size = max(max(xs) - min(xs), max(ys) - min(ys), 1)
    strongest = max((math.hypot(gx, gy) for g in grads for gx, gy in g), default=0.0)
    return share * size / strongest if strongest > 0 else 0.0


def plot_loss_state(plan: FloorPlan, room: int = 0, dx: int = 0, dy: int = 0, beta: float = 10.0,
                    sigma: float = 1.0, gamma: float = 30.0, arrow_scale: float | None = None):
    """Figure: the plan with one room moved and -dL_E/dvertex drawn at every vertex (arrow length
    `arrow_scale` grid units per unit of gradient; by default the strongest pull is drawn an
    eighth of the plan's size and the others in proportion); each rule's share of L_E (the
    shares add up to L_E; rules that do not apply are marked); v-bar for a toy two-peaked
    coordinate distribution under window sigma. A room moved onto another shows the overlap in
    red. Axes stay fixed while the room moves, so successive states can be compared."""
    from matplotlib.patches import Patch
    p = moved(plan, room, dx, dy)
    le, terms, grads = vertex_gradients(p, beta)
    fig, axes = plt.subplots(1, 3, figsize=(12, 4.2), gridspec_kw={"width_ratios": [1.6, 1, 1]})
    hits = _moved_room_panel(axes[0], plan, p, room, (dx, dy), grads, arrow_scale)
    _shares_panel(axes[1], le, terms, gamma)
    _vbar_panel(axes[2], sigma)
    extra = [Patch(facecolor="none", edgecolor="#B22222", hatch="xxx", label="overlap")] if hits else []
    fig.legend(handles=legend_handles(sorted({r.type for r in p.rooms})) + extra, loc="lower center", ncol=9,
               fontsize=7, frameon=False)
    fig.tight_layout(rect=(0, 0.07, 1, 1))
    return fig


def _moved_room_panel(ax, plan: FloorPlan, p: FloorPlan, room: int, by, grads, arrow_scale) -> list:
    """The plan `p` (`plan` with `room` moved `by`), overlaps hatched red, -dL_E/dvertex as
    arrows, on axes fixed to `plan`'s; returns the overlaps."""
    hits = overlaps(p, room)
    clash = ("\noverlaps " + ", ".join(f"room {k} ({a:.1f} m²)" for k, a in hits)) if hits else ""
    draw_plan(p, ax, title=f"room {room} ({p.rooms[room].type.label}) moved by ({by[0]}, {by[1]}) grid units{clash}")
    if hits:
        ax.title.set_color("#B22222")
        polys = p.room_polygons()
        for k, _ in hits:
            shared = polys[room].intersection(polys[k])
            for part in getattr(shared, "geoms", [shared]):
                if part.geom_type == "Polygon":
                    ax.fill(*part.exterior.xy, facecolor="none", edgecolor="#B22222", hatch="xxx", linewidth=1.2)
    xs = [x for x, _ in plan.boundary]
    ys = [y for _, y in plan.boundary]
    ax.set_xlim(min(xs) - 45, max(xs) + 45)          # room for a room moved up to 40 units
    ax.set_ylim(max(ys) + 45, min(ys) - 45)
    scale = auto_arrow_scale(p, grads) if arrow_scale is None else arrow_scale
    for r, g in zip(p.rooms, grads):
        for (x, y), (gx, gy) in zip(r.polygon, g):
            length = math.hypot(gx, gy) * scale
            if length > 0.5:
                ax.arrow(x, y, -gx * scale, -gy * scale, head_width=min(4.0, 0.3 * length),
                         color="black", length_includes_head=True, alpha=0.8)
    return hits


def _shares_panel(ax, le: float, terms: dict, gamma: float) -> None:
    """Each rule's share of L_E as a bar (those that do not apply marked), and alpha."""
    applies = [not math.isnan(terms[n]) for n in TERM_NAMES]
    n_apply = max(sum(applies), 1)
    shares = [terms[n] / n_apply if a else 0.0 for n, a in zip(TERM_NAMES, applies)]
    bars = ax.bar(TERM_NAMES, shares, color=[TERM_COLOURS[n] if a else "#FFFFFF" for n, a in zip(TERM_NAMES, applies)],
                  edgecolor=["none" if a else "#999999" for a in applies], hatch=None)
    for bar, a in zip(bars, applies):
        if not a:
            ax.text(bar.get_x() + bar.get_width() / 2, 0.5, "does not\napply", ha="center", va="bottom",
                    fontsize=7, color="#777777")
    ax.set_ylim(0, max(40.0, 1.15 * max(shares)))
    ax.set_ylabel("share of L_E (grid units)")
    alpha = 0.0 if math.isnan(le) else min(max(le / gamma, 0.0), 1.0)
    le_txt = "no rule applies" if math.isnan(le) else f"L_E = {le:.2f} ({le * METRES_PER_UNIT:.2f} m) = sum of bars"
    ax.set_title(f"{le_txt}\nalpha = clamp(L_E / gamma, 0, 1) = {alpha:.2f}", fontsize=8)
    ax.tick_params(axis="x", labelsize=7)


def _vbar_panel(ax, sigma: float) -> None:
    """v-bar of a toy two-peaked coordinate distribution under window sigma."""
    v = np.arange(256)
    logit = -0.5 * ((v - 120) / 2.0) ** 2 + np.log(0.6)
    logit = np.logaddexp(logit, -0.5 * ((v - 126) / 2.0) ** 2 + np.log(0.4))
    w = np.exp(logit - (v - 120) ** 2 / (2 * sigma ** 2))
    vbar = float((w * v).sum() / w.sum())
    ax.plot(v[100:146], np.exp(logit[100:146]), label="P(v), a toy distribution")
    ax.axvline(vbar, color="k", linestyle="--", label=f"v-bar = {vbar:.2f}")
    ax.set_ylim(0, 0.7)
    ax.set_xlabel("coordinate v (grid units)")
    ax.set_title(f"v-bar with sigma = {sigma:g} grid units", fontsize=9)
    ax.legend(fontsize=7, loc="upper right")


def loss_explorer(plan: FloorPlan, room: int = 0, beta: float = 10.0, sigma: float = 1.0, gamma: float = 30.0):
    """ipywidgets: choose a room by name, move it, change beta / sigma / gamma; the figure is
    redrawn in place. Starts exactly at the given values. The first state is drawn as a plain
    output (a display that the controls update), so a notebook executed without a browser keeps
    a picture of it. Returns nothing (no stray repr under the cell)."""
    import ipywidgets as w
    from IPython.display import display
    style = {"description_width": "220px"}
    layout = w.Layout(width="520px")
    controls = {
        "room": w.Dropdown(options=[(f"{i}: {r.type.label}", i) for i, r in enumerate(plan.rooms)],
                           value=min(max(room, 0), len(plan.rooms) - 1), description="room to move", style=style,
                           layout=w.Layout(width="420px")),
        "dx": w.IntSlider(0, -40, 40, description="move x (grid units)", style=style, layout=layout),
        "dy": w.IntSlider(0, -40, 40, description="move y (grid units)", style=style, layout=layout),
        "beta": w.FloatLogSlider(beta, base=10, min=-1, max=2, step=0.05,
                                 description="beta: softmin temperature", style=style, layout=layout),
        "sigma": w.FloatSlider(sigma, min=0.25, max=8, step=0.25,
                               description="sigma: v-bar window (grid units)", style=style, layout=layout),
        "gamma": w.FloatSlider(gamma, min=1, max=100, step=1,
                               description="gamma: alpha scale (grid units)", style=style, layout=layout),
    }

    def render():
        fig = plot_loss_state(plan, **{k: c.value for k, c in controls.items()})
        plt.close(fig)
        return fig

    display(w.VBox(list(controls.values())))
    handle = display(render(), display_id=True)

    resetting = []

    def redraw(_change):
        if not resetting:
            handle.update(render())

    def new_room(_change):
        """Another room starts where it is: the old room's offset is not carried over."""
        resetting.append(True)
        controls["dx"].value = controls["dy"].value = 0
        resetting.clear()
        handle.update(render())

    for name, c in controls.items():
        c.observe(new_room if name == "room" else redraw, names="value")


def plot_curves(runs: dict[str, list[dict]], ax=None):
    """Training curves (CE, L_E, alpha) from metrics.jsonl records of several runs."""
    fig, axes = plt.subplots(1, 3, figsize=(11, 3)) if ax is None else (None, ax)
    skipped = {1: [], 2: []}
    for i, (name, recs) in enumerate(runs.items()):
        colour = f"C{i}"                       # one colour per run in every panel
        tr = [r for r in recs if "loss" in r and "step" in r]
        va = [r for r in recs if "val_ce" in r]
        steps = [r["step"] for r in tr]
        for k, key in enumerate(("ce", "le", "alpha")):
            values = [r.get(key, 0.0) for r in tr]
            if k and not any(values):          # a run that does not compute L_E (the ce objective)
                skipped[k].append(name)
                continue
            axes[k].plot(steps, _smooth(values), color=colour, label=f"{name} train")
            if va:
                axes[k].plot([r["step"] for r in va], [r.get(f"val_{key}", math.nan) for r in va], "o--",
                             color=colour, alpha=0.6, label=f"{name} valid")
    titles = ("cross-entropy", "L_E, the ergonomic loss", "alpha = clamp(L_E / gamma, 0, 1)")
    ylabels = ("cross-entropy (nats per token)", "L_E (grid units)", "alpha, the weight of L_E")
    for k, (a, t, y) in enumerate(zip(axes, titles, ylabels)):
        a.set_title(t, fontsize=9)
        a.set_xlabel("step")
        a.set_ylabel(y, fontsize=8)
        if skipped.get(k):
            a.text(0.98, 0.02, f"not computed by {', '.join(skipped[k])}", transform=a.transAxes, ha="right",
                   va="bottom", fontsize=7, color="#666666")
        if a.lines:
            a.legend(fontsize=7)
    if fig:
        fig.tight_layout()
    return fig


def _smooth(v, k=10):
    v = np.asarray(v, float)
    if len(v) < k:
        return v
    ones = np.ones(k)   # a running mean that stays a mean at the ends
    return np.convolve(v, ones, mode="same") / np.convolve(np.ones_like(v), ones, mode="same")
