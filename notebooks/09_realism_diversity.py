# ---
# jupyter:
#   kernelspec:
#     display_name: Python 3 (ipykernel)
#     language: python
#     name: python3
# ---

# %% [markdown]
# # 09 · Beyond Table 1: realism and diversity
#
# Table 1 says whether a plan is valid and how far its rooms are from the rooms that use them.
# It does not say whether the plans look like real apartments, nor whether the ergonomic
# objective makes the model write the same plan for every boundary. The layout-generation
# literature measures both; this notebook computes its measures the same way for the ground
# truth, the baseline (`ce`) and the ergonomic model (`ergo`), under each decoding
# (docs/evaluation.md defines each measure and names the paper it follows):
#
# - **room-graph edit distance** to the real plan of the same prompt (rooms as typed nodes, an
#   edge where two rooms share a wall a door wide, the front door as a node); lower is closer;
# - **room-type recall** (does the plan have a kitchen where the real plan has one), the **count
#   error** per plan, and the **IoU** of the room-type maps;
# - the **Wasserstein distance** between the distributions of room areas and aspect ratios;
# - **diversity per boundary**: N constrained samples of each prompt at one temperature, their
#   mean pairwise dissimilarity (1 - IoU of the room-type maps) and their share of distinct
#   room-type sequences.
#
# The question the paper leaves open: what does the ergonomic loss cost in realism and in
# diversity?

# %% tags=["parameters"]
smoke: bool = False  # CI mode: a handful of prompts, tables to build/figures-smoke
publish: bool = False  # set by make figures: write figures/ from the prepared split
n_prompts: int = 0  # test prompts for the realism table, 0 for the whole test split
best_of: int = 8  # N of best of N, 0 to leave it out
best_of_prompts: int = 0  # prompts for the best-of-N columns, the same first prompts as notebook 05, 0 for all
diversity_prompts: int = 200  # the fixed subset of prompts drawn N times for diversity
diversity_samples: int = 8  # samples per prompt
temperature: float = 1.0  # the sampling temperature of both models' diversity samples
ged_timeout: float = 0.05  # seconds per graph edit distance before the best found is kept

# %%
import json

import matplotlib.pyplot as plt
import numpy as np
from IPython.display import Markdown, display

from ergoshort.core import paths
from ergoshort.evaluation.diversity import summarise
from ergoshort.generation.draws import draw_samples
from ergoshort.io.draw import add_legend, draw_plan, save_figure
from ergoshort.apps.experiment import as_plans, generated
from ergoshort.training.model import load_model
from ergoshort.core.plan import atomic_write
from ergoshort.evaluation.realism import format_realism, realism, room_samples
from ergoshort.apps.samples import notebook_plans

if smoke:
    n_prompts, best_of, best_of_prompts, diversity_prompts, diversity_samples = 4, 2, 2, 2, 2
FIG = paths.figure_dir(smoke, publish)
test, source_note = notebook_plans("test", n_prompts or None, smoke, publish)
print(source_note)

# %% [markdown]
# ## Realism against the real plan of each prompt
#
# The plans are the ones notebook 05 decodes (the same cache): greedy and constrained on every
# prompt, best of N on every prompt too. The RPLAN column scores the real plans against
# themselves, the check that every distance is zero there.

# %%
runs = {"greedy": (test, dict(decoding="greedy")), "constrained": (test, dict(decoding="constrained"))}
if best_of > 1:
    runs[f"best of {best_of}"] = (test[:best_of_prompts] if best_of_prompts else test,
                                  dict(decoding="constrained", samples=best_of))
results, decoded = {"RPLAN": realism(test, test, ged_timeout)}, {}
for dec, (prompts, kw) in runs.items():
    for name, label in (("ce", "Baseline"), ("ergo", "Ours")):
        plans = as_plans(generated(name, prompts, progress=not smoke, **kw))
        decoded[f"{label}, {dec}"] = plans
        results[f"{label}, {dec}"] = realism(plans, prompts, ged_timeout, progress=not smoke)
display(Markdown(format_realism(results, "markdown")))
print({k: f"{r['realism_plans']} plans, {r['ged_timeouts']} GED pairs at the {ged_timeout:g} s limit"
       for k, r in results.items()})

# %% [markdown]
# The distributions behind the Wasserstein rows: every room's area and aspect ratio (long side
# over short side of its bounding box), real plans against each model's constrained plans.

# %%
real_rooms = room_samples(test)
fig, axes = plt.subplots(1, 2, figsize=(10, 3.6))
for ax, key, bins, unit in ((axes[0], "area_m2", np.linspace(0, 40, 41), "room area [m²]"),
                            (axes[1], "aspect", np.linspace(1, 6, 26), "aspect ratio (long / short side)")):
    ax.hist(real_rooms[key], bins=bins, density=True, color="0.75", label=f"RPLAN ({len(real_rooms[key])} rooms)")
    for label, colour in (("Baseline, constrained", "#1f77b4"), ("Ours, constrained", "#d62728")):
        got = room_samples(decoded[label])[key]
        ax.hist(got, bins=bins, density=True, histtype="step", lw=1.6, color=colour, label=f"{label} ({len(got)})")
    ax.set_xlabel(unit)
    ax.set_ylabel("share of rooms (density)")
axes[0].legend(fontsize=8)
fig.suptitle(f"Rooms of {len(test)} test prompts: real plans against constrained decoding", fontsize=10)
fig.tight_layout()
save_figure(fig, FIG / "realism_distributions.png")
plt.show()

# %% [markdown]
# ## Diversity per boundary
#
# The first prompts, each drawn N times with constrained sampling, seeded, at the same
# temperature for both models.

# %%
sub = test[:diversity_prompts]
samples, diversity = {}, {}
for name in ("ce", "ergo"):
    samples[name] = draw_samples(load_model(name), sub, diversity_samples, seed=0, temperature=temperature,
                                 progress=not smoke)
    diversity[name] = {**summarise(samples[name]), "temperature": temperature, "seed": 0}
display(Markdown("| Model | Prompts measured | Samples each | Parsed [%] | Pairwise dissimilarity | "
                 "Distinct room-type sequences [%] |\n|---|---|---|---|---|---|\n" +
                 "\n".join(f"| {n} | {d['prompts_measured']} of {d['prompts']} | {d['samples']} | {d['parsed_pct']:.1f} | "
                           f"{d['pairwise_dissimilarity']:.3f} | {d['distinct_sequences_pct']:.1f} |"
                           for n, d in diversity.items())))

# %% [markdown]
# One boundary, the samples of each model (the first prompt of the subset).

# %%
k = min(diversity_samples, 6)
fig, axes = plt.subplots(2, k, figsize=(2.1 * k, 4.8), squeeze=False)
for r, name in enumerate(("ce", "ergo")):
    for c in range(k):
        p = samples[name][0][c]
        if p is None:
            axes[r, c].axis("off")
        else:
            draw_plan(p, axes[r, c], title=f"{name}, sample {c + 1}")
            axes[r, c].title.set_fontsize(8)
add_legend(fig, [p for name in samples for p in samples[name][0][:k] if p is not None], bottom=0.1)
save_figure(fig, FIG / "diversity_samples.png")
plt.show()

# %% [markdown]
# ## Reading
#
# The sentence below is written from the numbers above, so that it says what this run measured.

# %%
ce, ergo = results["Baseline, constrained"], results["Ours, constrained"]
dc, de = diversity["ce"], diversity["ergo"]
reading = (f"Under constrained decoding, the ergonomic model's plans are {'closer to' if ergo['ged_mean'] < ce['ged_mean'] else 'further from'} "
           f"the real plans' room graphs than the baseline's (edit distance {ergo['ged_mean']:.2f} against "
           f"{ce['ged_mean']:.2f}), recall {ergo['type_recall_pct']:.1f}% of the real room types against "
           f"{ce['type_recall_pct']:.1f}%, and their room areas lie {ergo['area_wasserstein_m2']:.2f} m² from the real "
           f"distribution against {ce['area_wasserstein_m2']:.2f} m². Per boundary, its samples differ by "
           f"{de['pairwise_dissimilarity']:.3f} (1 - IoU) against {dc['pairwise_dissimilarity']:.3f}, with "
           f"{de['distinct_sequences_pct']:.1f}% distinct room sequences against {dc['distinct_sequences_pct']:.1f}%.")
print(reading)
atomic_write(FIG / "table_realism.json", [json.dumps({"prompts": len(test), "ged_timeout_s": ged_timeout,
                                                      "realism": results, "diversity": diversity,
                                                      "diversity_prompts": len(sub), "reading": reading},
                                                     indent=2) + "\n"])
