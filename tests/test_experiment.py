import math

from ergoshort.apps.experiment import paired_summary
from ergoshort.core.plan import METRES_PER_UNIT as S, FloorPlan, FrontDoor, Room, RoomType as T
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


def test_pairs_rank_by_cost_drop_and_keep_costless_pairs_apart():
    import numpy as np

    from ergoshort.apps.experiment import costs_where_valid, paired
    base, ours = [FAR, NEAR, None, NO_RULE, FAR], [NEAR, FAR, NEAR, NEAR, FAR]
    pr = paired(base, ours)
    assert pr.prompts == [0, 1, 3, 4]                      # prompt 2: the baseline did not parse
    assert np.allclose(pr.gain[[0, 1, 3]], [60 * S, -60 * S, 0.0]) and np.isnan(pr.gain[2])
    assert pr.largest_gains(2) == [0, 4] and pr.largest_gains(9) == [0, 4, 1]
    c = costs_where_valid(base)
    assert np.isnan(c[2]) and np.isnan(c[3]) and c[1] == 0.0
    half = plan((T.MASTER, rect(0, 0, 100, 100)))          # covers half the boundary
    assert np.isnan(costs_where_valid([half], min_coverage=0.9)[0])


def test_qualitative_groups_pick_by_their_criteria():
    from ergoshort.apps.experiment import qualitative_groups
    # a bathroom reached only through the bedroom (baseline) vs one on the living room (ours)
    hidden = plan((T.LIVING, rect(0, 0, 100, 100)), (T.MASTER, rect(100, 0, 200, 100)), (T.BATHROOM, rect(160, 0, 200, 40)))
    open_ = plan((T.LIVING, rect(0, 0, 100, 100)), (T.MASTER, rect(140, 0, 200, 100)), (T.BATHROOM, rect(100, 0, 140, 40)),
                 (T.STORAGE, rect(100, 40, 140, 100)))
    g = qualitative_groups([hidden, open_], [hidden, hidden], [open_, hidden], rows=3, min_coverage=0.0)
    assert g["inaccessible bathroom"] == [0]
    assert g["better room arrangement"] == [0]             # hidden: the living room 60 units from the bathroom
    assert list(g) == ["inaccessible bathroom", "blind corridor", "better room arrangement"]
