"""Livability checks on hand plans (the access graph, the front door's room, private rooms off
circulation, en-suites, reachability, windows), and the front door rule of the decoder."""
import math

import torch

from ergoshort.core import tokens as tk
from ergoshort.decoding import PlanState
from ergoshort.decoding.rules.front_door import door_rooms
from ergoshort.decoding.state import CLOSE
from ergoshort.knowledge.livability import (access, access_graph, bedrooms_against_real,
                                            front_door_room, livability)
from ergoshort.core.plan import RoomType
from synthetic import rect, rect_plan

L, M, K, B, S = RoomType.LIVING, RoomType.MASTER, RoomType.KITCHEN, RoomType.BATHROOM, RoomType.STORAGE
# living on the left with the door; master, kitchen and an en-suite bathroom (off the master) on the right
FLAT = [(L, (0, 0, 150, 250)), (M, (150, 0, 250, 150)), (K, (150, 150, 200, 250)), (B, (200, 150, 250, 250))]


def test_rooms_are_joined_where_a_door_fits_and_the_door_room_is_the_one_along_the_door():
    plan = rect_plan(*FLAT, door=((0, 100), (0, 115)))
    assert access_graph(plan) == {0: {1, 2}, 1: {0, 2, 3}, 2: {0, 1, 3}, 3: {1, 2}}
    assert front_door_room(plan) == 0
    # 10 units of shared wall (0.7 m) hold no door: the storage room joins nothing
    closet = rect_plan((L, (0, 0, 150, 250)), (S, (150, 240, 160, 250)), door=((0, 100), (0, 115)))
    assert access_graph(closet) == {0: set(), 1: set()}


def test_private_rooms_are_reached_from_circulation_and_an_ensuite_through_its_bedroom():
    a = access(rect_plan(*FLAT, door=((0, 100), (0, 115))))
    assert (a.door_room, a.door_in_circulation) == (L, True)
    assert (a.private, a.private_reached, a.ensuite) == (3, 2, 1)
    assert a.reachable and (a.habitable, a.habitable_outside, a.bedrooms) == (3, 3, 1)
    # a bathroom reached only through the kitchen is no en-suite
    off_kitchen = access(rect_plan((L, (0, 0, 150, 250)), (K, (150, 0, 250, 200)), (B, (200, 200, 250, 250)),
                                   door=((0, 100), (0, 115))))
    assert (off_kitchen.private, off_kitchen.private_reached, off_kitchen.ensuite) == (2, 1, 0)


def test_a_door_into_the_bathroom_and_a_room_no_door_reaches_fail_their_checks():
    into_bathroom = access(rect_plan(*FLAT, door=((250, 200), (250, 215))))
    assert into_bathroom.door_room == B and not into_bathroom.door_in_circulation
    cut_off = access(rect_plan((L, (0, 0, 150, 250)), (M, (150, 0, 250, 245)), (S, (150, 245, 160, 250)),
                               door=((0, 100), (0, 115))))
    assert not cut_off.reachable


def test_table_rows_and_bedrooms_against_the_real_plans_of_the_same_outlines():
    good = rect_plan(*FLAT, door=((0, 100), (0, 115)))
    bad = rect_plan(*FLAT, door=((250, 200), (250, 215)))
    rows = livability([good, bad])
    assert rows["door_in_circulation_pct"] == 50.0
    assert math.isclose(rows["private_reached_pct"], 100 * 4 / 6)
    assert rows["private_reached_ensuite_pct"] == 100.0 and rows["bedrooms_per_plan"] == 1.0
    two = rect_plan(*FLAT[:2], (RoomType.SECOND, (150, 150, 250, 250)), door=((0, 100), (0, 115)))
    got = bedrooms_against_real([good, None, two], [two, good, two])
    assert got["all"] == {"plans": 2, "generated": 1.5, "real": 2.0, "same_count_pct": 50.0}


def room(t, *xy):
    return [tk.room_token(t)] + [tk.coord_token(v) for v in xy]


def stepped(tokens, door):
    s = PlanState([rect(0, 0, 100, 100)], "cpu", doors=[door])
    for t in tokens:
        ok, _ = s.allowed(torch.tensor([300]))
        assert ok[0, t], f"{tk.token_name(t)} was not allowed"
        s.update(torch.tensor([t]))
    s.allowed(torch.tensor([300]))
    return s


def test_a_room_that_would_take_the_front_door_is_written_again_as_circulation():
    living = room(L, 0, 50, 100, 50, 100, 100, 0, 100)
    bathroom = room(B, 0, 0, 50, 0, 50, 50, 0, 50)            # takes 10 of the door's 15 cells
    door = ((40, 0), (55, 0))
    s = stepped(living + bathroom, door)
    assert s.closable[0]
    written = lambda r: [living, bathroom]                     # noqa: E731
    again, back = door_rooms(s.state, s.step, torch.tensor([tk.EOS]), written)
    assert again == {0: [tk.room_token(RoomType.DINING)] + bathroom[1:] + [CLOSE]} and back == []
    # the same bathroom away from the door stays a bathroom
    s = stepped(living + bathroom, ((90, 0), (99, 0)))
    assert door_rooms(s.state, s.step, torch.tensor([tk.EOS]), written) == ({}, [])
    # and a prompt with no door known is left alone
    s = stepped(living + bathroom, None)
    assert door_rooms(s.state, s.step, torch.tensor([tk.EOS]), written) == ({}, [])


def test_the_demo_outlines_front_doors_open_into_circulation_under_both_models():
    """`make demo`'s first pictures: constrained plans of the project's own outlines."""
    import pytest
    pytest.importorskip("transformers")
    from ergoshort.apps.demo import demo_prompts
    from ergoshort.generation.generate import generate
    from ergoshort.training.model import load_model
    for name in ("ce", "ergo"):
        recs = generate(load_model(name), demo_prompts(), decoding="constrained", progress=False)
        assert all(r.plan is not None and access(r.plan).door_in_circulation for r in recs), name


def test_a_last_room_that_leaves_bedrooms_with_no_way_in_is_written_again_as_circulation():
    from ergoshort.decoding.rules.access import access_rooms, region_types, unreached
    master = room(M, 0, 50, 50, 50, 50, 100, 0, 100)          # top left
    bathroom = room(B, 50, 50, 100, 50, 100, 100, 50, 100)    # top right
    kitchen = room(K, 0, 0, 100, 0, 100, 50, 0, 50)           # the bottom half: the last region
    s = stepped(master + bathroom + kitchen, ((40, 0), (55, 0)))
    assert s.closable[0]
    written = lambda r: [master, bathroom, kitchen]            # noqa: E731
    interior = s.step.close_interior[0]
    assert [t for _, t in unreached(s.state, 0, interior, int(K), ending=True)] == [int(M), int(K)]   # the bathroom: en-suite
    again, back = access_rooms(s.state, s.step, torch.tensor([tk.EOS]), written)
    assert again == {0: [tk.room_token(L)] + kitchen[1:] + [CLOSE]} and back == []
    # as a last region, the bottom half may only be circulation
    assert torch.equal(region_types(s.state, 0, interior), s.state.tables.circulation)
    # with the living room below them first, the same top rooms are reached: nothing to do
    living = room(L, 0, 0, 100, 0, 100, 50, 0, 50)
    s = stepped(living + master + bathroom, ((40, 0), (55, 0)))
    written = lambda r: [living, master, bathroom]             # noqa: E731
    assert access_rooms(s.state, s.step, torch.tensor([tk.EOS]), written) == ({}, [])


def test_a_bedroom_keeps_a_way_in_only_beside_free_space_a_circulation_room_can_take():
    from ergoshort.decoding.rules.circulation import Openings
    master = room(M, 0, 0, 100, 0, 100, 90, 0, 90)            # leaves a 10-unit (0.7 m) strip above it
    s = stepped(master, None)
    cells = s.step.close_interior[0]
    assert not Openings.after(s.state, 0, cells, int(M)).beside(cells)
    master = room(M, 0, 0, 100, 0, 100, 40, 0, 40)            # leaves 60 units (4.2 m): a living room fits
    s = stepped(master, None)
    cells = s.step.close_interior[0]
    assert Openings.after(s.state, 0, cells, int(M)).beside(cells)
