"""Training: AdamW, cyclic or linear LR, on-the-fly augmentation, Accelerate for devices and mixed
precision, periodic validation, checkpoints that resume with no lost steps, a JSONL metrics log.

A run folder holds: config.json (resolved TrainConfig), metrics.jsonl, model/ (the newest
weights, a Hugging Face folder), checkpoint/ (weights + optimizer + step, for resuming).
"""
from __future__ import annotations

import dataclasses
import json
import math
import os
import signal
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np
import torch
from tqdm.auto import tqdm

from .data import PlanBatches, collate
from ..core.errors import UsageError
from ..core.values import number
from ..core.safefile import refuse_link_folder
from .loss import make_objective
from .model import MODEL_PRESETS, ModelConfig, PlanGPT, build_model, n_parameters, save_model
from ..core.plan import atomic_write
from ..core import tokens as tk


@dataclass
class TrainConfig:
    """One training run. The defaults are the `cpu` preset (the shipped models' settings)."""
    preset: str = "cpu"
    objective: str = "ce"            # ce | ergo
    data: str = "data/rplan"
    out: str = "runs/cpu-ce"
    model: ModelConfig = field(default_factory=ModelConfig)
    seed: int = 0
    batch_size: int = 32
    max_steps: int = 10_827
    max_minutes: float = 0.0         # stop (and save) after this long; 0 = no limit
    lr: float = 1e-3
    lr_min: float = 1e-5
    schedule: str = "linear"         # linear (warm-up then linear decay) | cyclic (paper: triangular)
    cycles: int = 3
    warmup: int = 100
    weight_decay: float = 0.01
    grad_clip: float = 1.0
    augmentation: str = "random"     # random | fixed | none
    bucket: int = 50                 # batches of similar length within windows of this many batches (0 = off)
    beta: float = 10.0
    sigma: float = 1.0
    gamma: float = 30.0
    eval_every: int = 400
    eval_plans: int = 256
    ckpt_every: int = 200
    log_every: int = 10
    limit_train: int = 0             # use only the first N training plans (0 = all)
    mixed_precision: str = "no"      # no | bf16 | fp16 (Accelerate)
    threads: int = 0                 # torch CPU threads (0 = torch's default)
    device: str = "auto"             # auto (a GPU when there is one) | cpu | cuda
    budget_minutes: float = 0.0      # > 0: train for this long, the LR schedule spread over the time


TRAIN_PRESETS = {
    "smoke": dict(model=MODEL_PRESETS["smoke"], batch_size=8, max_steps=24, warmup=4, eval_every=12,
                  eval_plans=16, ckpt_every=12, log_every=4, limit_train=64, lr=3e-3),
    # 10,827 steps x 32 plans (4.8 epochs of augmented plans), length-bucketed: 47 (ce) / 61 (ergo)
    # minutes on 2 cores, one run after the other (`make train-cpu`); 10,827 is where the shipped
    # `ergo` run's 61-minute budget ended
    "cpu": dict(model=MODEL_PRESETS["cpu"]),     # TrainConfig's defaults
    "paper": dict(model=MODEL_PRESETS["paper"], batch_size=32, max_steps=150 * 159_000 // 32, lr=1e-5,
                  lr_min=1e-12, schedule="cyclic", cycles=3, warmup=0, eval_every=2000, eval_plans=1024,
                  ckpt_every=2000, log_every=50, mixed_precision="bf16", bucket=50),
}


def _coerce(value: str, like):
    if isinstance(like, bool):
        if value.lower() in ("1", "true", "yes"):
            return True
        if value.lower() in ("0", "false", "no"):
            return False
        raise ValueError(f"expected a boolean, got {value!r}")
    return number(value, type(like), name="value")


class Diverged(UsageError):
    """The loss turned NaN or infinite: the message names the step (weights stay as they were)."""


def make_config(preset: str, overrides: dict[str, str] | None = None, **fixed) -> TrainConfig:
    """Preset + fixed fields + `key=value` overrides (model fields as model.n_layer=...); an
    unknown key is an error naming the known ones."""
    if preset not in TRAIN_PRESETS:
        raise UsageError(f"unknown preset {preset!r}: {sorted(TRAIN_PRESETS)}")
    p = dict(TRAIN_PRESETS[preset])
    p["model"] = dataclasses.replace(p.get("model", ModelConfig()))
    cfg = TrainConfig(preset=preset, **p, **fixed)
    for key, value in (overrides or {}).items():
        target, name = (cfg.model, key.split(".", 1)[1]) if key.startswith("model.") else (cfg, key)
        names = {f.name for f in dataclasses.fields(target)} - {"model"}
        if name not in names:
            raise UsageError(f"unknown setting {key!r}; known: {sorted(names)} and model.{{{', '.join(sorted(f.name for f in dataclasses.fields(ModelConfig)))}}}")
        like = getattr(target, name)
        if isinstance(like, str):
            setattr(target, name, value)
            continue
        try:
            setattr(target, name, _coerce(value, like))
        except ValueError as e:
            raise UsageError(f"setting {key}={value!r}: {str(e).removeprefix('value: ')}") from None
    return cfg


CHOICES = {"device": ("auto", "cpu", "cuda"), "objective": ("ce", "ergo"), "schedule": ("linear", "cyclic"), "augmentation": ("random", "fixed", "none"),
           "mixed_precision": ("no", "bf16", "fp16")}
POSITIVE = ("batch_size", "max_steps", "eval_every", "eval_plans", "ckpt_every", "log_every", "cycles", "lr")
# above these no run trains: Adam's steps overflow float32, or the weights decay to nothing in a step
AT_MOST = {"lr": 1.0, "lr_min": 1.0, "weight_decay": 1.0, "batch_size": 65_536}


def check_config(cfg: TrainConfig) -> None:
    """Every setting checked before a run folder is written (ValueError naming the setting;
    `paths.MissingData` for a split --data lacks)."""
    for obj, prefix in ((cfg, ""), (cfg.model, "model.")):
        for f in dataclasses.fields(obj):
            v = getattr(obj, f.name)
            if isinstance(v, float) and not np.isfinite(v):
                raise UsageError(f"setting {prefix}{f.name}={v!r}: must be a finite number")
    from ..core.values import MAX_SEED
    if not 0 <= cfg.seed <= MAX_SEED:
        raise UsageError(f"setting seed={cfg.seed}: must be from 0 to {MAX_SEED}")
    for key, allowed in CHOICES.items():
        if getattr(cfg, key) not in allowed:
            raise UsageError(f"setting {key}={getattr(cfg, key)!r}: use one of {', '.join(allowed)}")
    for key in POSITIVE:
        if not getattr(cfg, key) > 0:
            raise UsageError(f"setting {key}={getattr(cfg, key)!r}: must be positive")
    for key in ("warmup", "limit_train", "threads", "max_minutes", "weight_decay", "grad_clip", "lr_min", "bucket",
                "budget_minutes"):
        if getattr(cfg, key) < 0:
            raise UsageError(f"setting {key}={getattr(cfg, key)!r}: must not be negative")
    for key, hi in AT_MOST.items():
        if getattr(cfg, key) > hi:
            raise UsageError(f"setting {key}={getattr(cfg, key)!r}: must be at most {hi:g}")
    from ..core.shards import cores as usable_cores
    cores = usable_cores()
    if cfg.threads > cores:
        raise UsageError(f"setting threads={cfg.threads}: this machine has {cores} cores")
    m = cfg.model
    for key in ("n_layer", "n_head", "n_embd", "n_positions"):
        if not getattr(m, key) > 0:
            raise UsageError(f"setting model.{key}={getattr(m, key)!r}: must be positive")
    if m.n_embd % m.n_head:
        raise UsageError(f"setting model.n_embd={m.n_embd}: must be a multiple of model.n_head={m.n_head}")
    if m.n_positions < tk.CONTEXT_LENGTH:
        raise UsageError(f"setting model.n_positions={m.n_positions}: must be at least the context length "
                         f"{tk.CONTEXT_LENGTH}")
    from .model import config_problem
    problem = config_problem(m.hf_config().to_dict())      # the same bounds a model folder is held to
    if problem:
        raise UsageError(f"settings model.*: {problem}")
    if not 0 <= m.dropout < 1:
        raise UsageError(f"setting model.dropout={m.dropout}: must be in [0, 1)")
    from ..core.paths import split_file
    for split in ("train", "valid"):
        split_file(split, cfg.data)           # MissingData says how to prepare it


def lr_at(cfg: TrainConfig, step: int, progress: float | None = None) -> float:
    """The learning rate at `step`. The schedule runs over `max_steps`, or, in a run with a
    wall-clock budget, over `progress` (the fraction of the budget used), so it completes
    whatever the machine's speed."""
    if cfg.schedule not in ("linear", "cyclic"):
        raise ValueError(f"unknown schedule {cfg.schedule!r}: linear or cyclic")
    if cfg.schedule == "linear":
        if step < cfg.warmup:
            return cfg.lr * (step + 1) / cfg.warmup
        frac = (step - cfg.warmup) / max(cfg.max_steps - cfg.warmup, 1) if progress is None else progress
        return cfg.lr_min + (cfg.lr - cfg.lr_min) * max(1.0 - frac, 0.0)
    # cyclic (the paper's): triangular cycles between lr_min and lr
    frac = step / max(cfg.max_steps, 1) if progress is None else progress
    phase = (frac * cfg.cycles) % 1.0
    return cfg.lr_min + (cfg.lr - cfg.lr_min) * (1 - abs(2 * phase - 1))


class Callback:
    """Hook points for notebooks and tools: on_log(record) after each logged step or eval."""

    def on_log(self, record: dict) -> None:
        pass


@torch.no_grad()
def validate(model: PlanGPT, objective, batches: list[dict], device) -> dict:
    """Plan-weighted mean of the objective's logs over fixed validation batches."""
    model.eval()
    sums, n = {}, 0
    for b in batches:
        b = {k: v.to(device) for k, v in b.items()}
        out = objective(model(**b).logits, b["input_ids"])
        k = b["input_ids"].shape[0]
        for key, v in out.logs().items():
            sums[key] = sums.get(key, 0.0) + v * k
        n += k
    model.train()
    return {f"val_{k}": v / n for k, v in sums.items()}


def _save_checkpoint(run: Path, model, optimizer, step: int, cfg: TrainConfig):
    ck = run / "checkpoint"
    tmp = run / "checkpoint.tmp"
    if tmp.is_symlink() or tmp.is_file():      # never written through: a link is the link's own
        tmp.unlink()
    elif tmp.exists():
        import shutil
        shutil.rmtree(tmp)
    tmp.mkdir()
    save_model(model, tmp)
    torch.save({"optimizer": optimizer.state_dict(), "step": step}, tmp / "state.pt")
    (tmp / "COMPLETE").write_text(str(step))
    if ck.exists():
        import shutil
        shutil.rmtree(ck)
    os.replace(tmp, ck)
    save_model(model, run / "model", extra={"train_config": asdict(cfg), "step": step})


def _processes(cfg: TrainConfig, acc) -> tuple[int, int]:
    """(processes, this one's rank); each takes its share of the global batch."""
    world = acc.num_processes
    if cfg.batch_size % world:
        raise UsageError(f"setting batch_size={cfg.batch_size}: must be a multiple of the {world} processes")
    return world, acc.process_index


def _set_rate(cfg: TrainConfig, opt, step: int, t0: float, acc, log) -> float | None:
    """The schedule's rate for this step, set on the optimizer; None once the time budget is
    spent (logged)."""
    progress = _budget_used(cfg, t0, acc)
    if progress is not None and progress >= 1.0:
        log.write(json.dumps({"event": "budget_spent", "step": step}) + "\n")
        return None
    lr = lr_at(cfg, step, progress)
    for g in opt.param_groups:
        g["lr"] = lr
    return lr


def _save_last(acc, run: Path, model, opt, step: int, cfg: TrainConfig) -> bool:
    """The run's last weights saved where they are finite (True), else nothing; then the
    multi-process digest."""
    saved = weights_finite(model)
    if saved:
        _save_on_main(acc, run, model, opt, step, cfg)
    _write_weight_digest(acc, model, step)
    return saved


def weights_finite(model) -> bool:
    """Every weight a finite number: weights that are not are never saved as a model."""
    return all(bool(torch.isfinite(p).all()) for p in model.parameters())


def _nothing_saved(run: Path) -> str:
    ck = run / "checkpoint" / "COMPLETE"
    last = f"the checkpoint of step {ck.read_text().strip()} is the last" if ck.is_file() else "no checkpoint was"
    return f"the weights are no longer finite, so they were not saved ({last} saved)"


def _save_on_main(acc, run: Path, model, optimizer, step: int, cfg: TrainConfig) -> None:
    """The main process writes the checkpoint; the others wait for it."""
    if acc.is_main_process:
        _save_checkpoint(run, acc.unwrap_model(model), optimizer, step, cfg)
    acc.wait_for_everyone()


def _recover_checkpoint(run: Path) -> None:
    """A kill between removing checkpoint/ and renaming checkpoint.tmp leaves a complete
    checkpoint.tmp and no checkpoint/: finish the rename."""
    ck, tmp = run / "checkpoint", run / "checkpoint.tmp"
    if not ck.exists() and (tmp / "COMPLETE").exists() and (tmp / "state.pt").exists():
        os.replace(tmp, ck)


def _load_checkpoint(run: Path, model, optimizer) -> int:
    from .model import CheckpointError, load_model
    _recover_checkpoint(run)
    ck = run / "checkpoint"
    if not ck.exists():
        return 0
    if not (ck / "COMPLETE").exists() or not (ck / "state.pt").exists():
        raise CheckpointError(f"{ck}: incomplete checkpoint (killed while saving?); remove it to start over")
    loaded = load_model(ck)
    model.load_state_dict(loaded.state_dict())
    try:
        state = torch.load(ck / "state.pt", map_location="cpu", weights_only=True)
    except Exception as e:
        raise CheckpointError(f"{ck}/state.pt: cannot read the optimizer state ({type(e).__name__}: {e})") from None
    optimizer.load_state_dict(state["optimizer"])
    return int(state["step"])


def _run_folder(cfg: TrainConfig) -> Path:
    """The run folder, made or checked: a folder with saved steps resumes only the same run."""
    run = Path(cfg.out)
    refuse_link_folder(run, "run folder")
    if run.exists() and not run.is_dir():
        raise UsageError(f"{run}: exists and is not a folder (--out is a run folder)")
    if run.is_dir():
        _recover_checkpoint(run)
    cfg_path = run / "config.json"
    if cfg_path.exists() and (run / "checkpoint").exists():   # a run with saved steps: resume only the same run
        try:
            old = json.loads(cfg_path.read_text())
        except json.JSONDecodeError as e:
            raise UsageError(f"{cfg_path}: not valid JSON ({e.msg} at line {e.lineno}); "
                             "repair it or use another --out") from None
        for key in ("objective", "seed", "model", "batch_size", "data"):
            if old.get(key) != asdict(cfg).get(key):
                raise UsageError(f"{run} holds a run with {key}={old.get(key)!r}, not {asdict(cfg).get(key)!r}; "
                                 "use another --out or remove it")
    elif run.is_dir() and any(p.name not in ("config.json", "metrics.jsonl") for p in run.iterdir()):
        raise UsageError(f"{run}: folder holds files but no training run; use another --out")
    run.mkdir(parents=True, exist_ok=True)
    atomic_write(cfg_path, [json.dumps(asdict(cfg), indent=2) + "\n"])
    return run


def _optimizer(model, cfg: TrainConfig) -> torch.optim.AdamW:
    """AdamW with weight decay on the matrices only."""
    decay = [p for n, p in model.named_parameters() if p.ndim >= 2]
    no_decay = [p for n, p in model.named_parameters() if p.ndim < 2]
    return torch.optim.AdamW([{"params": decay, "weight_decay": cfg.weight_decay},
                              {"params": no_decay, "weight_decay": 0.0}], lr=cfg.lr, betas=(0.9, 0.95))


def finite_or_null(rec: dict) -> dict:
    """`rec` with its non-finite numbers (NaN, inf) as None.

    >>> finite_or_null({"loss": float("nan"), "step": 3, "lr": float("inf")})
    {'loss': None, 'step': 3, 'lr': None}
    """
    return {k: None if isinstance(v, float) and not math.isfinite(v) else v for k, v in rec.items()}


def _emit(log, rec: dict, callbacks) -> None:
    """One record to the run's log, pushed to disk, and to the callbacks."""
    log.write(json.dumps(finite_or_null(rec)) + "\n")      # JSON has no NaN: a diverged loss reads as null
    log.flush()
    for c in callbacks or []:
        c.on_log(rec)


def _stop_on_sigterm():
    """({"now": False}, set True by SIGTERM; the handler it replaced, None where none was set)."""
    stop = {"now": False}
    old_handler = signal.getsignal(signal.SIGTERM)
    try:
        signal.signal(signal.SIGTERM, lambda *_: stop.__setitem__("now", True))
    except ValueError:       # not in the main thread (e.g. a notebook worker)
        old_handler = None
    return stop, old_handler


def _budget_used(cfg: TrainConfig, t0: float, acc) -> float | None:
    """The share of the time budget spent (None: no budget); every process follows the slowest
    one's clock."""
    if not cfg.budget_minutes:
        return None
    used = torch.tensor([(time.time() - t0) / (60 * cfg.budget_minutes)], device=acc.device)
    return float(acc.reduce(used, "max")) if acc.num_processes > 1 else float(used)


def _optimizer_step(acc, model, opt, objective, b: dict, grad_clip: float, step: int):
    """One step on batch `b`; the objective's output (its loss and logs). A loss that is not
    finite stops the run before it reaches the weights."""
    with acc.autocast():
        logits = model(**b).logits
    out = objective(logits.float(), b["input_ids"])
    if not torch.isfinite(out.loss.detach()).all():
        raise Diverged(f"the training loss is {float(out.loss.detach()):g} at step {step + 1}")
    opt.zero_grad(set_to_none=True)
    acc.backward(out.loss)
    if grad_clip:
        acc.clip_grad_norm_(model.parameters(), grad_clip)
    opt.step()
    return out


def _write_weight_digest(acc, model, step: int) -> None:
    """Multi-process checks: each rank's weights, hashed, where ERGOSHORT_WEIGHT_DIGEST asks."""
    digest = os.environ.get("ERGOSHORT_WEIGHT_DIGEST")
    if digest:
        import hashlib
        h = hashlib.sha256(b"".join(p.detach().cpu().numpy().tobytes() for p in acc.unwrap_model(model).parameters()))
        Path(f"{digest}.{acc.process_index}").write_text(f"{step} {h.hexdigest()}\n")


def _accelerator(cfg: TrainConfig):
    from accelerate import Accelerator
    if cfg.device == "cuda" and not torch.cuda.is_available():
        raise UsageError("setting device='cuda': no CUDA GPU here")
    return Accelerator(mixed_precision=cfg.mixed_precision, cpu=cfg.device == "cpu" or not torch.cuda.is_available())


def _data(cfg: TrainConfig):
    """(training plans, their batches, the validation batches: encoded once, reused every eval)."""
    from ..core.paths import read_split
    train_plans = read_split("train", cfg.data, limit=cfg.limit_train or None)
    if cfg.batch_size > len(train_plans):
        raise UsageError(f"setting batch_size={cfg.batch_size}: more than the {len(train_plans)} training plans")
    val_plans = read_split("valid", cfg.data, limit=cfg.eval_plans)
    val_batches = [collate([np.asarray(tk.encode_ids(p), np.int64) for p in val_plans[i:i + cfg.batch_size]])
                   for i in range(0, len(val_plans), cfg.batch_size)]
    return train_plans, PlanBatches(train_plans, cfg.batch_size, cfg.seed, cfg.augmentation, bucket=cfg.bucket), \
        val_batches


def _open_log(acc, run: Path, start: int, model, n_train: int):
    """The run's metrics log. One writer: the main process; a run that never saved a step starts
    its log afresh, a resumed one appends."""
    log = open(run / "metrics.jsonl", "a" if start else "w", encoding="utf-8") if acc.is_main_process \
        else open(os.devnull, "w")
    if start == 0:
        log.write(json.dumps({"event": "start", "params": n_parameters(model), "train_plans": n_train,
                              "device": str(acc.device)}) + "\n")
    return log


def _over_time_limit(cfg: TrainConfig, t0: float, acc) -> bool:
    """Past `max_minutes`, on any process: every process stops at the same step."""
    if not cfg.max_minutes:
        return False
    over = torch.tensor([float((time.time() - t0) / 60 > cfg.max_minutes)], device=acc.device)
    return float(acc.reduce(over, "max")) > 0


def _progress_bar(cfg: TrainConfig, start: int, show: bool):
    """A budgeted run counts its budget's seconds (its step count is not known ahead), others steps."""
    timed = bool(cfg.budget_minutes)
    return tqdm(total=round(60 * cfg.budget_minutes) if timed else cfg.max_steps, initial=0 if timed else start,
                unit="s" if timed else "it", desc=f"train {cfg.objective}" + (" (budget)" if timed else ""),
                disable=not show)


def _close_log(log, step: int, t0: float, old_handler) -> None:
    """The stop record; the SIGTERM handler the run replaced comes back."""
    log.write(json.dumps({"event": "stop", "step": step, "elapsed_s": round(time.time() - t0, 1)}) + "\n")
    log.close()
    if old_handler is not None:
        signal.signal(signal.SIGTERM, old_handler)


def train(cfg: TrainConfig, callbacks: list[Callback] | None = None, progress: bool = True) -> Path:
    from accelerate.utils import set_seed
    check_config(cfg)
    if cfg.threads:
        torch.set_num_threads(cfg.threads)
    run = _run_folder(cfg)
    acc = _accelerator(cfg)
    set_seed(cfg.seed)
    train_plans, batches, val_batches = _data(cfg)
    model = build_model(cfg.model)
    opt = _optimizer(model, cfg)
    start = _load_checkpoint(run, model, opt)
    model, opt = acc.prepare(model, opt)
    world, rank = _processes(cfg, acc)
    objective = make_objective(cfg.objective, cfg.beta, cfg.sigma, cfg.gamma)
    log = _open_log(acc, run, start, model, len(train_plans))
    stop, old_handler = _stop_on_sigterm()
    t0 = time.time()
    bar = _progress_bar(cfg, start, progress and acc.is_main_process)
    step, diverged = start, None
    model.train()
    try:
        while step < cfg.max_steps and not stop["now"]:
            lr = _set_rate(cfg, opt, step, t0, acc, log)
            if lr is None:
                break
            # the global batch is the same as one process's; each process takes its share of it
            b = {k: v[rank::world].to(acc.device) for k, v in batches.batch(step).items()}
            out = _optimizer_step(acc, model, opt, objective, b, cfg.grad_clip, step)
            step += 1
            bar.update(min(int(time.time() - t0), bar.total) - bar.n if cfg.budget_minutes else 1)
            if step % cfg.log_every == 0 or step == cfg.max_steps:
                rec = {"step": step, "lr": lr, "elapsed_s": round(time.time() - t0, 1), **out.logs()}
                bar.set_postfix(step=step, ce=f"{rec['ce']:.3f}", le=f"{rec['le']:.2f}")
                _emit(log, rec, callbacks)
            if step % cfg.eval_every == 0 or step == cfg.max_steps:
                _emit(log, {"step": step, **validate(acc.unwrap_model(model), objective, val_batches, acc.device)},
                      callbacks)
            if step % cfg.ckpt_every == 0:
                _save_on_main(acc, run, model, opt, step, cfg)
            if _over_time_limit(cfg, t0, acc):
                log.write(json.dumps({"event": "time_limit", "step": step}) + "\n")
                break
        if step % cfg.eval_every and step > start and step < cfg.max_steps:
            # stopped by the budget, a time limit or SIGTERM between evaluations: the saved model's
            # own validation, so that runs of different lengths compare on their last weights
            _emit(log, {"step": step, **validate(acc.unwrap_model(model), objective, val_batches, acc.device)},
                  callbacks)
    except Diverged as e:
        diverged = e
    finally:
        bar.close()
        saved = _save_last(acc, run, model, opt, step, cfg)
        _close_log(log, step, t0, old_handler)
    if diverged is not None:
        raise Diverged(f"{diverged}; " + ("the last finite weights are saved" if saved else _nothing_saved(run))
                       + " (lower lr, or check the data)")
    if stop["now"] and callable(old_handler):
        old_handler(signal.SIGTERM, None)   # saved: now the caller's own stop (reproduce: every stage)
    return run


def read_metrics(run: str | Path) -> list[dict]:
    with open(Path(run) / "metrics.jsonl", encoding="utf-8") as f:
        return [json.loads(line) for line in f if line.strip()]
