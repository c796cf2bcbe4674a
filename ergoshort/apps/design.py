"""From a drawing to drawings: an outline read from DXF, GeoJSON, SVG or IFC (`importer`), put
on the grid (`fitting`), planned by a model under the constrained decoder, and written back to
every export format in the source file's own frame, with a PNG and the JSON Lines."""
from __future__ import annotations

import json
import math
import sys
from pathlib import Path

from ..io.export import FORMATS, ExportError, export_plans, refuse_existing, safe_name, targets
from dataclasses import dataclass

from ..io.fitting import DEFAULT_TOLERANCE_M, DoorSpec, Fit, Outline, OutlineError, clean_ring, fit
from ..io.importer import read_outline
from ..core.plan import FloorPlan, atomic_write

DOOR_WIDTH_M = 0.9      # a proposed front door's width
DOOR_PROPOSALS = 4      # candidate doors tried where the drawing has none: the middle of the longest edges
MIN_DOOR_EDGE_M = 1.5   # an edge shorter than this is a jamb or a corner, not a front door's wall


@dataclass(frozen=True)
class Proposals:
    """An outline whose drawing gives no front door (`why`), fitted once per candidate door."""
    fits: tuple
    specs: tuple
    why: str

    @property
    def first(self) -> Fit:
        return self.fits[0]

    def report(self) -> str:
        """The fitting steps every candidate door shares (each fit's last step is its door)."""
        f = self.first
        return "\n".join([*f.steps[:-1], *(f"warning: {w}" for w in f.warnings)])


def fit_file(path, layer: str | None = None, door: str | DoorSpec | None = None, scale: float | None = None,
             tolerance_m: float = DEFAULT_TOLERANCE_M, pick: int | None = None, propose: bool = False):
    """Read and fit one outline; the prompt is named after the file, and after the candidate
    (layer, storey, feature, element, or number) chosen from it, so that two outlines of one file
    do not write over each other's plans in one folder. With `propose`, an outline whose drawing
    has no usable front door and no `door` by hand gives `Proposals` (the model chooses)."""
    spec = DoorSpec.parse(door) if isinstance(door, str) else door
    outline = read_outline(path, layer, scale, pick)
    stem = Path(path).stem
    chosen = layer if layer is not None else None if pick is None else str(pick)
    name = stem if chosen is None else safe_name(f"{stem}-{chosen}", stem)
    try:
        if propose and spec is None and outline.door is None and (outline.door_unsure or not outline.door_problem):
            return door_proposals(outline, tolerance_m, name)
        return fit(outline, tolerance_m, spec, name=name)
    except OutlineError as e:
        raise OutlineError(f"{path}: {e}") from None


def door_proposals(outline: Outline, tolerance_m: float, name: str) -> Proposals:
    """A door in the middle of each of the longest edges (at least MIN_DOOR_EDGE_M long) that
    fits on the grid, up to DOOR_PROPOSALS of them."""
    ring, k = clean_ring(outline.ring), outline.unit_m
    length = [math.dist(a, b) * k for a, b in zip(ring, ring[1:] + ring[:1])]
    fits, specs, last = [], [], None
    for i in sorted(range(len(ring)), key=lambda i: -length[i]):
        if length[i] < MIN_DOOR_EDGE_M or len(fits) == DOOR_PROPOSALS:
            break
        spec = DoorSpec(i, round((length[i] - DOOR_WIDTH_M) / 2, 3), DOOR_WIDTH_M)
        try:
            fits.append(fit(outline, tolerance_m, spec, name=name))
            specs.append(spec)
        except OutlineError as e:
            last = e
    if not fits:
        raise last or OutlineError(f"no front door drawn and no edge of {MIN_DOOR_EDGE_M:g} m or more to put one on")
    why = outline.door_problem or "the drawing has no front door"
    return Proposals(tuple(fits), tuple(specs), why)


def choose_door(model, proposals: Proposals) -> tuple[Fit, str]:
    """The candidate door whose one constrained greedy plan ranks best (`best_of.ranked`: valid,
    livable, covered, then cost), and a line saying where it went and why."""
    from ..decoding.best_of import ranked
    from ..generation.generate import generate
    recs = generate(model, [f.prompt for f in proposals.fits], decoding="constrained", progress=False)
    best = ranked(recs)[0]
    i = next(j for j, r in enumerate(recs) if r is best)
    s = proposals.specs[i]
    tried = ", ".join(str(sp.edge) for sp in proposals.specs)
    return proposals.fits[i], (f"note: {proposals.why}: the front door is proposed on edge {s.edge}, {s.offset_m:g} m "
                               f"from its first vertex, {s.width_m:g} m wide (the best constrained plan of "
                               f"{len(proposals.specs)} doors, on edges {tried}); --door EDGE:OFFSET overrides")


def alternatives(fitted: Fit, plans: int) -> list[FloorPlan]:
    """The prompt once per plan asked for, named NAME-1, NAME-2, ..."""
    return [fitted.prompt.replace(id=f"{fitted.prompt.id}-{i + 1}") for i in range(plans)]


def design(model, fitted: Fit, plans: int = 3, samples: int = 8, seed: int = 0, progress: bool = True) -> list:
    """`plans` plans for the outline, each the best of `samples` constrained draws (one
    constrained greedy plan with `samples` 1), best first by best of N's own rule
    (`decoding.best_of.ranked`), renamed so that -1 is the best."""
    from ..generation.generate import generate
    prompts = alternatives(fitted, plans)
    decoding = "constrained" if samples == 1 else "constrained-sample"
    recs = generate(model, prompts, decoding=decoding, samples=samples, seed=seed, progress=progress)
    from dataclasses import replace

    from ..decoding.best_of import ranked
    return [replace(r, id=p.id, plan=r.plan and r.plan.replace(id=p.id)) for r, p in zip(ranked(recs), prompts)]


def outputs(stem: str, out: Path, plans: list[FloorPlan]) -> dict:
    """Every file `write` makes, by kind."""
    files = {fmt: targets(plans, out, fmt) for fmt in FORMATS}
    files["jsonl"] = [out / f"{stem}.jsonl"]
    files["png"] = [out / f"{stem}.png"]
    files["fit"] = [out / f"{stem}-fit.json"]
    return files


def write(fitted: Fit, records: list, out, force: bool = False, formats=FORMATS) -> list[Path]:
    """The plans in each format in the source's frame, the JSON Lines, a PNG, and the fit's
    report; nothing is written if any target exists and `force` is not set."""
    from ..io.draw import save_figure
    from ..generation.generate import write_generated
    out = Path(out)
    plans = [r.plan for r in records if r.plan is not None]
    files = outputs(fitted.prompt.id, out, plans)
    skipped = set(FORMATS) - set(formats)
    refuse_existing([p for kind, ps in files.items() if kind not in skipped for p in ps], force)
    out.mkdir(parents=True, exist_ok=True)
    written = []
    for fmt in formats:
        try:
            written += export_plans(plans, out, fmt, frame=fitted.frame, force=force)
        except ExportError as e:
            print(f"note: {e}", file=sys.stderr)
    written.append(write_generated(files["jsonl"][0], records))
    written += save_figure(figure(fitted, records), files["png"][0])
    written.append(atomic_write(files["fit"][0], [json.dumps(fit_record(fitted), indent=1) + "\n"]))
    return written


def fit_record(fitted: Fit) -> dict:
    f = fitted.frame
    return {"prompt": fitted.prompt.to_dict(), "steps": list(fitted.steps), "warnings": list(fitted.warnings),
            "max_move_cm": fitted.max_move_cm, "rotation_deg": fitted.angle_deg,
            "frame": {"matrix": list(f.matrix) if f.matrix else None, "unit": f.unit, "unit_m": f.unit_m,
                      "metres_per_grid_unit": f.scale}}


def figure(fitted: Fit, records: list):
    """The source outline with the fitted one over it, then each plan titled with its checks."""
    import matplotlib.pyplot as plt

    from .demo import checks
    from ..io.draw import add_legend, draw_plan
    n = len(records) + 1
    fig, axes = plt.subplots(1, n, figsize=(2.8 * n, 3.4), squeeze=False)
    draw_fit(fitted, axes[0, 0])
    for ax, rec in zip(axes[0, 1:], records):
        if rec.plan is None:
            ax.axis("off")
            ax.set_title(f"{rec.id}\nno plan ({rec.code})", fontsize=8)
        else:
            draw_plan(rec.plan, ax, title=f"{rec.id}\n{checks(rec.plan)}")
            ax.title.set_fontsize(8)
    add_legend(fig, [r.plan for r in records if r.plan is not None], bottom=0.02)
    return fig


MAX_EDGE_LABELS = 120     # a drawing's walls; a traced or curved outline has thousands of edges


def labelled_edges(edges) -> list[int]:
    """The edges whose numbers are drawn: all of them, or the longest MAX_EDGE_LABELS (a front
    door is on a wall, not on a 2 cm facet), in order."""
    if len(edges) <= MAX_EDGE_LABELS:
        return list(range(len(edges)))
    length = [abs(x1 - x0) + abs(y1 - y0) for (x0, y0), (x1, y1) in edges]
    return sorted(sorted(range(len(edges)), key=lambda i: -length[i])[:MAX_EDGE_LABELS])


def draw_fit(fitted: Fit, ax):
    """The outline as read (metres, y up, grey) and the snapped grid outline mapped back onto it
    (black), the door in red, edges numbered as --door counts them."""
    from matplotlib.patches import Polygon as MplPolygon

    from ..io.draw import DOOR_COLOR
    src = list(fitted.source_m)
    k = fitted.frame.unit_m
    back = [tuple(v * k for v in fitted.frame.point(p)) for p in fitted.prompt.boundary]
    ax.add_patch(MplPolygon(src, closed=True, facecolor="#dddddd", edgecolor="#888888", linewidth=3))
    ax.add_patch(MplPolygon(back, closed=True, fill=False, edgecolor="black", linewidth=1))
    (ax_, ay), (bx, by) = (tuple(v * k for v in fitted.frame.point(p)) for p in fitted.prompt.door.points)
    ax.plot([ax_, bx], [ay, by], color=DOOR_COLOR, linewidth=4, solid_capstyle="butt")
    edges = list(zip(src, src[1:] + src[:1]))
    for i in labelled_edges(edges):
        (x0, y0), (x1, y1) = edges[i]
        ax.text((x0 + x1) / 2, (y0 + y1) / 2, str(i), fontsize=7, ha="center", va="center", color="#444444",
                bbox={"boxstyle": "circle,pad=0.15", "fc": "white", "ec": "#888888", "lw": 0.5})
    xs, ys = [p[0] for p in src + back], [p[1] for p in src + back]
    pad = 0.06 * max(max(xs) - min(xs), max(ys) - min(ys))
    ax.set_xlim(min(xs) - pad, max(xs) + pad)
    ax.set_ylim(min(ys) - pad, max(ys) + pad)
    ax.set_aspect("equal")
    ax.tick_params(labelsize=6)
    ax.set_xlabel("x [m], the drawing's frame", fontsize=7)
    ax.set_ylabel("y [m]", fontsize=7)
    ax.set_title(f"outline: rotated {-fitted.angle_deg:+.1f} deg,\nsnapped (max {fitted.max_move_cm:.1f} cm)",
                 fontsize=8)
    return ax



MAX_DRAWN = 12      # candidates drawn in the --list figure (flat-sized ones first)


def list_file(path, scale: float | None, out) -> tuple[list[str], Path]:
    """`design --list`: one line per candidate outline the file offers (numbered as --pick
    counts them) and a PNG of them, each with its edges numbered as --door counts them."""
    from ..io.candidates import flat_limits, flat_sized
    from ..io.draw import save_figure
    from ..io.importer import list_candidates
    cands, unit_m = list_candidates(path, scale)
    limits = flat_limits()
    fits = [bool(c.ring) and flat_sized(c, unit_m, limits) for c in cands]
    lines = [c.describe(i, unit_m) + ("" if ok else "  (not of a flat's size)") for i, (c, ok) in enumerate(zip(cands, fits))]
    shown = sorted((i for i, c in enumerate(cands) if c.ring), key=lambda i: (not fits[i], -cands[i].area()))[:MAX_DRAWN]
    target = Path(out) / f"{Path(path).stem}-candidates.png"
    save_figure(candidates_figure([(i, cands[i]) for i in shown], unit_m or 1.0), target)
    return lines, target


def candidates_figure(indexed, unit_m: float):
    """Each candidate outline in metres (file units where the drawing has no scale), numbered,
    its edges numbered."""
    import matplotlib.pyplot as plt
    from matplotlib.patches import Polygon as MplPolygon
    n = max(len(indexed), 1)
    cols = min(n, 4)
    rows = math.ceil(n / cols)
    fig, axes = plt.subplots(rows, cols, figsize=(3.4 * cols, 3.4 * rows), squeeze=False)
    for ax in axes.flat:
        ax.axis("off")
    for ax, (i, c) in zip(axes.flat, indexed):
        ring = [(x * unit_m, y * unit_m) for x, y in c.ring]
        ax.axis("on")
        ax.add_patch(MplPolygon(ring, closed=True, facecolor="#e8e8e8", edgecolor="black", linewidth=1))
        edges = list(zip(ring, ring[1:] + ring[:1]))
        for e in labelled_edges(edges):
            (x0, y0), (x1, y1) = edges[e]
            ax.text((x0 + x1) / 2, (y0 + y1) / 2, str(e), fontsize=6, ha="center", va="center",
                    bbox={"boxstyle": "circle,pad=0.1", "fc": "white", "ec": "#888888", "lw": 0.4})
        ax.autoscale_view()
        ax.set_aspect("equal")
        ax.tick_params(labelsize=6)
        ax.set_title(f"--pick {i}: {c.kind}\n{c.name[:30]!r} {c.area(unit_m):.1f} m2", fontsize=7)
    fig.tight_layout()
    return fig
