"""One command from a wall-clock budget to Table 1: train `ce` then `ergo` with the preset's
schedule fitted to the time there is, evaluate both on the test split with greedy and
constrained decoding, and write a results folder.

    python -m ergoshort reproduce --preset paper --budget-minutes 10 --device cuda --out build/reproduce

The budget covers everything: a short calibration measures this machine's seconds per step
for each objective; 70% of what is left goes to training, split between the two models in
proportion to their step times (so both train about the same number of steps); the rest is for
evaluation. Each model trains for its share of wall time with the learning-rate schedule (the
paper's cyclic one for `paper`) spread over that time, not over a step count, so a short
budget gives complete cycles whatever the machine's speed (at the price of runs that are not
bit-for-bit repeatable). The budget is wall-clock seconds; each model trains for at least
MIN_TRAIN_S, so a budget spent by the calibration still ends (a zero share would mean untimed).

SIGTERM and Ctrl-C stop every stage, not just the current one: the stage running saves what it
has (a training run its checkpoint), results.json records how far the run got, and nothing more
starts.
"""
from __future__ import annotations

import json
import math
import signal
import time
from contextlib import contextmanager
from dataclasses import asdict, dataclass
from pathlib import Path

from ..core.paths import read_split, split_file

OBJECTIVES = ("ce", "ergo")
TRAIN_SHARE = 0.7
MIN_TRAIN_S = 5.0


class Stopped(Exception):
    """SIGTERM arrived: every stage stops (its str is the signal's name)."""


@contextmanager
def _stop_on_sigterm():
    """SIGTERM raises Stopped in the main thread. A training run that has its own handler calls
    this one once it has saved (train.train), so the stop reaches every stage."""
    def handler(signum, frame):
        raise Stopped(signal.Signals(signum).name)
    try:
        old = signal.signal(signal.SIGTERM, handler)
    except ValueError:        # not the main thread: no handler, as before
        yield
        return
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, old)


def _timed_steps(cfg, steps: int) -> float:
    """Seconds per step of the real loop (first step excluded: warm-up, compilation)."""
    from ..training.train import train
    times = {}

    class Clock:
        def on_log(self, rec):
            if "loss" in rec:
                times[rec["step"]] = time.perf_counter()

    import dataclasses
    train(dataclasses.replace(cfg, max_steps=steps + 1, log_every=1, eval_every=10 ** 9, ckpt_every=10 ** 9),
          callbacks=[Clock()], progress=False)
    return (times[steps + 1] - times[1]) / steps


@dataclass(frozen=True)
class ReproduceConfig:
    """One `reproduce` run: the training preset, the wall budget for everything, where the data is
    and what to run on; `eval_limit` test prompts (None: all), generated `batch_size` at a time;
    `overrides`: training settings over the preset's (as `train --set`)."""
    preset: str = "paper"
    budget_minutes: float = 10.0
    data: str | Path = "data/rplan"
    device: str = "auto"
    eval_limit: int | None = None
    batch_size: int = 256
    calibration_steps: int = 10
    overrides: dict | None = None


def reproduce(config: ReproduceConfig, out: str | Path, progress: bool = True) -> Path:
    from ..core.plan import atomic_write
    out = Path(out)
    report = {"preset": config.preset, "budget_minutes": config.budget_minutes, "device": config.device,
              "data": str(config.data), "models": {}, "stopped": None}
    with _stop_on_sigterm():
        try:
            _run(report, config, out, progress)
        except (Stopped, KeyboardInterrupt) as e:
            report["stopped"] = str(e) if isinstance(e, Stopped) else "SIGINT"
            out.mkdir(parents=True, exist_ok=True)
            atomic_write(out / "results.json", [json.dumps(report, indent=2, default=str) + "\n"])
            raise
    atomic_write(out / "results.json", [json.dumps(report, indent=2, default=str) + "\n"])
    return out


def _run(report: dict, config: ReproduceConfig, out: Path, progress: bool) -> None:
    """The stages, filling `report` as each ends (so that a stop keeps what was done)."""
    from ..core.plan import atomic_write
    from ..evaluation.metrics import format_table, write_table_json
    t_start = time.monotonic()
    data, budget = config.data, config.budget_minutes * 60
    cfgs = _training_configs(config, out / "runs")
    report["stage"] = "calibration"     # steps/s of each objective, in scratch folders
    per_step = {o: _timed_steps(_scratch(c, out / "calibration" / o), config.calibration_steps)
                for o, c in cfgs.items()}
    left = budget - (time.monotonic() - t_start)
    train_seconds = max(left * TRAIN_SHARE, 0.0)
    steps = max(int(train_seconds / sum(per_step.values())), 1)      # the expected steps per model
    report.update(calibration_s_per_step=per_step, expected_steps=steps)
    _train_both(report, cfgs, per_step, train_seconds, steps, out / "runs", data, progress)
    report["stage"] = "evaluation"
    test = read_split("test", data, limit=config.eval_limit)
    t = time.perf_counter()
    tables = _evaluate_both(out / "runs", test, config.device, config.batch_size, progress)
    report["evaluation"] = {"prompts": len(test), "seconds": round(time.perf_counter() - t, 1),
                            "batch_size": config.batch_size}
    report["total_minutes"] = round((time.monotonic() - t_start) / 60, 2)
    report["stage"] = "done"
    write_table_json(out / "table1.json", tables)
    reached = ", ".join(f"{o} {m['steps']} steps ({m['epochs']:g} epochs)" for o, m in report["models"].items())
    atomic_write(out / "table1.md", [format_table(tables, "markdown") +
                                     f"\n\n{len(test)} test prompts; preset {config.preset}, {reached}, in a "
                                     f"{budget / 60:g}-minute budget on {config.device}.\n"])


def _training_configs(config: ReproduceConfig, runs: Path) -> dict:
    """Each objective's training configuration, checked before anything runs."""
    from ..training.train import check_config, make_config
    cfgs = {}
    for objective in OBJECTIVES:
        cfg = make_config(config.preset, dict(config.overrides or {}), objective=objective, data=str(config.data),
                          out=str(runs / objective))
        cfg.device = config.device
        check_config(cfg)
        cfgs[objective] = cfg
    return cfgs


def _train_both(report, cfgs, per_step, train_seconds, steps, runs, data, progress) -> None:
    """Each model for its share of the training time, the schedule spread over that time."""
    from ..training.train import train
    n_train = sum(1 for _ in open(split_file("train", data), encoding="utf-8"))
    for objective, cfg in cfgs.items():
        cfg.budget_minutes = max(train_seconds * per_step[objective] / sum(per_step.values()), MIN_TRAIN_S) / 60
        cfg.max_steps = 10 ** 9                                    # the budget ends the run
        cfg.warmup = min(cfg.warmup, steps // 10)
        cfg.eval_every = max(steps // 4, 1)
        cfg.ckpt_every = max(steps // 2, 1)
        t = time.perf_counter()
        report["stage"] = f"training {objective}"
        train(cfg, progress=progress)
        report["models"][objective] = _model_report(cfg, runs / objective, time.perf_counter() - t, data, n_train)


def _model_report(cfg, run: Path, seconds: float, data, n_train: int) -> dict:
    """What one model's training reached, from its metrics log."""
    log = [json.loads(line) for line in (run / "metrics.jsonl").read_text().splitlines()]
    done = max(r["step"] for r in log if "step" in r)
    val = [r for r in log if "val_ce" in r]
    tokens = _tokens_per_step(cfg, data)
    return {"steps": done, "seconds": round(seconds, 1), "epochs": round(done * cfg.batch_size / n_train, 3),
            "steps_per_s": round(done / seconds, 3), "tokens_per_s": round(done * tokens / seconds),
            "last_validation": {k: round(v, 4) for k, v in val[-1].items()} if val else None,
            "config": asdict(cfg)}


def _evaluate_both(runs: Path, test, device, batch_size: int, progress: bool) -> dict:
    """Table 1's columns: both models on the test split, greedy (the paper's protocol) and
    constrained, beside the real plans."""
    from .experiment import as_plans
    from ..generation.generate import generate
    from ..evaluation.metrics import evaluate
    from ..training.model import load_model
    tables = {}
    for objective in OBJECTIVES:
        model = load_model(runs / objective, device="cuda" if _cuda(device) else "cpu")
        for decoding in ("greedy", "constrained"):
            recs = generate(model, test, decoding=decoding, batch_size=batch_size, progress=progress)
            tables[f"{'Baseline' if objective == 'ce' else 'Ours'}, {decoding}"] = evaluate(as_plans(recs))
    tables["RPLAN"] = evaluate(test)
    return tables


def _scratch(cfg, folder: Path):
    import dataclasses
    import shutil
    if folder.exists():
        shutil.rmtree(folder)     # our own calibration scratch
    return dataclasses.replace(cfg, out=str(folder))


def _cuda(device: str) -> bool:
    import torch
    return device.startswith("cuda") or (device == "auto" and torch.cuda.is_available())


def _tokens_per_step(cfg, data) -> float:
    """Mean real (non-pad) tokens in a training batch, from the first batches."""
    from ..core import tokens as tk
    from ..training.data import PlanBatches
    plans = read_split("train", data, limit=2000)
    b = PlanBatches(plans, cfg.batch_size, cfg.seed, cfg.augmentation, bucket=cfg.bucket)
    n = min(5, b.steps_per_epoch)
    return sum(int((b.batch(s)["input_ids"] != tk.PAD).sum()) for s in range(n)) / max(n, 1) if n else math.nan
