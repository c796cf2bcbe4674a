"""The golden record of the decoders: which token ids each decoding writes for a fixed set of
prompts, with both shipped models. Restructuring the decoder must keep every entry; a change
that alters plans on purpose regenerates the record in the same commit and says so.

    python tests/golden_decoding.py            # compare (what the test does), prints the moved cases
    python tests/golden_decoding.py --write    # regenerate tests/fixtures/golden_decoding.json
    python tests/golden_decoding.py --vouch    # compare; where identical, add this machine to the record's

The record lists the machines (torch build, CPU kernels) it was checked on: the test runs there and
skips elsewhere, since other kernels may add in another order. The tests pin torch's kernels to
AVX2's (`ATEN_CPU_CAPABILITY=avx2`, tests/conftest.py), so any x86 machine with AVX2, AVX-512
ones included, checks the record; run this script with the same setting.

Prompts: the demo outlines (the project's own), plans from nothing, and the first real plans of
the suite's own RPLAN sample (`conftest.real_plans`; skipped without RPLAN). Only a short hash of
each sequence is stored: nothing decoded from RPLAN is committed.
"""
from __future__ import annotations

import hashlib
import json
import sys
from pathlib import Path

FIXTURE = Path(__file__).parent / "fixtures" / "golden_decoding.json"
MODELS = ("ce", "ergo")
PROGRAMME = "bathroom=2,second>=1"

# case name -> (prompt set, prompts taken, generate() settings)
CASES = {
    "demo/greedy": ("demo", 6, dict(decoding="greedy")),
    "scratch/sample": ("scratch", 8, dict(decoding="sample", seed=1)),
    "demo/constrained": ("demo", 6, dict(decoding="constrained")),
    "demo/constrained-sample": ("demo", 6, dict(decoding="constrained-sample", seed=3)),
    "demo/best-of-4": ("demo", 6, dict(samples=4, seed=2)),
    "demo/programme": ("demo", 6, dict(decoding="constrained", programme=PROGRAMME)),
    "rplan/greedy": ("rplan", 32, dict(decoding="greedy")),
    "rplan/constrained": ("rplan", 32, dict(decoding="constrained")),
    "rplan/constrained-sample": ("rplan", 24, dict(decoding="constrained-sample", seed=5)),
    "rplan/best-of-8": ("rplan", 8, dict(samples=8)),
    "rplan/programme": ("rplan", 8, dict(decoding="constrained", programme=PROGRAMME)),
    "rplan/keep-kitchen-bathroom": ("rplan", 8, dict(decoding="constrained", keep="kitchen,bathroom")),
}
BATCH = 8          # small batches, so that refilling a finished row's place is exercised too


def machine() -> dict:
    """What the floating-point order of the model's arithmetic depends on: the record holds for
    the same torch build on the same CPU kernels."""
    import torch
    return {"torch": torch.__version__, "cpu": torch.backends.cpu.get_cpu_capability()}


def digest(ids) -> str:
    return hashlib.sha256(json.dumps(list(map(int, ids))).encode()).hexdigest()[:16]


def prompts_for(kind: str, n: int, real_plans=None):
    from ergoshort.apps.demo import demo_prompts
    if kind == "demo":
        return demo_prompts()[:n]
    if kind == "scratch":
        return None
    return real_plans[:n]


def run_case(model, name: str, real_plans=None) -> list[str]:
    """The digests of the sequences that case `name` writes (one per prompt, in prompt order)."""
    from ergoshort.generation.generate import generate, kept_rooms
    from ergoshort.core import tokens as tk
    kind, n, kw = CASES[name]
    kw = dict(kw)
    prompts = prompts_for(kind, n, real_plans)
    keep = kw.pop("keep", None)
    if keep:
        prompts = [kept_rooms(p, keep) for p in prompts]
        kw["keep_rooms"] = True
    recs = generate(model, prompts, n=n if prompts is None else 0, batch_size=BATCH, progress=False, **kw)
    return [digest(tk.encode_ids(r.plan)) if r.plan is not None else f"error:{r.error.split(':')[0]}" for r in recs]


def record(real_plans=None, models=MODELS) -> dict:
    from ergoshort.training.model import load_model
    out = {}
    for m in models:
        model = load_model(m)
        for name, (kind, _, _) in CASES.items():
            if kind == "rplan" and real_plans is None:
                continue
            out[f"{m}:{name}"] = run_case(model, name, real_plans)
    return out


def _real_plans():
    """The suite's RPLAN sample, made as `conftest.real_plans` makes it."""
    import tempfile

    from data_prep.pipeline import prepare
    from ergoshort.core import paths
    from ergoshort.core.plan import read_jsonl
    src = paths.rplan_source()
    if src is None or not src.exists():
        return None
    out = Path(tempfile.mkdtemp())
    prepare(src, out, limit=400, workers=1, progress=False)
    return [p for s in ("train", "valid", "test") for p in read_jsonl(out / f"{s}.jsonl")]


if __name__ == "__main__":
    import os
    os.environ.setdefault("ATEN_CPU_CAPABILITY", "avx2")        # as the tests pin it (conftest)
    import torch
    torch.set_num_threads(1)            # as each pytest-xdist worker runs (conftest)
    got = record(_real_plans())
    if "--write" in sys.argv:
        FIXTURE.parent.mkdir(exist_ok=True)
        FIXTURE.write_text(json.dumps({"machines": [machine()], **got}, indent=1) + "\n")
        print(f"wrote {FIXTURE}: {len(got)} cases, {sum(map(len, got.values()))} sequences")
    else:
        want = json.loads(FIXTURE.read_text())
        machines = want.pop("machines")
        moved = {k: sum(a != b for a, b in zip(v, want.get(k, []))) for k, v in got.items()}
        if "--vouch" in sys.argv and not any(moved.values()) and set(got) == set(want) and machine() not in machines:
            FIXTURE.write_text(json.dumps({"machines": machines + [machine()], **want}, indent=1) + "\n")
            print(f"identical on {machine()}: added to the record's machines")
        print(json.dumps({k: v for k, v in moved.items() if v} or "identical"))
