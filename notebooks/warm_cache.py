"""Decode the plans notebooks 05 and 09 read, one process per shipped model, for `make figures`.

Much of a decoding step is Python on one core, so the two models decoded side by side, one
thread each, finish sooner on a 2-core machine than one after the other with two threads. The
notebooks then find every file in `build/generated` (`experiment.generated`).

    python notebooks/warm_cache.py [--best-of 8] [--best-of-prompts 0] [--processes 2]
"""
from __future__ import annotations

import argparse
import multiprocessing as mp
import time

MODELS = ("ce", "ergo")


def decode_all(job: tuple[str, int, int]) -> str:
    """Greedy and constrained for one model on the whole test split, best of N on its first
    `best_of_prompts` (0: all), as the notebooks read them."""
    name, best_of, best_of_prompts = job
    import torch
    torch.set_num_threads(1)
    from tqdm.auto import tqdm

    from ergoshort.apps import experiment
    from ergoshort.apps.samples import notebook_plans
    test, _ = notebook_plans("test", None, smoke=False, publish=True)
    runs = [(test, dict(decoding="greedy")), (test, dict(decoding="constrained"))]
    if best_of > 1:
        runs.append((test[:best_of_prompts] if best_of_prompts else test, dict(decoding="constrained", samples=best_of)))
    start = time.perf_counter()
    for prompts, kw in runs:
        tqdm.write(f"{name}: {kw} on {len(prompts)} prompts")
        experiment.generated(name, prompts, progress=True, **kw)
    return f"{name}: {len(runs)} decodings of {len(test)} prompts ready in {time.perf_counter() - start:.0f} s"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--best-of", type=int, default=8, help="N of best of N as the notebooks use it, 0 for none")
    ap.add_argument("--best-of-prompts", type=int, default=0,
                    help="the first test prompts of best of N, 0 for all (as notebook 05 uses it)")
    ap.add_argument("--processes", type=int, default=2)
    a = ap.parse_args()
    jobs = [(name, a.best_of, a.best_of_prompts) for name in MODELS]
    with mp.get_context("spawn").Pool(max(1, min(a.processes, len(jobs)))) as pool:
        for line in pool.imap_unordered(decode_all, jobs):
            print(line, flush=True)


if __name__ == "__main__":
    main()
