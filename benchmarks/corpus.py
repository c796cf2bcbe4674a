"""How `design` does on the corpus of real drawings (tests/corpus/drawings.json): each entry
read, fitted and planned as `design` does it with one constrained greedy plan, and timed.

    python benchmarks/corpus.py [--model ergo]

Prints JSON: one row per entry (planned or refused, the reason, the outline's largest move,
the plan's coverage, seconds to read and to refuse), and the share of apartment-sized outlines
planned. The drawings are read from $ERGOSHORT_DRAWINGS or ../shared/drawings
(`python tests/corpus/fetch.py` fetches them).
"""
from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

MANIFEST = Path(__file__).resolve().parents[1] / "tests" / "corpus" / "drawings.json"


def run_entry(entry: dict, folder: Path, model) -> dict:
    """One entry as design runs it: read and fit (before the model), then one constrained plan."""
    from ergoshort.apps.design import Proposals, choose_door, fit_file
    from ergoshort.core.errors import UserError
    from ergoshort.evaluation.metrics import plan_geometry
    from ergoshort.generation.generate import generate
    row = {"file": entry["file"], "layer": entry["layer"], "pick": entry["pick"], "expect": entry["expect"]}
    t = time.perf_counter()
    try:
        fitted = fit_file(folder / entry["file"], entry["layer"], pick=entry["pick"], propose=True)
    except UserError as e:
        return {**row, "result": "refused", "reason": str(e).split(": ", 1)[-1], "read_s": time.perf_counter() - t}
    row["read_s"] = time.perf_counter() - t
    if isinstance(fitted, Proposals):
        fitted, note = choose_door(model, fitted)
        row["door"] = note.split(": ", 1)[-1]
    rec = generate(model, [fitted.prompt], decoding="constrained", progress=False)[0]
    g = plan_geometry([rec.plan])[0] if rec.plan is not None else None
    return {**row, "result": "planned", "max_move_cm": round(fitted.max_move_cm, 2),
            "coverage": None if g is None else round(g.coverage, 4), "valid": bool(g and g.valid and g.no_overlap),
            "total_s": round(time.perf_counter() - t, 2)}


def refusal_wall_s(path: Path) -> float:
    """A refusal as a user meets it: a whole `design` process, start to exit."""
    import subprocess
    import sys
    t = time.perf_counter()
    subprocess.run([sys.executable, "-m", "ergoshort", "design", str(path), "--out", "/tmp/ergoshort-corpus-refusal"],
                   capture_output=True, check=False)
    return round(time.perf_counter() - t, 2)


def big_dxf_read_s() -> dict:
    """A 10 MB DXF of wall lines read and its candidates listed, in seconds."""
    import tempfile

    import ezdxf

    from ergoshort.io.importer import list_candidates
    doc = ezdxf.new("R2010")
    msp = doc.modelspace()
    for i in range(80_000):
        x, y = (i % 300) * 0.05, (i // 300) * 0.05
        msp.add_line((x, y), (x + 0.04, y), dxfattribs={"layer": f"L{i % 7}"})
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "big.dxf"
        doc.saveas(path)
        t = time.perf_counter()
        list_candidates(path)
        return {"mb": round(path.stat().st_size / 1e6, 1), "list_s": round(time.perf_counter() - t, 2)}


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--model", default="ergo")
    a = p.parse_args()
    from ergoshort import load_pretrained
    from ergoshort.core.paths import drawings_folder
    folder = drawings_folder()
    entries = [e for e in json.loads(MANIFEST.read_text(encoding="utf-8"))["drawings"] if (folder / e["file"]).is_file()]
    model = load_pretrained(a.model)
    rows = [run_entry(e, folder, model) for e in entries]
    apartments = [r for r, e in zip(rows, entries) if e["apartment_sized"]]
    planned = [r for r in apartments if r["result"] == "planned" and (r.get("coverage") or 0) >= 0.95
               and r["max_move_cm"] <= 10]
    print(json.dumps({"folder": str(folder), "entries": len(rows), "files": len({r["file"] for r in rows}),
                      "apartment_sized": len(apartments), "planned_with_95pct_cover": len(planned),
                      "planned_share": round(len(planned) / max(len(apartments), 1), 3),
                      "slowest_refusal_s": round(max((r["read_s"] for r in rows if r["result"] == "refused"), default=0), 2),
                      "slowest_read_s": round(max((r["read_s"] for r in rows), default=0), 2),
                      "refusal_wall_s": {e["file"]: refusal_wall_s(folder / e["file"]) for e in entries
                                         if e["expect"] == "refused" and e["layer"] is None and e["pick"] is None},
                      "big_dxf": big_dxf_read_s(),
                      "rows": rows}, indent=1))


if __name__ == "__main__":
    main()
