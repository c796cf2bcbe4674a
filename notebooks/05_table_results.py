# %% [markdown]
# # 05 · Table 1: baseline, ours and RPLAN
#
# The paper's protocol: each test plan's ground-truth boundary and front door are the prompt,
# the model writes the rooms with greedy decoding, and six metrics are computed: parsability,
# validity, full coverage, no overlap (binary per plan), the mean ergonomic cost in metres and
# the share of plans whose cost is exactly zero. Denominators cascade: validity over parsed
# plans, the rest over valid ones. The RPLAN row scores the ground truth itself. Beyond the
# paper, the same models with constrained decoding (only rectilinear rooms inside the boundary
# are possible).

# %% tags=["parameters"]
smoke: bool = False  # CI mode: a handful of prompts, tables to build/figures-smoke
n_prompts: int = 0  # test prompts to use (0 = the whole test split)
constrained: bool = True  # add the constrained-decoding columns

# %%
import json

from data_prep.pipeline import real_plans
from ergoshort import paths
from ergoshort.experiment import as_plans, generated, paired_summary, table_for
from ergoshort.metrics import evaluate, format_table, write_table_json
from ergoshort.plan import atomic_write_text

FIG = paths.figure_dir(smoke)
limit = 12 if smoke else (n_prompts or None)
test = real_plans("test", limit=limit, strict=True)
print(f"{len(test)} test prompts")
greedy = {name: as_plans(generated(name, test, "greedy", progress=not smoke)) for name in ("ce", "ergo")}
tables = {"Baseline": evaluate(greedy["ce"]), "Ours": evaluate(greedy["ergo"])}
tables["RPLAN"] = evaluate(test)
if constrained:
    for name, label in (("ce", "Baseline, constrained"), ("ergo", "Ours, constrained")):
        tables[label] = table_for(generated(name, test, "constrained", progress=not smoke))

# %% [markdown]
# The cascade compares each model over its own valid plans. A paired view: the prompts where both
# greedy plans are valid (and have a cost), cost of the same prompt side by side.

# %%
paired = paired_summary(greedy["ce"], greedy["ergo"])
print(json.dumps(paired, indent=1))

# %%
md = format_table(tables, fmt="markdown")
print(md)
note = (f"\n\n{len(test)} RPLAN test prompts (ground-truth boundary + front door), greedy decoding unless "
        "marked constrained; shipped `cpu`-preset models. Regenerate: `make figures` (notebook 05).\n")
if paired["prompts_both_valid"]:
    note += (f"\nPaired, over the {paired['prompts_both_valid']} prompts where both greedy plans are valid and have a cost: "
             f"baseline {paired['baseline_cost_m']:.3f} m, ours {paired['ours_cost_m']:.3f} m; perfect "
             f"{paired['baseline_perfect_pct']:.1f}% vs {paired['ours_perfect_pct']:.1f}%; ours lower on "
             f"{paired['ours_lower_pct']:.1f}% of them, higher on {paired['ours_higher_pct']:.1f}%.\n")
atomic_write_text(FIG / "table_results.md", [md + note])
write_table_json(FIG / "table_results.json", tables)
atomic_write_text(FIG / "table_results_paired.json", [json.dumps(paired, indent=2) + "\n"])
