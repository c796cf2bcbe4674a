"""How often constrained decoding runs out of rollbacks, on the first N real test prompts:
python benchmarks/stuck_rooms.py [N] [MODEL ...] [--[no-]reserve] [--[no-]required-first] [--backtrack B] [--avoid-slivers]
    [--samples K] [--draw] [--temperature T]
(default 128 prompts of the test split, or --split valid; ce ergo; constrained). Prints one JSON line per model: rooms rolled back
per drawn plan and the share of drawn plans that used up their retries (and so ended at their
last complete room), beside full coverage, the required-rooms and no-narrow shares and the
ergonomic cost of the kept plans. --reserve: a closing room leaves space for the required rooms a
plan lacks (generate --reserve); --avoid-slivers: edges keep off walls that would leave a sliver
beside them (rule 2e); --samples K: best of K constrained samples, drawn with generate.BEST_OF's settings
(temperature 0.7, --reserve, --required-first, --backtrack 0) unless given (--no-reserve, --no-required-first);
--draw: one draw of best of N (constrained-sample with generate.BEST_OF's settings, unless given), so
the share of draws that lack a required room shows before the selection hides it;
--backtrack B: rooms a plan that would end lacking a required room may give back (generate.CONSTRAINED: 24).
Prints rooms given back per plan too."""
import argparse
import json

from ergoshort.generation.generate import decoder_settings, generate
from ergoshort.evaluation.metrics import as_plans, evaluate
from ergoshort.training.model import load_model
from ergoshort.core.paths import read_split

ap = argparse.ArgumentParser()
ap.add_argument("n", nargs="?", type=int, default=128)
ap.add_argument("models", nargs="*", default=["ce", "ergo"])
ap.add_argument("--reserve", action=argparse.BooleanOptionalAction, default=None)
ap.add_argument("--avoid-slivers", action="store_true")
ap.add_argument("--required-first", action=argparse.BooleanOptionalAction, default=None)
ap.add_argument("--backtrack", type=int, default=None)
ap.add_argument("--samples", type=int, default=1)
ap.add_argument("--draw", action="store_true")
ap.add_argument("--temperature", type=float, default=None)
ap.add_argument("--split", default="test", choices=["valid", "test"])
a = ap.parse_args()
retries = 8                                    # generate's default max_retries
prompts = read_split(a.split, limit=a.n)
# unset options: generate's defaults (best of N: generate.BEST_OF; one draw: off, temperature 1.0)
best = {"temperature": 1.0, **decoder_settings("constrained", 8 if a.draw else a.samples)}
opts = {k: best.get(k, False) if getattr(a, k) is None else getattr(a, k)
        for k in ("temperature", "reserve", "required_first", "backtrack")}
for name in a.models:
    stats: dict = {}
    decoding = "constrained-sample" if a.draw and a.samples == 1 else "constrained"
    records = generate(load_model(name), prompts, decoding=decoding, stats=stats, progress=False,
                       samples=a.samples, avoid_slivers=a.avoid_slivers, **opts)
    rolled = stats["rolled_back"]
    t = evaluate(as_plans(records))
    print(json.dumps({"model": name, "split": a.split, "prompts": a.n, "samples": a.samples, "draw": a.draw, **opts,
                      "avoid_slivers": a.avoid_slivers,
                      "rolled_back_per_plan": round(sum(rolled) / len(rolled), 2),
                      "given_back_per_plan": round(sum(stats["given_back"]) / len(rolled), 3),
                      "ran_out_of_retries_pct": round(100 * sum(k > retries for k in rolled) / len(rolled), 1),
                      "fully_covered_pct": round(t.fully_covered, 1), "required_rooms_pct": round(t.required_rooms_pct, 1),
                      "no_narrow_pct": round(t.no_narrow_pct, 1), "ergonomic_cost_m": round(t.ergonomic_cost_m, 3)}))
