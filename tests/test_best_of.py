"""Best of N stops drawing for a prompt at a draw no later draw can beat, and keeps the plan
that all N draws would have given."""
import pytest
import torch

from ergoshort.core import tokens as tk
from ergoshort.decoding import BEST_OF
from ergoshort.decoding.best_of import Draws, select_best, unbeatable
from ergoshort.decoding.loop import Decoder, Once, Prompts, constrained_ids
from ergoshort.decoding.sampling import draw_keys
from ergoshort.core.plan import FloorPlan, FrontDoor, Generated, Room, RoomType
from ergoshort.knowledge.programme import Programme
from synthetic import rect

B, DOOR = rect(0, 0, 100, 100), FrontDoor((0, 10), (0, 20))


def plan(*rooms):
    return Generated("p", FloorPlan(B, DOOR, rooms, "p"))


def unbeatable_flat():
    """49 m2 with the 2 bedrooms plans of that size have (the shipped plausible programme's
    median), livable, covered, costing nothing."""
    L, M, S, Ba = RoomType.LIVING, RoomType.MASTER, RoomType.SECOND, RoomType.BATHROOM
    return plan(Room(L, rect(0, 0, 100, 40)), Room(M, rect(0, 40, 40, 100)), Room(Ba, rect(40, 40, 60, 100)),
                Room(S, rect(60, 40, 100, 100)))


def test_only_a_plan_that_covers_all_costs_nothing_and_is_plausible_is_unbeatable():
    L, M, S, B = RoomType.LIVING, RoomType.MASTER, RoomType.SECOND, RoomType.BATHROOM
    near = unbeatable_flat()
    one_bedroom = plan(Room(L, rect(0, 0, 100, 40)), Room(M, rect(0, 40, 60, 100)), Room(B, rect(60, 40, 100, 100)))
    half = plan(Room(L, rect(0, 0, 100, 50)))
    far = plan(Room(L, rect(0, 0, 100, 40)), Room(RoomType.BALCONY, rect(0, 40, 100, 60)), Room(B, rect(0, 60, 100, 100)))
    no_living = plan(Room(S, rect(0, 0, 100, 50)), Room(B, rect(0, 50, 100, 100)))
    assert unbeatable(near)
    assert not any(unbeatable(p) for p in (one_bedroom, half, far, no_living))
    assert not unbeatable(near, programme=Programme.parse("kitchen>=1"))
    # and it is what the selection keeps, whatever comes after it: a tie goes to the earlier draw
    again = plan(*near.plan.rooms)
    assert select_best([half, one_bedroom, near, far, again]) is near and select_best([again, near]) is again


def test_a_livable_plan_is_kept_before_one_whose_front_door_opens_into_the_bathroom():
    # the door (x = 0, y 10..20) in the bathroom's half, then in the living room's
    into_bathroom = plan(Room(RoomType.BATHROOM, rect(0, 0, 100, 50)), Room(RoomType.LIVING, rect(0, 50, 100, 100)))
    into_living = plan(Room(RoomType.LIVING, rect(0, 0, 100, 50)), Room(RoomType.BATHROOM, rect(0, 50, 100, 100)))
    assert select_best([into_bathroom, into_living]) is into_living
    assert not unbeatable(into_bathroom)


def test_a_prompts_next_draw_waits_for_its_last_and_spare_rows_draw_ahead():
    d = Draws(2, 3)
    assert d.take(1) == [0] and d.take(1) == [3] and d.pending() == 2
    assert d.add(3, plan()) is None                # an empty plan does not settle prompt 1
    assert d.take(1) == [4]                        # its next draw, before drawing ahead for prompt 0
    assert d.take(3) == [1, 5, 2] and d.pending() == 0      # rows with nothing else draw ahead, in turn


def test_the_first_unbeatable_draw_settles_its_prompt_and_later_ones_are_dropped():
    near = unbeatable_flat()
    half = plan(Room(RoomType.LIVING, rect(0, 0, 100, 50)))
    d = Draws(1, 4)
    d.take(4)
    assert d.add(1, near) is None                # draw 0 is not in yet
    assert d.add(0, half) is near                # draws 0 and 1 in: 1 is unbeatable
    assert d.unwanted() == {2, 3} and d.unwanted() == set()   # in flight when it settled: a decoder stops them
    assert d.add(2, half) is None and d.pending() == 0
    d = Draws(1, 2)
    d.take(2)
    assert d.add(1, half) is None and d.add(0, half) is half  # all in, none unbeatable: the best


@pytest.fixture(scope="module")
def shipped():
    from ergoshort.training.model import load_model
    return load_model("ce")


def test_best_of_keeps_what_all_draws_would_give_with_fewer_draws(shipped):
    from ergoshort.apps.demo import demo_prompts
    from ergoshort.generation.generate import generate
    prompts, S = demo_prompts()[:6], 4
    stats: dict = {}
    got = generate(shipped, prompts, samples=S, seed=2, batch_size=8, progress=False, stats=stats)
    # every draw of every prompt, as best of N made them before it stopped early
    ids = [tk.encode_ids(p, rooms=False, eos=False) for p in prompts for _ in range(S)]
    keys = draw_keys(2, torch.arange(len(ids)))
    with torch.no_grad():
        seqs = constrained_ids(shipped, Prompts(ids, [list(p.boundary) for p in prompts for _ in range(S)], keys=keys),
                               BEST_OF, True, tk.CONTEXT_LENGTH, width=8)
    drawn = [[tk.try_decode(s, p.id) for s in seqs[j * S:(j + 1) * S]] for j, p in enumerate(prompts)]
    want = [select_best(d) for d in drawn]
    assert [g.plan for g in got] == [w.plan for w in want]
    stopped = [next((k + 1 for k, d in enumerate(ds) if unbeatable(d)), S) for ds in drawn]
    # draws made: at least up to each prompt's first unbeatable one (an unbeatable draw also
    # needs the bedrooms of its size, so on these outlines few settle early: the Draws tests
    # above pin the early stop itself)
    assert sum(stopped) <= len(stats["rolled_back"]) <= len(ids)


def test_a_decoder_stops_the_rows_whose_items_the_queue_no_longer_wants(shipped):
    from ergoshort.apps.demo import demo_prompts

    class DropsOne(Once):
        asked = 0

        def unwanted(self):
            self.asked += 1
            return {1} if self.asked == 1 else set()

    prompts = demo_prompts()[:4]
    ids = [tk.encode_ids(p, rooms=False, eos=False) for p in prompts]
    args = (shipped, ids, [list(p.boundary) for p in prompts], BEST_OF, True, tk.CONTEXT_LENGTH,
            draw_keys(0, torch.arange(4)))
    with torch.no_grad():
        every = {i: seq for i, seq, _, _ in Decoder(*args).run()}
        kept = {i: seq for i, seq, _, _ in Decoder(*args, queue=DropsOne([4] * 4, 4)).run()}
    assert sorted(every) == [0, 1, 2, 3] and sorted(kept) == [0, 2, 3]
    assert all(kept[i] == every[i] for i in kept)


def test_a_decoder_starts_the_largest_boundaries_first_and_writes_the_plans_it_would_in_order(shipped):
    from ergoshort.decoding.config import CONSTRAINED
    from ergoshort.apps.demo import demo_prompts
    prompts = demo_prompts()[:4]
    ids = [tk.encode_ids(p, rooms=False, eos=False) for p in prompts]
    bounds = [list(p.boundary) for p in prompts]
    args = (shipped, ids, bounds, CONSTRAINED, False, tk.CONTEXT_LENGTH, draw_keys(0, torch.arange(4)))
    dec = Decoder(*args, width=2)
    with torch.no_grad():
        ordered = {i: seq for i, seq, _, _ in dec.run()}
        in_order = {i: seq for i, seq, _, _ in Decoder(*args, width=2, queue=Once([0] * 4, 4)).run()}
    sizes = [len(b) for b in bounds]
    assert len(set(sizes)) > 1                                  # the order differs from the prompts'
    assert dec.queue.order == sorted(range(4), key=lambda i: -sizes[i])
    assert ordered == in_order


def test_a_prompt_with_no_plausible_draw_keeps_the_constrained_plan_where_that_one_is(shipped):
    from ergoshort.apps.demo import demo_prompts
    from ergoshort.generation.generate import GenerateConfig, _fall_back_to_constrained, generate
    from ergoshort.knowledge.plausible import PlausibleProgramme, problems
    p = demo_prompts()[0]
    constrained = generate(shipped, [p], decoding="constrained", progress=False)[0]
    assert not any(problems(constrained.plan, PlausibleProgramme.load()).values())
    no_living = Generated(p.id, FloorPlan(p.boundary, p.door, tuple(r for r in constrained.plan.rooms
                                                                   if r.type != RoomType.LIVING), p.id))
    good = Generated(p.id, FloorPlan(p.boundary, p.door, constrained.plan.rooms[::-1], p.id))
    item = (0, tk.encode_ids(p, rooms=False, eos=False), list(p.boundary), None)
    records = {0: no_living, 1: good}
    _fall_back_to_constrained(shipped, records, {0: item, 1: item}, [(p.id, p)] * 2, GenerateConfig.of(samples=8),
                              PlausibleProgramme.load())
    assert records[0].plan == constrained.plan and records[1] is good      # a plausible draw stays
