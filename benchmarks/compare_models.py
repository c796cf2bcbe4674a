"""Two trained baseline/ergonomic pairs side by side on the validation split, to choose which to
ship: python benchmarks/compare_models.py --pair ce ergo --pair runs/cpu2-ce runs/cpu2-ergo [--n 512]

For each model: steps trained, epochs of augmented plans, wall time and the last validation
cross-entropy (from its metrics.jsonl); then, on the first N validation prompts, Table 1's
columns under greedy and constrained decoding, and for each pair the paired ergonomic cost
(ergo / ce, over prompts where both plans are valid). Prints one JSON object."""
import argparse
import json
import time

import torch

from ergoshort.apps.experiment import paired_summary
from ergoshort.generation.generate import generate
from ergoshort.evaluation.metrics import as_plans, evaluate
from ergoshort.training.model import load_model, resolve
from ergoshort.core.paths import read_split

ap = argparse.ArgumentParser()
ap.add_argument("--pair", nargs=2, action="append", metavar=("CE", "ERGO"), required=True)
ap.add_argument("--n", type=int, default=512)
ap.add_argument("--threads", type=int, default=2)
ap.add_argument("--decodings", default="greedy,constrained")
a = ap.parse_args()
torch.set_num_threads(a.threads)
prompts = read_split("valid", limit=a.n)


def training(name):
    """What the metrics log beside the weights says about the run that made them."""
    folder = resolve(name)
    log = folder / "metrics.jsonl"
    if not log.exists():
        log = folder.parent / "metrics.jsonl"          # a run folder's model/ keeps its log one level up
    recs = [json.loads(line) for line in log.read_text().splitlines() if line.strip()]
    val = [r for r in recs if "val_ce" in r]
    start = next((r for r in recs if r.get("event") == "start"), {})
    stop = [r for r in recs if r.get("event") == "stop"]
    steps = val[-1]["step"] if val else None
    cfg = json.loads((folder / "ergoshort.json").read_text()).get("train_config", {}) \
        if (folder / "ergoshort.json").exists() else {}
    batch = cfg.get("batch_size", 32)
    return {"params": start.get("params"), "steps": steps, "val_ce": val[-1]["val_ce"] if val else None,
            "epochs": round(steps * batch / start["train_plans"], 2) if steps and start.get("train_plans") else None,
            "train_minutes": round(stop[-1]["elapsed_s"] / 60, 1) if stop else None}


out = {"prompts": len(prompts), "split": "valid", "threads": a.threads, "pairs": []}
for ce, ergo in a.pair:
    row = {"ce": ce, "ergo": ergo, "training": {ce: training(ce), ergo: training(ergo)}, "decodings": {}}
    for decoding in a.decodings.split(","):
        plans, tables = {}, {}
        for name in (ce, ergo):
            t = time.perf_counter()
            recs = generate(load_model(name), prompts, decoding=decoding, progress=False)
            plans[name] = as_plans(recs)
            tables[name] = {**{k: v for k, v in evaluate(plans[name]).as_dict().items()
                               if k in ("parsability", "validity", "fully_covered", "no_overlap", "mean_coverage",
                                        "ergonomic_cost_m", "perfect_ergonomic_pct", "no_narrow_pct",
                                        "required_rooms_pct")},
                            "seconds": round(time.perf_counter() - t, 1)}
        pr = paired_summary(plans[ce], plans[ergo])
        ratio = pr["ours_cost_m"] / pr["baseline_cost_m"] if pr.get("baseline_cost_m") else None
        row["decodings"][decoding] = {"tables": tables, "paired_prompts": pr["prompts_both_valid"],
                                      "paired_cost_ratio": None if ratio is None else round(ratio, 3)}
    out["pairs"].append(row)
print(json.dumps(out, indent=1))
