# ---
# jupyter:
#   kernelspec:
#     display_name: Python 3 (ipykernel)
#     language: python
#     name: python3
# ---

# %% [markdown]
# # 07 · Qualitative comparison: ours / baseline / RPLAN
#
# The paper's Fig. 3 has three groups of rows. Here each row is chosen by a computed criterion
# (`ergoshort.knowledge.criteria`), never by hand, over the test prompts where both models give valid plans
# that cover at least `min_coverage` of the boundary:
#
# * **inaccessible bathroom**: the baseline has more bathrooms that share under 0.8 m of wall
#   with any living room, entrance or dining room than ours; ranked by that difference, then by
#   the bathroom cost difference;
# * **blind corridor**: the baseline's living room and entrance have more area in parts narrower
#   than 1.2 m than ours; ranked by that area difference;
# * **better room arrangement**: the largest drops in ergonomic cost from baseline to ours.
#
# The RPLAN column is the ground-truth plan for the same boundary.

# %% tags=["parameters"]
smoke: bool = False  # CI mode: a handful of prompts, figure to build/figures-smoke
publish: bool = False  # set by make figures: write figures/ from the prepared split
n_prompts: int = 0  # test prompts searched, 0 for the whole test split
rows_per_group: int = 3  # rows in each of the three groups
min_coverage: float = 0.95  # both plans must cover this share of the boundary

# %%

import matplotlib.pyplot as plt

from ergoshort.core import paths
from ergoshort.io.draw import add_legend, draw_plan, save_figure
from ergoshort.apps.experiment import as_plans, costs_where_valid, generated, qualitative_groups
from ergoshort.apps.samples import notebook_plans

FIG = paths.figure_dir(smoke, publish)
limit = 12 if smoke else (n_prompts or None)
test, source_note = notebook_plans("test", limit, smoke, publish)
print(source_note)
ours = as_plans(generated("ergo", test, "greedy", progress=not smoke))
base = as_plans(generated("ce", test, "greedy", progress=not smoke))
groups = qualitative_groups(test, base, ours, rows_per_group, min_coverage)
c_o, c_b = costs_where_valid(ours, min_coverage), costs_where_valid(base, min_coverage)
for g, rows in groups.items():
    print(f"{g}: {len(rows)} rows, prompts {[test[i].id for i in rows]}")

# %% [markdown]
# One band per criterion (its name on the left); each example is three plans side by side:
# ours, the baseline and the RPLAN ground truth for the same boundary and door.

# %%
n_cols = max([len(ks) for ks in groups.values()] + [1])
fig, axes = plt.subplots(len(groups), 3 * n_cols, figsize=(1.9 * 3 * n_cols, 2.1 * len(groups) + 0.6), squeeze=False)
for ax in axes.flat:
    ax.axis("off")
for r, (g, ks) in enumerate(groups.items()):
    axes[r, 0].text(-0.12, 0.5, g, transform=axes[r, 0].transAxes, rotation=90, ha="right", va="center",
                    fontsize=9, weight="bold")
    if not ks:
        axes[r, 0].text(0.0, 0.5, "no candidate among these prompts", transform=axes[r, 0].transAxes, fontsize=7)
    for c, i in enumerate(ks):
        draw_plan(ours[i], axes[r, 3 * c], title=f"ours, {c_o[i]:.2f} m")
        draw_plan(base[i], axes[r, 3 * c + 1], title=f"baseline, {c_b[i]:.2f} m")
        draw_plan(test[i], axes[r, 3 * c + 2], title=f"RPLAN {test[i].id}")
add_legend(fig, [ours[i] for ks in groups.values() for i in ks] + [test[i] for ks in groups.values() for i in ks],
           bottom=0.07)
save_figure(fig, FIG / "figure_qualitative.png")
plt.show()
