"""Where constrained decoding spends its time, beside greedy on the same prompts:
python benchmarks/constrained_profile.py [--model ce] [--n 64] [--threads 2]
Runs greedy, then constrained under cProfile, on the first N real test prompts (one batch), and
prints JSON: both wall times, their ratio, the model's forward steps, and the seconds spent in
the model's steps (a token a row), in running new prompts through it with their fresh state, in
writing the KV cache (`decoding.cache.RowCache.write`), in attention, in the decoder's masks
(`decoding.masks.step_masks`), in advancing its state, in rewinds, and in each stage of
`decoding.stages.STAGES`.
--samples K profiles best of K instead of constrained decoding."""
import argparse
import cProfile
import json
import pstats
import time

import torch

from ergoshort.decoding.stages import STAGES
from ergoshort.generation.generate import generate
from ergoshort.training.model import load_model
from ergoshort.core.paths import read_split

ap = argparse.ArgumentParser()
ap.add_argument("--model", default="ce")
ap.add_argument("--n", type=int, default=64)
ap.add_argument("--threads", type=int, default=2)
ap.add_argument("--samples", type=int, default=1)
ap.add_argument("--top", type=int, default=0, help="also print the N functions with the most own time")
a = ap.parse_args()
torch.set_num_threads(a.threads)
prompts = read_split("test", limit=a.n)
model = load_model(a.model)
generate(model, prompts[:8], decoding="constrained", progress=False)          # warm-up
t = time.perf_counter()
generate(model, prompts, decoding="greedy", batch_size=a.n, progress=False)
greedy_s = time.perf_counter() - t
prof = cProfile.Profile()
t = time.perf_counter()
prof.enable()
generate(model, prompts, decoding="constrained", batch_size=a.n, progress=False, samples=a.samples)
prof.disable()
constrained_s = time.perf_counter() - t
stats = pstats.Stats(prof).stats     # {(file, line, name): (cc, nc, tt, ct, callers)}


def cumulative(file_part, name):
    return sum(v[3] for (f, _, n), v in stats.items() if file_part in f and n == name)


def builtin(name_part):
    """Own time of the C functions whose name holds `name_part` (cProfile names them by their method)."""
    return sum(v[2] for (f, _, n), v in stats.items() if f == "~" and name_part in n)


def calls(file_part, name):
    return sum(v[1] for (f, _, n), v in stats.items() if file_part in f and n == name)


print(json.dumps({
    "model": a.model, "prompts": len(prompts), "threads": a.threads,
    "greedy_s": round(greedy_s, 2), "constrained_s": round(constrained_s, 2),
    "constrained_over_greedy_speed": round(greedy_s / constrained_s, 3),
    "samples": a.samples,
    "constrained_model_steps": calls("ergoshort/decoding/cache.py", "step"),
    "model_steps_s": round(cumulative("ergoshort/decoding/cache.py", "step"), 2),
    "prompts_through_model_s": round(cumulative("ergoshort/decoding/loop.py", "begin"), 2),
    "kv_cache_write_s": round(cumulative("ergoshort/decoding/cache.py", "write"), 2),
    "attention_s": round(builtin("scaled_dot_product_attention"), 2),
    "masks_s": round(cumulative("ergoshort/decoding/masks.py", "step_masks"), 2),
    "advance_s": round(cumulative("ergoshort/decoding/backtrack.py", "advance_rows"), 2),
    "rewinds_s": round(cumulative("ergoshort/decoding/loop.py", "rewind"), 2),
    # each stage of the decoder's list, its own work and the instructions it returns
    "stages_s": {stage.__name__: round(cumulative("ergoshort/decoding/stages.py", stage.__name__), 2)
                 for stage in STAGES},
}))
if a.top:
    own = sorted(stats.items(), key=lambda kv: -kv[1][2])[:a.top]
    for (f, line, name), v in own:
        print(f"{v[2]:7.2f} s own {v[3]:7.2f} s cum {v[1]:8d} calls  {f.split('site-packages/')[-1]}:{line} {name}")
