"""Seconds for the whole realism evaluation of one generated file against its prompts' real plans
(the command's own path, start-up included), printed as JSON.

    python benchmarks/realism_speed.py GENERATED.jsonl --prompts data/rplan/test.jsonl
"""
import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
ap.add_argument("plans")
ap.add_argument("--prompts", required=True)
ap.add_argument("--ged-timeout", default=None)
a = ap.parse_args()
with tempfile.TemporaryDirectory() as tmp:
    out = Path(tmp) / "m.json"
    cmd = [sys.executable, "-m", "ergoshort", "evaluate", a.plans, "--realism", "--prompts", a.prompts,
           "--json", str(out)] + (["--ged-timeout", a.ged_timeout] if a.ged_timeout else [])
    t = time.perf_counter()
    r = subprocess.run(cmd, capture_output=True, text=True)
    seconds = time.perf_counter() - t
    if r.returncode:
        sys.exit(f"error: {r.stderr.strip().splitlines()[-1]}")
    m = json.loads(out.read_text())
print(json.dumps({"plans": m["plans"], "realism_plans": m["realism_plans"], "seconds": round(seconds, 1),
                  "ged_mean": m["ged_mean"], "ged_timeouts": m["ged_timeouts"], "ged_timeout_s": m["ged_timeout_s"]}))
