"""Training throughput: python benchmarks/train_throughput.py [--presets smoke,cpu,paper] [--steps N] [--set k=v ...]
For each preset and objective (ce, ergo), runs the real training loop (`ergoshort.training.train.train`) for
N steps on this machine's device and prints one JSON line: steps/s and tokens/s (real tokens;
padding counted apart), the padding share, and the settings used. Data: the first 4,000 plans of
data/rplan/train.jsonl when prepared, else the project's own tilings (then say so)."""
import argparse
import json
import tempfile
import time
from pathlib import Path

import torch

from ergoshort.core import tokens as tk
from ergoshort.training.data import PlanBatches
from ergoshort.core.plan import read_jsonl, write_jsonl
from ergoshort.training.train import make_config, train

ap = argparse.ArgumentParser()
ap.add_argument("--presets", default="smoke,cpu,paper")
ap.add_argument("--objectives", default="ce,ergo")
ap.add_argument("--steps", type=int, default=30, help="timed steps (after 5 warm-up steps; paper: a third)")
ap.add_argument("--set", nargs="*", default=[], help="extra settings, e.g. threads=2 bucket=50")
a = ap.parse_args()

data_file = Path("data/rplan/train.jsonl")
plans = read_jsonl(data_file, limit=4000) if data_file.exists() else None
source = f"{data_file} (first 4,000)" if plans else "project-made tilings (no prepared data)"
if plans is None:
    from ergoshort.apps.samples import tiled_plans
    plans = tiled_plans(4000)
tmp = Path(tempfile.mkdtemp())
write_jsonl(tmp / "train.jsonl", plans)
write_jsonl(tmp / "valid.jsonl", plans[:64])
extra = dict(s.split("=", 1) for s in a.set)
device = "cuda" if torch.cuda.is_available() else "cpu"
for preset in a.presets.split(","):
    for objective in a.objectives.split(","):
        steps = a.steps if preset != "paper" or device == "cuda" else max(a.steps // 3, 4)
        warm = 5 if preset != "paper" or device == "cuda" else 2
        settings = {"max_steps": str(warm + steps), "log_every": "1", "eval_every": "1000000", "ckpt_every": "1000000",
                    "warmup": "1", **extra}
        cfg = make_config(preset, settings, objective=objective, data=str(tmp), out=str(tmp / f"run-{preset}-{objective}"))
        times = {}

        class Clock:
            def on_log(self, rec):
                if "loss" in rec:
                    times[rec["step"]] = time.perf_counter()

        train(cfg, callbacks=[Clock()], progress=False)
        batches = PlanBatches(plans, cfg.batch_size, cfg.seed, cfg.augmentation, bucket=cfg.bucket)
        real = padded = 0
        for s in range(warm, warm + steps):
            ids = batches.batch(s)["input_ids"]
            real += int((ids != tk.PAD).sum())
            padded += ids.numel()
        dt = times[warm + steps] - times[warm]
        print(json.dumps({"preset": preset, "objective": objective, "device": device,
                          "threads": torch.get_num_threads(), "steps": steps, "seconds": round(dt, 2),
                          "steps_per_s": round(steps / dt, 3), "tokens_per_s": round(real / dt),
                          "padded_tokens_per_s": round(padded / dt), "padding_share": round(1 - real / padded, 3),
                          "batch_size": cfg.batch_size, "bucket": cfg.bucket, "mixed_precision": cfg.mixed_precision,
                          "params_m": round(sum(p.numel() for p in __import__("ergoshort.training.model", fromlist=["x"]).build_model(cfg.model).parameters()) / 1e6, 2),
                          "data": source, "settings": extra}), flush=True)
