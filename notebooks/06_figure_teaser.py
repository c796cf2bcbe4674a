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
import matplotlib.pyplot as plt
import numpy as np

from ergoshort.core import paths
from ergoshort.io.draw import add_legend, draw_plan, draw_rule_graph, save_figure
from ergoshort.apps.experiment import as_plans, generated, paired
from ergoshort.apps.samples import notebook_plans

FIG = paths.figure_dir(smoke, publish)
limit = 12 if smoke else (n_prompts or None)
test, source_note = notebook_plans("test", limit, smoke, publish)
print(source_note)
ours = as_plans(generated("ergo", test, "greedy", progress=not smoke))
base = as_plans(generated("ce", test, "greedy", progress=not smoke))
pairs = paired(base, ours, min_coverage)
order = pairs.largest_gains(n_pairs)
cost = {i: (b, o) for i, b, o in zip(pairs.prompts, pairs.baseline, pairs.ours)}
print(f"{len(test)} prompts; {len(pairs.prompts)} pairs both valid and covered; "
      f"cost gain (baseline - ours) over those with a cost: mean {np.nanmean(pairs.gain):.3f} m")

# %%
fig = plt.figure(figsize=(3 * (2 * max(len(order), 1)) / 2 + 4, 6))
gs = fig.add_gridspec(2, max(len(order), 1) + 1, width_ratios=[1] * max(len(order), 1) + [1.6])
for k, i in enumerate(order):
    draw_plan(ours[i], fig.add_subplot(gs[0, k]), title=f"ours, {cost[i][1]:.2f} m (test {test[i].id})")
    draw_plan(base[i], fig.add_subplot(gs[1, k]), title=f"baseline, {cost[i][0]:.2f} m")
draw_rule_graph(fig.add_subplot(gs[:, -1]))
add_legend(fig, [ours[i] for i in order] + [base[i] for i in order], bottom=0.08)
save_figure(fig, FIG / "figure_teaser.png")
plt.show()
