"""Generate-and-evaluate for named models on a prompt set, cached on disk (notebooks 05-07)."""
from __future__ import annotations

import hashlib
import json
from pathlib import Path
from typing import Sequence

from . import paths
from .metrics import DEFAULT_PROTOCOL, Table, as_plans, evaluate
from .plan import FloorPlan, Generated, read_generated


def prompts_key(prompts: Sequence[FloorPlan]) -> str:
    h = hashlib.blake2b(digest_size=6)
    for p in prompts:
        h.update(json.dumps([p.id, p.boundary, p.door.points]).encode())
    return h.hexdigest()


def generated(model_name: str, prompts: Sequence[FloorPlan], decoding: str = "greedy",
              cache: Path | None = None, batch_size: int = 64, progress: bool = True,
              samples: int = 1) -> list[Generated]:
    """Generated records for the prompts, from `build/generated` when the same model file and
    prompts were already decoded. `samples` > 1: best of N constrained samples."""
    from .generate import generate, write_generated
    from .model import load_model, resolve
    folder = resolve(model_name)
    weights = (folder / "model.safetensors").stat()
    how = f"best{samples}" if samples > 1 else decoding
    tag = f"{Path(str(model_name)).name}_{how}_{len(prompts)}_{prompts_key(prompts)}_{int(weights.st_mtime)}"
    cache = cache or paths.BUILD / "generated"
    path = cache / f"{tag}.jsonl"
    if path.exists():
        recs = read_generated(path)
        # Files cached before error records kept their token ids: decode the cut-off prompts
        # again (deterministic decodings only) so that the paper protocol can read them.
        stale = [i for i, r in enumerate(recs) if r.code == "missing_eos" and not r.ids]
        if stale and samples == 1 and decoding in ("greedy", "constrained"):
            again = generate(load_model(model_name), [prompts[i] for i in stale], decoding=decoding,
                             batch_size=batch_size, progress=progress)
            for i, r in zip(stale, again):
                recs[i] = r
            write_generated(path, recs)
        return recs
    recs = generate(load_model(model_name), prompts, decoding=decoding, batch_size=batch_size, progress=progress,
                    samples=samples)
    write_generated(path, recs)
    return recs


def table_for(records: Sequence[Generated], protocol: str = DEFAULT_PROTOCOL) -> Table:
    return evaluate(as_plans(records, protocol), protocol)


def valid_and_covered(plans: Sequence[FloorPlan | None], min_coverage: float = 0.0) -> list[bool]:
    """Per plan: parsed, valid geometry, and covering at least `min_coverage` of its boundary."""
    from .metrics import plan_geometry
    parsed = [p for p in plans if p is not None]
    geo = iter(plan_geometry(parsed))
    out = []
    for p in plans:
        g = next(geo) if p is not None else None
        out.append(bool(g is not None and g.valid and g.coverage >= min_coverage))
    return out


def paired_summary(baseline: Sequence[FloorPlan | None], ours: Sequence[FloorPlan | None],
                   protocol: str = DEFAULT_PROTOCOL) -> dict:
    """Both models on the same prompts: only prompts where both plans are valid and have a cost.
    Mean cost and perfect share of each, how often ours is lower / higher, per-term means."""
    import numpy as np

    from .ergonomics import ergonomic_costs
    ok = [i for i, (a, b) in enumerate(zip(valid_and_covered(baseline), valid_and_covered(ours))) if a and b]
    ca, cb = ergonomic_costs([baseline[i] for i in ok], protocol), ergonomic_costs([ours[i] for i in ok], protocol)
    pairs = [(a, b) for a, b in zip(ca, cb) if a.defined and b.defined]
    out: dict = {"prompts_both_valid": len(pairs)}
    if not pairs:
        return out
    a, b = (np.array([p[k].total for p in pairs]) for k in (0, 1))

    def term_mean(k, term):
        v = [p[k].terms[term] for p in pairs if not np.isnan(p[k].terms[term])]
        return float(np.mean(v)) if v else None

    out.update({"baseline_cost_m": float(a.mean()), "ours_cost_m": float(b.mean()),
                "baseline_perfect_pct": float(100 * np.mean(a == 0)), "ours_perfect_pct": float(100 * np.mean(b == 0)),
                "ours_lower_pct": float(100 * np.mean(b < a)), "ours_higher_pct": float(100 * np.mean(b > a)),
                "terms_m": {t: {"baseline": term_mean(0, t), "ours": term_mean(1, t)} for t in pairs[0][0].terms}})
    return out
