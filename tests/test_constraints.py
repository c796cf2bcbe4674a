"""The valid-by-construction decoder: hand cases for each rule, and a property test."""
import random

import numpy as np
import pytest
import torch

from ergoshort.core import tokens as tk
from ergoshort.decoding import DecoderConfig, PlanState as _PlanState, Prompts
from ergoshort.decoding.grid import boundary_cells, largest_square
from ergoshort.knowledge.programme import Programme
from ergoshort.decoding.room_sizes import RoomSizes
from ergoshort.apps.experiment import as_plans
from ergoshort.generation.generate import generate, generate_ids, select_best
from ergoshort.evaluation.metrics import plan_geometry
from ergoshort.training.model import MODEL_PRESETS, build_model
from ergoshort.core.plan import FloorPlan, FrontDoor, Generated, Room, RoomType
from synthetic import guillotine_plan, l_shaped_plan, rect

LOOSE = RoomSizes([4] * 13, [2] * 13, "test")


RULE_SET_8 = {"plausible": False, "last_region": False, "front_door": False, "access": False}


def PlanState(*args, **settings):
    """These cases pin the rules of rule set 8; the plausible programme and the last region have
    their own (`test_plausible.py`)."""
    return _PlanState(*args, **{**RULE_SET_8, **settings})
LEFT = torch.tensor([300])


def feed(state, tokens):
    """Feed tokens one by one, asserting each was allowed; returns the mask after them."""
    for t in tokens:
        ok, stuck = state.allowed(LEFT)
        assert ok[0, t], f"{tk.token_name(t)} was not allowed"
        state.update(torch.tensor([t]))
    return state.allowed(LEFT)


def room(t, *xy):
    return [tk.room_token(t)] + [tk.coord_token(v) for v in xy]


def test_a_rectangle_closes_and_its_cells_are_taken():
    s = PlanState([l_shaped_plan().boundary], "cpu", LOOSE)
    ok, _ = feed(s, room(3, 20, 20, 40, 20, 40, 60, 20, 60))
    assert s.closable[0] and ok[0, tk.room_token(0)]
    s.update(torch.tensor([tk.room_token(0)]))
    assert not s.free[0, 20:60, 20:40].any() and s.free[0, 20:60, 40].all()


def test_an_edge_may_not_run_through_an_earlier_room_or_leave_the_boundary():
    s = PlanState([l_shaped_plan().boundary], "cpu", LOOSE)
    feed(s, room(3, 20, 20, 40, 20, 40, 60, 20, 60) + [tk.room_token(0)])
    ok, _ = s.allowed(LEFT)
    xs = ok[0, tk.COORD_BASE:].nonzero().flatten()
    assert int(xs.min()) == 20        # (20, 60) and up is free; nothing starts inside the bathroom
    ok, _ = feed(s, [tk.coord_token(20), tk.coord_token(60)])
    xs = ok[0, tk.COORD_BASE:].nonzero().flatten().tolist()
    assert max(xs) == 80 and 81 not in xs              # the L's notch: row y=60 leaves the boundary at x=80
    s2 = PlanState([l_shaped_plan().boundary], "cpu", LOOSE)
    feed(s2, room(0, 20, 20, 40, 20))
    ok, _ = s2.allowed(LEFT)
    ys = ok[0, tk.COORD_BASE:].nonzero().flatten()
    # from (40, 20) a vertical edge goes up only (down is outside), at most to the top wall; or
    # it has no length (y = 20 again), the wall going on along y = 20
    ok2, _ = feed(s2, [tk.coord_token(40)])
    ys = ok2[0, tk.COORD_BASE:].nonzero().flatten()
    assert int(ys[ys != 20].min()) > 20 and int(ys.max()) == 120 and 20 in ys.tolist()


def test_a_room_may_not_enclose_an_earlier_room():
    b = rect(0, 0, 100, 100)
    s = PlanState([b], "cpu", LOOSE)
    feed(s, room(3, 40, 40, 60, 40, 60, 60, 40, 60) + [tk.room_token(0)])
    ok, _ = feed(s, [tk.coord_token(v) for v in (10, 10, 90, 10, 90, 90, 10, 90)])
    # every edge ran through free cells, but closing would wrap the bathroom
    assert not s.closable[0] and not ok[0, tk.EOS] and not ok[0, tk.ROOM_BASE:tk.COORD_BASE].any()


def test_a_path_may_not_touch_itself():
    s = PlanState([rect(0, 0, 100, 100)], "cpu", LOOSE)
    ok, _ = feed(s, room(0, 10, 10, 50, 10, 50, 50, 30, 50, 30))
    ys = ok[0, tk.COORD_BASE:].nonzero().flatten().tolist()
    # down from (30, 50) would hit the first edge at y=10: stop above it
    assert ys and min(ys) > 10 and 10 not in ys
    assert 60 in ys
    s.update(torch.tensor([tk.coord_token(20)]))                  # (30, 20)
    ok, _ = s.allowed(LEFT)
    xs = ok[0, tk.COORD_BASE:].nonzero().flatten().tolist()
    assert 60 not in xs and 40 in xs and 50 not in xs             # crossing x=50 would touch the path


def test_an_l_shaped_boundary_last_free_space_is_its_notch():
    b = l_shaped_plan().boundary
    s = PlanState([b], "cpu", LOOSE)
    ok, _ = feed(s, room(0, 20, 20, 120, 20, 120, 60, 20, 60) + [tk.room_token(7)])
    assert not ok[0, tk.EOS]                                       # the arm above is free: not yet
    ok, _ = feed(s, [tk.coord_token(v) for v in (20, 60, 80, 60, 80, 120, 20, 120)])
    assert s.closable[0] and ok[0, tk.EOS]                         # covered: the plan may end
    assert not ok[0, tk.COORD_BASE + 81]


def test_the_end_rule_waits_for_room_sized_free_space():
    s = PlanState([rect(0, 0, 100, 100)], "cpu", RoomSizes([100] * 13, [10] * 13), gap=1)
    ok, _ = feed(s, room(0, 0, 0, 100, 0, 100, 95, 0, 95))
    assert ok[0, tk.EOS]                       # a 5-unit strip is left: too narrow for any room
    assert not ok[0, tk.ROOM_BASE:tk.COORD_BASE].any()
    s = PlanState([rect(0, 0, 100, 100)], "cpu", RoomSizes([100] * 13, [10] * 13))
    ok, _ = feed(s, room(0, 0, 0, 100, 0, 100, 80, 0, 80))
    assert not ok[0, tk.EOS] and ok[0, tk.room_token(3)]


def test_an_edge_leaves_no_sliver_before_a_wall():
    s = PlanState([rect(0, 0, 100, 100)], "cpu", RoomSizes([100] * 13, [10] * 13))
    ok, _ = feed(s, room(0, 0, 0, 100, 0, 100))
    ys = set(ok[0, tk.COORD_BASE:].nonzero().flatten().tolist())
    assert 100 in ys and 90 in ys and not ys & set(range(91, 100))   # the wall, or 10 before it


def test_rooms_keep_their_minimum_width_and_area():
    sizes = RoomSizes([100] * 13, [20] * 13)
    s = PlanState([rect(0, 0, 100, 100)], "cpu", sizes)
    feed(s, room(3, 0, 0, 100, 0, 100, 15, 0, 15))
    assert not s.closable[0]                                       # 15 wide, 20 needed: may not close
    s = PlanState([rect(0, 0, 100, 100)], "cpu", sizes)
    feed(s, room(3, 0, 0, 100, 0, 100, 15, 20, 15, 20, 30, 0, 30))
    assert s.closable[0]                                           # with a 20 x 30 end it holds a 20-square
    s = PlanState([rect(0, 0, 100, 100)], "cpu", RoomSizes([400] * 13, [5] * 13))
    feed(s, room(3, 0, 0, 15, 0, 15, 15, 0, 15))
    assert not s.closable[0]                                       # 225 cells < 400: too small
    assert largest_square(np.pad(np.ones((5, 40), bool), 2)) == 5


def test_a_stuck_room_is_rolled_back_and_its_start_forbidden():
    # an untrained model wanders: rooms get stuck and are rolled back, and yet every plan is valid
    torch.manual_seed(0)
    m = build_model(MODEL_PRESETS["smoke"]).eval()
    prompt = l_shaped_plan()
    stats: dict = {}
    seq = generate_ids(m, Prompts([tk.encode_ids(prompt, rooms=False, eos=False)], [prompt.boundary]), "constrained",
                       DecoderConfig(sizes=LOOSE), stats=stats)[0]
    assert stats["rolled_back"][0] >= 1
    plan = tk.decode(seq)
    assert plan_geometry([plan])[0].valid and plan_geometry([plan])[0].no_overlap


def test_an_edge_that_would_make_a_narrow_space_is_avoided():
    from ergoshort.evaluation.metrics import narrow_spaces
    s = PlanState([rect(0, 0, 100, 100)], "cpu", LOOSE)
    # (10, 10) -> (50, 10) -> (50, 15): a 5-unit jog after a 40-unit edge; turning left again and
    # running 9+ units would make the jog a 0.35 m passage between two left turns
    ok, _ = feed(s, room(0, 10, 10, 50, 10, 50, 15))
    xs = set(ok[0, tk.COORD_BASE:].nonzero().flatten().tolist())
    assert xs and not xs & set(range(10, 42)) and {42, 49, 60} <= xs
    assert narrow_spaces([(10, 10), (50, 10), (50, 15), (41, 15), (41, 40), (10, 40)])      # what it avoids
    assert not narrow_spaces([(10, 10), (50, 10), (50, 15), (60, 15), (60, 40), (10, 40)])
    # the closing edge: back at the first vertex's x 10 units above it, after a 20-unit edge
    s = PlanState([rect(0, 0, 100, 100)], "cpu", LOOSE)
    ok, _ = feed(s, room(0, 10, 10, 50, 10, 50, 30, 30, 30, 30, 20))
    assert not ok[0, tk.coord_token(10)] and ok[0, tk.coord_token(20)]
    assert narrow_spaces([(10, 10), (50, 10), (50, 30), (30, 30), (30, 20), (10, 20)])


def test_a_narrow_space_is_found_however_its_walls_were_written():
    from ergoshort.evaluation.metrics import narrow_spaces
    strip = [(0, 0), (10, 0), (10, 100), (0, 100)]            # 0.7 m x 7 m: both ends narrow
    assert len(narrow_spaces(strip)) == 2
    assert len(narrow_spaces([(0, 0), (10, 0), (10, 0), (10, 60), (10, 60), (10, 100), (0, 100)])) == 2


def test_a_room_type_that_got_stuck_is_not_retried_first():
    s = PlanState([rect(0, 0, 100, 100)], "cpu", LOOSE)
    feed(s, room(int(RoomType.KITCHEN), 10, 10, 50, 10))
    s.rollback(torch.tensor([0]))
    ok, _ = s.allowed(LEFT)
    assert not ok[0, tk.room_token(int(RoomType.KITCHEN))] and ok[0, tk.room_token(int(RoomType.BATHROOM))]
    s2 = PlanState([rect(0, 0, 100, 100)], "cpu", LOOSE)        # a closed room clears the ban
    feed(s2, room(int(RoomType.KITCHEN), 10, 10, 50, 10))
    s2.rollback(torch.tensor([0]))
    ok, _ = feed(s2, room(int(RoomType.BATHROOM), 60, 10, 90, 10, 90, 50, 60, 50))
    assert s2.closable[0] and not ok[0, tk.room_token(int(RoomType.KITCHEN))]
    s2.update(torch.tensor([tk.room_token(int(RoomType.LIVING))]))
    s2.rollback(torch.tensor([0]))                              # back to the end of the bathroom
    ok, _ = s2.allowed(LEFT)
    assert ok[0, tk.room_token(int(RoomType.KITCHEN))] and not ok[0, tk.room_token(int(RoomType.LIVING))]


def test_rollback_state_is_clean():
    s = PlanState([rect(0, 0, 100, 100)], "cpu", LOOSE)
    feed(s, room(0, 10, 10, 50, 10, 50, 50))
    assert bool(s.rollback(torch.tensor([0]))[0])
    assert not s.in_room[0] and not s.visited[0].any() and s.forbidden[0, 10, 10]
    ok, _ = s.allowed(LEFT)
    assert ok[0, tk.ROOM_BASE + 1:tk.COORD_BASE].all() and not ok[0, tk.EOS]   # no room yet: no EOS
    assert not ok[0, tk.ROOM_BASE]                     # the type that got stuck is not retried first
    ok, _ = feed(s, [tk.room_token(1), tk.coord_token(10)])
    assert not ok[0, tk.COORD_BASE + 10] and not ok[0, tk.COORD_BASE + 12] and ok[0, tk.COORD_BASE + 13]


def _untrained_valid_and_overlap_free(prompts):
    torch.manual_seed(0)
    m = build_model(MODEL_PRESETS["smoke"]).eval()
    recs = generate(m, prompts, decoding="constrained", progress=False, batch_size=64)
    plans = [p for p in as_plans(recs) if p is not None]
    # an untrained model may fail to finish any room (8 rollbacks, then the plan ends with none:
    # `no_rooms`); every plan that has rooms is valid and overlap-free
    assert all(r.code == "no_rooms" for r in recs if r.plan is None)
    assert len(plans) >= len(prompts) // 2, f"only {len(plans)} of {len(prompts)} plans have a room"
    geo = plan_geometry(plans)
    assert all(g.valid for g in geo) and all(g.no_overlap for g in geo)


@pytest.mark.slow
def test_untrained_model_gives_only_valid_overlap_free_plans_on_synthetic_prompts():
    rng = random.Random(3)
    _untrained_valid_and_overlap_free([guillotine_plan(rng, 4, f"s{i}") for i in range(16)] + [l_shaped_plan()])


@pytest.mark.rplan
@pytest.mark.slow
def test_untrained_model_gives_only_valid_overlap_free_plans_on_real_prompts(real_plans):
    _untrained_valid_and_overlap_free(real_plans[:64])


def _refilled_like_one_batch(prompts, width):
    """Constrained decoding with `width` rows in flight (finished rows take up the next prompts)
    gives each prompt the sequence, and the rollbacks, that one batch of all of them gives."""
    torch.manual_seed(0)
    m = build_model(MODEL_PRESETS["smoke"]).eval()
    ids = [tk.encode_ids(p, rooms=False, eos=False) for p in prompts]
    bounds = [list(p.boundary) for p in prompts]
    one, refilled = {}, {}
    whole = generate_ids(m, Prompts(ids, bounds), "constrained", stats=one)
    calls = []
    m.register_forward_pre_hook(lambda mod, args, kw: calls.append(kw["input_ids"].shape), with_kwargs=True)
    parts = generate_ids(m, Prompts(ids, bounds), "constrained", stats=refilled, width=width)
    assert sum(shape[1] > 1 for shape in calls) > 1           # prompts were started more than once
    assert max(shape[0] for shape in calls) <= width
    assert parts == whole and refilled["rolled_back"] == one["rolled_back"]
    assert sum(one["rolled_back"]) > 0                         # rows were rolled back on the way


def test_rows_that_finish_take_up_the_next_prompts():
    rng = random.Random(5)
    _refilled_like_one_batch([guillotine_plan(rng, 4, f"r{i}") for i in range(9)] + [l_shaped_plan()], 3)


@pytest.mark.rplan
def test_rows_that_finish_take_up_the_next_real_prompts(real_plans):
    _refilled_like_one_batch(real_plans[:24], 8)


def test_a_batch_with_nothing_left_to_start_shrinks_to_the_rows_still_writing(monkeypatch):
    """Once the queue is empty, finished rows leave the batch (half of it at a time): the model
    runs on fewer rows, and every prompt gets the sequence and rollbacks it gets without that."""
    from ergoshort.decoding import loop
    from ergoshort.apps.demo import demo_prompts
    from ergoshort.training.model import load_model
    prompts, m = demo_prompts(), load_model("ce")           # a trained model: its plans depend on its cache
    ids = [tk.encode_ids(p, rooms=False, eos=False) for p in prompts]
    bounds = [list(p.boundary) for p in prompts]
    shrunk, whole, rows = {}, {}, []
    step = loop.step
    monkeypatch.setattr(loop, "step", lambda model, tok, *a: rows.append(len(tok)) or step(model, tok, *a))
    got = generate_ids(m, Prompts(ids, bounds), "constrained", stats=shrunk)
    steps = len(rows)
    with monkeypatch.context() as mp:
        mp.setattr(loop.Decoder, "shrink", lambda self, tok: tok)
        want = generate_ids(m, Prompts(ids, bounds), "constrained", stats=whole)
    n = len(prompts)
    assert rows[0] == n and min(rows[:steps]) <= n // 2 and set(rows[steps:]) == {n}
    assert got == want and shrunk["rolled_back"] == whole["rolled_back"]
    assert sum(whole["rolled_back"]) > 0


def test_best_of_n_prefers_coverage_then_lower_cost():
    b = rect(0, 0, 100, 100)
    door = FrontDoor((0, 10), (0, 20))
    g = lambda *rooms: Generated("p", FloorPlan(b, door, rooms, "p"))   # noqa: E731
    half = g(Room(RoomType.LIVING, rect(0, 0, 100, 50)))
    near = g(Room(RoomType.LIVING, rect(0, 0, 100, 50)), Room(RoomType.BATHROOM, rect(0, 50, 100, 100)))
    far = g(Room(RoomType.LIVING, rect(0, 0, 100, 40)), Room(RoomType.BALCONY, rect(0, 40, 100, 60)),
            Room(RoomType.BATHROOM, rect(0, 60, 100, 100)))
    bad = Generated("p", None, "missing_eos: cut off")
    assert select_best([bad, half, far, near]) is near     # both cover fully: near costs 0
    assert select_best([bad, half]) is half
    assert select_best([bad]) is bad
    with pytest.raises(ValueError, match="selection"):
        select_best([half], "largest")


def test_best_of_n_draws_with_its_own_settings_unless_told():
    from ergoshort.decoding import BEST_OF
    torch.manual_seed(0)
    m = build_model(MODEL_PRESETS["smoke"]).eval()
    rng = random.Random(3)
    prompts = [guillotine_plan(rng, 4, f"t{i}") for i in range(4)]
    draw = lambda **kw: [r.to_dict() for r in generate(m, prompts, samples=2, progress=False, **RULE_SET_8, **kw)]  # noqa: E731
    # an untrained model's draws are all implausible, so the fallback's constrained plan (slow
    # with such a model) would stand in for them: the draws' own settings show with it off
    default = draw(plausible_fallback=False)
    assert default == draw(**{**BEST_OF.settings(), "plausible_fallback": False}, backtrack=0)
    assert default != draw(temperature=1.0, plausible_fallback=False)
    assert default != draw(required_first=False, reserve=False, plausible_fallback=False)


def test_boundary_cells():
    m = boundary_cells(l_shaped_plan().boundary)
    assert m[20, 20] and m[59, 119] and not m[60, 119] and m[119, 79] and not m[119, 80]


# --- room programmes -------------------------------------------------------------------------

def test_programme_parsing_and_errors():
    from ergoshort.knowledge.programme import Programme, ProgrammeError
    p = Programme.parse("bathroom=2,second>=2,balcony<=1")
    assert p.satisfied_by([RoomType.BATHROOM] * 2 + [RoomType.SECOND] * 3 + [RoomType.LIVING])
    assert not p.satisfied_by([RoomType.BATHROOM] * 3 + [RoomType.SECOND] * 2)
    assert not p.satisfied_by([RoomType.BATHROOM] * 2 + [RoomType.SECOND] * 2 + [RoomType.BALCONY] * 2)
    assert Programme.parse(str(p)) == p and not Programme.parse("")
    for bad, words in (("sauna=1", "unknown room type 'sauna'"), ("bathroom", "type=N"), ("kitchen>=x", "whole number"),
                       ("kitchen>=3,kitchen<=1", "cannot both hold")):
        with pytest.raises(ProgrammeError, match=words):
            Programme.parse(bad)


def test_a_used_up_type_is_masked():
    from ergoshort.knowledge.programme import Programme
    s = PlanState([rect(0, 0, 100, 100)], "cpu", LOOSE, programme=Programme.parse("bathroom<=1,balcony=0"))
    ok, _ = s.allowed(LEFT)
    assert not ok[0, tk.room_token(9)] and ok[0, tk.room_token(3)]        # no balcony at all
    ok, _ = feed(s, room(3, 0, 0, 20, 0, 20, 20, 0, 20))
    assert s.closable[0] and not ok[0, tk.room_token(3)] and ok[0, tk.room_token(0)]   # one bathroom, used up


def test_a_room_may_not_take_the_space_a_missing_room_needs():
    from ergoshort.knowledge.programme import Programme
    sizes = RoomSizes([100] * 13, [10] * 13)
    both = Programme.parse("kitchen>=1,bathroom>=1")
    s = PlanState([rect(0, 0, 100, 100)], "cpu", sizes, programme=both, gap=1)
    feed(s, room(2, 0, 0, 100, 0, 100, 95, 0, 95))
    assert not s.closable[0]                       # 5 units left: the bathroom would not fit
    s = PlanState([rect(0, 0, 100, 100)], "cpu", sizes, programme=both)
    ok, _ = feed(s, room(2, 0, 0, 100, 0, 100, 80, 0, 80))
    assert s.closable[0] and ok[0, tk.room_token(3)]
    s = PlanState([rect(0, 0, 100, 100)], "cpu", sizes, gap=1)   # without the programme it may close
    feed(s, room(2, 0, 0, 100, 0, 100, 95, 0, 95))
    assert s.closable[0]


def test_a_room_leaves_space_for_the_required_rooms_the_plan_lacks():
    # kitchen 120 units wide: it never fits this boundary, so it binds nothing; the rest 10 wide
    sizes = RoomSizes([100] * 13, [10, 10, 120] + [10] * 10)
    s = PlanState([rect(0, 0, 100, 100)], "cpu", sizes, gap=1, reserve=True)
    feed(s, room(0, 0, 0, 100, 0, 100, 95, 0, 95))
    assert not s.closable[0]                 # the living room would take the bathroom's last place
    s = PlanState([rect(0, 0, 100, 100)], "cpu", sizes, gap=1)
    feed(s, room(0, 0, 0, 100, 0, 100, 95, 0, 95))
    assert s.closable[0]
    s = PlanState([rect(0, 0, 100, 100)], "cpu", sizes, gap=1, reserve=True)
    feed(s, room(0, 0, 0, 100, 0, 100, 80, 0, 80))
    assert s.closable[0]                     # 20 units stay: a bathroom and a sleeping room fit
    feed(s, room(3, 0, 80, 50, 80, 50, 100, 0, 100) + [tk.room_token(9)])
    ok, _ = feed(s, [tk.coord_token(50), tk.coord_token(80), tk.coord_token(100), tk.coord_token(80),
                     tk.coord_token(100), tk.coord_token(100), tk.coord_token(50)])
    assert not s.closable[0]                 # a balcony over the last place of a sleeping room
    s2 = PlanState([rect(0, 0, 100, 100)], "cpu", sizes, gap=1, reserve=True)
    feed(s2, room(0, 0, 0, 100, 0, 100, 80, 0, 80) + room(3, 0, 80, 50, 80, 50, 100, 0, 100)
         + room(5, 50, 80, 100, 80, 100, 100, 50, 100))
    assert s2.closable[0]                    # a child's room is a sleeping room: it may close there


def test_required_rooms_come_first_while_they_fit():
    from ergoshort.evaluation.metrics import REQUIRED
    sizes = RoomSizes([100] * 13, [10] * 13)
    sleeping = {int(t) for t in REQUIRED[2]}
    starts = lambda ok: set(ok[0, tk.ROOM_BASE:tk.COORD_BASE].nonzero().flatten().tolist())   # noqa: E731
    ok, _ = PlanState([rect(0, 0, 100, 100)], "cpu", sizes).allowed(LEFT)
    assert starts(ok) == set(range(13))
    s = PlanState([rect(0, 0, 100, 100)], "cpu", sizes, required_first=True)
    ok, _ = s.allowed(LEFT)
    assert starts(ok) == {0, 2, 3} | sleeping                    # and the living room, the hub
    ok, _ = feed(s, room(2, 0, 0, 50, 0, 50, 30, 0, 30))          # a kitchen, closing
    assert starts(ok) == {0, 3} | sleeping
    ok, _ = feed(s, room(3, 50, 0, 100, 0, 100, 30, 50, 30) + room(7, 0, 30, 100, 30, 100, 60, 0, 60))
    assert starts(ok) == set(range(13))                          # all three written: any type
    s = PlanState([rect(0, 0, 100, 100)], "cpu", sizes, required_first=True)
    feed(s, room(3, 0, 0, 50))
    s.rollback(torch.tensor([0]))
    ok, _ = s.allowed(LEFT)
    assert starts(ok) == {0, 2} | sleeping                       # the bathroom got stuck: the others first
    s = PlanState([rect(0, 0, 100, 100)], "cpu", sizes, required_first=True)
    feed(s, room(2, 0, 0, 50, 0, 50, 30, 0, 30) + room(7, 50, 0, 100, 0, 100, 30, 50, 30) + room(3, 0, 30, 50))
    s.rollback(torch.tensor([0]))
    ok, _ = s.allowed(LEFT)
    assert starts(ok) == set(range(13)) - {3}                    # the only one lacking got stuck: any other first
    s = PlanState([rect(0, 0, 100, 100)], "cpu", RoomSizes([100] * 13, [10, 10, 120] + [10] * 10), required_first=True)
    ok, _ = feed(s, room(3, 0, 0, 50, 0, 50, 30, 0, 30) + room(7, 50, 0, 100, 0, 100, 30, 50, 30))
    assert starts(ok) == set(range(13)) - {2}                    # no kitchen fits: it binds nothing


def test_a_plan_that_would_end_lacking_a_required_room_gives_rooms_back():
    from ergoshort.evaluation.metrics import REQUIRED
    sizes = RoomSizes([100] * 13, [10] * 13)
    sleeping = {int(t) for t in REQUIRED[2]}
    starts = lambda ok: set(ok[0, tk.ROOM_BASE:tk.COORD_BASE].nonzero().flatten().tolist())   # noqa: E731
    full = room(0, 0, 0, 100, 0, 100, 50, 0, 50) + room(3, 0, 50, 50, 50, 50, 100, 0, 100) \
        + room(7, 50, 50, 100, 50, 100, 100, 50, 100)
    s = PlanState([rect(0, 0, 100, 100)], "cpu", sizes, backtrack=3)
    ok, _ = feed(s, full)                          # living, bathroom, a bedroom closing: full, no kitchen
    assert ok[0, tk.EOS] and not starts(ok)
    assert s.score(0) == (2, 0, 100 * 100)
    depth, best = s.give_back(torch.tensor([0]))
    assert depth.tolist() == [1] and best.tolist() == [True]          # the bedroom goes: a kitchen fits
    assert s.free[0, 50:100, 50:100].all() and not s.in_room[0] and s.n_rooms[0] == 2
    ok, _ = s.allowed(LEFT)
    assert starts(ok) == {2} | sleeping - {7}     # lacking rooms first, not the living room, not the same bedroom
    ok, _ = feed(s, room(2, 50, 50, 100, 50, 100, 100, 50, 100))      # a kitchen takes the place, closing
    assert ok[0, tk.EOS]
    depth, best = s.give_back(torch.tensor([0]))   # now without a sleeping room; back to the bathroom was tried
    assert depth.tolist() == [2] and best.tolist() == [False] and s.n_rooms[0] == 1
    assert int(s.retries_left[0]) >= 1             # a retry for the lacking rooms
    assert s.free[0, 50:100, :100].all() and int(s.backtrack_left[0]) == 0
    ok, _ = s.allowed(LEFT)
    assert starts(ok) == {3} | sleeping           # the kitchen given back last does not come next
    feed(s, room(3, 0, 50, 50, 50, 50, 100, 0, 100))
    assert s.give_back(torch.tensor([0]))[0].tolist() == [0]          # nothing left to give back
    # only the kitchen lacking: a kitchen that got stuck after the give-back comes again, not another room
    s = PlanState([rect(0, 0, 100, 100)], "cpu", sizes, backtrack=3)
    feed(s, room(0, 0, 0, 100, 0, 100, 40, 0, 40) + room(7, 0, 40, 100, 40, 100, 70, 0, 70)
         + room(3, 0, 70, 50, 70, 50, 100, 0, 100) + room(9, 50, 70, 100, 70, 100, 100, 50, 100))
    s.retries_left[0] = 0
    assert s.give_back(torch.tensor([0]))[0].tolist() == [1] and int(s.retries_left[0]) >= 1
    feed(s, room(2, 50, 70, 60))
    s.rollback(torch.tensor([0]))
    ok, _ = s.allowed(LEFT)
    assert starts(ok) == {2}
    no_kitchen_fits = RoomSizes([100] * 13, [10, 10, 120] + [10] * 10)
    for backtrack, sizes_, rooms_ in ((0, sizes, full),                  # no budget
                                      (3, no_kitchen_fits, full),        # no kitchen fits anywhere
                                      (3, sizes, [tk.room_token(7)] + full[1:18] + [tk.room_token(2)] + full[19:])):
        s = PlanState([rect(0, 0, 100, 100)], "cpu", sizes_, backtrack=backtrack)
        feed(s, rooms_)                                                  # (the last: nothing lacks)
        assert s.give_back(torch.tensor([0]))[0].tolist() == [0]


def test_rectangle_corners_and_widths_agree_with_a_brute_force_search():
    from ergoshort.decoding.grid import free_above, holds_rectangles, rectangle_corners, rectangle_widths
    rng = np.random.default_rng(3)
    free = torch.from_numpy(rng.random((4, 14, 14)) < 0.85)
    free[:, 2:9, 3:12] = True                              # one block that holds the larger ones
    up = free_above(free)
    for width, area in ((3, 9), (3, 20), (4, 30), (6, 40)):
        fits = lambda i, y, x, w, h: bool(free[i, y:y + h, x:x + w].all()) and y + h <= 14 and x + w <= 14  # noqa: E731
        sizes = [(w, h) for w in range(width, 15) for h in range(width, 15) if w * h >= area]
        corners = rectangle_corners(up, width, area)
        for i in range(4):
            for y in range(14):
                for x in range(14):
                    assert bool(corners[i, y, x]) == any(fits(i, y, x, w, h) for w, h in sizes), (width, area, i, y, x)
                    widths = rectangle_widths(up[i, y, x:][None], width, area)[0]
                    assert {w + 1 for w in widths.nonzero().flatten().tolist()} == \
                        {w for w in range(1, 15 - x) if any(fits(i, y, x, w, h) for ww, h in sizes if ww == w)}
        assert corners.any()
        assert holds_rectangles(free, [width, 1], [area, 1])[:, 0].tolist() == corners.flatten(1).any(1).tolist()
    empty = torch.zeros(1, 14, 14, dtype=torch.bool)
    assert holds_rectangles(empty, [1], [1]).tolist() == [[False]]
    # one free block, w x h: sizes that just fit it, and one cell more
    for w, h in ((3, 5), (6, 4), (7, 7), (2, 9)):
        block = empty.clone()
        block[0, 4:4 + h, 2:2 + w] = True
        side = min(w, h)
        assert holds_rectangles(block, [side, side, side + 1], [w * h, w * h + 1, side]).tolist() == [[True, False, False]]


def test_reserve_keeps_a_rectangle_for_a_lacking_room_that_had_one():
    # kitchens here: at least 20 wide and high and 600 cells. What is left is 50 x 25 (a 24 x 25
    # kitchen fits); a balcony 28 x 14 in its corner would leave 858 cells and a 20-unit square
    # (all the square test asks), but no rectangle of 600 at least 20 high and wide
    sizes = RoomSizes([100, 100, 600] + [100] * 10, [10, 10, 20] + [10] * 10)
    closes = {}
    for reserve, w in ((False, 28), (True, 28), (True, 20)):
        s = PlanState([rect(0, 0, 100, 100)], "cpu", sizes, reserve=reserve)
        ok, _ = feed(s, room(7, 0, 0, 100, 0, 100, 75, 0, 75) + room(3, 0, 75, 50, 75, 50, 100, 0, 100)
                     + room(9, 50, 75, 50 + w, 75, 50 + w, 89))
        if ok[0, tk.coord_token(50)]:                               # back to x = 50 ...
            feed(s, [tk.coord_token(50), tk.coord_token(89)])
        closes[reserve, w] = bool(s.closable[0])                    # ... closes it
    # refused only under reserve; a 20-wide balcony leaves 30 x 25 for the kitchen
    assert closes == {(False, 28): True, (True, 28): False, (True, 20): True}


def test_a_lacking_room_stuck_after_a_give_back_is_retried_as_a_rectangle():
    # kitchens here: at least 20 wide and high and 600 cells; the place given back is 50 x 30
    sizes = RoomSizes([100, 100, 600] + [100] * 10, [10, 10, 20] + [10] * 10)
    coords = lambda ok: set((ok[0, tk.COORD_BASE:].nonzero().flatten()).tolist())   # noqa: E731
    s = PlanState([rect(0, 0, 100, 100)], "cpu", sizes, backtrack=3)
    feed(s, room(0, 0, 0, 100, 0, 100, 40, 0, 40) + room(7, 0, 40, 100, 40, 100, 70, 0, 70)
         + room(3, 0, 70, 50, 70, 50, 100, 0, 100) + room(9, 50, 70, 100, 70, 100, 100, 50, 100))
    assert s.give_back(torch.tensor([0]))[0].tolist() == [1]          # the balcony goes
    feed(s, room(2, 50, 70, 60))                                     # a kitchen that gets stuck
    s.rollback(torch.tensor([0]))
    assert s.rectangle[0]
    ok, _ = feed(s, [tk.room_token(2), tk.coord_token(60)])
    # a 20-high rectangle's corner from y = 70 .. 80, and of those the ones that leave no sliver
    # under `gap` (10 here) below it: on the wall or 10 off it (`preferences.sliver_starts`)
    assert coords(ok) == {70, 80}
    ok, _ = feed(s, [tk.coord_token(70)])
    assert 70 not in coords(ok) and {80, 90, 100} <= coords(ok)     # at least 20 wide (10 would not do)
    ok, _ = feed(s, [tk.coord_token(80), tk.coord_token(70), tk.coord_token(80)])
    assert coords(ok) == {100}                      # 20 wide: 30 high for 600 cells, all there is
    ok, _ = feed(s, [tk.coord_token(100)])
    assert coords(ok) == {60}                       # back to the start ...
    ok, _ = feed(s, [tk.coord_token(60), tk.coord_token(100)])
    assert s.closable[0] and not coords(ok)         # ... and closed
    s.update(torch.tensor([tk.EOS]))
    assert not s.rectangle[0] and not s.free[0, 70:100, 60:80].any()
    # a room that does not lack: its rollback does not make a rectangle
    s = PlanState([rect(0, 0, 100, 100)], "cpu", sizes, backtrack=3)
    feed(s, room(2, 0, 0, 40, 0, 40, 40, 0, 40) + room(0, 40, 0, 100, 0, 100, 20))
    s.rollback(torch.tensor([0]))
    assert not s.rectangle[0]


def test_a_draw_out_of_retries_that_lacks_a_room_tries_it_once_more_as_a_rectangle():
    # best of N's draws give no rooms back: a kitchen stuck on the last retry gets one more try,
    # as a rectangle, and comes first though it was just rolled back
    sizes = RoomSizes([100, 100, 600] + [100] * 10, [10, 10, 20] + [10] * 10)
    coords = lambda ok: set((ok[0, tk.COORD_BASE:].nonzero().flatten()).tolist())   # noqa: E731
    types = lambda ok: ok[0, tk.ROOM_BASE:tk.COORD_BASE].nonzero().flatten().tolist()   # noqa: E731
    rooms = (room(0, 0, 0, 100, 0, 100, 40, 0, 40) + room(7, 0, 40, 100, 40, 100, 70, 0, 70)
             + room(3, 0, 70, 50, 70, 50, 100, 0, 100))

    def stuck(backtrack, plan=rooms, last=room(2, 50, 70, 60)):
        s = PlanState([rect(0, 0, 100, 100)], "cpu", sizes, max_retries=0, backtrack=backtrack)
        feed(s, plan + last)
        return s, s.rollback(torch.tensor([0])).tolist()
    s, left = stuck(0)
    assert left == [True] and s.rectangle[0] and s.lacking_first[0]
    ok, _ = s.allowed(LEFT)
    assert types(ok) == [int(RoomType.KITCHEN)]
    ok, _ = feed(s, [tk.room_token(2), tk.coord_token(60)])
    assert coords(ok) == {70, 80}                   # a rectangle's lower-left corner, no sliver below it
    feed(s, [tk.coord_token(70)])
    assert s.rollback(torch.tensor([0])).tolist() == [False]     # that try stuck too: the plan ends
    # a row that may still give rooms back leaves it to `give_back`
    s, left = stuck(3)
    assert left == [False] and not s.rectangle[0]
    # a plan that lacks nothing ends when out of retries
    s, left = stuck(0, rooms + room(2, 50, 70, 100, 70, 100, 90, 50, 90), room(9, 50, 90, 60))
    assert left == [False] and not s.rectangle[0]


def test_giving_rooms_back_never_leaves_a_plan_worse(monkeypatch):
    # before its first give-back a greedy plan is the one decoded without giving back (and
    # without the last try of a row that cannot give back): the plan it ends with must be at
    # least as good (required groups met, then cells covered)
    from ergoshort.decoding.room_sizes import room_cells
    from ergoshort.evaluation.metrics import REQUIRED
    torch.manual_seed(1)
    m = build_model(MODEL_PRESETS["smoke"]).eval()
    rng = random.Random(8)
    prompts = [guillotine_plan(rng, 4, f"b{i}") for i in range(12)]
    sizes = RoomSizes([300] * 13, [12] * 13, "test")

    def score(plan):
        types = {r.type for r in plan.rooms}
        return sum(bool(types & set(g)) for g in REQUIRED), sum(int(room_cells(r.polygon).sum()) for r in plan.rooms)
    stats: dict = {}
    plain = generate(m, prompts, decoding="constrained", progress=False, sizes=sizes, backtrack=0, last_try=False,
                     **RULE_SET_8)
    back = generate(m, prompts, decoding="constrained", progress=False, sizes=sizes, backtrack=6, stats=stats,
                    **RULE_SET_8)
    assert sum(stats["given_back"]) > 0                     # the case arises
    pairs = [(a.plan, b.plan) for a, b in zip(plain, back) if a.plan is not None]
    assert pairs and all(b is not None and score(b) >= score(a) for a, b in pairs)
    assert any(score(b) > score(a) for a, b in pairs)


def test_an_edge_beside_a_wall_leaves_no_sliver_when_it_can():
    sizes = RoomSizes([100] * 13, [10] * 13)                 # gap: 10
    xs = {}
    for avoid in (False, True):
        s = PlanState([rect(0, 0, 100, 100)], "cpu", sizes, avoid_slivers=avoid)
        feed(s, room(2, 0, 60, 30, 60, 30, 100, 0, 100))    # a kitchen in the top-left corner
        ok, _ = feed(s, [tk.room_token(0)] + room(0, 0, 0, 40, 0, 40, 55)[1:])
        xs[avoid] = set((ok[0, tk.COORD_BASE:].nonzero().flatten()).tolist())
    # back to x = 0 along y = 55 the top edge would run 5 units under the kitchen: a sliver
    assert 0 in xs[False] and 0 not in xs[True]
    assert 30 in xs[True]                                    # stopping at the kitchen's corner leaves none


def test_only_missing_types_start_while_a_minimum_is_unmet():
    from ergoshort.knowledge.programme import Programme
    sizes = RoomSizes([400] * 13, [10] * 13)
    s = PlanState([rect(0, 0, 100, 100)], "cpu", sizes, programme=Programme.parse("kitchen>=1,bathroom>=1"))
    ok, _ = s.allowed(LEFT)
    types = ok[0, tk.ROOM_BASE:tk.COORD_BASE].nonzero().flatten().tolist()
    assert types == [int(RoomType.KITCHEN), int(RoomType.BATHROOM)]
    ok, _ = feed(s, room(2, 0, 0, 40, 0, 40, 40, 0, 40))            # the kitchen closes: the bathroom is next
    assert ok[0, tk.ROOM_BASE:tk.COORD_BASE].nonzero().flatten().tolist() == [int(RoomType.BATHROOM)]
    ok, _ = feed(s, room(3, 40, 0, 80, 0, 80, 40, 40, 40))
    assert ok[0, tk.ROOM_BASE:tk.COORD_BASE].all()                   # met: every type again


def test_an_untrained_model_keeps_the_programme_maxima():
    torch.manual_seed(0)
    m = build_model(MODEL_PRESETS["smoke"]).eval()
    rng = random.Random(4)
    prompts = [guillotine_plan(rng, 4, f"s{i}") for i in range(8)]
    recs = generate(m, prompts, decoding="constrained", progress=False, sizes=LOOSE, programme="bathroom<=1,balcony=0")
    plans = [p for p in as_plans(recs) if p is not None]
    assert plans and all(sum(r.type == RoomType.BATHROOM for r in p.rooms) <= 1 for p in plans)
    assert all(not any(r.type == RoomType.BALCONY for r in p.rooms) for p in plans)
    with pytest.raises(ValueError, match="constrained"):
        generate(m, prompts[:1], decoding="greedy", progress=False, programme="bathroom<=1")


def test_a_plan_short_of_its_programme_is_drawn_again_or_refused():
    torch.manual_seed(0)
    m = build_model(MODEL_PRESETS["smoke"]).eval()
    rng = random.Random(6)
    prompts = [guillotine_plan(rng, 4, f"p{i}") for i in range(6)]
    want = Programme.parse("bathroom>=1,second>=1")
    plain = generate(m, prompts, decoding="constrained", progress=False, sizes=LOOSE, programme=want, programme_draws=0)
    again = generate(m, prompts, decoding="constrained", progress=False, sizes=LOOSE, programme=want, programme_draws=6)
    for recs in (plain, again):
        assert [r.id for r in recs] == [p.id for p in prompts]
        for r in recs:                                   # a plan that meets it, or a refusal saying what is missing
            assert (r.plan is not None and want.satisfied_by([x.type for x in r.plan.rooms])) or \
                r.code in ("programme_unmet", "no_rooms"), r.error
    assert sum(r.plan is not None for r in again) >= sum(r.plan is not None for r in plain)
    # twenty living rooms fit nowhere: every prompt is refused, naming what is missing
    (r,) = generate(m, prompts[:1], decoding="constrained", progress=False, sizes=LOOSE, programme="living=20",
                    programme_draws=2)
    assert r.code == "programme_unmet" and "living" in r.error and "of 20" in r.error
    assert "not drawn again" in r.error          # short by many rooms: redraws would not find them


def test_a_programme_the_outline_cannot_hold_is_refused_before_decoding(monkeypatch):
    """Twenty bathrooms of at least their smallest plausible area do not fit in a 5.6 x 5.6 m flat:
    refused by area before any row is decoded; a programme that fits is decoded."""
    from ergoshort.decoding import loop
    from ergoshort.generation.generate import programme_problem
    from ergoshort.decoding.room_sizes import RoomSizes
    torch.manual_seed(0)
    m = build_model(MODEL_PRESETS["smoke"]).eval()
    side = 80                                         # grid units: 5.6 m
    small = FloorPlan(((40, 40), (40 + side, 40), (40 + side, 40 + side), (40, 40 + side)),
                      FrontDoor((60, 40), (74, 40)), (), "small")
    sizes = RoomSizes.load()
    assert "grid cells" in programme_problem(small, Programme.parse("bathroom=20"), sizes)
    assert programme_problem(small, Programme.parse("bathroom=1,kitchen=1"), sizes) is None
    assert "tokens" in programme_problem(small, Programme.parse("storage=20,balcony=20,guest=20"), RoomSizes([1] * 13, [1] * 13))

    def no_decoding(*a, **k):
        raise AssertionError("decoded a prompt that was refused")
    monkeypatch.setattr(loop.Decoder, "begin", no_decoding)
    (r,) = generate(m, [small], decoding="constrained", progress=False, programme="bathroom=20")
    assert r.code == "programme_unmet" and "found before decoding" in r.error and "m²" in r.error


# --- lock and complete -----------------------------------------------------------------------

def test_kept_rooms_are_taken_before_decoding_starts():
    s = PlanState([rect(0, 0, 100, 100)], "cpu", LOOSE, kept=[[(RoomType.KITCHEN, rect(0, 0, 50, 100))]])
    assert not s.free[0, :, :50].any() and s.free[0, :100, 50:100].all() and int(s.n_rooms[0]) == 1
    ok, _ = s.allowed(LEFT)
    assert not ok[0, tk.EOS] and ok[0, tk.ROOM_BASE:tk.COORD_BASE].any()     # half the flat is still free
    ok, _ = feed(s, [tk.room_token(0)])
    assert int(ok[0, tk.COORD_BASE:].nonzero().min()) == 50          # nothing starts inside the kept kitchen


def test_completion_keeps_the_rooms_exactly_and_fills_around_them():
    from ergoshort.generation.generate import kept_rooms
    torch.manual_seed(0)
    m = build_model(MODEL_PRESETS["smoke"]).eval()
    rng = random.Random(8)
    plans = [guillotine_plan(rng, 5, f"c{i}") for i in range(6)]
    prompts = [kept_rooms(p, "0,1") for p in plans]
    recs = generate(m, prompts, decoding="constrained", progress=False, sizes=LOOSE, keep_rooms=True)
    done = [(p, q) for p, q in zip(prompts, as_plans(recs)) if q is not None]
    assert len(done) == len(prompts)
    for p, q in done:
        assert q.rooms[:2] == p.rooms and q.boundary == p.boundary and q.door == p.door
    geo = plan_geometry([q for _, q in done])
    assert all(g.valid and g.no_overlap for g in geo)
    # overlapping kept rooms are refused per prompt, not by a failed run
    bad = prompts[0].replace(id="bad", rooms=(Room(RoomType.LIVING, rect(*prompts[0].boundary[0], 60, 60)),) * 2)
    rec = generate(m, [bad], decoding="constrained", progress=False, sizes=LOOSE, keep_rooms=True)[0]
    assert rec.code == "kept_rooms_overlap"
    with pytest.raises(ValueError, match="neither a room index nor a room type"):
        kept_rooms(plans[0], "sofa")
    with pytest.raises(ValueError, match="has 5 rooms"):
        kept_rooms(plans[0], "7")


class Forced(torch.nn.Module):
    """A tiny model whose logits are pushed hard towards a target sequence per row: a model that
    certainly writes rooms, so the constrained decoder's effect on them can be checked exactly."""

    def __init__(self, targets: list[list[int]], push: float = 40.0):
        super().__init__()
        torch.manual_seed(0)
        self.inner = build_model(MODEL_PRESETS["smoke"]).eval()
        self.config, self.targets, self.push = self.inner.config, targets, push

    def forward(self, position_ids=None, **kw):
        out = self.inner(position_ids=position_ids, **kw)
        logits = out.logits.clone()
        nxt = position_ids[:, -1] + 1                        # the index of the token to be chosen
        for r, t in enumerate(self.targets):
            if int(nxt[r]) < len(t):
                logits[r, -1, t[int(nxt[r])]] += self.push
        out.logits = logits
        return out


def roomy_plans(seed: int, n: int, rooms: int) -> list[FloorPlan]:
    """Synthetic tilings with no narrow space (which the decoder steers away from, rule 2d)."""
    from ergoshort.evaluation.metrics import narrow_spaces
    rng, out = random.Random(seed), []
    while len(out) < n:
        p = guillotine_plan(rng, rooms, f"t{len(out)}")
        if not any(narrow_spaces(r.polygon) for r in p.rooms):
            out.append(p)
    return out


def test_a_model_that_writes_a_valid_plan_is_left_alone():
    targets = roomy_plans(4, 4, 5)
    model = Forced([tk.encode_ids(p) for p in targets])
    greedy = [tk.decode(s) for s in generate_ids(model, [tk.encode_ids(p, rooms=False, eos=False) for p in targets])]
    assert [g.rooms for g in greedy] == [p.rooms for p in targets]          # the push alone writes the targets
    # (backtrack=0: some targets lack a required room, which giving rooms back would change)
    got = generate(model, targets, decoding="constrained", progress=False, sizes=LOOSE, backtrack=0, **RULE_SET_8)
    assert [g.plan.rooms for g in got] == [p.rooms for p in targets]        # and the masks allow every token of them


def test_a_model_that_writes_overlapping_rooms_is_kept_valid():
    (good,) = roomy_plans(5, 1, 4)
    first = good.rooms[0]
    bad = good.replace(rooms=(first, Room(RoomType.BATHROOM, first.polygon)) + good.rooms[1:])   # room 1 = room 0
    model = Forced([tk.encode_ids(bad)])
    (greedy,) = generate(model, [good], decoding="greedy", progress=False)
    assert greedy.plan is not None and not plan_geometry([greedy.plan])[0].no_overlap   # unconstrained: it overlaps
    stats = {}
    (got,) = generate(model, [good], decoding="constrained", progress=False, sizes=LOOSE, stats=stats, **RULE_SET_8)
    assert got.plan is not None and got.plan.rooms[0] == first
    g = plan_geometry([got.plan])[0]
    assert g.valid and g.no_overlap
    assert got.plan.rooms[1] != bad.rooms[1]


def test_the_grid_shortcuts_agree_with_their_plain_definitions():
    """The counting and byte-wise shortcuts the path rules use, against what they stand for, on
    random lines and masks."""
    from ergoshort.decoding.grid import both, either, prefix_count, same_count, shifted_same, square_corners
    rng = np.random.default_rng(5)
    bad = torch.from_numpy(rng.random((6, 40)) < 0.2)
    pc, at = prefix_count(bad), torch.from_numpy(rng.integers(0, 40, 6))
    same = same_count(pc, at)
    for i in range(6):
        a = int(at[i])
        for v in range(40):
            assert bool(same[i, v]) == (not bad[i, min(a, v):max(a, v)].any()), (i, v)
    for k in (3, -3, 1):
        shifted = shifted_same(pc, k)
        for i in range(6):
            for v in range(40):
                lo, hi = (v, v + k) if k > 0 else (v + k, v)
                assert bool(shifted[i, v]) == (not bad[i, max(lo, 0):min(hi, 40)].any()), (k, i, v)
    col, row = torch.from_numpy(rng.random((6, 1)) < 0.5), torch.from_numpy(rng.random((1, 40)) < 0.5)
    assert torch.equal(both(col, bad), col & bad) and torch.equal(either(row, bad), row | bad)
    cube = torch.from_numpy(rng.random((3, 9, 1)) < 0.5)
    assert torch.equal(both(cube, row[:, None, :9]), cube & row[:, None, :9])
    free = torch.from_numpy(rng.random((3, 12, 12)) < 0.8)
    for w in (1, 2, 3, 5):
        corners = square_corners(free, w)
        for i in range(3):
            for y in range(12):
                for x in range(12):
                    held = y + w <= 12 and x + w <= 12 and bool(free[i, y:y + w, x:x + w].all())
                    assert bool(corners[i, y, x]) == held, (w, i, y, x)
