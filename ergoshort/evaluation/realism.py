"""How much generated plans look like the real ones of the same prompts (docs/evaluation.md).

The layout-generation literature's measures, computed the same way for every plan file:

- `room_graph`: rooms as nodes with their type, an edge where two rooms share a wall at least a
  door's width long, and the front door as a node joined to the room it opens into
  (House-GAN's and Graph2Plan's bubble diagrams).
- `graph_distance`: the graph edit distance between two room graphs with networkx, type-aware
  (a node changes type at cost 1, a node or an edge comes or goes at cost 1), within a time limit
  per pair; a pair that reaches it counts as a timeout and keeps the best distance found.
- `type_raster`: the room type of every grid cell, exact on the 256 grid, for IoU per type.
- `realism`: per plan file against its prompts' real plans: the distances, the recall of the real
  plans' room types, the counts per type, the IoU per type, and the Wasserstein distances between
  the distributions of room areas and aspect ratios.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Sequence

import numpy as np

from ..core.plan import METRES_PER_UNIT, FloorPlan, RoomType

DOOR_WIDTH_M = 0.8          # a shared wall shorter than a door leaf cannot hold a door
GED_TIMEOUT_S = 0.05
DOOR = "door"
TYPE_NAMES = [t.name.lower() for t in RoomType]


def _edges(plan: FloorPlan, vertical: bool) -> np.ndarray:
    """(k, 4) int: the rooms' axis-parallel edges as (line, start, end, room), start < end; a
    vertical edge's line is its x, a horizontal one's its y."""
    out = []
    for i, r in enumerate(plan.rooms):
        pts = r.polygon
        for (x0, y0), (x1, y1) in zip(pts, pts[1:] + pts[:1]):
            if vertical and x0 == x1 and y0 != y1:
                out.append((x0, min(y0, y1), max(y0, y1), i))
            elif not vertical and y0 == y1 and x0 != x1:
                out.append((y0, min(x0, x1), max(x0, x1), i))
    return np.asarray(out, dtype=np.int64).reshape(-1, 4)


def shared_walls(plan: FloorPlan) -> np.ndarray:
    """(rooms, rooms) grid units of wall each pair of rooms shares (rooms are rectilinear)."""
    n = len(plan.rooms)
    out = np.zeros((n, n))
    for vertical in (True, False):
        e = _edges(plan, vertical)
        if not len(e):
            continue
        same = e[:, None, 0] == e[None, :, 0]
        overlap = np.minimum(e[:, None, 2], e[None, :, 2]) - np.maximum(e[:, None, 1], e[None, :, 1])
        w = np.where(same & (e[:, None, 3] != e[None, :, 3]), np.maximum(overlap, 0), 0)
        np.add.at(out, (e[:, None, 3].repeat(len(e), 1), e[None, :, 3].repeat(len(e), 0)), w)
    return out


def room_graph(plan: FloorPlan, door_width_m: float = DOOR_WIDTH_M):
    """The plan's room-adjacency graph (networkx): node i is room i with attribute `type` (its
    `RoomType` value); node "door" (type -1) is joined to the room whose wall holds most of the
    front door."""
    import networkx as nx
    g = nx.Graph()
    for i, r in enumerate(plan.rooms):
        g.add_node(i, type=int(r.type))
    walls = shared_walls(plan)
    least = door_width_m / METRES_PER_UNIT - 1e-9
    g.add_edges_from((int(i), int(j)) for i, j in zip(*np.nonzero(np.triu(walls >= least, 1))))
    g.add_node(DOOR, type=-1)
    (ax, ay), (bx, by) = plan.door.points
    vertical = ax == bx
    e = _edges(plan, vertical)
    if len(e):
        line, lo, hi = (ax, min(ay, by), max(ay, by)) if vertical else (ay, min(ax, bx), max(ax, bx))
        touch = np.where(e[:, 0] == line, np.maximum(np.minimum(e[:, 2], hi) - np.maximum(e[:, 1], lo), 0), 0)
        if touch.max() > 0:
            g.add_edge(DOOR, int(e[int(np.argmax(touch)), 3]))
    return g


def _types(g) -> list:
    return [g.nodes[n]["type"] for n in g]


def ged_lower_bound(a, b) -> float:
    """No edit path costs less: the nodes no type-preserving match can pair, and the edge-count gap."""
    from collections import Counter
    same = sum((Counter(_types(a)) & Counter(_types(b))).values())
    return float(max(len(a), len(b)) - same + abs(a.number_of_edges() - b.number_of_edges()))


def ged_upper_bound(a, b) -> float:
    """The cost of one edit path: nodes matched by an assignment on type and degree (Riesen and
    Bunke's bipartite approximation), front door to front door, then every edge the match leaves
    unpaired deleted or inserted."""
    from scipy.optimize import linear_sum_assignment
    na, nb = list(a), list(b)
    n, m, big = len(na), len(nb), 1e6
    cost = np.full((n + m, n + m), big)
    cost[n:, m:] = 0.0
    for i, u in enumerate(na):
        cost[i, m + i] = 1 + a.degree(u) / 2                       # delete u
        for j, v in enumerate(nb):
            if (u == DOOR) == (v == DOOR):
                cost[i, j] = float(a.nodes[u]["type"] != b.nodes[v]["type"]) + abs(a.degree(u) - b.degree(v)) / 2
    for j, v in enumerate(nb):
        cost[n + j, j] = 1 + b.degree(v) / 2                       # insert v
    rows, cols = linear_sum_assignment(cost)
    match = {na[i]: nb[j] for i, j in zip(rows, cols) if i < n and j < m}
    nodes = sum(float(a.nodes[u]["type"] != b.nodes[v]["type"]) for u, v in match.items()) + (n - len(match)) + \
        (m - len(match))
    kept = sum(1 for u, v in a.edges if u in match and v in match and b.has_edge(match[u], match[v]))
    return nodes + (a.number_of_edges() - kept) + (b.number_of_edges() - kept)


def graph_distance(a, b, timeout_s: float = GED_TIMEOUT_S) -> tuple[float, bool]:
    """(graph edit distance, timed out) between two room graphs, front door mapped to front door.
    The exact search starts from `ged_upper_bound` and is skipped where that meets
    `ged_lower_bound`; a search that reaches `timeout_s` keeps the best distance found."""
    import networkx as nx
    lo, hi = ged_lower_bound(a, b), ged_upper_bound(a, b)
    if hi <= lo:
        return hi, False
    roots = (DOOR, DOOR) if DOOR in a and DOOR in b else None
    t = time.perf_counter()
    d = nx.graph_edit_distance(a, b, node_subst_cost=lambda x, y: float(x["type"] != y["type"]),
                               node_del_cost=lambda x: 1.0, node_ins_cost=lambda x: 1.0,
                               edge_subst_cost=lambda x, y: 0.0, edge_del_cost=lambda x: 1.0,
                               edge_ins_cost=lambda x: 1.0, roots=roots, upper_bound=hi, timeout=timeout_s)
    timed_out = time.perf_counter() - t >= timeout_s
    return min(float(d) if d is not None else hi, hi), timed_out


def type_raster(plan: FloorPlan, size: int = 256) -> np.ndarray:
    """(size, size) int8: 1 + the type of the room holding each sampled cell's centre, 0 outside
    every room. Exact for rectilinear rooms on the 256 grid (even-odd fill by vertical edges);
    below 256, one cell in every (256 // size) along each axis is sampled."""
    step = max(256 // size, 1)
    n, off = 256 // step, step // 2 + 0.5             # sampled cell k has its centre at step * k + off
    below = lambda v: min(max(math.ceil((v - off) / step), 0), n)  # noqa: E731  (samples left of / above v)
    out = np.zeros((n, n), np.int8)
    for r in plan.rooms:
        inside = np.zeros((n, n), bool)
        pts = r.polygon
        for (x0, y0), (x1, y1) in zip(pts, pts[1:] + pts[:1]):
            if x0 == x1 and y0 != y1:
                lo, hi = sorted((y0, y1))
                inside[below(lo):below(hi), :below(x0)] ^= True
        out[inside] = int(r.type) + 1
    return out


def raster_iou(a: np.ndarray, b: np.ndarray) -> float:
    """Cells where both rasters hold the same room type over cells where either holds a room."""
    union = (a > 0) | (b > 0)
    n = int(union.sum())
    return float(((a == b) & (a > 0)).sum()) / n if n else 1.0


def _aspect(polygon) -> float:
    xs, ys = [p[0] for p in polygon], [p[1] for p in polygon]
    w, h = max(xs) - min(xs), max(ys) - min(ys)
    return max(w, h) / min(w, h) if min(w, h) > 0 else math.inf


@dataclass
class _Rooms:
    """Per-room samples of one side (generated or real) for the distribution distances."""
    area: list
    aspect: list
    by_type: dict

    @classmethod
    def of(cls, plans: Sequence[FloorPlan]) -> "_Rooms":
        area, aspect, by_type = [], [], {}
        for p in plans:
            for r in p.rooms:
                pts = r.polygon
                a = abs(sum(x0 * y1 - x1 * y0 for (x0, y0), (x1, y1) in zip(pts, pts[1:] + pts[:1]))) / 2 \
                    * METRES_PER_UNIT ** 2
                area.append(a)
                aspect.append(min(_aspect(r.polygon), 20.0))      # a sliver counts as 20:1
                by_type.setdefault(TYPE_NAMES[r.type], []).append(a)
        return cls(area, aspect, by_type)


def _wasserstein(u, v) -> float | None:
    from scipy.stats import wasserstein_distance
    return float(wasserstein_distance(u, v)) if len(u) and len(v) else None


def pairs(plans: Sequence[FloorPlan | None], truth: Sequence[FloorPlan]) -> tuple[list, int]:
    """(generated plan, real plan) for every parsed plan whose id is a prompt's, and how many
    parsed plans had an id no prompt has."""
    by_id = {t.id: t for t in truth}
    got = [(p, by_id[p.id]) for p in plans if p is not None and p.id in by_id]
    return got, sum(p is not None and p.id not in by_id for p in plans)


def _distance(pair_and_timeout):
    (a, b), timeout_s = pair_and_timeout
    return graph_distance(a, b, timeout_s)


def distances(graph_pairs: list, timeout_s: float = GED_TIMEOUT_S, workers: int | None = None,
              progress: bool = False) -> list[tuple[float, bool]]:
    """`graph_distance` of every pair, over `workers` processes (default: the CPU count, at most 8;
    a pair's time limit is its own wall time, so each worker needs a core)."""
    import os

    from tqdm.auto import tqdm
    workers = workers or min(os.cpu_count() or 1, 8)
    jobs = [(p, timeout_s) for p in graph_pairs]
    bar = dict(total=len(jobs), desc="graph edit distances", unit="pair", disable=not progress)
    if workers < 2 or len(jobs) < 200:
        return [_distance(j) for j in tqdm(jobs, **bar)]
    import multiprocessing
    with multiprocessing.get_context("spawn").Pool(workers) as pool:
        return list(tqdm(pool.imap(_distance, jobs, chunksize=32), **bar))


def realism(plans: Sequence[FloorPlan | None], truth: Sequence[FloorPlan], timeout_s: float = GED_TIMEOUT_S,
            progress: bool = False, workers: int | None = None) -> dict:
    """The realism measures of generated plans against the real plans of the same prompts
    (docs/evaluation.md defines each key)."""
    matched, unmatched = pairs(plans, truth)
    found = distances([(room_graph(g), room_graph(r)) for g, r in matched], timeout_s, workers, progress)
    geds, timeouts = [d for d, _ in found], sum(slow for _, slow in found)
    hit, want, count_err = 0, 0, []
    iou_by_type: dict[str, list] = {n: [] for n in TYPE_NAMES}
    iou_all = []
    for gen, real in matched:
        tg, tr = {r.type for r in gen.rooms}, {r.type for r in real.rooms}
        hit, want = hit + len(tg & tr), want + len(tr)
        cg, cr = np.bincount([r.type for r in gen.rooms], minlength=len(RoomType)), \
            np.bincount([r.type for r in real.rooms], minlength=len(RoomType))
        count_err.append(int(np.abs(cg - cr).sum()))
        ra, rb = type_raster(gen, 64), type_raster(real, 64)
        iou_all.append(raster_iou(ra, rb))
        for t in tg | tr:
            a, b = ra == t + 1, rb == t + 1
            iou_by_type[TYPE_NAMES[t]].append(float((a & b).sum()) / max(int((a | b).sum()), 1))
    gen_rooms, real_rooms = _Rooms.of([g for g, _ in matched]), _Rooms.of([r for _, r in matched])
    counts = {n: [round(float(np.mean([sum(r.type == t for r in g.rooms) for g, _ in matched])), 3) if matched else None,
                  round(float(np.mean([sum(r.type == t for r in r_.rooms) for _, r_ in matched])), 3) if matched else None]
              for t, n in zip(RoomType, TYPE_NAMES)}
    hist = np.bincount(np.minimum(np.round(geds).astype(int), 20), minlength=21).tolist() if geds else []
    return {
        "realism_plans": len(matched), "realism_unmatched": unmatched,
        "ged_mean": float(np.mean(geds)) if geds else None,
        "ged_median": float(np.median(geds)) if geds else None,
        "ged_hist": hist, "ged_timeouts": timeouts, "ged_timeout_s": timeout_s,
        "type_recall_pct": 100.0 * hit / want if want else None,
        "type_counts": counts, "count_abs_error_mean": float(np.mean(count_err)) if count_err else None,
        "iou_pct": 100.0 * float(np.mean(iou_all)) if iou_all else None,
        "type_iou_pct": {n: (100.0 * float(np.mean(v)) if v else None) for n, v in iou_by_type.items()},
        "area_wasserstein_m2": _wasserstein(gen_rooms.area, real_rooms.area),
        "aspect_wasserstein": _wasserstein(gen_rooms.aspect, real_rooms.aspect),
        "area_wasserstein_by_type_m2": {n: _wasserstein(gen_rooms.by_type.get(n, []), real_rooms.by_type.get(n, []))
                                        for n in TYPE_NAMES},
    }


def room_samples(plans: Sequence[FloorPlan | None]) -> dict:
    """Every room's area (m2) and aspect ratio, for the histograms of notebook 09."""
    r = _Rooms.of([p for p in plans if p is not None])
    return {"area_m2": r.area, "aspect": r.aspect}


REALISM_ROWS = [("realism_plans", "Plans measured"), ("ged_mean", "Room-graph edit distance"), ("ged_timeouts", "GED pairs at the time limit"),
                ("type_recall_pct", "Room-type recall [%]"), ("iou_pct", "Room-type IoU [%]"),
                ("count_abs_error_mean", "Room-count error per plan"),
                ("area_wasserstein_m2", "Room-area Wasserstein [m²]"), ("aspect_wasserstein", "Aspect-ratio Wasserstein")]


def format_realism(results: dict[str, dict], fmt: str = "text") -> str:
    """The realism rows x one column per named result."""
    names = list(results)
    rows = [[label] + [_cell(results[n].get(k)) for n in names] for k, label in REALISM_ROWS]
    if fmt == "markdown":
        head = "| Measure | " + " | ".join(names) + " |"
        return "\n".join([head, "|" + "---|" * (len(names) + 1)] + ["| " + " | ".join(r) + " |" for r in rows])
    width = max(len(r[0]) for r in rows) + 2
    cols = [max(len(n), 8) + 2 for n in names]
    lines = ["Measure".ljust(width) + "".join(n.rjust(c) for n, c in zip(names, cols))]
    lines += [r[0].ljust(width) + "".join(v.rjust(c) for v, c in zip(r[1:], cols)) for r in rows]
    return "\n".join(lines)


def _cell(v) -> str:
    if v is None:
        return "-"
    return str(v) if isinstance(v, int) else f"{v:.2f}"
