"""python -m ergoshort <command>: each command imports only what it needs."""
from __future__ import annotations

import argparse
import os
import sys

from .guard import (UsageError, bounded, check_output, device, input_file, non_negative_int,
                    positive_float, positive_int, probability, run_command, same_path, seed, Parser)
from ..core.safefile import LinkError, copy_regular, open_append, private_folder, refuse_link_folder

MAX_SAMPLES = 64          # best of N: beyond this, draws add cost and no plan worth the wait
MAX_BATCH = 4096
MAX_WORKERS = 32
AUTO_WORKERS_ROWS = 128   # rows of decoding (prompts x samples) from which --workers defaults to the cores
# (where workers fork, on Linux; elsewhere each spawns an interpreter and loads the model: 4 x that)
MAX_BACKTRACK = 256       # rooms given back; no plan holds a tenth of that
MAX_PLANS_DRAWN = 1000    # plans in one figure


def _draw_args(p):
    p.add_argument("plans", type=input_file, help="plans .jsonl")
    p.add_argument("--out", default="figures/plans.png", help="PNG/SVG path (no suffix: both)")
    p.add_argument("--limit", type=bounded(int, 1, MAX_PLANS_DRAWN), default=16,
                   help=f"plans drawn (1 to {MAX_PLANS_DRAWN})")
    p.add_argument("--cols", type=bounded(int, 1, 50), default=4, help="columns (1 to 50)")
    p.add_argument("--labels", action="store_true")
    p.add_argument("--force", action="store_true", help="replace an existing figure")


def _draw(a) -> int:
    from pathlib import Path

    from ..io.draw import draw_grid, figure_targets, save_figure, use_headless_backend
    from ..core.plan import read_jsonl
    try:
        targets = figure_targets(a.out)
    except ValueError as e:
        raise UsageError(str(e)) from None
    for t in targets:
        check_output(t, a.force, inputs=[a.plans])
    use_headless_backend()
    errors: list[str] = []
    plans = read_jsonl(a.plans, skip_errors=True, errors=errors)[: a.limit]
    for e in errors[:5]:
        print(f"skipped: {e}", file=sys.stderr)
    fig = draw_grid(plans, ncols=a.cols, titles=[p.id for p in plans], labels=a.labels)
    for p in save_figure(fig, a.out):
        print(p)
    return 0


def _evaluate_args(p):
    p.add_argument("plans", nargs="+", type=input_file, help="one or more plans .jsonl (generated or ground truth)")
    p.add_argument("--json", default=None, help="write the metrics as JSON here ('-': standard output)")
    p.add_argument("--force", action="store_true", help="replace an existing --json file")
    p.add_argument("--protocol", choices=("paper", "strict"), default="paper",
                   help="paper (default): Table 1 as the paper's evaluation code computes it, its two bugs fixed; "
                        "strict: the rules as the paper's text states them (docs/evaluation.md)")
    g = p.add_argument_group("realism (docs/evaluation.md)")
    g.add_argument("--realism", action="store_true",
                   help="also the room-graph edit distance, room-type recall, counts and IoU, and the area and "
                        "aspect-ratio Wasserstein distances, against the real plans of --prompts")
    g.add_argument("--prompts", type=input_file, default=None, help="the real plans the files were generated from")
    g.add_argument("--ged-timeout", type=bounded(float, 0.001, 60), default=None,
                   help="seconds per graph edit distance before the best found is kept (default 0.05)")
    g.add_argument("--fid-weights", type=input_file, default=None,
                   help="a TorchScript feature network (N, 3, S, S) -> (N, D), e.g. Inception-v3 pool features "
                        "exported by you: adds fid (docs/evaluation.md)")
    g.add_argument("--fid-size", type=bounded(int, 8, 1024), default=299, help="image side for --fid-weights")


def _evaluate(a) -> int:
    from ..evaluation.metrics import evaluate, format_table, load_for_evaluation
    from ..generation.outfile import unfinished
    from ..evaluation.realism import format_realism
    if a.json and a.json != "-":
        check_output(a.json, a.force, inputs=a.plans)
    truth = _realism_truth(a)
    tables, extra = {}, {}
    for path, label in zip(a.plans, _labels(a.plans)):
        problems: list[str] = []
        plans = load_for_evaluation(path, problems, a.protocol)
        short = unfinished(path, len(plans))
        if not plans:
            raise UsageError(short or f"{path}: holds no plans to evaluate")
        if short:
            print(f"warning: {short}", file=sys.stderr)
        for p in problems[:10]:
            print(f"warning: {p} (counted as unparsable)", file=sys.stderr)
        if len(problems) > 10:
            print(f"warning: {len(problems) - 10} more malformed lines", file=sys.stderr)
        tables[label] = evaluate(plans, a.protocol)
        if truth is not None:
            extra[label] = _realism_of(a, plans, truth)
    both = {k: {**t.as_dict(), **extra.get(k, {})} for k, t in tables.items()}
    data = next(iter(both.values())) if len(both) == 1 else both
    text = format_table(tables) + (f"\n\n{format_realism(extra)}" if extra else "") + f"\n(protocol: {a.protocol})"
    return _report(text, data, a.json)


def _report(text: str, data: dict, json_path: str | None) -> int:
    """The text for people on standard output and the JSON to `json_path`; with '-', the JSON
    alone on standard output and the text on standard error."""
    import json

    from ..core.plan import atomic_write
    if json_path == "-":
        print(text, file=sys.stderr)
        print(json.dumps(data, indent=2))
        return 0
    print(text)
    if json_path:
        atomic_write(json_path, [json.dumps(data, indent=2) + "\n"])
    return 0


def _realism_truth(a):
    """The real plans --realism compares with (None without --realism)."""
    from ..core.plan import read_jsonl
    if not a.realism:
        if a.prompts or a.fid_weights:
            raise UsageError("--prompts and --fid-weights belong to --realism: add it")
        return None
    if not a.prompts:
        raise UsageError("--realism compares with the real plans of the prompts: add --prompts FILE")
    if a.fid_weights:            # before the graph edit distances, which take minutes
        from ..evaluation.fid import load_network
        load_network(a.fid_weights)
    truth = read_jsonl(a.prompts)
    if not truth:
        raise UsageError(f"{a.prompts}: holds no plans")
    return truth


def _realism_of(a, plans, truth) -> dict:
    from ..evaluation.realism import GED_TIMEOUT_S, realism
    out = realism(plans, truth, a.ged_timeout or GED_TIMEOUT_S, progress=True)
    if out["realism_unmatched"]:
        print(f"warning: {out['realism_unmatched']} plans have ids that no prompt in {a.prompts} has (left out)",
              file=sys.stderr)
    if a.fid_weights:
        from ..evaluation.fid import fid
        out["fid"] = fid(plans, truth, a.fid_weights, a.fid_size)
        out["fid_weights"] = str(a.fid_weights)
    return out


def _labels(paths: list[str]) -> list[str]:
    """A column name per file: its stem, or more of its path where stems repeat.

    >>> _labels(["a/gen.jsonl", "b/gen.jsonl", "c.jsonl"])
    ['a/gen', 'b/gen', 'c']
    >>> _labels(["x.jsonl"])
    ['plans']
    """
    from pathlib import Path
    if len(paths) == 1:
        return ["plans"]
    for depth in range(1, 64):
        labels = ["/".join(Path(p).with_suffix("").parts[-depth:]) for p in paths]
        if len(set(labels)) == len(labels):
            return labels
    return [str(p) for p in paths]


def _demo_args(p):
    p.add_argument("--out", default=None, help="figure path (default build/demo/demo.png)")
    p.add_argument("--force", action="store_true", help="replace an existing --out figure")
    p.add_argument("--n", type=bounded(int, 1, 64), default=4, help="plans generated from nothing per model (1 to 64)")
    p.add_argument("--eval-limit", type=positive_int, default=256,
                   help="real test prompts evaluated when RPLAN is available")


def _demo(a) -> int:
    from .demo import run_demo
    return run_demo(a)


COMMANDS = {
    "demo": ("the README's main job", _demo_args, _demo),
    "draw": ("draw plans from a JSON Lines file to PNG/SVG", _draw_args, _draw),
    "evaluate": ("the paper's metrics (Table 1 columns) for plan files", _evaluate_args, _evaluate),
}


def register(name: str, help_: str, add_args, run) -> None:
    COMMANDS[name] = (help_, add_args, run)


def build_parser() -> argparse.ArgumentParser:
    ap = Parser(prog="python -m ergoshort", description=__doc__)
    sub = ap.add_subparsers(dest="cmd", required=True, metavar="command", parser_class=Parser)
    for name, (help_, add_args, _) in COMMANDS.items():
        add_args(sub.add_parser(name, help=help_, description=help_))
    return ap


def main(argv=None) -> int:
    a = build_parser().parse_args(argv)
    return run_command(COMMANDS[a.cmd][2], a)


def _parse_sets(items):
    out = {}
    for s in items or []:
        if "=" not in s:
            raise UsageError(f"--set expects key=value, got {s!r}")
        k, v = s.split("=", 1)
        out[k.strip()] = v.strip()
    return out


def _train_args(p):
    p.add_argument("--preset", default="cpu", help="smoke | cpu | paper")
    p.add_argument("--objective", default="ce", choices=["ce", "ergo"])
    p.add_argument("--data", default="data/rplan", help="folder with train.jsonl and valid.jsonl")
    p.add_argument("--out", required=True, help="run folder (resumes if it holds a checkpoint)")
    p.add_argument("--set", nargs="*", default=[], metavar="KEY=VALUE",
                   help="override settings, e.g. max_steps=500 model.n_layer=6 (unknown keys are errors)")


def _train(a) -> int:
    from ..training.train import check_config, make_config, train
    cfg = make_config(a.preset, _parse_sets(a.set), objective=a.objective, data=a.data, out=a.out)
    check_config(cfg)      # before anything is written
    run = train(cfg)
    print(f"run folder: {run}")
    return 0


register("train", "train a model (objective ce or ergo) on prepared data", _train_args, _train)


def _generate_args(p):
    p.add_argument("run", help="a shipped model name (ergo, ce), a run folder or a model folder")
    src = p.add_mutually_exclusive_group()
    src.add_argument("--prompts", type=input_file, default=None,
                     help="plans .jsonl whose boundary + door start each sequence (omit for whole plans from nothing)")
    src.add_argument("--boundary", type=input_file, default=None,
                     help="an outline drawn in DXF, GeoJSON, SVG or IFC, fitted to the grid as `design` does "
                          "(docs/import.md)")
    _outline_args(p)
    p.add_argument("--n", type=bounded(int, 1, 100_000), default=16,
                   help="plans from nothing when there are no prompts (1 to 100000)")
    p.add_argument("--out", required=True, help="generated plans .jsonl, written batch by batch")
    _decoding_args(p, "greedy", "greedy (the paper's protocol), sample, constrained (greedy under the validity masks) "
                                "or constrained-sample", "generate")
    p.add_argument("--limit", type=positive_int, default=None, help="only the first N prompts")


DECODING_CHOICES = ["greedy", "sample", "constrained", "constrained-sample"]


def _decoding_args(p, default: str, decoding_help: str, verb: str):
    """The decoding, sampling and output-safety arguments `generate` and `complete` share."""
    p.add_argument("--decoding", default=default, choices=DECODING_CHOICES, help=decoding_help)
    p.add_argument("--samples", type=bounded(int, 1, MAX_SAMPLES), default=1,
                   help=f"best of N: draw N constrained samples per prompt and keep one (see --select; 1 to {MAX_SAMPLES})")
    p.add_argument("--select", default="coverage-then-ergonomic", choices=["coverage-then-ergonomic"],
                   help="best-of-N rule: the valid plan with the largest covered share, ties to the lower ergonomic cost")
    p.add_argument("--programme", type=_programme, default=None, metavar="TYPE=N,TYPE>=N,TYPE<=N",
                   help="room counts the constrained decoder enforces for the whole plan, e.g. "
                        "'bathroom=2,second>=2,balcony<=1' (types: living master kitchen bathroom dining child study "
                        "second guest balcony entrance storage wall_in)")
    p.add_argument("--programme-draws", type=bounded(int, 0, MAX_SAMPLES), default=8,
                   help="samples drawn again for a prompt whose plan ended short of the programme; a prompt whose "
                        "draws all fall short gets a programme_unmet record, never a plan that breaks it "
                        f"(0 to {MAX_SAMPLES})")
    p.add_argument("--reserve", action=argparse.BooleanOptionalAction, default=None,
                   help="constrained decodings: a room may not take the last place where a kitchen, a bathroom or a "
                        "sleeping room the plan lacks would fit (default: on for best of N, off otherwise; "
                        "docs/decoding.md)")
    p.add_argument("--keep-always", action=argparse.BooleanOptionalAction, default=None,
                   help="constrained decodings: a room may not take the last place where a living room or a "
                        "bathroom the plan lacks would fit (default: on for constrained decoding, off for best of "
                        "N; docs/decoding.md)")
    p.add_argument("--required-first", action=argparse.BooleanOptionalAction, default=None,
                   help="constrained decodings: while the plan lacks a kitchen, a bathroom or a sleeping room and "
                        "one fits, the next room is one of them or the living room (default: on for best of N, "
                        "off otherwise; docs/decoding.md)")
    p.add_argument("--backtrack", type=bounded(int, 0, MAX_BACKTRACK), default=None, metavar="N",
                   help="constrained decodings: a plan that would end lacking a kitchen, a bathroom or a sleeping "
                        "room gives up to N of its last rooms back and writes the lacking ones first (default: 24; "
                        f"best of N: 0; at most {MAX_BACKTRACK}; docs/decoding.md)")
    p.add_argument("--batch-size", type=bounded(int, 1, MAX_BATCH), default=64, help=f"prompts a batch (1 to {MAX_BATCH})")
    p.add_argument("--workers", type=bounded(int, 1, MAX_WORKERS), default=None,
                   help=f"processes of one thread each that decode the batches in turn, on the CPU (1 to "
                        f"{MAX_WORKERS}; the same plans, but for a rare rounding tie; default: one per CPU core "
                        f"for a run of at least {AUTO_WORKERS_ROWS} rows of decoding (prompts x samples; on "
                        "Linux, where workers fork, 4 x that elsewhere) on the CPU, else 1)")
    p.add_argument("--temperature", type=bounded(float, 0, 100, low_open=True), default=None,
                   help="sampling temperature, above 0 and at most 100 (default 1.0; best of N: 0.7, which covers "
                        "more, docs/decoding.md)")
    p.add_argument("--top-p", type=probability, default=0.9)
    p.add_argument("--seed", type=seed, default=0, help="0 to 2^32 - 1")
    p.add_argument("--device", type=device, default=None, help="cpu, cuda, cuda:N (default: cuda if present)")
    g = p.add_mutually_exclusive_group()
    g.add_argument("--resume", action="store_true", help=f"keep the plans already in --out and {verb} the rest")
    g.add_argument("--force", action="store_true", help="replace an existing --out")


def _check_programme(a) -> None:
    for flag, given in (("--programme", a.programme), ("--reserve", a.reserve), ("--keep-always", a.keep_always),
                        ("--required-first", a.required_first), ("--backtrack", a.backtrack)):
        if given and not (a.decoding.startswith("constrained") or a.samples > 1):
            raise UsageError(f"{flag} is enforced by the constrained decoder: add --decoding constrained "
                             "(or constrained-sample, or --samples N)")


def _programme(text: str):
    from ..knowledge.programme import Programme, ProgrammeError
    try:
        return Programme.parse(text)
    except ProgrammeError as e:
        raise argparse.ArgumentTypeError(str(e)) from None


def _read_prompts(path, limit):
    from ..core.plan import read_jsonl
    prompts = read_jsonl(path, limit=limit)      # every line checked before decoding
    if not prompts:
        raise UsageError(f"{path}: holds no prompts")
    ids = [p.id for p in prompts]
    if len(set(ids)) != len(ids):
        dup = next(i for i in ids if ids.count(i) > 1)
        raise UsageError(f"{path}: prompt id {dup!r} appears more than once (ids name the generated plans)")
    return prompts


def _generate(a) -> int:
    check_output(a.out, a.force or a.resume, inputs=[a.prompts or a.boundary])
    if (a.decoding.startswith("constrained") or a.samples > 1) and a.prompts is None and a.boundary is None:
        raise UsageError("constrained decoding and --samples need --prompts or --boundary (boundary + door)")
    _check_programme(a)
    if a.boundary:
        fitted = _fit_outline(a, a.boundary)
        prompts = [fitted.prompt]
    else:
        prompts = _read_prompts(a.prompts, a.limit) if a.prompts else None
    return _decode_to_file(a, prompts)


def _outline_args(p):
    from ..io.fitting import DEFAULT_TOLERANCE_M
    g = p.add_argument_group("an outline from a drawing (docs/import.md)")
    g.add_argument("--layer", default=None,
                   help="where the boundary is: a DXF layer, a GeoJSON feature id or name, an SVG element id, an "
                        "IFC storey name (default: the one named like BOUNDARY, else the only one)")
    g.add_argument("--door", default=None, metavar="EDGE:OFFSET[:WIDTH]",
                   help="the front door on the outline's edge EDGE (as the file lists its vertices, from 0), "
                        "starting OFFSET metres from the edge's first vertex, WIDTH metres wide (default 0.9); "
                        "default: the door drawn in the file")
    g.add_argument("--scale", type=bounded(float, 1e-6, 1e3, low_open=True), default=None,
                   help="metres per SVG user unit (an SVG not written by this project has no unit of its own)")
    g.add_argument("--tolerance", type=bounded(float, 0, 1), default=DEFAULT_TOLERANCE_M,
                   help=f"metres an edge may stray off the axes and still be snapped onto them (0 to 1, "
                        f"default {DEFAULT_TOLERANCE_M:g})")


def _fit_outline(a, path):
    """The outline of `path` on the grid; the fitting report goes to stderr."""
    from .design import fit_file
    fitted = fit_file(path, a.layer, a.door, a.scale, a.tolerance)
    print(fitted.report(), file=sys.stderr)
    return fitted


def _load_model(run, device):
    """A model on the asked device, else CUDA when there is one, else the CPU."""
    import torch

    from ..training.model import load_model
    return load_model(run, device=device or ("cuda" if torch.cuda.is_available() else "cpu"))


def _decode_to_file(a, prompts, keep_rooms: bool = False) -> int:
    """Generate batch by batch into a.out (appending on --resume), with the CLI's progress and summary."""
    from ..generation import outfile
    from ..generation.generate import written_ids
    from ..training.model import resolve
    model = _load_model(a.run, a.device)
    on_cpu = next(model.parameters()).device.type == "cpu"
    if a.workers is None:
        a.workers = auto_workers(len(prompts) if prompts is not None else a.n, a.samples, on_cpu)
        if a.workers > 1:
            print(f"decoding in {a.workers} processes, one per CPU core (--workers 1: one)", file=sys.stderr)
    if a.workers > 1 and not on_cpu:
        raise UsageError(f"--workers {a.workers}: worker processes decode on the CPU, the model is on "
                         f"{next(model.parameters()).device}; use --device cpu or --workers 1")
    settings = outfile.settings(a, "complete" if keep_rooms else "generate", resolve(a.run))
    ids = [p.id for p in prompts] if prompts is not None else [f"scratch-{i}" for i in range(a.n)]
    settings["prompts"] = len(ids)
    if os.path.islink(a.out) and getattr(a, "force", False) and not a.resume:
        os.unlink(a.out)                # --force replaces the link with a file, never writes through it
    try:
        f = open_append(a.out)
    except LinkError as e:
        raise UsageError(str(e)) from None
    with f:
        outfile.lock(f, a.out)
        done = written_ids(a.out) if a.resume else set()
        outfile.check_resume(a.out, settings, done, ids)
        if done:
            outfile.check_prompts_unchanged(a.out, prompts)
        if done:
            print(f"resuming {a.out}: {len(done)} plans already written", file=sys.stderr)
        else:
            f.truncate(0)
            f.write(outfile.header(settings))
            f.flush()           # a run stopped before its first batch leaves a file that says what it was
        n, ok, stats = _write_batches(a, f, model, prompts, done, keep_rooms)
    rolled = stats.get("rolled_back")
    extra = f", {sum(rolled) / len(rolled):.2f} rooms rolled back per drawn plan" if rolled else ""
    given = stats.get("given_back")
    if given and any(given):
        extra += f", {sum(given) / len(given):.2f} given back for a required room"
    from ..core.plan import PLAN_FLAWS
    flawed = [f"{stats[c]} {c}" for c in PLAN_FLAWS if stats.get(c)]
    extra += f"; {', '.join(flawed)} (in the record's error)" if flawed else ""
    print(f"wrote {a.out}: {n} plans, {ok} parsed ({100 * ok / max(n, 1):.1f}%){extra}"
          + (f"; {len(done)} kept from before" if done else ""))
    return 0


def auto_workers(n: int, samples: int, on_cpu: bool) -> int:
    """`--workers` left out: one process per CPU core where the run is long enough to repay their
    start (much of a decoding step is Python on one core), else one.

    >>> auto_workers(10, 8, True), auto_workers(4007, 8, False)
    (1, 1)
    """
    from ..core.shards import cores, forks
    if not on_cpu or n * max(samples, 1) < AUTO_WORKERS_ROWS * (1 if forks(on_cpu) else 4):
        return 1
    return max(1, min(cores(), MAX_WORKERS))


def _write_batches(a, f, model, prompts, done, keep_rooms):
    """(plans written, plans parsed, decoder stats); Ctrl-C leaves whole lines and says how to resume."""
    from ..generation.generate import append_records, iter_generate
    stats: dict = {}
    n = ok = 0
    try:
        for batch in iter_generate(model, prompts, n=getattr(a, "n", 0), decoding=a.decoding,
                                   batch_size=a.batch_size, top_p=a.top_p,
                                   seed=a.seed, samples=a.samples, select=a.select, stats=stats, skip=done,
                                   programme=a.programme, programme_draws=a.programme_draws,
                                   keep_rooms=keep_rooms, workers=a.workers,
                                   **{k: v for k, v in (("temperature", a.temperature), ("reserve", a.reserve),
                                                        ("keep_always", a.keep_always),
                                                        ("required_first", a.required_first),
                                                        ("backtrack", a.backtrack)) if v is not None}):
            append_records(f, batch)
            n += len(batch)
            ok += sum(r.plan is not None for r in batch)
            for r in batch:
                for code in r.flaws:
                    stats[code] = stats.get(code, 0) + 1
    except KeyboardInterrupt:
        print(f"\n{a.out} holds {n + len(done)} finished plans; rerun with --resume to complete it",
              file=sys.stderr)
        raise
    return n, ok, stats


register("generate", "generate plans from a trained model (greedy, sample, constrained or best of N)",
         _generate_args, _generate)


def _percentile(text: str) -> float:
    v = positive_float(text)
    if v >= 100:
        raise argparse.ArgumentTypeError(f"must be below 100, got {text!r}")
    return v


MIN_ROOM_SIZE_PLANS = 300     # a percentile per room type, and some types are in one plan in ten


def _room_sizes_args(p):
    p.add_argument("--data", default="data/rplan", help="prepared folder with train.jsonl")
    p.add_argument("--limit", type=positive_int, default=2000, help="training plans sampled (seeded)")
    p.add_argument("--percentile", type=_percentile, default=1.0)
    p.add_argument("--out", default=None, help="default: the shipped ergoshort/pretrained/room_sizes.json")
    p.add_argument("--force", action="store_true", help="replace an existing file (the shipped one included)")


def _room_sizes(a) -> int:
    """The decoder's per-type minimum room area and width, learned from the training split."""
    import json
    import random
    from pathlib import Path

    from ..core import paths
    from ..decoding.room_sizes import learn_room_sizes
    from ..core.plan import atomic_write, read_jsonl
    from ..core.paths import split_file
    train = split_file("train", a.data)
    out = check_output(Path(a.out) if a.out else paths.PRETRAINED / "room_sizes.json", a.force, inputs=[train])
    plans = read_jsonl(train)
    if not plans:
        raise UsageError(f"{train}: holds no plans")
    used = min(len(plans), a.limit)
    if used < MIN_ROOM_SIZE_PLANS and not a.force:
        raise UsageError(f"{train}: {used} plans are too few to learn the decoder's room sizes from (its 1st "
                         f"percentiles need at least {MIN_ROOM_SIZE_PLANS}); --force learns them anyway")
    random.Random(0).shuffle(plans)
    sizes = learn_room_sizes(plans[: a.limit], a.percentile)
    atomic_write(out, [json.dumps(sizes.to_dict(), indent=2) + "\n"])
    print(f"wrote {out}")
    return 0


register("room-sizes", "learn the decoder's minimum room sizes from a training split", _room_sizes_args, _room_sizes)


def _plausible_args(p):
    p.add_argument("--data", default="data/rplan", help="prepared folder with train.jsonl")
    p.add_argument("--limit", type=positive_int, default=20000, help="training plans sampled (seeded)")
    p.add_argument("--percentile", type=_percentile, default=99.0, help="of the room count per type and band")
    p.add_argument("--bands", type=bounded(int, 1, 20), default=5, help="bands of boundary area (quantiles, 1 to 20)")
    p.add_argument("--out", default=None, help="default: the shipped ergoshort/pretrained/plausible.json")
    p.add_argument("--force", action="store_true", help="replace an existing file (the shipped one included)")


def _plausible(a) -> int:
    """The plausible programme (rooms always there, counts per size, rooms on the outline, rare
    types), learned from the training split."""
    import json
    import random
    from pathlib import Path

    from ..core import paths
    from ..core.plan import atomic_write, read_jsonl
    from ..knowledge.plausible import learn_plausible
    train = paths.split_file("train", a.data)
    out = check_output(Path(a.out) if a.out else paths.PRETRAINED / "plausible.json", a.force, inputs=[train])
    plans = read_jsonl(train)
    if not plans:
        raise UsageError(f"{train}: holds no plans")
    random.Random(0).shuffle(plans)
    learned = learn_plausible(plans[: a.limit], a.bands, a.percentile)
    atomic_write(out, [json.dumps(learned.to_dict(), indent=2) + "\n"])
    print(f"wrote {out}")
    return 0


register("plausible", "learn the plausible programme (counts per size, rooms on the outline) from a training split",
         _plausible_args, _plausible)


def _model_name(text: str) -> str:
    import re
    if not re.fullmatch(r"[A-Za-z0-9][A-Za-z0-9_.-]{0,63}", text) or text in (".", ".."):
        raise argparse.ArgumentTypeError(f"{text!r}: a model name is letters, digits, '_', '-' and '.', "
                                         "not a path (it is written to ergoshort/pretrained/NAME)")
    return text


def _export_args(p):
    p.add_argument("run", help="a run folder (holding model/) or a model folder")
    p.add_argument("name", type=_model_name, help="shipped model name, e.g. ergo or ce (ergoshort/pretrained/NAME)")
    p.add_argument("--force", action="store_true", help="replace an existing shipped model of that name")


def _export(a) -> int:
    """Half-precision weights + config + the run's metrics log, loadable by name."""
    import json
    import shutil

    from ..core import paths
    from ..training.model import load_model, resolve, save_model
    src = resolve(a.run)               # a model folder, or a run's model/ (CheckpointError otherwise)
    run = src.parent if src.name == "model" else src
    dest = paths.PRETRAINED / a.name
    if dest.exists():
        if not (dest / "config.json").exists():
            raise UsageError(f"{dest}: exists and is not a model folder; not replacing it")
        if not a.force:
            raise UsageError(f"{dest}: a shipped model of that name exists; --force replaces it")
        if same_path(dest, src):
            raise UsageError(f"{dest}: is the model being exported")
    model = load_model(src)
    extra = json.loads((src / "ergoshort.json").read_text()) if (src / "ergoshort.json").exists() else {}
    paths.PRETRAINED.mkdir(parents=True, exist_ok=True)
    tmp = private_folder(paths.PRETRAINED, a.name)     # nobody else's: no link can be planted there
    save_model(model, tmp, extra=extra, half=True)
    if os.path.lexists(run / "metrics.jsonl"):
        try:
            copy_regular(run / "metrics.jsonl", tmp / "metrics.jsonl")
        except LinkError as e:
            shutil.rmtree(tmp)
            raise UsageError(str(e)) from None
    (tmp / "generation_config.json").unlink(missing_ok=True)
    if dest.exists():
        shutil.rmtree(dest)
    tmp.rename(dest)
    size = sum(f.stat().st_size for f in dest.iterdir()) / 1e6
    print(f"exported {src} -> {dest} ({size:.1f} MB)")
    return 0


register("export", "ship a run's weights in half precision as a named model", _export_args, _export)


def _export_plan_args(p):
    p.add_argument("plans", type=input_file, help="plans .jsonl (generated or ground truth)")
    p.add_argument("--format", required=True, choices=["svg", "geojson", "dxf", "ifc", "all"],
                   help="svg, geojson, dxf (ezdxf), ifc (ifcopenshell, IFC4) or all four (in subfolders)")
    p.add_argument("--out", required=True, help="folder for one file per plan, named by plan id")
    p.add_argument("--scale-m", default="18/256", help="metres per grid unit (RPLAN: 256 units = 18 m)")
    p.add_argument("--force", action="store_true", help="replace files that already exist")


def _export_plan(a) -> int:
    """Plans to SVG / GeoJSON / DXF / IFC in metres, y up (docs/export.md)."""
    from pathlib import Path

    from ..io.export import (FORMATS, export_plans, parse_scale, read_plans_for_export, refuse_existing,
                             targets)
    try:
        scale = parse_scale(a.scale_m)
    except ValueError as e:
        raise UsageError(str(e)) from None
    plans, skipped = read_plans_for_export(a.plans)
    outs = {fmt: Path(a.out) / fmt if a.format == "all" else Path(a.out)
            for fmt in (FORMATS if a.format == "all" else (a.format,))}
    refuse_link_folder(a.out)
    for fmt, out in outs.items():   # refuse before writing anything
        if out.exists() and not out.is_dir():
            raise UsageError(f"{out}: exists and is not a folder")
        refuse_existing(targets(plans, out, fmt), a.force)
    if skipped:
        shown = ", ".join(skipped[:10]) + (" ..." if len(skipped) > 10 else "")
        print(f"skipped {len(skipped)} unparsable plans: {shown}", file=sys.stderr)
    for fmt, out in outs.items():
        written = export_plans(plans, out, fmt, scale, force=a.force)
        print(f"wrote {len(written)} {fmt} files to {out}")
    return 0


register("export-plan", "write plans as SVG, GeoJSON, DXF or IFC files in metres", _export_plan_args, _export_plan)


def _design_args(p):
    p.add_argument("outline", type=input_file, help="the apartment's outline: a .dxf, .geojson, .svg or .ifc file")
    p.add_argument("--model", default="ergo", help="a shipped model name (ergo, ce), a run folder or a model folder")
    p.add_argument("--out", required=True, help="folder for the plans: every export format in the outline's own "
                                                "frame, a PNG, the .jsonl and the fitting report")
    p.add_argument("--plans", type=bounded(int, 1, 16), default=3, help="alternative plans, best first (1 to 16)")
    p.add_argument("--samples", type=bounded(int, 1, MAX_SAMPLES), default=8,
                   help=f"each plan is the best of this many constrained draws (1: one constrained greedy plan; "
                        f"1 to {MAX_SAMPLES})")
    p.add_argument("--seed", type=seed, default=0, help="0 to 2^32 - 1")
    p.add_argument("--device", type=device, default=None, help="cpu, cuda, cuda:N (default: cuda if present)")
    p.add_argument("--force", action="store_true", help="replace files in --out that already exist")
    _outline_args(p)


def _design(a) -> int:
    """Outline file -> fitted prompt -> best plans -> the same formats, in the file's frame."""
    from pathlib import Path

    from .design import alternatives, design, outputs, write
    from ..io.export import refuse_existing
    if a.samples == 1 and a.plans > 1:
        raise UsageError(f"--plans {a.plans} needs --samples 2 or more: constrained greedy decoding writes one "
                         "plan per outline")
    out = Path(a.out)
    if out.exists() and not out.is_dir():
        raise UsageError(f"{out}: exists and is not a folder")
    fitted = _fit_outline(a, a.outline)
    refuse_existing([p for ps in outputs(fitted.prompt.id, out, alternatives(fitted, a.plans)).values() for p in ps],
                    a.force)        # before the model loads
    records = design(_load_model(a.model, a.device), fitted, a.plans, a.samples, a.seed)
    for p in write(fitted, records, out, force=a.force):
        print(f"wrote {p}")
    return 0


register("design", "plans for your own outline (DXF, GeoJSON, SVG, IFC), written back in its frame",
         _design_args, _design)


def _explain_args(p):
    p.add_argument("plans", type=input_file, help="plans .jsonl (generated or ground truth)")
    p.add_argument("--out", required=True, help="folder: a PNG per plan and explanations.json")
    p.add_argument("--limit", type=positive_int, default=None, help="only the first N plans")
    p.add_argument("--force", action="store_true", help="replace files that already exist")


def _explain(a) -> int:
    """Per plan: each rule's assignments, distances in metres and closest points, drawn and as JSON."""
    from .explain import write_explanations
    from ..core.plan import read_jsonl
    errors: list[str] = []
    plans = read_jsonl(a.plans, skip_errors=True, errors=errors, limit=a.limit)
    if errors:
        print(f"skipped {len(errors)} unparsable lines (first: {errors[0]})", file=sys.stderr)
    if not plans:
        raise UsageError(f"{a.plans}: no parsable plans to explain")
    pngs, table = write_explanations(plans, a.out, a.force)
    print(f"wrote {len(pngs)} drawings and {table}")
    return 0


register("explain", "explain each plan's ergonomic cost: assignments, distances, closest points", _explain_args, _explain)


def _complete_args(p):
    p.add_argument("plans", type=input_file, help="plans .jsonl whose boundary, door and kept rooms start each sequence")
    p.add_argument("--keep", required=True, metavar="ROOMS",
                   help="rooms kept, by index and/or type, comma-separated: '0,2', 'kitchen,bathroom', 'living,3'")
    p.add_argument("--out", required=True, help="completed plans .jsonl")
    p.add_argument("--model", dest="run", default="ergo", help="shipped model name, run folder or model folder")
    _decoding_args(p, "constrained", "constrained (default: the rest fits around the kept rooms), constrained-sample, "
                                     "or the model alone (greedy, sample)", "complete")
    p.add_argument("--limit", type=positive_int, default=None, help="only the first N plans")


def _complete(a) -> int:
    """Lock some rooms of each plan and let the model write the rest around them."""
    from ..generation.generate import kept_rooms
    check_output(a.out, a.force or a.resume, inputs=[a.plans])
    _check_programme(a)
    try:
        prompts = [kept_rooms(p, a.keep) for p in _read_prompts(a.plans, a.limit)]
    except ValueError as e:
        raise UsageError(str(e)) from None
    kept = sum(len(p.rooms) for p in prompts)
    print(f"keeping {kept} rooms in {len(prompts)} plans ({kept / len(prompts):.1f} a plan)", file=sys.stderr)
    return _decode_to_file(a, prompts, keep_rooms=True)


register("complete", "keep some rooms of each plan and let the model write the rest", _complete_args, _complete)


def _holds_a_line(path) -> bool:
    with open(path, encoding="utf-8", errors="replace") as f:
        return any(line.strip() for line in f)


def _reproduce_args(p):
    p.add_argument("--preset", default="paper", help="smoke | cpu | paper")
    p.add_argument("--budget-minutes", type=bounded(float, 1, 7 * 24 * 60), required=True,
                   help="wall time for everything, in minutes (1 to 10080); SIGTERM or Ctrl-C stops every stage "
                        "and keeps what was saved")
    p.add_argument("--device", default="auto", choices=["auto", "cpu", "cuda"])
    p.add_argument("--data", default="data/rplan", help="prepared folder with train/valid/test.jsonl")
    p.add_argument("--out", default="build/reproduce", help="results folder")
    p.add_argument("--eval-limit", type=positive_int, default=None, help="test prompts evaluated (default: all)")
    p.add_argument("--batch-size", type=bounded(int, 1, MAX_BATCH), default=256, help=f"generation batch (1 to {MAX_BATCH})")
    p.add_argument("--set", nargs="*", default=[], metavar="KEY=VALUE", help="training overrides, as for train")
    p.add_argument("--force", action="store_true", help="replace an existing results folder")


def _reproduce(a) -> int:
    """Train ce then ergo within a wall budget, evaluate both, write a results folder."""
    import shutil
    from pathlib import Path

    from .reproduce import reproduce
    out = Path(a.out)
    from ..core.paths import SPLITS, split_file
    for split in SPLITS:
        if not _holds_a_line(split_file(split, a.data)):
            raise UsageError(f"{split_file(split, a.data)}: holds no plans; reproduce trains on train, validates "
                             "on valid and evaluates on test")
    check_output(out, a.force, what="results folder", folder=True)
    if out.exists() and a.force:
        if not (out / "results.json").exists() and any(out.iterdir()):
            raise UsageError(f"{out}: not a results folder of this command; not replacing it")
        shutil.rmtree(out)
    from .reproduce import Stopped
    try:
        folder = reproduce(a.preset, a.budget_minutes, out, a.data, a.device, a.eval_limit, a.batch_size,
                           overrides=_parse_sets(a.set))
    except Stopped as e:
        print(f"stopped by {e}: what was saved is in {out} (results.json says how far it got)", file=sys.stderr)
        return 143
    print((folder / "table1.md").read_text())
    print(f"results in {folder}")
    return 0


register("reproduce", "train ce and ergo within a wall budget, evaluate both, write Table 1", _reproduce_args, _reproduce)


def _diversity_args(p):
    p.add_argument("run", help="a shipped model name (ergo, ce), a run folder or a model folder")
    p.add_argument("--prompts", type=input_file, required=True, help="plans .jsonl whose boundary + door are drawn for")
    p.add_argument("--limit", type=positive_int, default=200, help="the first N prompts (default 200)")
    p.add_argument("--samples", type=bounded(int, 2, MAX_SAMPLES), default=8,
                   help=f"constrained samples per prompt (2 to {MAX_SAMPLES})")
    p.add_argument("--temperature", type=bounded(float, 0, 100, low_open=True), default=1.0,
                   help="sampling temperature: compare models at the same one (default 1.0)")
    p.add_argument("--seed", type=seed, default=0, help="0 to 2^32 - 1")
    p.add_argument("--batch-size", type=bounded(int, 1, MAX_BATCH), default=64)
    p.add_argument("--json", default=None, help="write the measures as JSON here ('-': standard output)")
    p.add_argument("--force", action="store_true", help="replace an existing --json file")


def _diversity(a) -> int:
    """Per boundary, how different a model's constrained samples are (docs/evaluation.md)."""
    from ..generation.draws import diversity
    from ..training.model import load_model
    if a.json and a.json != "-":
        check_output(a.json, a.force, inputs=[a.prompts])
    prompts = _read_prompts(a.prompts, a.limit)
    d = diversity(load_model(a.run), prompts, a.samples, a.seed, a.temperature, a.batch_size)
    d["model"] = str(a.run)
    text = (f"{a.run}: {d['prompts_measured']} of {d['prompts']} prompts, {a.samples} samples each at temperature "
            f"{a.temperature:g} ({d['parsed_pct']:.1f}% parsed): pairwise dissimilarity "
            f"{_fmt(d['pairwise_dissimilarity'])}, distinct room-type sequences {_fmt(d['distinct_sequences_pct'])}%")
    return _report(text, d, a.json)


def _fmt(v) -> str:
    return "-" if v is None else f"{v:.3f}"


register("diversity", "per boundary, how different a model's constrained samples are", _diversity_args, _diversity)
