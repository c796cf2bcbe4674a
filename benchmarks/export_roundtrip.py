"""Export plans to all four formats, reopen every file with its own library and compare each room's
type and area with the plan's: python benchmarks/export_roundtrip.py PLANS.jsonl [N]
Prints JSON: files written and reopened, rooms checked, the largest relative area error, seconds
per format. Default: the first 200 plans of data/rplan/test.jsonl."""
import json
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests"))
from test_export import READERS, expected  # noqa: E402  (the tests' independent readers)

from ergoshort.io.export import FORMATS, export_plans, read_plans_for_export  # noqa: E402

path = sys.argv[1] if len(sys.argv) > 1 else "data/rplan/test.jsonl"
n = int(sys.argv[2]) if len(sys.argv) > 2 else 200
plans, skipped = read_plans_for_export(path)
plans = plans[:n]
report = {"plans": len(plans), "skipped": len(skipped), "files": 0, "reopened": 0, "rooms": 0,
          "type_mismatches": 0, "max_rel_area_error": 0.0, "seconds": {}}
with tempfile.TemporaryDirectory() as tmp:
    for fmt in FORMATS:
        t = time.perf_counter()
        files = export_plans(plans, Path(tmp) / fmt, fmt)
        report["seconds"][fmt] = round(time.perf_counter() - t, 2)
        report["files"] += len(files)
        for plan, f in zip(plans, files):
            got, want = READERS[fmt](f), expected(plan)
            report["reopened"] += 1
            report["rooms"] += len(want)
            report["type_mismatches"] += sum(g[0] != w[0] for g, w in zip(got, want)) + abs(len(got) - len(want))
            for g, w in zip(got, want):
                for v in g[1:]:
                    report["max_rel_area_error"] = max(report["max_rel_area_error"], abs(v - w[1]) / w[1])
print(json.dumps(report))
