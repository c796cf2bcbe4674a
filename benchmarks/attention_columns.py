"""How much of the KV cache constrained decoding's attention reads, on the first N real test
prompts: python benchmarks/attention_columns.py [--model ergo] [--n 128] [--batch 64]
Prints JSON: the rows x columns its attention calls read (summed over calls and layers' calls
alike), and, from the columns each step's rows had in use (in storage order), what one call
over the widest row's columns, the groups as run, the best group boundaries and groups re-sorted
at every step would read. Run it with PYTHONPATH set to another checkout (a git worktree) for
its reads; the alternatives need this one's grouped cache."""
import argparse
import json

import numpy as np
import torch

from ergoshort.decoding import cache
from ergoshort.generation.generate import generate
from ergoshort.training.model import load_model
from ergoshort.core.paths import read_split


def grouped(widths: np.ndarray, n: int) -> int:
    """Columns read by n equal groups of consecutive rows, each over its widest row's."""
    b = [len(widths) * i // n for i in range(n + 1)]
    return int(sum((hi - lo) * widths[lo:hi].max() for lo, hi in zip(b, b[1:])))


def best_grouped(widths: np.ndarray, n: int) -> int:
    """Columns read by the best n groups of consecutive rows (dynamic programme on the cuts)."""
    B, inf = len(widths), float("inf")
    cost = [0.0] + [inf] * B
    for _ in range(n):
        nxt = [inf] * (B + 1)
        for i in range(1, B + 1):
            m = 0
            for j in range(i - 1, -1, -1):
                m = max(m, widths[j])
                nxt[i] = min(nxt[i], cost[j] + (i - j) * m)
        cost = [min(a, b) for a, b in zip(cost, nxt)]
    return int(cost[B])


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--model", default="ergo")
    ap.add_argument("--n", type=int, default=128)
    ap.add_argument("--batch", type=int, default=64)
    a = ap.parse_args()
    torch.set_num_threads(1)
    read = {"calls": 0, "row_columns": 0}
    sdpa = torch.nn.functional.scaled_dot_product_attention

    def counted(q, k, v, **kw):
        read["calls"] += 1
        read["row_columns"] += k.shape[0] * k.shape[2]
        return sdpa(q, k, v, **kw)

    steps = []
    blocks = getattr(cache.RowCache, "_blocks", None)

    def logged(self, *args):                 # the cache's own arguments, whatever its version
        blocks(self, *args)
        steps.append((self.col[torch.argsort(self.phys)] + 1).numpy().copy())

    cache.F = type("F", (), {"scaled_dot_product_attention": staticmethod(counted),
                             "__getattr__": lambda self, n: getattr(torch.nn.functional, n)})()
    if blocks:
        cache.RowCache._blocks = logged
    generate(load_model(a.model), read_split("test", limit=a.n), decoding="constrained", batch_size=a.batch,
             progress=False)
    out = {"model": a.model, "prompts": a.n, "batch": a.batch, "attention_calls": read["calls"],
           "row_columns_read": read["row_columns"]}
    if steps:
        layers = load_model(a.model).config.n_layer
        groups = [max(1, min(cache.RowCache.BLOCKS, len(w) // 8)) for w in steps]
        per = lambda f: layers * sum(f(w, g) for w, g in zip(steps, groups))
        out.update({"per_step_alternatives_all_layers": {
            "one_call_over_the_widest_row": layers * int(sum(len(w) * w.max() for w in steps)),
            "groups_as_run": per(grouped),
            "best_group_boundaries": per(best_grouped),
            "groups_resorted_every_step": per(lambda w, g: grouped(np.sort(w)[::-1], g)),
            "twice_the_groups": layers * sum(grouped(w, max(1, min(2 * cache.RowCache.BLOCKS, len(w) // 8)))
                                             for w in steps)}})
    print(json.dumps(out))


if __name__ == "__main__":
    main()
