"""What the notebooks show beyond plain drawing: rule annotations, the loss explorer, curves."""
from __future__ import annotations

import math

import matplotlib.pyplot as plt
import numpy as np
import torch

from . import tokens as tk
from .draw import draw_plan
from .ergonomics import ergonomic_cost
from .plan import METRES_PER_UNIT, FloorPlan, Room

TERM_COLOURS = {"entrance": "#d62728", "kitchen": "#2ca02c", "bathroom": "#1f77b4", "balcony": "#9467bd"}


def draw_ergonomics(plan: FloorPlan, ax=None, title: str | None = None):
    """The plan with each rule's assignment drawn as a segment between the closest points of the
    two rooms (or room and door), labelled with its length in metres."""
    from shapely.ops import nearest_points
    ax = draw_plan(plan, ax, title=title)
    cost = ergonomic_cost(plan)
    polys = plan.room_polygons()
    for i, j, d, term in cost.assignments:
        p, q = nearest_points(polys[i], plan.door_segment() if j < 0 else polys[j])
        col = TERM_COLOURS[term]
        ax.plot([p.x, q.x], [p.y, q.y], color=col, linewidth=1.5, marker="o", markersize=2)
        if d > 0:
            ax.text((p.x + q.x) / 2, (p.y + q.y) / 2, f"{d:.1f} m", color=col, fontsize=6,
                    ha="center", va="bottom", bbox=dict(facecolor="white", alpha=0.7, lw=0, pad=0.5))
    total = "no cost" if math.isnan(cost.total) else f"cost {cost.total:.2f} m"
    ax.set_title((title + "\n" if title else "") + total, fontsize=8)
    return ax


def vertex_gradients(plan: FloorPlan, beta: float = 10.0):
    """L_E of a plan (grid units), its four terms, and dL_E / d(vertex) for every room vertex."""
    from .loss import distance_matrix, loss_from_distances, unpack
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


def plot_loss_state(plan: FloorPlan, room: int = 0, dx: int = 0, dy: int = 0, beta: float = 10.0,
                    sigma: float = 1.0, gamma: float = 30.0):
    """Figure: the (moved) plan with -dL_E/dvertex arrows; the loss terms; v-bar for a toy
    two-peaked coordinate distribution under window sigma."""
    p = moved(plan, room, dx, dy)
    le, terms, grads = vertex_gradients(p, beta)
    fig, axes = plt.subplots(1, 3, figsize=(11, 3.6), gridspec_kw={"width_ratios": [1.3, 1, 1]})
    draw_plan(p, axes[0], title=f"room {room} ({p.rooms[room].type.label}) moved by ({dx}, {dy})")
    scale = 0
    for g in grads:
        scale = max(scale, float(np.abs(g).max()) if g.size else 0)
    for r, g in zip(p.rooms, grads):
        for (x, y), (gx, gy) in zip(r.polygon, g):
            if gx or gy:
                axes[0].arrow(x, y, -gx / scale * 12, -gy / scale * 12, head_width=2.5, color="black",
                              length_includes_head=True, alpha=0.8)
    alpha = 0.0 if math.isnan(le) else min(max(le / gamma, 0.0), 1.0)
    names = list(terms)
    vals = [0 if math.isnan(terms[n]) else terms[n] for n in names]
    axes[1].bar(names, vals, color=[TERM_COLOURS[n] for n in names])
    axes[1].set_ylabel("grid units")
    axes[1].set_title(f"L_E = {le:.2f} ({le * METRES_PER_UNIT:.2f} m), alpha = {alpha:.2f}", fontsize=9)
    axes[1].tick_params(axis="x", labelsize=7)
    v = np.arange(256)
    logit = -0.5 * ((v - 120) / 2.0) ** 2 + np.log(0.6)
    logit = np.logaddexp(logit, -0.5 * ((v - 126) / 2.0) ** 2 + np.log(0.4))
    w = np.exp(logit - (v - 120) ** 2 / (2 * sigma ** 2))
    vbar = float((w * v).sum() / w.sum())
    axes[2].plot(v[100:146], np.exp(logit[100:146]), label="P(v) (toy)")
    axes[2].axvline(vbar, color="k", linestyle="--", label=f"v-bar = {vbar:.2f}")
    axes[2].set_title(f"v-bar with sigma = {sigma}", fontsize=9)
    axes[2].legend(fontsize=7)
    fig.tight_layout()
    return fig


def loss_explorer(plan: FloorPlan):
    """ipywidgets: pick a room, move it, change beta / sigma / gamma; the figure updates."""
    import ipywidgets as w
    from IPython.display import display

    def show(room, dx, dy, beta, sigma, gamma):
        fig = plot_loss_state(plan, room, dx, dy, beta, sigma, gamma)
        display(fig)
        plt.close(fig)

    return w.interact(show, room=w.IntSlider(0, 0, len(plan.rooms) - 1),
                      dx=w.IntSlider(0, -40, 40), dy=w.IntSlider(0, -40, 40),
                      beta=w.FloatLogSlider(10, base=10, min=-1, max=2), sigma=w.FloatSlider(1.0, min=0.25, max=8),
                      gamma=w.FloatSlider(30, min=1, max=100))


def plot_curves(runs: dict[str, list[dict]], ax=None):
    """Training curves (CE, L_E, alpha) from metrics.jsonl records of several runs."""
    fig, axes = plt.subplots(1, 3, figsize=(11, 3)) if ax is None else (None, ax)
    for name, recs in runs.items():
        tr = [r for r in recs if "loss" in r and "step" in r]
        va = [r for r in recs if "val_ce" in r]
        steps = [r["step"] for r in tr]
        for k, key in enumerate(("ce", "le", "alpha")):
            axes[k].plot(steps, _smooth([r[key] for r in tr]), label=f"{name} train")
            if va:
                axes[k].plot([r["step"] for r in va], [r[f"val_{key}"] for r in va], "o--", label=f"{name} valid")
    for a, t in zip(axes, ("cross-entropy", "L_E (grid units)", "alpha")):
        a.set_title(t, fontsize=9)
        a.set_xlabel("step")
    axes[0].legend(fontsize=7)
    if fig:
        fig.tight_layout()
    return fig


def _smooth(v, k=10):
    v = np.asarray(v, float)
    if len(v) < k:
        return v
    ones = np.ones(k)   # a running mean that stays a mean at the ends
    return np.convolve(v, ones, mode="same") / np.convolve(np.ones_like(v), ones, mode="same")
