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
# the masks of `ergoshort.constraints`: rooms inside the boundary, never over an earlier room,
# simple, of a plausible size) and best of N (N constrained samples per prompt, the valid plan
# covering most of the boundary kept, ties to the lower ergonomic cost). Two usability checks
# sit below the paper's six rows: no narrow spaces and the required rooms.

# %% tags=["parameters"]
smoke: bool = False  # CI mode: a handful of prompts, tables to build/figures-smoke
publish: bool = False  # set by make figures: write figures/ from the prepared split
n_prompts: int = 0  # test prompts to use, 0 for the whole test split
constrained: bool = True  # add the constrained and best-of-N columns
constrained_prompts: int = 0  # prompts for those columns, 0 for the same as greedy; slower on a CPU
best_of: int = 8  # N of best of N, 0 to leave it out

# %%
import json

from IPython.display import Markdown, display

from ergoshort import paths
from ergoshort.experiment import as_plans, generated, paired_summary
from ergoshort.metrics import evaluate, format_table, write_table_json
from ergoshort.plan import atomic_write_text
from ergoshort.samples import notebook_plans

FIG = paths.figure_dir(smoke, publish)
limit = 12 if smoke else (n_prompts or None)
test, source_note = notebook_plans("test", limit, smoke, publish)
print(source_note)
greedy = {name: as_plans(generated(name, test, "greedy", progress=not smoke)) for name in ("ce", "ergo")}
tables = {"Baseline": evaluate(greedy["ce"]), "Ours": evaluate(greedy["ergo"])}
tables["RPLAN"] = evaluate(test)
decoded = {"greedy": greedy}
if constrained:
    sub = test[:constrained_prompts] if constrained_prompts else test
    runs = {"constrained": dict(decoding="constrained")}
    if best_of > 1:
        runs[f"best of {best_of}"] = dict(decoding="constrained", samples=best_of)
    for dec, kw in runs.items():
        decoded[dec] = {name: as_plans(generated(name, sub, progress=not smoke, **kw)) for name in ("ce", "ergo")}
        tables[f"Baseline, {dec}"] = evaluate(decoded[dec]["ce"])
        tables[f"Ours, {dec}"] = evaluate(decoded[dec]["ergo"])

# %% [markdown]
# The cascade compares each model over its own valid plans. A paired view, under each decoding:
# the prompts where both plans are valid (and have a cost), cost of the same prompt side by side.

# %%
paired_all = {dec: paired_summary(d["ce"], d["ergo"]) for dec, d in decoded.items()}
paired = paired_all["greedy"]
for dec, pr in paired_all.items():
    if pr["prompts_both_valid"]:
        print(f"{dec}: {pr['prompts_both_valid']} prompts, baseline {pr['baseline_cost_m']:.3f} m vs ours "
              f"{pr['ours_cost_m']:.3f} m, perfect {pr['baseline_perfect_pct']:.1f}% vs {pr['ours_perfect_pct']:.1f}%")

# %%
md = format_table(tables, fmt="markdown")
display(Markdown(md))
note = (f"\n\n{len(test)} RPLAN test prompts (ground-truth boundary + front door), greedy decoding unless "
        "marked; shipped `cpu`-preset models. Regenerate: `make figures` (notebook 05).\n")
if constrained and len(sub) != len(test):
    note += f"\nConstrained and best-of-N columns: the first {len(sub)} of those prompts.\n"
if paired["prompts_both_valid"]:
    note += (f"\nPaired, over the {paired['prompts_both_valid']} prompts where both greedy plans are valid and have a cost: "
             f"baseline {paired['baseline_cost_m']:.3f} m, ours {paired['ours_cost_m']:.3f} m; perfect "
             f"{paired['baseline_perfect_pct']:.1f}% vs {paired['ours_perfect_pct']:.1f}%; ours lower on "
             f"{paired['ours_lower_pct']:.1f}% of them, higher on {paired['ours_higher_pct']:.1f}%.\n")
atomic_write_text(FIG / "table_results.md", [md + note])
write_table_json(FIG / "table_results.json", tables)
atomic_write_text(FIG / "table_results_paired.json", [json.dumps(paired_all, indent=2) + "\n"])
