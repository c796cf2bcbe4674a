"""Generated plans per second on real test prompts: greedy, constrained and best of 8, with the
rooms the constrained decoder rolled back per plan.
python benchmarks/generate_speed.py [--model ergo] [--n 256] [--batch 64] [--samples 8] [--device cpu]
    [--only greedy,constrained]
Prints JSON."""
import argparse
import json
import time

import torch

from ergoshort.generate import generate
from ergoshort.model import load_model
from ergoshort.plan import read_jsonl

ap = argparse.ArgumentParser()
ap.add_argument("--model", default="ergo")
ap.add_argument("--data", default="data/rplan")
ap.add_argument("--n", type=int, default=256)
ap.add_argument("--batch", type=int, default=64)
ap.add_argument("--samples", type=int, default=8)
ap.add_argument("--device", default="cuda" if torch.cuda.is_available() else "cpu")
ap.add_argument("--only", default="", help="comma-separated subset of greedy,constrained,best_of_N")
a = ap.parse_args()
prompts = read_jsonl(f"{a.data}/test.jsonl", limit=a.n)
model = load_model(a.model, device=a.device)
res = {}
runs = {"greedy": dict(decoding="greedy"), "constrained": dict(decoding="constrained"),
        f"best_of_{a.samples}": dict(samples=a.samples)}
if a.only:
    runs = {k: v for k, v in runs.items() if k in a.only.split(",")}
for name, kw in runs.items():
    warm = prompts[:max(a.batch // kw.get("samples", 1), 1)]      # one batch of sequences
    generate(model, warm, batch_size=a.batch, progress=False, **kw)
    if a.device.startswith("cuda"):
        torch.cuda.synchronize()
    stats: dict = {}
    t = time.perf_counter()
    recs = generate(model, prompts, batch_size=a.batch, progress=False, stats=stats, **kw)
    if a.device.startswith("cuda"):
        torch.cuda.synchronize()
    dt = time.perf_counter() - t
    rolled = stats.get("rolled_back", [])
    res[name] = {"seconds": round(dt, 2), "plans_per_s": round(len(prompts) / dt, 2),
                 "parsed_pct": round(100 * sum(r.plan is not None for r in recs) / len(recs), 1),
                 "rolled_back_per_drawn_plan": round(sum(rolled) / len(rolled), 3) if rolled else 0.0}
if "constrained" in res and "greedy" in res:
    res["constrained_vs_greedy_speed"] = round(res["constrained"]["plans_per_s"] / res["greedy"]["plans_per_s"], 3)
res.update({"prompts": len(prompts), "batch": a.batch, "device": a.device, "model": a.model,
            "threads": torch.get_num_threads()})
print(json.dumps(res))
