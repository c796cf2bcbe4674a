"""How long a prompt takes under a room programme, and how often its first draw meets it:
python benchmarks/programme_time.py [--model ce] [--split valid] [--n 40] [--programme TEXT]

Without --programme, each prompt is decoded under its own real plan's programme (its count of
each room type, which the real flat meets), once with no redraws and once with the default 8;
with --programme, under that one. Prints one JSON line per prompt (seconds, error or null) and a
summary line: prompts met by the first draw and with redraws, and the missing rooms of each short
first draw (read from its record), the figure behind generate.REDRAW_MISSING."""
import argparse
import json
import re
import time
from collections import Counter

from ergoshort.generation.generate import generate
from ergoshort.training.model import load_model
from ergoshort.core.paths import read_split

ap = argparse.ArgumentParser()
ap.add_argument("--model", default="ce")
ap.add_argument("--split", default="valid")
ap.add_argument("--n", type=int, default=40)
ap.add_argument("--programme", default=None)
a = ap.parse_args()
model = load_model(a.model)
rows = []
for plan in read_split(a.split, limit=a.n):
    counts = Counter(r.type.name.lower() for r in plan.rooms)
    text = a.programme or ",".join(f"{k}={v}" for k, v in counts.items())
    row = {"id": plan.id, "programme": text}
    for draws in (0, 8):
        t = time.perf_counter()
        rec = generate(model, [plan.replace(rooms=())], decoding="constrained", programme=text,
                       programme_draws=draws, progress=False)[0]
        row[f"seconds_{draws}"] = round(time.perf_counter() - t, 2)
        row[f"error_{draws}"] = rec.error
        if draws == 0 and rec.error and rec.error.startswith("programme_unmet"):
            # "bathroom 1 of 2, balcony 0 of 1": the rooms the first draw lacked (or had too many of)
            found = re.findall(r"(\w+) (\d+) of (?:at least |at most )?(\d+)", rec.error)
            row["missing_first"] = sum(abs(int(want) - int(got)) for _, got, want in found)
    rows.append(row)
    print(json.dumps(row), flush=True)
print(json.dumps({"prompts": len(rows), "met_first": sum(not r["error_0"] for r in rows),
                  "met_with_redraws": sum(not r["error_8"] for r in rows),
                  "seconds_first": round(sum(r["seconds_0"] for r in rows), 1),
                  "seconds_with_redraws": round(sum(r["seconds_8"] for r in rows), 1)}))
