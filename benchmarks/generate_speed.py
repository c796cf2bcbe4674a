"""Generated plans per second on real test prompts: greedy, constrained and best of N, for this
code and, with --before, for another checkout of the project (a git worktree), alternating
the two in one run so that both see the same machine. Prints JSON: per model and decoding the
seconds, plans per second, speed ratio (now / before), whether both wrote the same plans and the
draws made per plan (best of N stops early).

python benchmarks/generate_speed.py [--before ../before] [--models ce,ergo] [--n 256] [--batch 64]
    [--samples 8] [--only greedy,constrained,best_of_8] [--rounds 1] [--threads 2] [--workers 1]
(`git worktree add ../before <commit>` makes the other checkout.) With greedy and constrained both
asked for and --before, constrained decoding now is also timed against greedy decoding before,
the two back to back in each round: per model, the median ratio and its range. --workers N
decodes this code's runs in N processes of one thread each (`generate(workers=N)`), and the
other checkout's too where it has them (`ergoshort/core/shards.py`); else the other runs as it is."""
import argparse
import hashlib
import json
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parents[1]


def worker(a) -> None:
    """One timing in this process, of the code on sys.path (PYTHONPATH chooses the checkout)."""
    import torch
    torch.set_num_threads(a.threads)
    try:
        from ergoshort.core import tokens as tk
        from ergoshort.core.plan import read_jsonl
        from ergoshort.generation.generate import generate
        from ergoshort.training.model import load_model
    except ImportError:         # a checkout from before the layer folders
        from ergoshort import tokens as tk
        from ergoshort.generate import generate
        from ergoshort.model import load_model
        from ergoshort.plan import read_jsonl
    prompts = read_jsonl(f"{a.data}/test.jsonl", limit=a.n)
    model = load_model(a.model)
    kw = {"decoding": a.decoding} if a.decoding != "best_of" else {"samples": a.samples}
    if a.workers > 1:
        kw["workers"] = a.workers
    generate(model, prompts[:max(a.batch // kw.get("samples", 1), 1)], batch_size=a.batch, progress=False, **kw)
    stats: dict = {}
    t = time.perf_counter()
    recs = generate(model, prompts, batch_size=a.batch, progress=False, stats=stats, **kw)
    dt = time.perf_counter() - t
    h = hashlib.sha256()
    for r in recs:
        h.update(json.dumps(tk.encode_ids(r.plan) if r.plan is not None else r.error).encode())
    rolled = stats.get("rolled_back", [])
    print(json.dumps({"seconds": round(dt, 2), "plans_per_s": round(len(prompts) / dt, 2), "plans": h.hexdigest()[:16],
                      "rolled_back_per_drawn_plan": round(sum(rolled) / len(rolled), 3) if rolled else 0.0,
                      "draws_per_plan": round(len(rolled) / len(prompts), 2)}))


def workers(tree: Path, a) -> int:
    """The processes a checkout's runs use: --workers where it has them."""
    return a.workers if any((tree / "ergoshort" / f).exists() for f in ("shards.py", "core/shards.py")) else 1


def timed(tree: Path, a, model: str, decoding: str) -> dict:
    env = {**os.environ, "PYTHONPATH": str(tree), "OMP_NUM_THREADS": str(a.threads)}
    cmd = [sys.executable, str(HERE / "benchmarks" / "generate_speed.py"), "--worker", "--model", model,
           "--decoding", decoding, "--data", str(Path(a.data).resolve()), "--n", str(a.n), "--batch", str(a.batch),
           "--samples", str(a.samples), "--threads", str(a.threads),
           "--workers", str(workers(tree, a))]
    out = subprocess.run(cmd, env=env, cwd=tree, capture_output=True, text=True)
    if out.returncode:
        sys.exit(f"error: {tree}: {model} {decoding}: {out.stderr.strip().splitlines()[-1]}")
    return json.loads(out.stdout.strip().splitlines()[-1])


def cross(trees: dict, a, model: str) -> dict:
    """Constrained decoding now against greedy decoding before, timed back to back in each round
    (who goes first alternates): the machine's drift between rounds, larger than the effect,
    then cancels out of each round's ratio. The median and the range of those ratios."""
    ratios = []
    for k in range(a.rounds):
        pair = [("before", "greedy"), ("now", "constrained")]
        got = {t: timed(trees[t], a, model, d) for t, d in (pair if k % 2 == 0 else pair[::-1])}
        ratios.append(round(got["now"]["plans_per_s"] / got["before"]["plans_per_s"], 3))
    return {"median": statistics.median(ratios), "min": min(ratios), "max": max(ratios), "per_round": ratios}


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--before", help="another checkout of the project to time beside this one")
    ap.add_argument("--models", default="ce,ergo")
    ap.add_argument("--data", default="data/rplan")
    ap.add_argument("--n", type=int, default=256)
    ap.add_argument("--batch", type=int, default=64)
    ap.add_argument("--samples", type=int, default=8)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--rounds", type=int, default=1)
    ap.add_argument("--workers", type=int, default=1, help="processes for each run of a checkout that has them")
    ap.add_argument("--only", default="", help="comma-separated subset of greedy,constrained,best_of_N")
    ap.add_argument("--worker", action="store_true", help=argparse.SUPPRESS)
    ap.add_argument("--model", help=argparse.SUPPRESS)
    ap.add_argument("--decoding", help=argparse.SUPPRESS)
    a = ap.parse_args()
    if a.worker:
        return worker(a)
    trees = {"now": HERE} | ({"before": Path(a.before).resolve()} if a.before else {})
    runs = {"greedy": "greedy", "constrained": "constrained", f"best_of_{a.samples}": "best_of"}
    if a.only:
        runs = {k: v for k, v in runs.items() if k in a.only.split(",")}
    res: dict = {"prompts": a.n, "batch": a.batch, "threads": a.threads, "rounds": a.rounds, "workers_now": a.workers}
    if a.before:
        res["workers_before"] = workers(trees["before"], a)
    for model in a.models.split(","):
        for name, decoding in runs.items():
            got: dict = {t: [] for t in trees}
            for k in range(a.rounds):
                for t in (list(trees) if k % 2 == 0 else list(trees)[::-1]):     # alternate who goes first
                    got[t].append(timed(trees[t], a, model, decoding))
            row = {t: {"seconds": min(g["seconds"] for g in v), "plans_per_s": max(g["plans_per_s"] for g in v),
                       "rolled_back_per_drawn_plan": v[0]["rolled_back_per_drawn_plan"],
                       "draws_per_plan": v[0].get("draws_per_plan")} for t, v in got.items()}
            if "before" in got:
                row["speed_ratio"] = round(row["now"]["plans_per_s"] / row["before"]["plans_per_s"], 3)
                row["same_plans"] = all(g["plans"] == got["before"][0]["plans"] for v in got.values() for g in v)
            res[f"{model}:{name}"] = row
        if "before" in trees and {"greedy", "constrained"} <= set(runs):
            res[f"{model}:constrained_now_vs_greedy_before"] = cross(trees, a, model)
    print(json.dumps(res))


if __name__ == "__main__":
    main()
