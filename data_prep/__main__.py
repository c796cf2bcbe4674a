"""python -m data_prep rplan --source PATH --out DIR [--limit N] [--workers K] [--seed S]"""
from __future__ import annotations

import json
import os
import sys

from ergoshort.apps.guard import (Parser, UsageError, check_output, non_negative_int, positive_int,
                                  run_command, same_path)


def main(argv=None) -> int:
    ap = Parser(prog="python -m data_prep", description="RPLAN sources to vector plans")
    sub = ap.add_subparsers(dest="cmd", required=True, parser_class=Parser)
    r = sub.add_parser("rplan", help="convert an RPLAN source into train/valid/test JSON Lines")
    r.add_argument("--source", default=os.environ.get("ERGOSHORT_RPLAN"),
                   help="Tell2Design colour zip/folder, raw RPLAN PNG folder or Graph2Plan data.mat "
                        "(default: $ERGOSHORT_RPLAN)")
    r.add_argument("--out", required=True, help="output folder")
    r.add_argument("--limit", type=positive_int, default=None, help="only the first N plans")
    r.add_argument("--workers", type=positive_int, default=os.cpu_count() or 1)
    r.add_argument("--seed", type=non_negative_int, default=0, help="split seed")
    r.add_argument("--force", action="store_true", help="replace the splits of an existing output folder")
    r.add_argument("--drop-imperfect", action="store_true",
                   help="also drop plans without a kitchen (kept and flagged by default, as the paper keeps them)")
    c = sub.add_parser("check", help="geometric quality of a prepared folder (validity, exact tiling)")
    c.add_argument("dir", help="folder with train/valid/test.jsonl")
    a = ap.parse_args(argv)
    if a.cmd == "check":
        return run_command(_check, a.dir)
    if not a.source:
        ap.error("no source: pass --source or set ERGOSHORT_RPLAN (RPLAN is not shipped; see README)")
    return run_command(_rplan, a)


def _rplan(a) -> int:
    from pathlib import Path

    from .pipeline import OUTPUTS, prepare
    out = Path(a.out)
    if out.exists() and not out.is_dir():
        raise UsageError(f"{out}: exists and is not a folder")
    if any(same_path(a.source, out / name) for name in OUTPUTS) or same_path(a.source, out):
        raise UsageError(f"{out}: the output would overwrite the source {a.source}")
    check_output(out, a.force, what="output folder", folder=True)
    others = sorted(p.name for p in out.iterdir() if p.name not in OUTPUTS) if out.is_dir() else []
    m = prepare(a.source, out, a.limit, a.workers, a.seed, drop_imperfect=a.drop_imperfect)
    if others:
        print(f"note: {out} also holds files this command did not write, left as they are: "
              f"{', '.join(others[:5])}{' ...' if len(others) > 5 else ''}", file=sys.stderr)
    print(json.dumps({k: m[k] for k in ("total", "kept", "dropped", "imperfect_kept", "duplicates", "splits", "seconds")}, indent=2))
    return 0


def _check(folder: str) -> int:
    from pathlib import Path

    from ergoshort.evaluation.metrics import plan_geometry
    from ergoshort.core.plan import read_jsonl
    if not Path(folder).is_dir():
        raise UsageError(f"{folder}: not a folder (expected a prepared folder with train/valid/test.jsonl)")
    out = {}
    for split in ("train", "valid", "test"):
        f = Path(folder) / f"{split}.jsonl"
        if not f.is_file():
            raise UsageError(f"{f}: not found (not a prepared folder?)")
        plans = read_jsonl(f)
        geo = plan_geometry(plans)
        n = max(len(plans), 1)    # an empty split reports 0 %, not a division by zero
        out[split] = {"plans": len(plans), "valid_pct": 100 * sum(g.valid for g in geo) / n,
                      "exact_tiling_pct": 100 * sum(g.valid and g.fully_covered and g.no_overlap for g in geo) / n,
                      "imperfect_no_kitchen": sum(p.extra.get("imperfect") == "no_kitchen" for p in plans)}
    from .pipeline import mixed_files
    mixed = mixed_files(Path(folder))
    if mixed:
        raise UsageError(f"{folder}: {', '.join(mixed)} not the file(s) its manifest.json was written with "
                         "(splits of two runs mixed?); prepare it again with --force")
    print(json.dumps(out, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
