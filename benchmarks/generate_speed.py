"""Generated plans per second for real test prompts, greedy vs constrained decoding.
python benchmarks/generate_speed.py [--model ergo] [--n 512] [--batch 64] [--device cpu]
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
ap.add_argument("--n", type=int, default=512)
ap.add_argument("--batch", type=int, default=64)
ap.add_argument("--device", default="cuda" if torch.cuda.is_available() else "cpu")
a = ap.parse_args()
prompts = read_jsonl(f"{a.data}/test.jsonl", limit=a.n)
model = load_model(a.model, device=a.device)
res = {}
for decoding in ("greedy", "constrained"):
    generate(model, prompts[: a.batch], decoding=decoding, batch_size=a.batch, progress=False)   # warm-up
    if a.device.startswith("cuda"):
        torch.cuda.synchronize()
    t = time.perf_counter()
    recs = generate(model, prompts, decoding=decoding, batch_size=a.batch, progress=False)
    if a.device.startswith("cuda"):
        torch.cuda.synchronize()
    dt = time.perf_counter() - t
    res[decoding] = {"seconds": round(dt, 2), "plans_per_s": round(len(prompts) / dt, 2),
                     "parsed_pct": round(100 * sum("error" not in r for r in recs) / len(recs), 1)}
res["constrained_overhead"] = round(res["constrained"]["seconds"] / res["greedy"]["seconds"] - 1, 3)
res.update({"prompts": len(prompts), "batch": a.batch, "device": a.device, "model": a.model,
            "threads": torch.get_num_threads()})
print(json.dumps(res))
