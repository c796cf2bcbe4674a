# ---
# jupyter:
#   kernelspec:
#     display_name: Python 3 (ipykernel)
#     language: python
#     name: python3
# ---

# %% [markdown]
# # 06 · Teaser: ergonomic model beside the baseline, and the rules as a graph
#
# Left: for the same real boundary and front door, the plan the ergonomic model writes beside
# the baseline's (greedy). Shown are the test prompts where the ergonomic cost drops the most
# while both plans are valid: the figure illustrates the effect, Table 1 (notebook 05) measures
# it over all prompts. Right: the desired proximities of paper section 3 as a graph.

# %% tags=["parameters"]
smoke: bool = False  # CI mode: a handful of prompts, figure to build/figures-smoke
publish: bool = False  # set by make figures: write figures/ from the prepared split
n_prompts: int = 0  # test prompts searched, 0 for the whole test split
n_pairs: int = 3  # plan pairs shown
min_coverage: float = 0.95  # both plans must cover this share of the boundary to be shown

# %%
import math

import matplotlib.pyplot as plt
import numpy as np

from ergoshort import paths
from ergoshort.draw import add_legend, draw_plan, save_figure
from ergoshort.ergonomics import BALCONY_NEIGHBOURS, BATHROOM_USERS, KITCHEN_USERS, ergonomic_costs
from ergoshort.experiment import as_plans, generated, valid_and_covered
from ergoshort.samples import notebook_plans
from ergoshort.plan import RoomType as T

FIG = paths.figure_dir(smoke, publish)
limit = 12 if smoke else (n_prompts or None)
test, source_note = notebook_plans("test", limit, smoke, publish)
print(source_note)
ours = as_plans(generated("ergo", test, "greedy", progress=not smoke))
base = as_plans(generated("ce", test, "greedy", progress=not smoke))


def cost_if_valid(plans):
    good = valid_and_covered(plans, min_coverage)
    costs = iter(c.total for c in ergonomic_costs([p for p, g in zip(plans, good) if g]))
    return [next(costs) if g else math.nan for g in good]


gain = np.array(cost_if_valid(base)) - np.array(cost_if_valid(ours))
order = [i for i in np.argsort(-np.nan_to_num(gain, nan=-np.inf)) if not math.isnan(gain[i])][:n_pairs]
print(f"{len(test)} prompts; {int((~np.isnan(gain)).sum())} pairs both valid and covered; "
      f"cost gain (baseline - ours) over them: mean {np.nanmean(gain):.3f} m")

# %%
EDGES = [(T.ENTRANCE, "front door")] + [(u, T.KITCHEN) for u in KITCHEN_USERS] + \
        [(u, T.BATHROOM) for u in BATHROOM_USERS] + [(T.BALCONY, n) for n in BALCONY_NEIGHBOURS]


def draw_rule_graph(ax):
    nodes = sorted({n for e in EDGES for n in e}, key=str)
    angle = {n: 2 * math.pi * k / len(nodes) for k, n in enumerate(nodes)}
    xy = {n: (math.cos(a), math.sin(a)) for n, a in angle.items()}
    for a, b in EDGES:
        ax.plot(*zip(xy[a], xy[b]), color="#777", lw=1.2, zorder=1)
    for n, (x, y) in xy.items():
        colour = "#D62728" if n == "front door" else T(n).color
        ax.scatter([x], [y], s=1500, color=colour, edgecolor="#333", zorder=2)
        label = "front\ndoor" if isinstance(n, str) else T(n).label.replace(" room", "")
        ax.text(x, y, label, ha="center", va="center", fontsize=6.5, zorder=3)
    ax.set_xlim(-1.35, 1.35)
    ax.set_ylim(-1.35, 1.35)
    ax.set_aspect("equal")
    ax.axis("off")
    ax.set_title("desired proximities", fontsize=9)


fig = plt.figure(figsize=(3 * (2 * max(len(order), 1)) / 2 + 4, 6))
gs = fig.add_gridspec(2, max(len(order), 1) + 1, width_ratios=[1] * max(len(order), 1) + [1.6])
costs_o, costs_b = cost_if_valid(ours), cost_if_valid(base)
for k, i in enumerate(order):
    draw_plan(ours[i], fig.add_subplot(gs[0, k]), title=f"ours, {costs_o[i]:.2f} m (test {test[i].id})")
    draw_plan(base[i], fig.add_subplot(gs[1, k]), title=f"baseline, {costs_b[i]:.2f} m")
draw_rule_graph(fig.add_subplot(gs[:, -1]))
add_legend(fig, [ours[i] for i in order] + [base[i] for i in order], bottom=0.08)
save_figure(fig, FIG / "figure_teaser.png")
plt.show()
