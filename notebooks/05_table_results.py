# ---
# jupyter:
#   kernelspec:
#     display_name: Python 3 (ipykernel)
#     language: python
#     name: python3
# ---

# %% [markdown]
# # 05 · Table 1: baseline, ours and RPLAN
#
# The paper's protocol: each test plan's ground-truth boundary and front door are the prompt,
# the model writes the rooms with greedy decoding, and six metrics are computed: parsability,
# validity, full coverage, no overlap (binary per plan), the mean ergonomic cost in metres and
# the share of plans whose cost is exactly zero. Denominators cascade: validity over parsed
# plans, the rest over valid ones. The RPLAN row scores the ground truth itself. Beyond the
# paper, the same models under the valid-by-construction decoder: `constrained` (greedy under
# the rules of `ergoshort.decoding`: rooms inside the boundary, never over an earlier room,
# simple, of a plausible size) and best of N (N constrained samples per prompt, the valid plan
# covering most of the boundary kept, ties to the lower ergonomic cost). Two usability checks
# sit below the paper's six rows: no narrow spaces and the required rooms; and whether plans are
# apartments: the plausible programme learned from the training split, and rooms under 1 m2.
#
# `protocol = "paper"` computes every column as the paper's evaluation code does (sequences cut
# off at the context length parsed as far as they go, its kitchen and bathroom assignment), with
# two of its bugs fixed; `"strict"` follows the paper's text instead (docs/evaluation.md). The
# README's results block is written from the files this notebook saves (`make figures`).

# %% tags=["parameters"]
smoke: bool = False  # CI mode: a handful of prompts, tables to build/figures-smoke
publish: bool = False  # set by make figures: write figures/ from the prepared split
n_prompts: int = 0  # test prompts to use, 0 for the whole test split
constrained: bool = True  # add the constrained and best-of-N columns
constrained_prompts: int = 0  # prompts for the constrained columns, 0 for the same as greedy
best_of: int = 8  # N of best of N, 0 to leave it out
best_of_prompts: int = 0  # prompts for the best-of-N columns, 0 for the same as constrained; up to N draws each
protocol: str = "paper"  # paper: computed as the paper's evaluation code does; strict: as its text states
before_after_prompts: int = 300  # prompts of the figure of plans before and after the plausible programme

# %%
import json

from IPython.display import Markdown, display

from ergoshort.core import paths
from ergoshort.apps.experiment import as_plans, generated, paired_summary
from ergoshort.evaluation.metrics import evaluate, format_table, write_table_json
from ergoshort.core.plan import atomic_write
from ergoshort.evaluation.results import paired_line
from ergoshort.apps.samples import notebook_plans

FIG = paths.figure_dir(smoke, publish)
limit = 12 if smoke else (n_prompts or None)
test, source_note = notebook_plans("test", limit, smoke, publish)
print(source_note)
greedy = {name: as_plans(generated(name, test, "greedy", progress=not smoke), protocol) for name in ("ce", "ergo")}
tables = {"Baseline": evaluate(greedy["ce"], protocol), "Ours": evaluate(greedy["ergo"], protocol)}
tables["RPLAN"] = evaluate(test, protocol)
decoded = {"greedy": greedy}
if constrained:
    sub = test[:constrained_prompts] if constrained_prompts else test
    runs = {"constrained": (sub, dict(decoding="constrained"))}
    if best_of > 1:
        runs[f"best of {best_of}"] = (sub[:best_of_prompts] if best_of_prompts else sub,
                                      dict(decoding="constrained", samples=best_of))
    for dec, (prompts, kw) in runs.items():
        decoded[dec] = {name: as_plans(generated(name, prompts, progress=not smoke, **kw), protocol)
                        for name in ("ce", "ergo")}
        tables[f"Baseline, {dec}"] = evaluate(decoded[dec]["ce"], protocol)
        tables[f"Ours, {dec}"] = evaluate(decoded[dec]["ergo"], protocol)

# %% [markdown]
# The cascade compares each model over its own valid plans. A paired view, under each decoding:
# the prompts where both plans are valid (and have a cost), cost of the same prompt side by side.

# %%
paired_all = {dec: paired_summary(d["ce"], d["ergo"], protocol) for dec, d in decoded.items()}
for dec, pr in paired_all.items():
    print(paired_line(dec, pr))

# %%
md = format_table(tables, fmt="markdown")
display(Markdown(md))
note = (f"\n\n{len(test)} RPLAN test prompts (ground-truth boundary + front door), greedy decoding unless "
        f"marked (the Plans row: how many prompts a column used); shipped `cpu`-preset models; protocol {protocol}. "
        "Regenerate: `make figures` (notebook 05).\n\n" + "\n".join(paired_line(d, pr) for d, pr in paired_all.items()) + "\n")
atomic_write(FIG / "table_results.md", [md + note])
write_table_json(FIG / "table_results.json", tables)
atomic_write(FIG / "table_results_paired.json", [json.dumps(paired_all, indent=2) + "\n"])

# %% [markdown]
# Valid is not yet plausible. The decoder's rules before the plausible programme (rule set 8,
# `plausible=False, last_region=False`) and now, on the same prompts: the plans of rule set 8
# that break the learned programme (`ergoshort.knowledge.plausible`: no living room, a balcony inside the
# flat, too many rooms of a type for the plan's size), each beside the plan the decoder writes
# now. The titles are each plan's plausibility check.

# %%
import textwrap

import matplotlib.pyplot as plt

from ergoshort.io.draw import add_legend, draw_plan, save_figure
from ergoshort.knowledge.plausible import PlausibleProgramme, describe, problems

learned = PlausibleProgramme.load()
head = test[:before_after_prompts] if before_after_prompts else test
before = as_plans(generated("ce", head, "constrained", progress=not smoke, plausible=False, last_region=False), protocol)
after = as_plans(generated("ce", head, "constrained", progress=not smoke), protocol)
said = lambda p: describe(problems(p, learned)) if p is not None else "unparsable"  # noqa: E731
changed = [i for i, (b, a) in enumerate(zip(before, after)) if b is not None and said(b) != "yes"][:4]
print(f"rule set 8: {sum(b is not None and said(b) != 'yes' for b in before)} of {len(head)} plans implausible; "
      f"now: {sum(a is not None and said(a) != 'yes' for a in after)}")
fig, axes = plt.subplots(2, max(len(changed), 1), figsize=(3.2 * max(len(changed), 1), 7.4), squeeze=False)
for ax in axes.flat:
    ax.axis("off")
for c, i in enumerate(changed):
    for r, (plans, label) in enumerate(((before, "rule set 8"), (after, "now"))):
        title = textwrap.fill(f"{head[i].id}, {label}: plausible {said(plans[i])}", 44)
        draw_plan(plans[i], axes[r, c], title=title)
        axes[r, c].title.set_fontsize(7)
add_legend(fig, [p for i in changed for p in (before[i], after[i]) if p is not None], bottom=0.06)
save_figure(fig, FIG / "figure_plausible_before_after.png")
plt.show()

# %% [markdown]
# Valid is not yet tiled. The same prompts without the tiling rule (`tile=False`) and with it:
# the plans that left part of the boundary in no room, beside the plan the decoder writes now. A
# closing room takes the slivers and strips it would leave by the walls, which no room could
# take; the titles give each plan's covered share.

# %%
from ergoshort.evaluation.metrics import plan_geometry

untiled = as_plans(generated("ce", head, "constrained", progress=not smoke, tile=False), protocol)
share = lambda p: plan_geometry([p])[0] if p is not None else None  # noqa: E731
gaps = [i for i, p in enumerate(untiled) if p is not None and share(p).valid and not share(p).fully_covered]
tiled_now = sum(a is not None and share(a).fully_covered for a in after)
print(f"without the tiling rule: {len(head) - len(gaps)} of {len(head)} plans tile the boundary; now: {tiled_now}")
shown = gaps[:4]
fig, axes = plt.subplots(2, max(len(shown), 1), figsize=(3.2 * max(len(shown), 1), 7.4), squeeze=False)
for ax in axes.flat:
    ax.axis("off")
for c, i in enumerate(shown):
    for r, (plans, label) in enumerate(((untiled, "tile=False"), (after, "now"))):
        g = share(plans[i])
        cover = f"{100 * g.coverage:.1f}% covered" if g is not None and g.valid else "no valid plan"
        draw_plan(plans[i], axes[r, c], title=textwrap.fill(f"{head[i].id}, {label}: {cover}", 44))
        axes[r, c].title.set_fontsize(7)
add_legend(fig, [p for i in shown for p in (untiled[i], after[i]) if p is not None], bottom=0.06)
save_figure(fig, FIG / "figure_tiling_before_after.png")
plt.show()
