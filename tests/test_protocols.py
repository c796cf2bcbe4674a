"""Hand cases where `--protocol paper` and `--protocol strict` differ (docs/evaluation.md)."""
import json
import math
import subprocess
import sys

import pytest

from ergoshort.core import tokens as tk
from ergoshort.knowledge.ergonomics import ergonomic_cost
from ergoshort.evaluation.metrics import as_plans, evaluate, load_for_evaluation
from ergoshort.core.plan import METRES_PER_UNIT as S, FloorPlan, Generated, RoomType as T, write_jsonl
from synthetic import l_shaped_plan, rect_plan as plan


def test_paper_assigns_by_centroid_strict_by_polygon():
    # the living room touches bathroom A at its far end (polygon distance 0, centroids 57 apart)
    # and lies 10 below bathroom B (centroids 35 apart)
    p = plan((T.LIVING, (0, 0, 100, 40)), (T.BATHROOM, (100, 0, 110, 10)), (T.BATHROOM, (40, 50, 60, 60)))
    strict, paper = ergonomic_cost(p, "strict"), ergonomic_cost(p, "paper")
    assert [(a[0], a[1]) for a in strict.assignments] == [(0, 1)] and strict.total == 0.0
    assert [(a[0], a[1]) for a in paper.assignments] == [(0, 2)]
    # bathroom B costs 10 units; A, assigned nothing, counts as a zero-cost room in the mean
    assert paper.total == pytest.approx((10 * S + 0.0) / 2)


def test_paper_counts_every_kitchen_in_the_mean():
    # one entrance, nearest kitchen 5 away by both measures; a second kitchen far from everything
    p = plan((T.ENTRANCE, (0, 0, 20, 40)), (T.KITCHEN, (0, 45, 20, 55)), (T.KITCHEN, (200, 200, 210, 210)))
    strict, paper = ergonomic_cost(p, "strict"), ergonomic_cost(p, "paper")
    # entrance: touches the door (0); kitchen 1: 5 units; kitchen 2: no cost (strict) / 0 (paper)
    assert strict.total == pytest.approx((0 + 5 * S) / 2)
    assert paper.total == pytest.approx((0 + 5 * S + 0) / 3)
    # no user room at all: the kitchens have no cost under both (the code's "no neighbours")
    lone = plan((T.KITCHEN, (0, 45, 20, 55)), (T.KITCHEN, (200, 200, 210, 210)))
    assert math.isnan(ergonomic_cost(lone, "paper").total) and math.isnan(ergonomic_cost(lone, "strict").total)


def test_balcony_next_to_a_dining_room_only_counts_under_strict():
    p = plan((T.BALCONY, (0, 0, 20, 10)), (T.DINING, (20, 0, 40, 10)), (T.LIVING, (0, 30, 40, 60)))
    assert ergonomic_cost(p, "strict").total == 0.0                      # the text's neighbours include dining
    assert ergonomic_cost(p, "paper").total == pytest.approx(20 * S)    # the code's: living, 20 away


def _cut(plan_: FloorPlan, extra: list[int]) -> list[int]:
    """The plan's sequence without EOS, then `extra` tokens: a sequence cut off mid-plan."""
    return tk.encode_ids(plan_, eos=True)[:-1] + extra


def test_cut_off_sequences_parse_under_paper_only():
    base = l_shaped_plan("c")
    x, y = tk.coord_token(20), tk.coord_token(30)
    cases = {
        "after a room token": (_cut(base, [tk.room_token(2)]), len(base.rooms)),
        "after a whole room": (_cut(base, []), len(base.rooms)),
        "mid coordinate": (_cut(base, [tk.room_token(2), x, y, x]), None),          # odd: unparsable
        "two vertices": (_cut(base, [tk.room_token(2), x, y, x, x]), None),          # the code raises; here unparsable
    }
    recs = [tk.try_decode(ids, name) for name, (ids, _) in cases.items()]
    assert all(r.code == "missing_eos" and r.ids for r in recs)                 # strict: all cut off
    assert as_plans(recs, "strict") == [None] * len(recs)
    got = as_plans(recs, "paper")
    for (name, (_, rooms)), p in zip(cases.items(), got):
        assert (p is None if rooms is None else len(p.rooms) == rooms), name
    # a record without ids (an old file) stays unparsable, and only missing_eos is re-read
    assert as_plans([Generated("o", None, "missing_eos: cut")], "paper") == [None]
    assert as_plans([Generated("n", None, "no_rooms: x", tuple(_cut(base, [])))], "paper") == [None]


def test_evaluate_cli_protocols_on_a_cut_off_file(tmp_path):
    base = l_shaped_plan("c")
    src = tmp_path / "g.jsonl"
    write_jsonl(src, [base, tk.try_decode(_cut(base, []), "cut")])
    out = {}
    for protocol in ("paper", "strict"):
        j = tmp_path / f"{protocol}.json"
        r = subprocess.run([sys.executable, "-m", "ergoshort", "evaluate", str(src), "--protocol", protocol, "--json", str(j)],
                           capture_output=True, text=True)
        assert r.returncode == 0, r.stderr
        assert f"(protocol: {protocol})" in r.stdout
        out[protocol] = json.loads(j.read_text())
    assert out["paper"]["parsability"] == 100.0 and out["strict"]["parsability"] == 50.0
    assert out["paper"]["protocol"] == "paper"
    assert load_for_evaluation(src, protocol="paper")[1] is not None
    with pytest.raises(ValueError, match="protocol"):
        evaluate([base], "official")


def test_means_divide_by_plans_that_have_a_cost():
    # the published code divides by every valid plan; a plan with no cost must not pull the mean down
    costly = plan((T.MASTER, (0, 0, 40, 40)), (T.BATHROOM, (60, 0, 80, 40)))
    nothing = plan((T.STORAGE, (0, 0, 40, 40)))
    t = evaluate([costly, nothing], "paper")
    assert t.no_cost_plans == 1 and t.ergonomic_cost_m == pytest.approx(20 * S)
    assert t.perfect_ergonomic_pct == 0.0
