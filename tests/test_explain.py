"""Per-plan explanations on hand-made plans whose distances are known."""
import json
import math
import subprocess
import sys

import pytest

from ergoshort.apps.explain import explain
from ergoshort.core.plan import METRES_PER_UNIT, FloorPlan, FrontDoor, Room, RoomType as T, write_jsonl
from synthetic import rect

M = METRES_PER_UNIT


def plan(rooms, door=((0, 40), (0, 60))):
    return FloorPlan(rect(0, 0, 200, 200), FrontDoor(*door), tuple(Room(t, p) for t, p in rooms), "hand")


def test_distances_and_closest_points_per_rule():
    p = plan([(T.LIVING, rect(0, 0, 80, 80)), (T.BATHROOM, rect(100, 0, 140, 40)),     # 20 units right of the living
              (T.ENTRANCE, rect(30, 100, 60, 130)),                                    # (30, 100) to the door's end (0, 60): 50
              (T.KITCHEN, rect(60, 150, 100, 200)), (T.KITCHEN, rect(160, 160, 200, 200)),
              (T.DINING, rect(0, 150, 50, 200)),                                       # touches neither kitchen: 10 to the first
              (T.BALCONY, rect(150, 0, 200, 40))])                                     # 10 from the bathroom, 70 from the living
    e = explain(p)
    got = {(q.term, q.room): q for q in e.pairs}
    assert math.isclose(got[("bathroom", 0)].distance_m, 20 * M)
    assert got[("bathroom", 0)].points == ((80.0, 0.0), (100.0, 0.0))
    assert math.isclose(got[("entrance", 2)].distance_m, 50 * M) and got[("entrance", 2)].target == -1
    assert got[("entrance", 2)].points == ((30.0, 100.0), (0.0, 60.0))
    assert got[("kitchen", 5)].target == 3 and math.isclose(got[("kitchen", 5)].distance_m, 10 * M)
    assert got[("kitchen", 2)].target == 3                        # the entrance: nearest kitchen too
    assert got[("balcony", 6)].target == 0 and math.isclose(got[("balcony", 6)].distance_m, 70 * M)
    assert math.isnan(explain(plan([(T.LIVING, rect(0, 0, 80, 80))])).total_m)
    # the cost is the mean of the rooms' costs, as in ergoshort.knowledge.ergonomics
    from ergoshort.knowledge.ergonomics import ergonomic_cost
    assert math.isclose(e.total_m, ergonomic_cost(p).total)
    assert "bathroom: room 0 (living room) -> room 1 (bathroom): 1.41 m" in "\n".join(e.lines())


def test_json_has_no_nan_and_the_cli_draws_every_plan(tmp_path):
    p = plan([(T.LIVING, rect(0, 0, 80, 80)), (T.BATHROOM, rect(100, 0, 140, 40))])
    d = explain(p).to_dict()
    assert d["terms"]["entrance"] is None and json.loads(json.dumps(d, allow_nan=False))["total_m"] == d["total_m"]
    src = write_jsonl(tmp_path / "p.jsonl", [p, p.replace(id="second"), {"id": "bad", "error": "missing_eos"}])
    cmd = [sys.executable, "-m", "ergoshort", "explain", str(src), "--out", str(tmp_path / "x")]
    r = subprocess.run(cmd, capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert sorted(f.name for f in (tmp_path / "x").iterdir()) == ["explanations.json", "hand.png", "second.png"]
    table = json.loads((tmp_path / "x" / "explanations.json").read_text())
    assert [t["plan_id"] for t in table] == ["hand", "second"] and table[0]["pairs"][0]["term"] == "bathroom"
    r = subprocess.run(cmd, capture_output=True, text=True)
    assert r.returncode == 2 and "--force" in r.stderr and "Traceback" not in r.stderr


@pytest.mark.rplan
def test_real_plans_explanations_match_the_cost(real_plans):
    from ergoshort.knowledge.ergonomics import ergonomic_costs
    for p, c in zip(real_plans[:100], ergonomic_costs(real_plans[:100])):
        e = explain(p)
        assert (math.isnan(e.total_m) and math.isnan(c.total)) or math.isclose(e.total_m, c.total)
        assert len(e.pairs) == len(c.assignments)
