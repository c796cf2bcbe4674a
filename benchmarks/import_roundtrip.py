"""Export real plans to all four formats and read each file back as an outline
(`importer.read_outline` + `fitting.fit`): how many come back as their own prompt exactly
(boundary and door), and how long reading and fitting take. Then the same plans' outlines drawn
in another frame (rotated by 30 degrees, a kilometre away, in millimetres, written by
`export.Frame`): how many fit back to the same grid outline and door (moved whole: a drawing is
centred on the grid), how many are refused and why, and the largest snapping move.

    python benchmarks/import_roundtrip.py [PLANS.jsonl] [N]

Prints JSON. Default: the first 500 plans of data/rplan/test.jsonl."""
import json
import math
import sys
import tempfile
import time
from pathlib import Path

from ergoshort.io.export import FORMATS, Frame, export_plans, read_plans_for_export
from ergoshort.io.fitting import OutlineError, fit
from ergoshort.io.importer import read_outline
from ergoshort.core.plan import GRID, METRES_PER_UNIT

path = sys.argv[1] if len(sys.argv) > 1 else "data/rplan/test.jsonl"
n = int(sys.argv[2]) if len(sys.argv) > 2 else 500
plans, _ = read_plans_for_export(path)
plans = [p.replace(rooms=()) for p in plans[:n]]


def rotated_frame(deg=30.0, offset=(1e6, 2e6), k=0.001):
    """Grid -> millimetres: the project's frame turned by `deg` and moved by `offset` (mm)."""
    s, c, sn = METRES_PER_UNIT / k, math.cos(math.radians(deg)), math.sin(math.radians(deg))
    # y up first (x s, (256 - y) s), then the rotation, then the offset
    return Frame(METRES_PER_UNIT, (c * s, sn * s, offset[0] - sn * GRID * s, sn * s, -c * s, offset[1] + c * GRID * s),
                 "mm", k)


report = {"plans": len(plans), "own_frame": {}, "rotated_mm_frame": {}}
with tempfile.TemporaryDirectory() as tmp:
    for name, frame in (("own_frame", None), ("rotated_mm_frame", rotated_frame())):
        for fmt in FORMATS:
            files = export_plans(plans, Path(tmp) / name / fmt, fmt, frame=frame)
            t = time.perf_counter()
            exact = same_shape = refused = 0
            reasons: dict = {}
            worst = 0.0
            for plan, f in zip(plans, files):
                try:
                    fitted = fit(read_outline(f))
                except OutlineError as e:
                    refused += 1
                    why = str(e).rsplit(": ", 1)[-1] if "door is" not in str(e) else "door under 0.6 m"
                    reasons[why] = reasons.get(why, 0) + 1
                    continue
                exact += fitted.prompt.boundary == plan.boundary and fitted.prompt.door == plan.door
                b = fitted.prompt.boundary        # a centred outline is the same one moved whole
                dx, dy = b[0][0] - plan.boundary[0][0], b[0][1] - plan.boundary[0][1]
                same_shape += (b == tuple((x + dx, y + dy) for x, y in plan.boundary)
                               and fitted.prompt.door.points == tuple((x + dx, y + dy) for x, y in plan.door.points))
                worst = max(worst, fitted.max_move_cm)
            report[name][fmt] = {"exact": exact, "same_outline_moved": same_shape, "refused": refused,
                                 "refused_why": reasons,
                                 "max_move_cm": round(worst, 3),
                                 "ms_per_file": round(1000 * (time.perf_counter() - t) / len(plans), 2)}
print(json.dumps(report))
