"""The README's main job (`make demo`): the shipped baseline and ergonomic models side by side,
each under the paper's greedy decoding and under the constrained decoder this project stands
behind, every plan titled with its checks (valid, covered share, ergonomic cost).

Prompts are the project's own outlines (`outlines.py`); plans from nothing join the metric table.
With RPLAN available (ERGOSHORT_RPLAN) the table is computed on real test prompts instead.
"""
from __future__ import annotations

import sys

from ..core import paths
from .outlines import demo_prompts  # noqa: F401  (the demo's prompts; importable from here too)

def run_demo(a) -> int:
    from ..io.draw import figure_targets, use_headless_backend
    from .guard import UsageError, check_output
    if a.out:                 # the default, build/demo/, is the demo's own to refresh
        try:
            for t in figure_targets(a.out):
                check_output(t, a.force)
        except ValueError as e:
            raise UsageError(str(e)) from None
    use_headless_backend()

    from ..io.draw import save_figure
    from ..generation.generate import generate
    from ..evaluation.metrics import evaluate, format_table
    from .experiment import table_for
    from ..training.model import CheckpointError, load_model

    try:
        models = {"baseline (ce)": load_model("ce"), "ergonomic (ergo)": load_model("ergo")}
    except CheckpointError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    prompts = demo_prompts()
    gen = {name: generate(m, prompts, decoding="greedy", progress=True) for name, m in models.items()}
    best = {name: generate(m, prompts, decoding="constrained", progress=True) for name, m in models.items()}
    scratch = {name: generate(m, None, n=a.n, decoding="sample", seed=1, progress=True) for name, m in models.items()}
    rows = {}
    for name in models:
        rows[f"{name}\ngreedy (the paper's)"] = gen[name]
        rows[f"{name}\nconstrained"] = best[name]
    columns = [(p.id, {r: recs[i] for r, recs in rows.items()}) for i, p in enumerate(prompts)]
    fig = _demo_figure(columns, list(rows), per_row=len(prompts))
    out = a.out or paths.BUILD / "demo" / "demo.png"     # `make figures` refreshes figures/demo.png
    for p in save_figure(fig, out):
        print(f"wrote {p}")
    export_demo_plans(best, paths.BUILD / "demo")

    from .samples import real_split
    real = real_split("test", a.eval_limit)
    if real is not None:
        test, where = real
        print(f"\nmetrics with {len(test)} real test prompts, ground truth beside ({where}): "
              f"{estimate(len(test), len(models))}")
        tables = {}
        for name, m in models.items():
            for dec in ("greedy", "constrained"):
                tables[f"{name}, {dec}"] = table_for(generate(m, test, decoding=dec, progress=True))
        tables["RPLAN"] = evaluate(test)
    else:
        print("\nmetrics on the demo's own boundaries and the plans from nothing "
              "(set ERGOSHORT_RPLAN for the real test split):")
        tables = {}
        for name in models:
            tables[f"{name}, greedy"] = table_for(gen[name] + scratch[name])
            tables[f"{name}, constrained"] = table_for(best[name])
    print(format_table(tables))
    print("(Table 1 as the paper's evaluation code computes it: docs/evaluation.md)")
    return 0


# plans a second, whole `generate` runs of `ce` on the first 1,024 test prompts, a quiet 2-core
# machine (measured at 43-46 greedy and 22-24 constrained; docs/usage.md has the benchmarks)
GREEDY_PER_S, CONSTRAINED_PER_S = 44, 23


def estimate(prompts: int, models: int) -> str:
    """How long the real-prompt metrics take: a greedy and a constrained run per model.

    >>> estimate(256, 2)
    'about 34 s on two free cores (longer on a busy machine)'
    """
    seconds = prompts * models * (1 / GREEDY_PER_S + 1 / CONSTRAINED_PER_S)
    took = f"{seconds:.0f} s" if seconds < 90 else f"{seconds / 60:.0f} min"
    return f"about {took} on two free cores (longer on a busy machine)"


def export_demo_plans(gen: dict, out) -> None:
    """The demo's plans in every export format, under build/demo/<model>/<format>/ (the demo's
    own folder: rewritten on every run)."""
    from ..io.export import FORMATS, ExportError, export_plans
    for name, recs in gen.items():
        plans = [r.plan for r in recs if r.plan is not None]
        folder = out / name.split("(")[-1].rstrip(")")
        done = []
        for fmt in FORMATS:
            try:
                export_plans(plans, folder / fmt, fmt, force=True)
                done.append(fmt)
            except ExportError as e:
                print(f"note: {e}", file=sys.stderr)
        print(f"wrote {len(plans)} plans of {name} as {', '.join(done)} to {folder}")


def checks(plan) -> str:
    """A plan's checks in a few words: valid or not, the share of the boundary covered, the
    cost (valid plans only), where the front door opens, and any check of livability it fails."""
    from ..knowledge.ergonomics import ergonomic_cost
    from ..knowledge.livability import access
    from ..evaluation.metrics import plan_geometry
    g = plan_geometry([plan])[0]
    if not g.valid or not g.no_overlap:
        return ("invalid geometry" if not g.valid else "overlapping rooms") + "\ncost not measured"
    a = access(plan)
    door = a.door_room.label.lower() if a.door_room is not None else "no room"
    fails = ([] if a.door_in_circulation else ["door into a private room"]) \
        + ([f"{a.private - a.private_reached_with_ensuite} off circulation"] if a.private_reached_with_ensuite < a.private
           else []) + ([] if a.reachable else ["a room unreached"])
    return (f"{100 * g.coverage:.0f}% covered, cost {ergonomic_cost(plan).total:.2f} m\n"
            + (f"door: {door}" if not fails else "; ".join(fails)))


def _demo_figure(columns: list, model_names: list, per_row: int = 5):
    """Plans in bands of `per_row` prompts: one row per model in each band, the model named on
    the left, the prompt above; a room-type legend below. About as tall as wide."""
    import matplotlib.pyplot as plt

    from ..io.draw import add_legend, draw_access, draw_plan
    bands = [columns[k:k + per_row] for k in range(0, len(columns), per_row)]
    rows = len(bands) * len(model_names)
    fig, axes = plt.subplots(rows, per_row, figsize=(2.2 * per_row, 2.3 * rows + 0.5), squeeze=False)
    for ax in axes.flat:
        ax.axis("off")
    drawn = []
    for b, band in enumerate(bands):
        for m, name in enumerate(model_names):
            r = b * len(model_names) + m
            axes[r, 0].text(-0.08, 0.5, name, transform=axes[r, 0].transAxes, rotation=90, ha="right",
                            va="center", fontsize=8, weight="bold")
            for c, (label, recs) in enumerate(band):
                rec, ax = recs[name], axes[r, c]
                head = f"{label}\n" if m == 0 else ""
                if rec.plan is None:
                    ax.set_title(f"{head}unparsable ({rec.code})", fontsize=7)
                    continue
                plan = rec.plan
                drawn.append(plan)
                title = head + checks(plan)
                if "not measured" in title:
                    draw_plan(plan, ax, title=title)
                else:
                    draw_access(plan, ax, title=title)      # rooms joined where a door fits
                ax.title.set_fontsize(7)
    add_legend(fig, drawn, bottom=0.05)
    return fig
