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
from ergoshort.experiment import generated, table_for
from ergoshort.metrics import evaluate, format_table, write_table_json
from ergoshort.plan import atomic_write_text

FIG = paths.figure_dir(smoke)
limit = 12 if smoke else (n_prompts or None)
test = real_plans("test", limit=limit, strict=True)
print(f"{len(test)} test prompts")
tables = {}
for name, label in (("ce", "Baseline"), ("ergo", "Ours")):
    tables[label] = table_for(generated(name, test, "greedy", progress=not smoke))
tables["RPLAN"] = evaluate(test)
if constrained:
    for name, label in (("ce", "Baseline, constrained"), ("ergo", "Ours, constrained")):
        tables[label] = table_for(generated(name, test, "constrained", progress=not smoke))

# %% [markdown]
# The cascade compares each model over its own valid plans. A paired view: the prompts where both
# greedy plans are valid (and have a cost), cost of the same prompt side by side.

# %%
import numpy as np

from ergoshort.ergonomics import ergonomic_costs
from ergoshort.experiment import as_plans, valid_and_covered

pl = {name: as_plans(generated(name, test, "greedy", progress=False)) for name in ("ce", "ergo")}
good = {n: valid_and_covered(p) for n, p in pl.items()}
ok = [i for i in range(len(test)) if all(good[n][i] for n in pl)]
costs = {n: ergonomic_costs([pl[n][i] for i in ok]) for n in pl}
# a valid plan with no room that a rule applies to has no cost: leave such prompts out of the pairs
both = [k for k in range(len(ok)) if all(costs[n][k].defined for n in pl)]
ok, costs = [ok[k] for k in both], {n: [costs[n][k] for k in both] for n in pl}
paired = {n: np.array([c.total for c in costs[n]]) for n in pl}


def term_mean(cs, term):
    v = [c.terms[term] for c in cs if not np.isnan(c.terms.get(term, np.nan))]
    return float(np.mean(v)) if v else None


paired_summary = {"prompts_both_valid": len(ok)}
if ok:
    paired_summary.update({
        "baseline_cost_m": float(paired["ce"].mean()), "ours_cost_m": float(paired["ergo"].mean()),
        "baseline_perfect_pct": float(100 * np.mean(paired["ce"] == 0)),
        "ours_perfect_pct": float(100 * np.mean(paired["ergo"] == 0)),
        "ours_lower_pct": float(100 * np.mean(paired["ergo"] < paired["ce"])),
        "ours_higher_pct": float(100 * np.mean(paired["ergo"] > paired["ce"])),
        "terms_m": {t: {"baseline": term_mean(costs["ce"], t), "ours": term_mean(costs["ergo"], t)}
                    for t in costs["ce"][0].terms}})
print(json.dumps(paired_summary, indent=1))

# %%
md = format_table(tables, fmt="markdown")
print(md)
note = (f"\n\n{len(test)} RPLAN test prompts (ground-truth boundary + front door), greedy decoding unless "
        "marked constrained; shipped `cpu`-preset models. Regenerate: `make figures` (notebook 05).\n")
if paired_summary["prompts_both_valid"]:
    note += (f"\nPaired, over the {paired_summary['prompts_both_valid']} prompts where both greedy plans are valid and have a cost: "
             f"baseline {paired_summary['baseline_cost_m']:.3f} m, ours {paired_summary['ours_cost_m']:.3f} m; perfect "
             f"{paired_summary['baseline_perfect_pct']:.1f}% vs {paired_summary['ours_perfect_pct']:.1f}%; ours lower on "
             f"{paired_summary['ours_lower_pct']:.1f}% of them, higher on {paired_summary['ours_higher_pct']:.1f}%.\n")
atomic_write_text(FIG / "table_results.md", [md + note])
write_table_json(FIG / "table_results.json", tables)
atomic_write_text(FIG / "table_results_paired.json", [json.dumps(paired_summary, indent=2) + "\n"])
