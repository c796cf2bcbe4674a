"""Time the Table 1 metrics on real plans: python benchmarks/metrics_speed.py [PLANS.jsonl] [N]
Prints JSON. Default: the first 4,000 plans of data/rplan/test.jsonl (run `make data` first)."""
import json
import sys
import time

from ergoshort.evaluation.metrics import evaluate
from ergoshort.core.plan import read_jsonl

path = sys.argv[1] if len(sys.argv) > 1 else "data/rplan/test.jsonl"
n = int(sys.argv[2]) if len(sys.argv) > 2 else 4000
plans = read_jsonl(path, limit=n)
t = time.perf_counter()
table = evaluate(plans)
dt = time.perf_counter() - t
print(json.dumps({"plans": len(plans), "seconds": round(dt, 3), "plans_per_s": round(len(plans) / dt, 1),
                  "ergonomic_cost_m": table.ergonomic_cost_m}))
