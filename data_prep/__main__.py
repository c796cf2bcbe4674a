"""python -m data_prep rplan --source PATH --out DIR [--limit N] [--workers K] [--seed S]"""
from __future__ import annotations

import argparse
import json
import os
import sys


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m data_prep", description="RPLAN sources to vector plans")
    sub = ap.add_subparsers(dest="cmd", required=True)
    r = sub.add_parser("rplan", help="convert an RPLAN source into train/valid/test JSON Lines")
    r.add_argument("--source", default=os.environ.get("ERGOSHORT_RPLAN"),
                   help="Tell2Design colour zip/folder, raw RPLAN PNG folder or Graph2Plan data.mat "
                        "(default: $ERGOSHORT_RPLAN)")
    r.add_argument("--out", required=True, help="output folder")
    r.add_argument("--limit", type=int, default=None, help="only the first N plans")
    r.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    r.add_argument("--seed", type=int, default=0, help="split seed")
    r.add_argument("--drop-imperfect", action="store_true",
                   help="also drop plans without a kitchen (kept and flagged by default, as the paper keeps them)")
    c = sub.add_parser("check", help="geometric quality of a prepared folder (validity, exact tiling)")
    c.add_argument("dir", help="folder with train/valid/test.jsonl")
    a = ap.parse_args(argv)
    if a.cmd == "check":
        return _check(a.dir)
    if not a.source:
        ap.error("no source: pass --source or set ERGOSHORT_RPLAN (RPLAN is not shipped; see README)")
    from .pipeline import prepare
    from .readers import SourceError
    try:
        m = prepare(a.source, a.out, a.limit, a.workers, a.seed, drop_imperfect=a.drop_imperfect)
    except SourceError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    print(json.dumps({k: m[k] for k in ("total", "kept", "dropped", "imperfect_kept", "duplicates", "splits", "seconds")}, indent=2))
    return 0


def _check(folder: str) -> int:
    from pathlib import Path

    from ergoshort.metrics import plan_geometry
    from ergoshort.plan import read_jsonl
    out = {}
    for split in ("train", "valid", "test"):
        plans = read_jsonl(Path(folder) / f"{split}.jsonl")
        geo = plan_geometry(plans)
        n = len(plans)
        out[split] = {"plans": n, "valid_pct": 100 * sum(g.valid for g in geo) / n,
                      "exact_tiling_pct": 100 * sum(g.valid and g.fully_covered and g.no_overlap for g in geo) / n,
                      "imperfect_no_kitchen": sum(p.extra.get("imperfect") == "no_kitchen" for p in plans)}
    print(json.dumps(out, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
