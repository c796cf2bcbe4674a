"""python -m ergoshort <command>: each command imports only what it needs."""
from __future__ import annotations

import argparse
import sys


def _draw_args(p):
    p.add_argument("plans", help="plans .jsonl")
    p.add_argument("--out", default="figures/plans.png", help="PNG/SVG path (no suffix: both)")
    p.add_argument("--limit", type=int, default=16)
    p.add_argument("--cols", type=int, default=4)
    p.add_argument("--labels", action="store_true")


def _draw(a) -> int:
    from .draw import draw_grid, save_figure, use_headless_backend
    from .plan import read_jsonl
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
    p.add_argument("plans", nargs="+", help="one or more plans .jsonl (generated or ground truth)")
    p.add_argument("--json", default=None, help="write the metrics as JSON here")


def _evaluate(a) -> int:
    import json
    from pathlib import Path

    from .metrics import evaluate, format_table, load_for_evaluation
    from .plan import atomic_write_text
    tables = {}
    for path in a.plans:
        problems: list[str] = []
        plans = load_for_evaluation(path, problems)
        for p in problems[:10]:
            print(f"warning: {p} (counted as unparsable)", file=sys.stderr)
        if len(problems) > 10:
            print(f"warning: {len(problems) - 10} more malformed lines", file=sys.stderr)
        tables[Path(path).stem if len(a.plans) > 1 else "plans"] = evaluate(plans)
    print(format_table(tables))
    if a.json:
        data = next(iter(tables.values())).as_dict() if len(tables) == 1 else {k: t.as_dict() for k, t in tables.items()}
        atomic_write_text(a.json, [json.dumps(data, indent=2) + "\n"])
    return 0


def _demo_args(p):
    p.add_argument("--out", default=None, help="figure path (default figures/demo.png)")
    p.add_argument("--n", type=int, default=4, help="plans generated from nothing per model")
    p.add_argument("--eval-limit", type=int, default=256, help="real test prompts evaluated when RPLAN is available")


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
    ap = argparse.ArgumentParser(prog="python -m ergoshort", description=__doc__)
    sub = ap.add_subparsers(dest="cmd", required=True, metavar="command")
    for name, (help_, add_args, _) in COMMANDS.items():
        add_args(sub.add_parser(name, help=help_, description=help_))
    return ap


def main(argv=None) -> int:
    a = build_parser().parse_args(argv)
    return COMMANDS[a.cmd][2](a)


def _parse_sets(items):
    out = {}
    for s in items or []:
        if "=" not in s:
            raise SystemExit(f"--set expects key=value, got {s!r}")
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
    from .train import make_config, train
    try:
        cfg = make_config(a.preset, _parse_sets(a.set), objective=a.objective, data=a.data, out=a.out)
    except (KeyError, ValueError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    run = train(cfg)
    print(f"run folder: {run}")
    return 0


register("train", "train a model (objective ce or ergo) on prepared data", _train_args, _train)


def _generate_args(p):
    p.add_argument("run", help="a shipped model name (ergo, ce), a run folder or a model folder")
    p.add_argument("--prompts", default=None, help="plans .jsonl whose boundary + door start each sequence "
                                                  "(omit for whole plans from nothing)")
    p.add_argument("--n", type=int, default=16, help="plans from nothing when there are no prompts")
    p.add_argument("--out", required=True, help="generated plans .jsonl")
    p.add_argument("--decoding", default="greedy", choices=["greedy", "sample", "constrained", "constrained-sample"],
                   help="greedy (the paper's protocol), sample, constrained (greedy under the validity masks) "
                        "or constrained-sample")
    p.add_argument("--samples", type=int, default=1,
                   help="best of N: draw N constrained samples per prompt and keep one (see --select)")
    p.add_argument("--select", default="coverage-then-ergonomic", choices=["coverage-then-ergonomic"],
                   help="best-of-N rule: the valid plan with the largest covered share, ties to the lower ergonomic cost")
    p.add_argument("--limit", type=int, default=None, help="only the first N prompts")
    p.add_argument("--batch-size", type=int, default=64)
    p.add_argument("--temperature", type=float, default=1.0)
    p.add_argument("--top-p", type=float, default=0.9)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--device", default="cuda" if _cuda() else "cpu")


def _cuda() -> bool:
    try:
        import torch
        return torch.cuda.is_available()
    except Exception:
        return False


def _generate(a) -> int:
    from .generate import generate, write_generated
    from .model import CheckpointError, load_model
    from .plan import read_jsonl
    try:
        model = load_model(a.run, device=a.device)
    except CheckpointError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    prompts = read_jsonl(a.prompts, limit=a.limit) if a.prompts else None
    if (a.decoding.startswith("constrained") or a.samples > 1) and prompts is None:
        print("error: constrained decoding and --samples need --prompts (boundary + door)", file=sys.stderr)
        return 2
    if a.samples < 1:
        print(f"error: --samples must be at least 1, got {a.samples}", file=sys.stderr)
        return 2
    stats: dict = {}
    recs = generate(model, prompts, n=a.n, decoding=a.decoding, batch_size=a.batch_size,
                    temperature=a.temperature, top_p=a.top_p, seed=a.seed, samples=a.samples, select=a.select,
                    stats=stats)
    write_generated(a.out, recs)
    ok = sum("error" not in r for r in recs)
    rolled = stats.get("rolled_back")
    extra = f", {sum(rolled) / len(rolled):.2f} rooms rolled back per drawn plan" if rolled else ""
    print(f"wrote {a.out}: {len(recs)} plans, {ok} parsed ({100 * ok / max(len(recs), 1):.1f}%){extra}")
    return 0


register("generate", "generate plans from a trained model (greedy, sample, constrained or best of N)",
         _generate_args, _generate)


def _room_sizes_args(p):
    p.add_argument("--data", default="data/rplan", help="prepared folder with train.jsonl")
    p.add_argument("--limit", type=int, default=2000, help="training plans sampled (seeded)")
    p.add_argument("--percentile", type=float, default=1.0)
    p.add_argument("--out", default=None, help="default: the shipped ergoshort/pretrained/room_sizes.json")


def _room_sizes(a) -> int:
    """The decoder's per-type minimum room area and width, learned from the training split."""
    import json
    import random
    from pathlib import Path

    from . import paths
    from .constraints import learn_room_sizes
    from .plan import atomic_write_text, read_jsonl
    train = Path(a.data) / "train.jsonl"
    if not train.exists():
        print(f"error: {train} not found (run make data first)", file=sys.stderr)
        return 2
    plans = read_jsonl(train)
    random.Random(0).shuffle(plans)
    sizes = learn_room_sizes(plans[: a.limit], a.percentile)
    out = Path(a.out) if a.out else paths.PRETRAINED / "room_sizes.json"
    atomic_write_text(out, [json.dumps(sizes.to_dict(), indent=2) + "\n"])
    print(f"wrote {out}")
    return 0


register("room-sizes", "learn the decoder's minimum room sizes from a training split", _room_sizes_args, _room_sizes)


def _export_args(p):
    p.add_argument("run", help="a run folder")
    p.add_argument("name", help="shipped model name, e.g. ergo or ce (written to ergoshort/pretrained/NAME)")


def _export(a) -> int:
    """Half-precision weights + config + the run's metrics log, loadable by name."""
    import json
    import shutil
    from pathlib import Path

    from . import paths
    from .model import load_model, save_model
    run = Path(a.run)
    model = load_model(run)
    extra = json.loads((run / "model" / "ergoshort.json").read_text()) if (run / "model" / "ergoshort.json").exists() else {}
    dest = paths.PRETRAINED / a.name
    if dest.exists():
        shutil.rmtree(dest)
    save_model(model, dest, extra=extra, half=True)
    if (run / "metrics.jsonl").exists():
        shutil.copy(run / "metrics.jsonl", dest / "metrics.jsonl")
    (dest / "generation_config.json").unlink(missing_ok=True)
    size = sum(f.stat().st_size for f in dest.iterdir()) / 1e6
    print(f"exported {run} -> {dest} ({size:.1f} MB)")
    return 0


register("export", "ship a run's weights in half precision as a named model", _export_args, _export)


def _export_plan_args(p):
    p.add_argument("plans", help="plans .jsonl (generated or ground truth)")
    p.add_argument("--format", required=True, choices=["svg", "geojson", "dxf", "ifc", "all"],
                   help="svg, geojson, dxf (ezdxf), ifc (ifcopenshell, IFC4) or all four (in subfolders)")
    p.add_argument("--out", required=True, help="folder for one file per plan, named by plan id")
    p.add_argument("--scale-m", default="18/256", help="metres per grid unit (RPLAN: 256 units = 18 m)")
    p.add_argument("--force", action="store_true", help="replace files that already exist")


def _export_plan(a) -> int:
    """Plans to SVG / GeoJSON / DXF / IFC in metres, y up (docs/export.md)."""
    from pathlib import Path

    from .export import FORMATS, ExportError, export_plans, parse_scale, read_plans_for_export, refuse_existing, targets
    try:
        scale = parse_scale(a.scale_m)
        plans, skipped = read_plans_for_export(a.plans)
        outs = {fmt: Path(a.out) / fmt if a.format == "all" else Path(a.out)
                for fmt in (FORMATS if a.format == "all" else (a.format,))}
        for fmt, out in outs.items():   # refuse before writing anything
            refuse_existing(targets(plans, out, fmt), a.force)
        if skipped:
            shown = ", ".join(skipped[:10]) + (" ..." if len(skipped) > 10 else "")
            print(f"skipped {len(skipped)} unparsable plans: {shown}", file=sys.stderr)
        for fmt, out in outs.items():
            written = export_plans(plans, out, fmt, scale, force=a.force)
            print(f"wrote {len(written)} {fmt} files to {out}")
    except (ExportError, ValueError, OSError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    return 0


register("export-plan", "write plans as SVG, GeoJSON, DXF or IFC files in metres", _export_plan_args, _export_plan)
