"""How often constrained decoding runs out of rollbacks, on the first N real test prompts:
python benchmarks/stuck_rooms.py [N] [MODEL ...]   (default 128, ce ergo)
Prints one JSON line per model: rooms rolled back per plan and the share of plans that used up
their retries (and so ended at their last complete room), beside full coverage and the
required-rooms share of the same plans."""
import json
import sys

from ergoshort.generate import generate
from ergoshort.metrics import as_plans, evaluate
from ergoshort.model import load_model
from ergoshort.paths import read_split

n = int(sys.argv[1]) if len(sys.argv) > 1 else 128
models = sys.argv[2:] or ["ce", "ergo"]
retries = 8                                    # generate's default max_retries
prompts = read_split("test", limit=n)
for name in models:
    stats: dict = {}
    records = generate(load_model(name), prompts, decoding="constrained", stats=stats, progress=False)
    rolled = stats["rolled_back"]
    t = evaluate(as_plans(records))
    print(json.dumps({"model": name, "prompts": n, "rolled_back_per_plan": round(sum(rolled) / len(rolled), 2),
                      "ran_out_of_retries_pct": round(100 * sum(k > retries for k in rolled) / len(rolled), 1),
                      "fully_covered_pct": round(t.fully_covered, 1), "required_rooms_pct": round(t.required_rooms_pct, 1)}))
