"""Decoding spread over worker processes, one thread each.

Most of a constrained decoding step is Python on one core (the masks, the policy, the model's
many small operations), so on a machine with few cores, processes decode more plans per second
than threads do. The prompts go to the workers a batch at a time, in turn; the batches come back
in prompt order. A draw's randomness is keyed to the draw (`decoding.sampling`), so the worker
that decodes a prompt does not choose its plan.
"""
from __future__ import annotations

import os
import sys
from typing import Iterator

import torch
import torch.multiprocessing as mp


def cores() -> int:
    """The CPU cores this process may run on."""
    return len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)


def sharded(run, todo: list, workers: int, method: str) -> Iterator[list]:
    """The batches `getattr(run, method)(todo)` yields (a `generate._Run` and its prompts), from
    `workers` processes, no more than the cores and the batches. `run.counts` gathers every
    worker's counts."""
    per = run.per_batch
    chunks = [todo[i:i + per] for i in range(0, len(todo), per)]
    workers = max(1, min(workers, len(chunks), cores()))
    on_cpu = all(p.device.type == "cpu" for p in run.model.parameters())
    ctx = mp.get_context("fork" if forks(on_cpu) else "spawn")
    outs = [ctx.Queue() for _ in range(workers)]
    procs = [ctx.Process(target=_work, args=(run, method, chunks[w::workers], outs[w]), daemon=True)
             for w in range(workers)]
    for p in procs:
        p.start()
    try:
        for k in range(len(chunks)):
            yield _take(outs[k % workers], "batch", k % workers, procs)
        for w in range(workers):
            for key, got in _take(outs[w], "counts", w, procs).items():
                run.counts[key] += got
    finally:
        for p in procs:
            if p.is_alive():
                p.terminate()
            p.join()


def forks(on_cpu: bool) -> bool:
    """Workers fork where that is safe (Linux, a model on the CPU), so that they begin at once
    with the parent's imports and model, as data loaders' workers do; else each is spawned, a
    fresh interpreter (seconds of imports: CUDA does not survive a fork, other systems do not
    fork)."""
    return sys.platform.startswith("linux") and on_cpu


def _take(queue, kind: str, w: int, procs):
    """The next message of worker w: what it sent, or its error raised here."""
    while True:
        try:
            got_kind, got = queue.get(timeout=5)
            break
        except Exception:               # queue.Empty: is the worker still there?
            if not procs[w].is_alive():
                raise RuntimeError(f"decoding worker {w} stopped (exit code {procs[w].exitcode})") from None
    if got_kind == "error":
        raise RuntimeError(f"decoding worker {w}: {got}")
    assert got_kind == kind, (got_kind, kind)
    return got


def _work(run, method: str, chunks: list, out) -> None:
    torch.set_num_threads(1)
    try:
        run.counts = {key: [] for key in run.counts}
        for batch in getattr(run, method)([item for chunk in chunks for item in chunk]):
            out.put(("batch", batch))
        out.put(("counts", run.counts))
    except Exception as e:  # the parent raises it, named
        out.put(("error", f"{type(e).__name__}: {e}"))
