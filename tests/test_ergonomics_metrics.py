import json
import math
import random
import subprocess
import sys

import pytest

from ergoshort.knowledge.ergonomics import ergonomic_cost, ergonomic_costs
from ergoshort.evaluation.metrics import evaluate, load_for_evaluation, plan_geometry
from ergoshort.core.plan import METRES_PER_UNIT as S, Room, RoomType as T, write_jsonl
from synthetic import guillotine_plan, l_shaped_plan, rect, rect_plan as plan


def test_bathroom_about_1_5_m_from_the_nearest_bedroom():
    p = plan((T.MASTER, (0, 0, 40, 40)), (T.BATHROOM, (61, 0, 80, 40)))
    c = ergonomic_cost(p)
    assert c.terms["bathroom"] == pytest.approx(21 * S) and c.total == pytest.approx(21 * S)
    assert 21 * S == pytest.approx(1.48, abs=0.01)
    assert math.isnan(c.terms["kitchen"]) and math.isnan(c.terms["entrance"])


def test_each_user_goes_to_its_nearest_bathroom():
    p = plan((T.MASTER, (0, 0, 40, 40)), (T.BATHROOM, (50, 0, 60, 40)),
             (T.SECOND, (0, 200, 40, 240)), (T.BATHROOM, (40, 200, 60, 240)), (T.LIVING, (0, 100, 40, 130)))
    c = ergonomic_cost(p)
    # bathroom 1: master (10) and living (dist to (50..60,0..40) from (0..40,100..130) = hypot(10, 60))
    b1 = (10 + math.hypot(10, 60)) / 2
    assert dict((i, v) for i, t, v in c.rooms) == pytest.approx({1: b1 * S, 3: 0.0})
    assert c.total == pytest.approx(b1 * S / 2)


def test_kitchen_shared_by_entrance_and_dining_and_an_unused_kitchen():
    p = plan((T.ENTRANCE, (0, 0, 10, 10)), (T.KITCHEN, (20, 0, 30, 10)), (T.DINING, (20, 30, 30, 40)),
             (T.KITCHEN, (200, 200, 210, 210)))
    c = ergonomic_cost(p)
    assert c.terms["entrance"] == 0.0
    assert c.terms["kitchen"] == pytest.approx(15 * S)        # (10 + 20) / 2; the far kitchen has no cost
    assert [t for _, t, _ in c.rooms].count("kitchen") == 1
    assert c.total == pytest.approx(7.5 * S)


def test_entrance_distance_to_the_door_segment():
    p = plan((T.ENTRANCE, (30, 0, 40, 10)))
    assert ergonomic_cost(p).total == pytest.approx(30 * S)


def test_balcony_touching_a_living_room_costs_zero_and_a_lonely_balcony_has_no_cost():
    touching = plan((T.LIVING, (0, 0, 40, 40)), (T.BALCONY, (40, 0, 60, 40)))
    assert ergonomic_cost(touching).total == 0.0
    lonely = plan((T.BATHROOM, (0, 0, 40, 40)), (T.BALCONY, (40, 0, 60, 40)))
    assert math.isnan(ergonomic_cost(lonely).total)


def test_plan_with_no_applicable_rooms_is_nan_not_zero():
    c = ergonomic_cost(plan((T.LIVING, (0, 0, 40, 40)), (T.MASTER, (40, 0, 80, 40))))
    assert math.isnan(c.total) and not c.defined


def test_batched_costs_equal_one_by_one():
    ps = [guillotine_plan(random.Random(i), 8) for i in range(30)]
    batch = ergonomic_costs(ps)
    for p, c in zip(ps, batch):
        one = ergonomic_cost(p).total
        assert (math.isnan(one) and math.isnan(c.total)) or one == pytest.approx(c.total)


def test_geometry_edge_cases():
    good = l_shaped_plan()
    gap = good.replace(rooms=good.rooms[:-1])                                       # balcony missing
    overlapping = good.replace(rooms=good.rooms + (Room(T.STORAGE, rect(20, 20, 30, 30)),))
    bowtie = good.replace(rooms=(Room(T.LIVING, ((0, 0), (10, 10), (10, 0), (0, 10))),))
    spill = good.replace(rooms=good.rooms + (Room(T.STORAGE, rect(120, 20, 130, 30)),))  # outside boundary
    g = plan_geometry([good, gap, overlapping, bowtie, spill])
    assert g[0].valid and g[0].fully_covered and g[0].no_overlap and g[0].coverage == 1.0
    assert g[1].valid and not g[1].fully_covered and g[1].no_overlap and g[1].coverage == pytest.approx(1 - 800 / 7600)
    assert not g[2].no_overlap and g[2].fully_covered and g[2].overlap > 0
    assert not g[3].valid
    assert not g[4].fully_covered and g[4].no_overlap


def test_table_cascade_of_denominators():
    box = rect(0, 0, 100, 40)
    a = plan((T.MASTER, (0, 0, 40, 40)), (T.BATHROOM, (40, 0, 70, 40)), (T.KITCHEN, (70, 0, 100, 40)), boundary=box)
    b = plan((T.MASTER, (0, 0, 40, 40)), (T.BATHROOM, (60, 0, 100, 40)), boundary=box)        # 20 apart, 80% covered
    c = plan((T.STORAGE, (0, 0, 100, 40)), boundary=box)                                        # no rule applies
    d = plan((T.MASTER, (0, 0, 100, 40)), (T.BATHROOM, (50, 10, 60, 20)), boundary=box)       # overlap; 0.7 m bathroom
    bowtie = a.replace(rooms=(Room(T.LIVING, ((0, 0), (10, 10), (10, 0), (0, 10))),))
    t = evaluate([a, b, c, d, bowtie, None])
    assert (t.plans, t.parsed, t.valid) == (6, 5, 4)
    assert t.parsability == pytest.approx(500 / 6) and t.validity == 80.0            # over all, then over parsed
    assert t.fully_covered == 75.0 and t.no_overlap == 75.0                           # over the 4 valid: a, c, d / a, b, c
    assert t.no_cost_plans == 1                                                       # c
    assert t.ergonomic_cost_m == pytest.approx(20 * S / 3)                           # over a, b, d (0, 20 units, 0)
    assert t.perfect_ergonomic_pct == pytest.approx(200 / 3)
    assert t.mean_coverage == pytest.approx((1 + 0.8 + 1 + 1) / 4)
    assert t.mean_overlap == pytest.approx(100 / 4100 / 4)
    assert t.no_narrow_pct == 75.0                                                    # d's 0.7 m bathroom
    assert t.required_rooms_pct == 25.0                                               # only a has a kitchen
    assert t.protocol == "paper"
    empty = evaluate([None, None])
    assert empty.parsability == 0.0 and math.isnan(empty.validity) and math.isnan(empty.ergonomic_cost_m)


def test_evaluate_cli_reports_malformed_lines_and_writes_json(tmp_path):
    f = tmp_path / "g.jsonl"
    write_jsonl(f, [l_shaped_plan("a"), {"id": "b", "error": "missing_eos"}])
    with open(f, "a") as fh:
        fh.write("{oops\n")
    problems = []
    assert load_for_evaluation(f, problems)[1:] == [None, None] and "g.jsonl:3" in problems[0]
    out = tmp_path / "m.json"
    r = subprocess.run([sys.executable, "-m", "ergoshort", "evaluate", str(f), "--json", str(out)],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert "g.jsonl:3" in r.stderr and "Parsability" in r.stdout
    m = json.loads(out.read_text())
    for k in ("plans", "parsability", "validity", "fully_covered", "no_overlap", "ergonomic_cost_m",
              "perfect_ergonomic_pct", "no_cost_plans"):
        assert k in m
    assert m["plans"] == 3 and m["parsability"] == pytest.approx(100 / 3)
