"""Room programmes on real test prompts: python benchmarks/programme_adherence.py [N] [MODEL ...]
For each model and programme (none included), constrained decoding on the first N test prompts
(default 256, data/rplan/test.jsonl): share of valid plans that meet the programme (plans that
end short are drawn again, then refused: `programme_unmet`), share of prompts that got a plan
meeting it, validity, full coverage, ergonomic cost and rooms rolled back per plan. Prints one
JSON line per run."""
import json
import sys
import time

from ergoshort.knowledge.programme import Programme
from ergoshort.apps.experiment import as_plans
from ergoshort.generation.generate import generate
from ergoshort.evaluation.metrics import evaluate, plan_geometry
from ergoshort.training.model import load_model
from ergoshort.core.plan import read_jsonl

n = int(sys.argv[1]) if len(sys.argv) > 1 else 256
models = sys.argv[2:] or ["ce", "ergo"]
PROGRAMMES = ["", "kitchen>=1,bathroom>=1", "bathroom=1,second=2", "bathroom=2,master=1,second=2"]
prompts = read_jsonl("data/rplan/test.jsonl", limit=n)
for name in models:
    model = load_model(name)
    for text in PROGRAMMES:
        prog = Programme.parse(text)
        stats: dict = {}
        t = time.perf_counter()
        recs = generate(model, prompts, decoding="constrained", programme=prog or None, stats=stats, progress=False)
        dt = time.perf_counter() - t
        plans = as_plans(recs)
        valid = [p for p, g in zip([p for p in plans if p], plan_geometry([p for p in plans if p])) if g.valid]
        met = sum(prog.satisfied_by([r.type for r in p.rooms]) for p in valid)
        table = evaluate(plans)
        print(json.dumps({"model": name, "programme": text or "none", "prompts": len(prompts),
                          "valid": len(valid), "meets_programme_pct": round(100 * met / max(len(valid), 1), 1),
                          "prompts_with_a_plan_meeting_it_pct": round(100 * met / len(prompts), 1),
                          "programme_unmet": sum(r.code == "programme_unmet" for r in recs),
                          "validity_pct": round(table.validity, 1), "fully_covered_pct": round(table.fully_covered, 1),
                          "ergonomic_cost_m": round(table.ergonomic_cost_m, 3),
                          "perfect_pct": round(table.perfect_ergonomic_pct, 1),
                          "rolled_back_per_plan": round(sum(stats["rolled_back"]) / len(stats["rolled_back"]), 2),
                          "plans_per_s": round(len(prompts) / dt, 2)}), flush=True)
