"""Which required rooms the plans of a generated file lack, and how full those plans are:
python benchmarks/missing_rooms.py G.jsonl [G2.jsonl ...]   (files of `generate`, or build/generated)
Prints one JSON line per file: valid plans; those lacking a required room, by the groups they lack
(kitchen, bathroom, sleeping room); the median covered share of those plans and the share that
cover at least 99%; the mean position of the kitchen among the rooms (0 first, 1 last) in the
plans that have one; the three commonest room orders."""
import collections
import json
import statistics
import sys

from ergoshort.evaluation.metrics import REQUIRED, plan_geometry
from ergoshort.core.plan import RoomType, read_generated

GROUPS = ("kitchen", "bathroom", "sleeping")
for path in sys.argv[1:]:
    plans = [r.plan for r in read_generated(path) if r.plan is not None]
    valid = [(p, g) for p, g in zip(plans, plan_geometry(plans)) if g.valid]
    lacking, covered, where, orders = collections.Counter(), [], [], collections.Counter()
    for p, g in valid:
        types = [r.type for r in p.rooms]
        orders[" ".join(t.name.lower() for t in types)] += 1
        if RoomType.KITCHEN in types and len(types) > 1:
            where.append(types.index(RoomType.KITCHEN) / (len(types) - 1))
        miss = [name for name, group in zip(GROUPS, REQUIRED) if not set(types) & set(group)]
        if miss:
            lacking["+".join(miss)] += 1
            covered.append(g.coverage)
    print(json.dumps({"file": path, "valid": len(valid), "lacking": sum(lacking.values()), "lacking_by_group": dict(lacking),
                      "lacking_median_covered": round(statistics.median(covered), 4) if covered else None,
                      "lacking_covering_99_pct": round(100 * sum(c >= 0.99 for c in covered) / len(covered), 1) if covered else None,
                      "kitchen_position": round(statistics.mean(where), 3) if where else None,
                      "commonest_orders": orders.most_common(3)}))
