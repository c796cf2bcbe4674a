"""Where a person waits: the studio's Generate (one boundary, one plan) and `design` with its
defaults on one 12 x 9 m outline, printed as JSON.

    python benchmarks/latency.py [--data data/rplan] [--n 8] [--rounds 3]

- `studio_s`: `Studio.generate` on each of the first `n` test boundaries (RPLAN where present,
  else the demo's outlines), constrained and best of 8 as the studio's menu offers them, model
  loaded once (the studio keeps it); the median and the slowest.
- `design_in_process_s`: `design` on the 12 x 9 m outline (a GeoJSON with its door) with the
  command's defaults (3 plans, best of 8), fitting, decoding and writing every format, the model
  already loaded: process start excluded.
- `design_wall_s`: the same as a user types it, `python -m ergoshort design ...` in a fresh
  process: start, imports and model load included; the median of `rounds`.
"""
from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(HERE))


def outline_file(folder: Path) -> Path:
    """A 12 x 9 m flat with its front door, as a GeoJSON in metres."""
    ring = [[0, 0], [12, 0], [12, 9], [0, 9], [0, 0]]
    door = [[0, 1.0], [0, 2.0]]
    data = {"type": "FeatureCollection", "features": [
        {"type": "Feature", "properties": {"name": "boundary"}, "geometry": {"type": "Polygon", "coordinates": [ring]}},
        {"type": "Feature", "properties": {"name": "door"}, "geometry": {"type": "LineString", "coordinates": door}}]}
    path = folder / "flat_12x9.geojson"
    path.write_text(json.dumps(data))
    return path


def studio_times(prompts, decodings) -> dict:
    from ergoshort.apps.studio import Studio
    out = {}
    studio = Studio(prompts[0])
    studio.generate("ergo", "constrained")                 # the model loads once, as in the studio
    for name, (decoding, samples) in decodings.items():
        times = []
        for p in prompts:
            studio = Studio(p, _models=studio._models)
            t = time.perf_counter()
            studio.generate("ergo", decoding, samples)
            times.append(time.perf_counter() - t)
        out[name] = {"median": round(statistics.median(times), 2), "max": round(max(times), 2)}
    return out


def design_in_process(path: Path, folder: Path) -> float:
    from ergoshort.apps.design import design, fit_file, write
    from ergoshort.training.model import load_model
    model = load_model("ergo")
    t = time.perf_counter()
    fitted = fit_file(path, None, None, None, 0.05)
    records = design(model, fitted, 3, 8, 0, progress=False)
    write(fitted, records, folder / "in_process", force=True)
    return time.perf_counter() - t


def design_wall(path: Path, folder: Path, rounds: int) -> list[float]:
    times = []
    for k in range(rounds):
        t = time.perf_counter()
        run = subprocess.run([sys.executable, "-m", "ergoshort", "design", str(path), "--out", str(folder / f"cli{k}")],
                             cwd=HERE, capture_output=True, text=True)
        times.append(time.perf_counter() - t)
        if run.returncode:
            sys.exit(f"error: design: {run.stderr.strip().splitlines()[-1]}")
    return times


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--data", default="data/rplan")
    ap.add_argument("--n", type=int, default=8, help="test boundaries the studio is timed on")
    ap.add_argument("--rounds", type=int, default=3, help="fresh `design` processes timed")
    a = ap.parse_args()
    from ergoshort.apps.outlines import demo_prompts
    from ergoshort.core.plan import read_jsonl
    test = Path(a.data) / "test.jsonl"
    prompts = read_jsonl(test, limit=a.n) if test.exists() else demo_prompts()[:a.n]
    prompts = [p.replace(rooms=()) for p in prompts]
    res = {"boundaries": len(prompts), "source": str(test) if test.exists() else "demo outlines"}
    res["studio_s"] = studio_times(prompts, {"constrained": ("constrained", 1), "best_of_8": ("constrained", 8)})
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        path = outline_file(folder)
        res["design_in_process_s"] = round(design_in_process(path, folder), 2)
        wall = design_wall(path, folder, a.rounds)
        res["design_wall_s"] = {"median": round(statistics.median(wall), 2), "runs": [round(w, 2) for w in wall]}
    res["targets"] = {"studio_constrained_s": 2.0, "design_wall_s": 4.0}
    print(json.dumps(res))


if __name__ == "__main__":
    main()
