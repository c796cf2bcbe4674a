"""Plausibility and coverage of generated plans beside the ground truth, on the head of a split
(tune decoders here, on `valid`, never on the whole test split). Prints JSON: per column the
Table 1 fields that say whether plans are apartments (`metrics.Table`), and the seconds taken.

python benchmarks/plausibility.py [--split valid] [--n 300] [--models ce] [--decodings constrained]
    [--set name=value ...]   (decoder settings, e.g. --set plausible=False)
"""
import argparse
import json
import time

KEYS = ("plans", "validity", "fully_covered", "no_overlap", "ergonomic_cost_m", "perfect_ergonomic_pct",
        "mean_coverage", "no_narrow_pct", "required_rooms_pct", "plausible_pct", "plausible_always_pct",
        "plausible_outside_pct", "plausible_counts_pct", "living_room_pct", "balcony_outside_pct",
        "three_bathrooms_pct", "master_per_plan", "small_rooms_pct")


COMMON = ("living", "master", "kitchen", "bathroom", "second", "balcony")


def median_areas(plans) -> dict:
    """Median area (m2) of each common room type's rooms in `plans` (None where there is none)."""
    import numpy as np

    from ergoshort.core.plan import RoomType
    from ergoshort.knowledge.plausible import area_m2
    out = {}
    for name in COMMON:
        t = RoomType[name.upper()]
        a = [area_m2(r.polygon) for p in plans if p is not None for r in p.rooms if r.type == t]
        out[name] = round(float(np.median(a)), 2) if a else None
    return out


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--data", default="data/rplan")
    ap.add_argument("--split", default="valid")
    ap.add_argument("--n", type=int, default=300)
    ap.add_argument("--models", default="ce")
    ap.add_argument("--decodings", default="constrained")
    ap.add_argument("--batch", type=int, default=64)
    ap.add_argument("--set", action="append", default=[], help="decoder setting name=value (Python literal)")
    a = ap.parse_args()
    import ast

    import torch
    torch.set_num_threads(2)
    from ergoshort.generation.generate import generate
    from ergoshort.evaluation.metrics import as_plans, evaluate
    from ergoshort.training.model import load_model
    from ergoshort.core.plan import read_jsonl
    settings = {k: ast.literal_eval(v) for k, v in (s.split("=", 1) for s in a.set)}
    prompts = read_jsonl(f"{a.data}/{a.split}.jsonl", limit=a.n)
    pick = lambda t: {k: round(v, 3) if isinstance(v, float) else v for k, v in t.as_dict().items() if k in KEYS}
    out = {"split": a.split, "n": len(prompts), "settings": a.set, "ground_truth": pick(evaluate(prompts))}
    out["ground_truth"]["median_area_m2"] = median_areas(prompts)
    for m in a.models.split(","):
        model = load_model(m)
        for d in a.decodings.split(","):
            t = time.perf_counter()
            recs = generate(model, prompts, decoding=d, batch_size=a.batch, progress=False, **settings)
            plans = as_plans(recs)
            col = pick(evaluate(plans))
            col["median_area_m2"] = median_areas(plans)
            col["seconds"] = round(time.perf_counter() - t, 1)
            out[f"{m}/{d}"] = col
    print(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()
