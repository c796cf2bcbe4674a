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
# (`ergoshort.criteria`), never by hand, over the test prompts where both models give valid plans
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
import numpy as np

from ergoshort import paths
from ergoshort.criteria import blind_corridor_area, inaccessible_bathrooms
from ergoshort.draw import add_legend, draw_plan, save_figure
from ergoshort.ergonomics import ergonomic_costs
from ergoshort.experiment import as_plans, generated, valid_and_covered
from ergoshort.samples import notebook_plans

FIG = paths.figure_dir(smoke, publish)
limit = 12 if smoke else (n_prompts or None)
test, source_note = notebook_plans("test", limit, smoke, publish)
print(source_note)
ours = as_plans(generated("ergo", test, "greedy", progress=not smoke))
base = as_plans(generated("ce", test, "greedy", progress=not smoke))
good_o, good_b = valid_and_covered(ours, min_coverage), valid_and_covered(base, min_coverage)
pairs = [i for i in range(len(test)) if good_o[i] and good_b[i]]
cost = lambda plans: np.array([c.total for c in ergonomic_costs(plans)])
c_o, c_b = cost([ours[i] for i in pairs]), cost([base[i] for i in pairs])
bath = np.array([inaccessible_bathrooms(base[i]) - inaccessible_bathrooms(ours[i]) for i in pairs])
blind = np.array([blind_corridor_area(base[i]) - blind_corridor_area(ours[i]) for i in pairs])
gain = np.nan_to_num(c_b - c_o, nan=-np.inf)
groups = {
    "inaccessible bathroom": [k for k in np.lexsort((-gain, -bath)) if bath[k] > 0][:rows_per_group],
    "blind corridor": [k for k in np.argsort(-blind) if blind[k] > 0][:rows_per_group],
    "better room arrangement": [k for k in np.argsort(-gain) if gain[k] > 0][:rows_per_group],
}
for g, ks in groups.items():
    print(f"{g}: {len(ks)} rows; candidates {int((bath > 0).sum()) if 'bath' in g else int((blind > 0).sum()) if 'blind' in g else int((gain > 0).sum())} of {len(pairs)} valid pairs")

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
    for c, k in enumerate(ks):
        i = pairs[k]
        draw_plan(ours[i], axes[r, 3 * c], title=f"ours, {c_o[k]:.2f} m")
        draw_plan(base[i], axes[r, 3 * c + 1], title=f"baseline, {c_b[k]:.2f} m")
        draw_plan(test[i], axes[r, 3 * c + 2], title=f"RPLAN {test[i].id}")
add_legend(fig, [ours[pairs[k]] for ks in groups.values() for k in ks] + [test[pairs[k]] for ks in groups.values() for k in ks],
           bottom=0.07)
save_figure(fig, FIG / "figure_qualitative.png")
plt.show()
