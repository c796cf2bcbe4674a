"""Best of N's temperature against what the table checks, on real validation prompts: for each
temperature, both models' best-of-N plans, their fully covered and required-rooms shares, and the
paired ergonomic cost (ergo / ce over the prompts where both plans are valid and have a cost).
python benchmarks/best_of_temperature.py [N] [--temperatures 0.7,0.85,1.0] [--samples 8] [--split valid]
    [--reserve]
Prints one JSON line per temperature."""
import argparse
import json
import time

from ergoshort.apps.experiment import paired_summary
from ergoshort.generation.generate import generate
from ergoshort.evaluation.metrics import as_plans, evaluate
from ergoshort.training.model import load_model
from ergoshort.core.paths import read_split

ap = argparse.ArgumentParser()
ap.add_argument("n", nargs="?", type=int, default=200)
ap.add_argument("--temperatures", default="0.7,0.85,1.0")
ap.add_argument("--samples", type=int, default=8)
ap.add_argument("--split", default="valid", choices=["valid", "test"])
ap.add_argument("--reserve", action="store_true")
a = ap.parse_args()
prompts = read_split(a.split, limit=a.n)
models = {name: load_model(name) for name in ("ce", "ergo")}
for t in (float(v) for v in a.temperatures.split(",")):
    plans, row, start = {}, {"temperature": t, "samples": a.samples, "split": a.split, "prompts": a.n,
                             "reserve": a.reserve}, time.perf_counter()
    for name, model in models.items():
        recs = generate(model, prompts, samples=a.samples, temperature=t, progress=False, reserve=a.reserve)
        plans[name] = as_plans(recs)
        tab = evaluate(plans[name])
        row[name] = {"fully_covered_pct": round(tab.fully_covered, 1), "required_rooms_pct": round(tab.required_rooms_pct, 1),
                     "ergonomic_cost_m": round(tab.ergonomic_cost_m, 3)}
    pr = paired_summary(plans["ce"], plans["ergo"])
    row["paired"] = {"prompts": pr["prompts_both_valid"], "ratio": round(pr["ours_cost_m"] / pr["baseline_cost_m"], 3),
                     "perfect_pct": [round(pr["baseline_perfect_pct"], 1), round(pr["ours_perfect_pct"], 1)]}
    row["seconds"] = round(time.perf_counter() - start)
    print(json.dumps(row), flush=True)
