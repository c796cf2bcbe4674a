"""The plausible programme: learned from plans, checked on plans (Table 1's rows), and kept by the
constrained decoder as rules of their own (counts, the outline, the retry's type, rare types, the
last region) on hand-built states."""
import dataclasses

import numpy as np
import torch

from ergoshort.core import tokens as tk
from ergoshort.decoding import backtrack
from ergoshort.decoding.rules import closing, last_room, plausible as rules
from ergoshort.decoding.rules.capacity import Memo
from ergoshort.evaluation.metrics import evaluate, format_table
from ergoshort.core.plan import FloorPlan, FrontDoor, Room, RoomType
from ergoshort.knowledge.plausible import PlausibleProgramme, describe, learn_plausible, problems
from ergoshort.decoding.room_sizes import RoomSizes
from synthetic import rect
from test_decoding_rules import room, written as rule_set_8_written

T = len(RoomType)
LOOSE = RoomSizes([4] * T, [2] * T, "test")
LEFT = torch.tensor([300])
ROW = torch.tensor([0])
BOX = rect(0, 0, 100, 100)


def limits(maximum=None, always=(RoomType.LIVING,), outside=(RoomType.BALCONY,), rare=(RoomType.STORAGE,)):
    flags = lambda ts: tuple(t in ts for t in RoomType)
    cap = [9] * T
    for t, n in (maximum or {}).items():
        cap[t] = n
    return PlausibleProgramme((), (tuple(cap),), flags(always), flags(outside), flags(rare), "test")


def written(tokens, learned=None, **settings):
    """`test_decoding_rules.written` with the plausible rules on, under `learned` limits."""
    return rule_set_8_written(tokens, LOOSE, BOX, **{"plausible": True, "last_region": True,
                                                     "plausible_programme": learned or limits(), **settings})


def plan_of(*rooms, boundary=BOX):
    return FloorPlan(tuple(boundary), FrontDoor((0, 0), (10, 0)), tuple(Room(RoomType(t), tuple(p)) for t, p in rooms))


def test_a_plan_is_implausible_for_each_check_it_breaks_and_says_which():
    inside_balcony = (RoomType.BALCONY, rect(40, 40, 60, 60))
    baths = [(RoomType.BATHROOM, rect(0, 10 * i, 10, 10 * i + 10)) for i in range(3)]
    found = problems(plan_of(inside_balcony, *baths), limits({RoomType.BATHROOM: 2}))
    assert found == {"always": ["no living room"], "outside": ["balcony 0 has no outside wall"],
                     "counts": ["bathroom x3 (at most 2 at this size)"]}
    ok = problems(plan_of((RoomType.LIVING, rect(0, 0, 50, 100)), (RoomType.BALCONY, rect(50, 0, 100, 10))), limits())
    assert describe(ok) == "yes" and describe(found).startswith("no (no living room; balcony 0")


def test_the_programme_is_learned_from_plans_by_size():
    small = [plan_of((RoomType.LIVING, rect(0, 0, 50, 100)), (RoomType.BATHROOM, rect(50, 0, 100, 50)),
                     (RoomType.BALCONY, rect(50, 50, 100, 100)), boundary=BOX)] * 50
    big_box = rect(0, 0, 200, 100)
    big = [plan_of((RoomType.LIVING, rect(0, 0, 100, 100)), (RoomType.BATHROOM, rect(100, 0, 150, 50)),
                   (RoomType.BATHROOM, rect(150, 0, 200, 50)), (RoomType.STORAGE, rect(100, 50, 120, 70)),
                   boundary=big_box)] * 2 + \
          [plan_of((RoomType.LIVING, rect(0, 0, 100, 100)), (RoomType.BATHROOM, rect(100, 0, 150, 50)),
                   (RoomType.BATHROOM, rect(150, 0, 200, 50)), boundary=big_box)] * 48
    learned = learn_plausible(small + big, bands=2, percentile=99, progress=False)
    assert learned.maximum_for(50.0)[RoomType.BATHROOM] == 1 and learned.maximum_for(150.0)[RoomType.BATHROOM] == 2
    assert learned.always[RoomType.LIVING] and learned.always[RoomType.BATHROOM] and not learned.always[RoomType.BALCONY]
    assert learned.rare[RoomType.STORAGE] and not learned.rare[RoomType.LIVING]
    assert learned.outside[RoomType.BALCONY] and not learned.outside[RoomType.STORAGE]   # storage lies inside
    assert PlausibleProgramme.from_dict(learned.to_dict()) == learned


def test_table_1_counts_plausible_plans_and_small_rooms():
    good = plan_of((RoomType.LIVING, rect(0, 0, 50, 100)), (RoomType.KITCHEN, rect(50, 0, 100, 50)),
                   (RoomType.BATHROOM, rect(50, 50, 100, 90)), (RoomType.SECOND, rect(50, 90, 100, 100)))
    bad = plan_of((RoomType.KITCHEN, rect(0, 0, 100, 99)), (RoomType.STORAGE, rect(0, 99, 10, 100)))
    t = evaluate([good, bad])
    assert t.plausible_pct == 50.0 and t.living_room_pct == 50.0 and t.plausible_always_pct == 50.0
    assert t.small_rooms_pct == 100 / 6                       # the 10 x 1 storage: 0.05 m2
    assert "Plausible programme [%]" in format_table({"x": t}) and "Rooms under 1 m²" in format_table({"x": t})


def test_a_balcony_closes_only_where_it_shares_a_wall_with_the_outline():
    inside = written(room(RoomType.BALCONY, 40, 40, 60, 40, 60, 60, 40, 60))
    assert closing.close_check(inside.state, Memo(), ROW)[0].tolist() == [False]
    at_wall = written(room(RoomType.BALCONY, 40, 0, 60, 0, 60, 20, 40, 20))
    assert closing.close_check(at_wall.state, Memo(), ROW)[0].tolist() == [True]
    off = written(room(RoomType.BALCONY, 40, 40, 60, 40, 60, 60, 40, 60), plausible=False)
    assert closing.close_check(off.state, Memo(), ROW)[0].tolist() == [True]


def test_a_stuck_living_room_is_retried_as_a_living_room_not_turned_into_a_bathroom():
    s = written(room(RoomType.LIVING, 10, 10, 30, 10))
    s.rollback(ROW)
    assert not s.state.retry.banned[0, RoomType.LIVING] and s.state.retry.forbidden[0, 10, 10]
    ok = s.between_rooms(ROW, LEFT, torch.tensor([tk.room_token(RoomType.LIVING)]))
    assert ok[0, tk.room_token(RoomType.LIVING)]
    for _ in range(backtrack.KEEP_TRIES):                      # kept a few times, then another type
        s.update(torch.tensor([tk.room_token(RoomType.LIVING)]))
        s.update(torch.tensor([tk.coord_token(70)]))
        s.update(torch.tensor([tk.coord_token(70)]))
        s.rollback(ROW)
    assert s.state.retry.banned[0, RoomType.LIVING]
    second = written(room(RoomType.SECOND, 0, 0, 50, 0, 50, 50, 0, 50) + room(RoomType.SECOND, 60, 60, 80, 60))
    second.rollback(ROW)
    assert second.state.retry.banned[0, RoomType.SECOND]      # the plan has one: another type may come


def test_a_type_at_its_count_limit_is_used_up_unless_the_users_programme_says_otherwise():
    baths = room(RoomType.BATHROOM, 0, 0, 20, 0, 20, 20, 0, 20) + room(RoomType.BATHROOM, 20, 0, 40, 0, 40, 20, 20, 20)
    capped = written(baths, limits({RoomType.BATHROOM: 2}))
    ok, _ = capped.allowed(LEFT)
    assert not ok[0, tk.room_token(RoomType.BATHROOM)] and ok[0, tk.room_token(RoomType.KITCHEN)]
    mine = written(baths, limits({RoomType.BATHROOM: 2}), programme="bathroom>=3")
    assert mine.allowed(LEFT)[0][0, tk.room_token(RoomType.BATHROOM)]


def test_a_rare_type_comes_only_where_the_model_chose_it():
    s = written(room(RoomType.LIVING, 0, 0, 50, 0, 50, 100, 0, 100))
    storage = tk.room_token(RoomType.STORAGE)
    assert not s.allowed(LEFT, torch.tensor([tk.room_token(RoomType.KITCHEN)]))[0][0, storage]
    assert s.allowed(LEFT, torch.tensor([storage]))[0][0, storage]


def test_a_sleeping_room_the_model_starts_is_the_master_room_while_the_plan_has_none():
    flags = lambda ts: tuple(t in ts for t in RoomType)
    learned = dataclasses.replace(limits(), usual=flags((RoomType.LIVING, RoomType.MASTER, RoomType.SECOND)))
    second, master = tk.room_token(RoomType.SECOND), tk.room_token(RoomType.MASTER)
    s = written(room(RoomType.LIVING, 0, 0, 50, 0, 50, 100, 0, 100), learned)
    ok = s.allowed(LEFT, torch.tensor([second]))[0][0]
    assert ok[master] and not ok[second]
    assert s.allowed(LEFT, torch.tensor([master]))[0][0, master]      # never the other way round
    s.state.retry.banned[0, RoomType.MASTER] = True                   # a master room got stuck here
    assert s.allowed(LEFT, torch.tensor([second]))[0][0, second]
    assert s.allowed(LEFT, torch.tensor([tk.room_token(RoomType.KITCHEN)]))[0][0, second]   # not the model's choice
    s = written(room(RoomType.MASTER, 0, 0, 50, 0, 50, 100, 0, 100), learned)
    assert s.allowed(LEFT, torch.tensor([second]))[0][0, second]                           # it has one


def test_the_last_region_becomes_the_last_room():
    rooms = (room(RoomType.KITCHEN, 0, 0, 100, 0, 100, 40, 0, 40) + room(RoomType.BATHROOM, 50, 40, 100, 40, 100, 70, 50, 70)
             + room(RoomType.MASTER, 50, 70, 100, 70, 100, 100, 50, 100))
    s = written(rooms)
    ok, _ = s.allowed(LEFT)
    eos = torch.tensor([tk.EOS])
    logits = torch.zeros(1, tk.VOCAB_SIZE)
    tok = s.last_rooms(eos, logits, LEFT)
    assert int(tok[0]) == tk.room_token(RoomType.LIVING)      # the lacking always-there type
    while int(tok[0]) != tk.EOS:
        s.update(tok)
        ok, stuck = s.allowed(LEFT)
        s.force_rooms()
        assert s.step.ok[0].sum() == 1 and not s.step.stuck[0]
        tok = s.step.ok[0].nonzero()[0]
    assert s.closable[0]
    s.update(tok)
    assert not s.state.free.any() and int(s.state.counts[0, RoomType.LIVING]) == 1


def test_a_last_region_no_room_can_take_is_left_and_the_plan_ends():
    only_a_kitchen = limits({t: int(t == RoomType.KITCHEN) for t in RoomType}, always=())
    s = written(room(RoomType.KITCHEN, 0, 0, 100, 0, 100, 60, 0, 60), only_a_kitchen)
    s.allowed(LEFT)
    tok = s.last_rooms(torch.tensor([tk.EOS]), torch.zeros(1, tk.VOCAB_SIZE), LEFT)
    assert int(tok[0]) == tk.EOS and not s.state.retry.forced[0]


def test_region_outlines_are_written_as_the_grammar_writes_rooms():
    f = np.zeros((8, 8), bool)
    f[2:6, 1:7] = True
    assert last_room.region_outline(f) == [(1, 2), (7, 2), (7, 6), (1, 6)]
    f[3:5, 3:5] = False                                         # a hole: no outline
    assert last_room.region_outline(f) is None
    middle = torch.from_numpy(np.pad(np.ones((2, 2), bool), 1))[None]
    nothing_outside = torch.zeros(1, 4, 4, dtype=torch.bool)
    assert not rules.borders(middle, nothing_outside).item() and rules.borders(middle, ~middle).item()
    assert rules.borders(torch.ones(1, 2, 2, dtype=torch.bool), torch.zeros(1, 2, 2, dtype=torch.bool)).item()


def test_best_of_n_keeps_a_plausible_draw_over_an_implausible_one_that_covers_more():
    from ergoshort.decoding.best_of import select_best
    from ergoshort.core.plan import Generated
    covers_all = plan_of((RoomType.KITCHEN, rect(0, 0, 100, 50)), (RoomType.BATHROOM, rect(0, 50, 100, 100)))
    with_living = plan_of((RoomType.LIVING, rect(0, 0, 100, 50)), (RoomType.BATHROOM, rect(0, 50, 100, 90)))
    draws = [Generated("p", covers_all), Generated("p", with_living)]
    assert select_best(draws).plan == with_living           # the shipped programme: a living room always
    assert select_best(draws[:1]).plan == covers_all


def _types_allowed(s) -> set[int]:
    ok, _ = s.allowed(LEFT)
    return set(ok[0, tk.ROOM_BASE:tk.COORD_BASE].nonzero().flatten().tolist())


def test_a_plan_about_to_end_without_a_living_room_gives_rooms_back_and_writes_one():
    full = room(RoomType.KITCHEN, 0, 0, 100, 0, 100, 40, 0, 40) + room(RoomType.BATHROOM, 0, 40, 30, 40, 30, 100, 0, 100) \
        + room(RoomType.SECOND, 30, 40, 60, 40, 60, 100, 30, 100) + room(RoomType.BALCONY, 60, 40, 100, 40, 100, 100, 60, 100)
    s = written(full, backtrack=3)
    ok, _ = s.allowed(LEFT)
    assert ok[0, tk.EOS]                                       # full: the plan would end here, no living room
    depth, best = s.give_back(ROW)
    assert depth.tolist() == [1] and best.tolist() == [True]  # the balcony goes: a living room fits
    assert _types_allowed(s) == {int(RoomType.LIVING)}        # and it comes next, not another room
    off = written(full, backtrack=3, plausible=False)          # no always-there rooms: nothing lacks
    off.allowed(LEFT)
    assert off.give_back(ROW)[0].tolist() == [0]


def test_where_no_living_room_fits_rooms_are_given_back_for_the_required_ones_alone():
    no_living = RoomSizes([100 * 100 + 1] + [4] * (T - 1), [2] * T, "test")   # no living room fits anywhere
    full = room(RoomType.BATHROOM, 0, 0, 100, 0, 100, 40, 0, 40) + room(RoomType.SECOND, 0, 40, 50, 40, 50, 100, 0, 100) \
        + room(RoomType.BALCONY, 50, 40, 100, 40, 100, 100, 50, 100)
    s = rule_set_8_written(full, no_living, BOX, plausible=True, plausible_programme=limits(), backtrack=3)
    s.allowed(LEFT)
    assert s.give_back(ROW)[0].tolist() == [1]                # for the kitchen: the balcony goes
    assert int(RoomType.KITCHEN) in _types_allowed(s)


def test_a_give_back_frees_a_place_only_for_a_type_below_its_count_limit():
    # no sleeping room: the balcony's place holds a child room (small) but no master room (50 wide)
    sizes = RoomSizes([4] * T, [2] * RoomType.MASTER + [50] + [2] * (T - RoomType.MASTER - 1), "test")
    full = room(RoomType.LIVING, 0, 0, 100, 0, 100, 50, 0, 50) + room(RoomType.KITCHEN, 0, 50, 50, 50, 50, 100, 0, 100) \
        + room(RoomType.BATHROOM, 50, 50, 100, 50, 100, 75, 50, 75) \
        + room(RoomType.BALCONY, 50, 75, 100, 75, 100, 100, 50, 100)
    no_child = limits({t: 0 for t in (RoomType.CHILD, RoomType.GUEST, RoomType.SECOND)})
    settings = dict(plausible=True, last_region=True, backtrack=4)
    s = rule_set_8_written(full, sizes, BOX, plausible_programme=no_child, **settings)
    s.allowed(LEFT)
    depth, _ = s.give_back(ROW)
    assert depth.tolist() == [2]                       # the bathroom goes too: a master room fits
    assert s.free[0, 50:100, 50:100].all()
    s = rule_set_8_written(full, sizes, BOX, plausible_programme=limits(), **settings)
    s.allowed(LEFT)
    assert s.give_back(ROW)[0].tolist() == [1]         # a child room may come: the balcony is enough
