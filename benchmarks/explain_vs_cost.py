"""Explanations against the cost they explain: python benchmarks/explain_vs_cost.py [PLANS.jsonl]
For every plan (default data/rplan/test.jsonl): does `explain` give the same total and as many
assignments as `ergonomics`, and is each pair's closest-point distance its cost distance? Prints JSON."""
import json
import math
import sys
import time

from ergoshort.knowledge.ergonomics import ergonomic_costs
from ergoshort.apps.explain import explain
from ergoshort.core.plan import METRES_PER_UNIT, read_jsonl

plans = read_jsonl(sys.argv[1] if len(sys.argv) > 1 else "data/rplan/test.jsonl")
t = time.perf_counter()
mismatches = pairs = 0
worst = 0.0
for plan, cost in zip(plans, ergonomic_costs(plans)):
    e = explain(plan)
    pairs += len(e.pairs)
    same = (math.isnan(e.total_m) and math.isnan(cost.total)) or math.isclose(e.total_m, cost.total, rel_tol=1e-12)
    mismatches += not same or len(e.pairs) != len(cost.assignments)
    for p in e.pairs:
        (x0, y0), (x1, y1) = p.points
        worst = max(worst, abs(math.hypot(x1 - x0, y1 - y0) * METRES_PER_UNIT - p.distance_m))
print(json.dumps({"plans": len(plans), "pairs": pairs, "mismatched_plans": mismatches,
                  "max_point_distance_error_m": worst, "seconds": round(time.perf_counter() - t, 1)}))
