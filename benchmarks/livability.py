"""Livability of decoded plans beside the real plans of the same outlines (docs/evaluation.md):
python benchmarks/livability.py [--split valid] [--n 256] [--from-end] [--models ce,ergo]
                                [--decodings constrained,best-of-8] [--set door_depth=8 ...]
Prints one JSON object: for the real plans and each model x decoding, the Table 1 livability
rows, validity, coverage and plausibility, and bedrooms per plan against the real plan of the
same outline by area band. `--from-end` takes the last N prompts of the split (the issue's
figures use the last 1,000 test prompts); `--set` overrides decoder settings."""
import argparse
import json
import time

from ergoshort.generation.generate import generate
from ergoshort.knowledge.livability import bedrooms_against_real
from ergoshort.evaluation.metrics import evaluate
from ergoshort.training.model import load_model
from ergoshort.core.paths import read_split

KEYS = ("plans", "validity", "fully_covered", "plausible_pct", "required_rooms_pct", "door_in_circulation_pct",
        "private_reached_pct", "private_reached_ensuite_pct", "all_reachable_pct", "habitable_outside_pct",
        "bedrooms_per_plan", "ergonomic_cost_m", "perfect_ergonomic_pct")


def row(plans) -> dict:
    t = evaluate(plans).as_dict()
    return {k: (round(t[k], 2) if isinstance(t[k], float) else t[k]) for k in KEYS}


def value(text: str):
    for cast in (int, float):
        try:
            return cast(text)
        except ValueError:
            pass
    return text


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--split", default="valid")
    ap.add_argument("--n", type=int, default=256)
    ap.add_argument("--from-end", action="store_true")
    ap.add_argument("--models", default="ce,ergo")
    ap.add_argument("--decodings", default="constrained")
    ap.add_argument("--set", nargs="*", default=[])
    a = ap.parse_args()
    real = read_split(a.split)
    real = real[-a.n:] if a.from_end else real[:a.n]
    settings = {k: value(v) for k, v in (s.split("=", 1) for s in a.set)}
    out = {"split": a.split, "n": len(real), "from_end": a.from_end, "settings": settings, "real": row(real)}
    for name in [m for m in a.models.split(",") if m]:
        model = load_model(name)
        for d in a.decodings.split(","):
            samples = int(d.split("-")[-1]) if d.startswith("best-of-") else 1
            t = time.time()
            recs = generate(model, real, decoding="constrained" if samples == 1 else "constrained-sample",
                            samples=samples, progress=False, **settings)
            plans = [r.plan for r in recs]
            out[f"{name}/{d}"] = row(plans) | {"seconds": round(time.time() - t, 1),
                                               "bedrooms_vs_real": bedrooms_against_real(plans, real)}
    print(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()
