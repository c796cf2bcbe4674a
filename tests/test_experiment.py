import math

from ergoshort.experiment import paired_summary
from ergoshort.plan import METRES_PER_UNIT as S, FloorPlan, FrontDoor, Room, RoomType as T
from synthetic import rect


def plan(*rooms):
    return FloorPlan(rect(0, 0, 200, 100), FrontDoor((0, 0), (0, 10)), tuple(Room(t, p) for t, p in rooms))


NEAR = plan((T.MASTER, rect(0, 0, 100, 100)), (T.BATHROOM, rect(100, 0, 140, 40)))        # touching: 0 m
FAR = plan((T.MASTER, rect(0, 0, 100, 100)), (T.BATHROOM, rect(160, 0, 200, 40)))         # 60 units apart
NO_RULE = plan((T.STORAGE, rect(0, 0, 100, 100)))                                          # valid, no cost


def test_pairs_only_prompts_where_both_are_valid_and_costed():
    s = paired_summary([FAR, NEAR, None, NO_RULE], [NEAR, NEAR, NEAR, NEAR])
    assert s["prompts_both_valid"] == 2
    assert math.isclose(s["baseline_cost_m"], 60 * S / 2)
    assert s["ours_cost_m"] == 0.0
    assert (s["baseline_perfect_pct"], s["ours_perfect_pct"]) == (50.0, 100.0)
    assert (s["ours_lower_pct"], s["ours_higher_pct"]) == (50.0, 0.0)
    assert math.isclose(s["terms_m"]["bathroom"]["baseline"], 60 * S / 2)
    assert s["terms_m"]["entrance"] == {"baseline": None, "ours": None}


def test_no_common_valid_prompt_gives_only_the_count():
    assert paired_summary([None, NO_RULE], [NEAR, NEAR]) == {"prompts_both_valid": 0}
