# ---
# jupyter:
#   kernelspec:
#     display_name: Python 3 (ipykernel)
#     language: python
#     name: python3
# ---

# %% [markdown]
# # 02 · The ergonomic cost on real plans
#
# Paper section 3 scores a plan by four proximity rules taken from Neufert's architects' data:
#
# * **entrance**: each entrance room's distance to the front door;
# * **kitchen**: each entrance and dining room goes to its nearest kitchen; a kitchen costs the
#   mean distance to the rooms that chose it;
# * **bathroom**: the same, with entrance, living, master and second rooms choosing bathrooms;
# * **balcony**: the distance to the nearest kitchen, dining, living, master, second or study room.
#
# The plan's cost is the mean over the rooms that have a cost, in metres; 0 means every rule is
# met by touching rooms. Segments below join the closest points of each assigned pair.

# %% tags=["parameters"]
smoke: bool = False  # CI mode: a small live-converted sample, figures go to build/figures-smoke
publish: bool = False  # set by make figures: write figures/ from the prepared split
split: str = "test"  # which split to score: train, valid or test
limit: int = 0  # plans to score, 0 for the whole split
seed: int = 0  # which example plans are drawn

# %%
import math
import random

import matplotlib.pyplot as plt
import numpy as np

from ergoshort.core import paths
from ergoshort.io.draw import add_legend, save_figure
from ergoshort.knowledge.ergonomics import TERMS, ergonomic_costs
from matplotlib.lines import Line2D

from ergoshort.apps.explain import RULES, TERM_COLOURS, draw_explanation
from ergoshort.apps.samples import notebook_plans

FIG = paths.figure_dir(smoke, publish)
plans, source_note = notebook_plans(split, 120 if smoke else (limit or None), smoke, publish)
print(source_note)
costs = ergonomic_costs(plans)

# %% [markdown]
# ## The four rules, drawn on real plans
# For each rule, a plan where it applies and is not met (its term is above zero). Each line joins
# two rooms the rule assigned, at their closest points, labelled with that distance; the line's
# colour names its rule (key below). A rule's term averages its lines as the rule says (the
# kitchen and bathroom rules average per kitchen or bathroom first), so the title's figure is that
# average, not any one label.

# %%
rng = random.Random(seed)
picked = []
for term in TERMS:
    cand = [(p, c) for p, c in zip(plans, costs) if not math.isnan(c.terms[term]) and c.terms[term] > 0]
    cand = cand or [(p, c) for p, c in zip(plans, costs) if not math.isnan(c.terms[term])]
    if cand:
        picked.append((term, *rng.choice(cand)))
fig, axes = plt.subplots(1, len(picked), figsize=(3.4 * len(picked), 3.8), squeeze=False)
for ax, (term, p, c) in zip(axes[0], picked):
    draw_explanation(p, ax, title=f"plan {p.id}: its {term} term is {c.terms[term]:.2f} m")
add_legend(fig, [p for _, p, _ in picked], bottom=0.08)
fig.legend(handles=[Line2D([], [], color=TERM_COLOURS[t], linewidth=2, marker="o", markersize=3,
                           label=f"{t} rule: {RULES[t].split(';')[0]}") for t in TERMS],
           loc="lower center", ncol=2, fontsize=7, frameon=False, bbox_to_anchor=(0.5, 1.0))
save_figure(fig, FIG / "ergonomic_rules.png")
plt.show()

# %% [markdown]
# ## How the cost is distributed over RPLAN

# %%
total = np.array([c.total for c in costs])
defined = total[~np.isnan(total)]
print(f"mean cost {defined.mean():.3f} m over {len(defined)} plans; perfect (0 m): {100 * np.mean(defined == 0):.1f}%; "
      f"no cost: {int(np.isnan(total).sum())}")
fig, axes = plt.subplots(1, 5, figsize=(17, 3.3))
axes[0].hist(defined, bins=40, color="#888")
axes[0].set_title(f"plan cost (mean {defined.mean():.2f} m)", fontsize=9)
axes[0].set_ylabel("plans")
fig.suptitle(f"{len(defined)} plans with a cost ({source_note.split(':')[0]})", fontsize=9)
for ax, term in zip(axes[1:], TERMS):
    v = np.array([c.terms[term] for c in costs])
    v = v[~np.isnan(v)]
    if len(v):
        ax.hist(v, bins=40, color="#A6C8E0")
        ax.set_title(f"{term}: {100 * np.mean(v == 0):.0f}% zero, n={len(v)}", fontsize=9)
        ax.set_ylabel(f"plans where the {term} rule applies", fontsize=7)
    else:
        ax.set_title(f"{term}: applies to no plan here", fontsize=9)
for ax in axes:
    ax.set_xlabel("metres")
fig.tight_layout()
save_figure(fig, FIG / "ergonomic_cost_distribution.png")
plt.show()

# %% [markdown]
# ## The worst plans and some perfect ones

# %%
order = np.argsort(np.nan_to_num(total, nan=-1))
worst = [plans[i] for i in order[::-1][:4]]
perfect = [p for p, c in zip(plans, costs) if c.total == 0][:4]
fig, axes = plt.subplots(2, 4, figsize=(13, 6.6))
for ax in axes.flat:
    ax.axis("off")
for ax, p in zip(axes[0], worst):
    draw_explanation(p, ax, title=f"worst: plan {p.id}")
for ax, p in zip(axes[1], perfect):
    draw_explanation(p, ax, title=f"perfect: plan {p.id}")
add_legend(fig, worst + perfect, bottom=0.06)
save_figure(fig, FIG / "ergonomic_extremes.png")
plt.show()
