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
    import dataclasses

    import numpy as np

    from ergoshort.apps.experiment import costs_where_valid, paired
    base, ours = [FAR, NEAR, None, NO_RULE, FAR], [NEAR, FAR, NEAR, NEAR, FAR]
    pr = paired(base, ours)
    assert pr.prompts == [0, 1, 3, 4]                      # prompt 2: the baseline did not parse
    assert np.allclose(pr.gain[[0, 1, 3]], [60 * S, -60 * S, 0.0]) and np.isnan(pr.gain[2])
    assert pr.shown == [False] * 4                          # no kitchen, no living room: not fit to show
    assert pr.largest_gains(2) == []
    ranked = dataclasses.replace(pr, shown=None)
    assert ranked.largest_gains(2) == [0, 4] and ranked.largest_gains(9) == [0, 4, 1]
    c = costs_where_valid(base)
    assert np.isnan(c[2]) and np.isnan(c[3]) and c[1] == 0.0
    half = plan((T.MASTER, rect(0, 0, 100, 100)))          # covers half the boundary
    assert np.isnan(costs_where_valid([half], min_coverage=0.9)[0])


# whole flats on a 200 x 100 outline, the front door into the living room: the bathroom on the
# living room (OPEN) or reached only through the master bedroom (HIDDEN, an en-suite)
OPEN = plan((T.LIVING, rect(0, 0, 100, 60)), (T.KITCHEN, rect(0, 60, 60, 100)), (T.BATHROOM, rect(60, 60, 100, 100)),
            (T.MASTER, rect(100, 0, 200, 100)))
HIDDEN = plan((T.LIVING, rect(0, 0, 80, 50)), (T.KITCHEN, rect(0, 50, 80, 100)), (T.MASTER, rect(80, 0, 160, 100)),
              (T.BATHROOM, rect(160, 0, 200, 100)))
NO_KITCHEN = plan((T.LIVING, rect(0, 0, 100, 100)), (T.BATHROOM, rect(100, 60, 140, 100)),
                  (T.MASTER, rect(100, 0, 200, 60)), (T.STORAGE, rect(140, 60, 200, 100)))


def test_only_whole_livable_plans_are_fit_to_show():
    from ergoshort.apps.experiment import fit_to_show
    overlapping = plan(*[(r.type, r.polygon) for r in OPEN.rooms], (T.BALCONY, rect(150, 0, 200, 30)))
    assert fit_to_show([OPEN, HIDDEN, NO_KITCHEN, None, overlapping, FAR]) == [True, True, False, False, False, False]


def test_the_teaser_shows_the_largest_gains_among_plans_fit_to_show():
    from ergoshort.apps.experiment import paired
    pr = paired([HIDDEN, HIDDEN, HIDDEN], [OPEN, NO_KITCHEN, HIDDEN])
    assert pr.shown == [True, False, True]
    assert pr.gain[1] > 0 and pr.largest_gains(3) == [0, 2]     # prompt 1 gains too, but lacks a kitchen


def test_qualitative_groups_pick_by_their_criteria():
    from ergoshort.apps.experiment import qualitative_groups
    args = ([HIDDEN, OPEN, OPEN], [HIDDEN, HIDDEN, HIDDEN], [OPEN, HIDDEN, NO_KITCHEN])
    g = qualitative_groups(*args, rows=3, min_coverage=0.0, teaser=0)
    assert g["inaccessible bathroom"] == [0]                # ours' bathroom on the living room, the baseline's not
    assert g["better room arrangement"] == []               # prompt 0 is shown once; prompt 2's plan lacks a kitchen
    assert list(g) == ["inaccessible bathroom", "blind corridor", "better room arrangement"]
    assert qualitative_groups(*args, rows=3, min_coverage=0.0, teaser=1)["inaccessible bathroom"] == []
