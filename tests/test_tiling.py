"""The tiling rules on hand-built states: a closing room takes the leftovers it makes that no
room can take, a region a room could take is left to one, and every region a room can take
becomes one before the plan ends."""
import numpy as np
import torch

from ergoshort.core import tokens as tk
from ergoshort.decoding.rules import tiling
from ergoshort.decoding.state import CLOSE, CLOSE_LAST
from ergoshort.core.plan import RoomType
from ergoshort.decoding.room_sizes import RoomSizes
from test_decoding_rules import room, written as rule_set_8_written
from test_plausible import BOX, LEFT, limits, written

EOS = torch.tensor([tk.EOS])


def write_forced(s, first: int, ends_with: int):
    """Step row 0 of `s` through the room the tiling rules forced on it, `first` its type's
    token: each step allows exactly its next token, up to the close."""
    tok = torch.tensor([first])
    for _ in range(2 * 40 + 2):                   # a room's tokens: at most 40 vertices
        s.update(tok)
        s.allowed(LEFT)
        s.force_rooms()
        assert not s.step.stuck[0]
        if s.state.retry.forced[0] == [ends_with]:
            assert s.closable[0] and not s.step.ok[0, tk.COORD_BASE:].any()   # it closes here
            return
        assert s.step.ok[0].sum() == 1
        tok = s.step.ok[0].nonzero()[0]
    raise AssertionError(f"the forced room never reached {ends_with}")


def test_a_closing_room_takes_the_strip_it_would_leave_beside_the_wall():
    kitchen_on_top = room(RoomType.KITCHEN, 0, 50, 100, 50, 100, 100, 0, 100)
    s = written(kitchen_on_top + room(RoomType.LIVING, 0, 0, 96, 0, 96, 50, 0, 50))   # 4 cells short of the wall
    s.allowed(LEFT)
    assert s.closable[0]
    grown = s.grow_rooms(EOS, LEFT)
    assert grown == {0: (tk.room_token(RoomType.LIVING), 1)}
    outline = [tk.COORD_BASE + c for c in (0, 0, 100, 0, 100, 50, 0, 50)]
    assert s.state.retry.forced[0] == [tk.room_token(RoomType.LIVING)] + outline + [CLOSE]
    assert not s.state.path.in_room[0]                      # the room as written is dropped
    write_forced(s, grown[0][0], CLOSE)
    s.update(EOS)
    assert not s.state.free.any() and int(s.state.counts[0, RoomType.LIVING]) == 1


def test_a_room_grown_into_a_strip_no_room_can_take_may_pass_its_types_largest_area():
    capped = RoomSizes([4] * len(RoomType), [2] * len(RoomType), "test", [96 * 50] * len(RoomType))
    tokens = room(RoomType.KITCHEN, 0, 50, 100, 50, 100, 100, 0, 100) + room(RoomType.LIVING, 0, 0, 96, 0, 96, 50, 0, 50)
    s = rule_set_8_written(tokens, capped, BOX, plausible=True, last_region=True, plausible_programme=limits(),
                           largest=("living",))                       # the living room at its largest
    s.allowed(LEFT)
    assert s.closable[0]
    assert s.grow_rooms(EOS, LEFT) == {0: (tk.room_token(RoomType.LIVING), 1)}


def test_a_strip_the_closing_room_cannot_take_goes_to_the_room_before_it():
    kitchen = room(RoomType.KITCHEN, 0, 0, 50, 0, 50, 90, 0, 90)              # 10 cells short of the top wall
    living = room(RoomType.LIVING, 50, 0, 100, 0, 100, 100, 50, 100)         # with the strip: a narrow arm
    s = written(kitchen + living)
    s.allowed(LEFT)
    assert s.grow_rooms(EOS, LEFT) == {}   # no sequence: nothing before it grows
    grown = s.grow_rooms(EOS, LEFT, lambda r: [kitchen, living])
    assert grown == {0: (tk.room_token(RoomType.KITCHEN), 2)}
    outline = [tk.COORD_BASE + c for c in (0, 0, 50, 0, 50, 100, 0, 100)]
    assert s.state.retry.forced[0] == [tk.room_token(RoomType.KITCHEN)] + outline + living + [CLOSE]
    assert int(s.state.counts[0].sum()) == 0 and not s.state.path.in_room[0]   # both written again
    write_forced(s, grown[0][0], CLOSE)
    s.update(EOS)
    assert not s.state.free.any()
    assert int(s.state.counts[0, RoomType.KITCHEN]) == int(s.state.counts[0, RoomType.LIVING]) == 1


def test_a_room_written_again_that_can_no_longer_close_where_its_outline_ends_is_stuck():
    s = written(room(RoomType.KITCHEN, 0, 0, 50, 0, 50, 40))             # two vertices: it cannot close
    s.state.retry.forced[0] = [tk.room_token(RoomType.LIVING)]           # the next room's type would close it
    s.allowed(LEFT)
    s.force_rooms()
    assert s.step.stuck[0] and not s.state.retry.forced[0]


def test_a_region_a_room_could_take_is_left_for_one():
    s = written(room(RoomType.LIVING, 0, 0, 100, 0, 100, 50, 0, 50))      # leaves a 100 x 50 region
    s.allowed(LEFT)
    assert s.grow_rooms(EOS, LEFT) == {}
    assert not s.state.retry.forced[0] and s.state.path.in_room[0]


def test_the_plans_last_room_grows_into_a_strip_left_beside_it():
    s = written(room(RoomType.KITCHEN, 0, 50, 100, 50, 100, 70, 0, 70)      # a band, free space above it
                + room(RoomType.LIVING, 0, 0, 96, 0, 96, 50, 0, 50) + [tk.room_token(RoomType.BATHROOM)])
    s.state.path.leave(torch.tensor([0]))            # the bathroom, not begun, goes: the plan ends
    s.allowed(LEFT)
    assert int(s.state.free[0, :50].sum()) == 4 * 50     # the strip the living room left
    assert s.grow_rooms(EOS, LEFT) == {0: (tk.room_token(RoomType.LIVING), 1)}
    assert int(s.state.counts[0, RoomType.LIVING]) == 0            # given back, to be written grown
    write_forced(s, tk.room_token(RoomType.LIVING), CLOSE)
    s.update(EOS)
    assert not s.state.free[0, :50].any() and int(s.state.counts[0, RoomType.LIVING]) == 1


def test_every_region_a_room_can_take_becomes_one_before_the_plan_ends():
    across = (room(RoomType.BATHROOM, 0, 40, 20, 40, 20, 60, 0, 60) + room(RoomType.MASTER, 20, 40, 40, 40, 40, 60, 20, 60)
              + room(RoomType.KITCHEN, 40, 40, 100, 40, 100, 60, 40, 60))
    s = written(across)                                      # two regions, below and above
    s.allowed(LEFT)
    tok = s.last_rooms(EOS, torch.zeros(1, tk.VOCAB_SIZE), LEFT)
    assert int(tok[0]) == tk.room_token(RoomType.LIVING)
    write_forced(s, int(tok[0]), CLOSE_LAST)
    tok = s.last_rooms(EOS, torch.zeros(1, tk.VOCAB_SIZE), LEFT)
    assert tk.is_room_type(tok)[0]                           # the other region, as the next room
    write_forced(s, int(tok[0]), CLOSE_LAST)
    s.update(EOS)
    assert not s.state.free.any() and int(s.state.n_rooms[0]) == 5


def test_a_strip_is_not_a_room_however_long():
    from ergoshort.decoding.config import DecoderConfig
    from ergoshort.decoding.state import Tables
    t = Tables.build(DecoderConfig(), "cpu")
    every = torch.ones(len(t.min_area), dtype=torch.bool)
    strip = np.zeros((20, 250), bool)
    strip[1:1 + tiling.PASSAGE - 1, 1:249] = True           # one cell short of a passage, 17 m long
    assert not tiling.takeable(strip, ~strip, every, t)
    strip[1:1 + tiling.PASSAGE + 5, 1:249] = True
    assert tiling.takeable(strip, ~strip, every, t)


def test_a_plan_the_decoder_could_not_tile_says_so_beside_the_plan():
    import pytest

    from ergoshort.generation.generate import flag_flaws
    from ergoshort.core.plan import Generated
    from test_plausible import plan_of
    from synthetic import rect
    strip_left = plan_of((RoomType.LIVING, rect(0, 0, 96, 50)), (RoomType.BATHROOM, rect(0, 50, 96, 100))).replace(id="a")
    tiled = plan_of((RoomType.LIVING, rect(0, 0, 100, 50)), (RoomType.BATHROOM, rect(0, 50, 30, 100)),
                    (RoomType.KITCHEN, rect(30, 50, 60, 100)), (RoomType.SECOND, rect(60, 50, 100, 100))).replace(id="b")
    flagged, fine = flag_flaws([Generated("a", strip_left), Generated("b", tiled)])
    assert flagged.code == "uncovered" and flagged.plan == strip_left and "4.0% of the boundary" in flagged.error
    assert fine.error is None
    assert Generated.from_dict(flagged.to_dict()) == flagged           # on disk: the plan's line and its error
    with pytest.raises(ValueError, match="may carry only"):
        Generated("c", tiled, "missing_eos: cut off")


def test_an_implausible_plan_says_why_beside_the_plan_unless_the_users_programme_asked_for_it():
    from ergoshort.generation.generate import flag_flaws
    from ergoshort.core.plan import Generated
    from ergoshort.knowledge.programme import Programme
    from test_plausible import plan_of
    from synthetic import rect
    inside = plan_of((RoomType.SECOND, rect(0, 0, 100, 40)), (RoomType.BATHROOM, rect(0, 40, 40, 60)),
                     (RoomType.BALCONY, rect(40, 40, 60, 60)), (RoomType.KITCHEN, rect(60, 40, 100, 60)),
                     (RoomType.MASTER, rect(0, 60, 100, 100))).replace(id="a")
    gap = plan_of((RoomType.SECOND, rect(0, 0, 96, 100))).replace(id="b")
    flagged, both = flag_flaws([Generated("a", inside), Generated("b", gap)])
    assert flagged.error == "implausible: no living room, balcony 2 has no outside wall" and flagged.plan == inside
    assert both.flaws == ("uncovered", "implausible", "lacking")
    assert both.error.endswith("implausible: no living room, no bathroom; lacking: no kitchen")   # the bathroom once
    assert Generated.from_dict(both.to_dict()) == both
    asked, = flag_flaws([Generated("b", gap)], Programme.parse("living=0"))
    assert asked.error.endswith("implausible: no bathroom; lacking: no kitchen")   # the programme names the living room
    no_bedroom = plan_of((RoomType.LIVING, rect(0, 0, 50, 100)), (RoomType.KITCHEN, rect(50, 0, 100, 50)),
                         (RoomType.BATHROOM, rect(50, 50, 100, 100)))
    lacking, = flag_flaws([Generated("c", no_bedroom)])
    assert lacking.error == "lacking: no sleeping room" and lacking.flaws == ("lacking",)
    assert flag_flaws([Generated("c", no_bedroom)], Programme.parse("second=0"))[0].error is None


def test_constrained_records_say_uncovered_exactly_where_the_plan_does_not_tile():
    from ergoshort.apps.demo import demo_prompts
    from ergoshort.generation.generate import generate
    from ergoshort.evaluation.metrics import plan_geometry
    from ergoshort.training.model import load_model
    recs = generate(load_model("ce"), demo_prompts(), decoding="constrained", progress=False, tile=False,
                    last_region=False)
    covered = [g.fully_covered for g in plan_geometry([r.plan for r in recs])]
    assert ["uncovered" in r.flaws for r in recs] == [not c for c in covered]
    assert not all(covered)                  # without the tiling rules some demo plan leaves a gap


def test_a_last_region_two_lacking_rooms_need_gives_one_a_corner_rectangle_and_the_rest_to_the_other():
    from ergoshort.decoding.room_sizes import RoomSizes
    from test_decoding_rules import written as stepped
    from test_plausible import BOX, limits
    n = len(RoomType)
    sizes = RoomSizes([300] * n, [2] * n, "test", [40000 if t == RoomType.LIVING else 1200 for t in RoomType])
    s = stepped(room(RoomType.MASTER, 0, 0, 20, 0, 20, 100, 0, 100), sizes, BOX, plausible=True, last_region=True,
                plausible_programme=limits())                # lacking: a living room, a kitchen, a bathroom
    written_types = []
    for _ in range(3):
        s.allowed(LEFT)
        tok = s.last_rooms(EOS, torch.zeros(1, tk.VOCAB_SIZE), LEFT)
        written_types.append(RoomType(int(tok[0]) - tk.ROOM_BASE))
        xy = [v - tk.COORD_BASE for v in s.state.retry.forced[0][1:-1]]
        write_forced(s, int(tok[0]), CLOSE_LAST)
        if len(written_types) < 3:                           # a carved room: a rectangle of the typical area
            (x0, y0), (x1, _), (_, y1) = xy[0:2], xy[2:4], xy[4:6]
            assert len(xy) == 8 and 600 <= (x1 - x0) * (y1 - y0) <= 660      # typical: 600
    s.update(EOS)
    assert written_types[2] == RoomType.LIVING and set(written_types[:2]) == {RoomType.KITCHEN, RoomType.BATHROOM}
    assert not s.state.free.any()


def test_a_last_region_is_not_forced_on_a_room_whose_close_would_take_a_kept_place():
    from ergoshort.decoding.room_sizes import RoomSizes
    from test_decoding_rules import written as stepped
    from test_plausible import BOX, limits
    n = len(RoomType)
    big = RoomSizes([3000 if t == RoomType.LIVING else 4 for t in RoomType], [2] * n, "test")
    s = stepped(room(RoomType.MASTER, 0, 0, 20, 0, 20, 100, 0, 100), big, BOX, plausible=True, last_region=True,
                keep_always=True, plausible_programme=limits(always=(RoomType.LIVING, RoomType.BATHROOM)))
    s.allowed(LEFT)
    s.state.free[0, :, 20:] = False
    s.state.free[0, :60, 20:70] = True                      # room for one of the two, not for both
    tok = s.last_rooms(EOS, torch.zeros(1, tk.VOCAB_SIZE), LEFT)
    assert int(tok[0]) == tk.EOS and not s.state.retry.forced[0]


def test_a_row_down_to_its_last_iterations_writes_its_region_instead_of_starting_a_room():
    s = written(room(RoomType.KITCHEN, 0, 0, 100, 0, 100, 40, 0, 40) + room(RoomType.BATHROOM, 50, 40, 100, 40, 100, 70, 50, 70)
                + room(RoomType.MASTER, 50, 70, 100, 70, 100, 100, 50, 100))
    s.allowed(LEFT)
    study = torch.tensor([tk.room_token(RoomType.STUDY)])
    args = (study, torch.zeros(1, tk.VOCAB_SIZE), LEFT)
    assert int(s.last_rooms(*args, late=torch.tensor([False]))[0]) == tk.room_token(RoomType.STUDY)
    assert not s.state.retry.forced[0]
    assert int(s.last_rooms(*args, late=torch.tensor([True]))[0]) == tk.room_token(RoomType.LIVING)
    write_forced(s, tk.room_token(RoomType.LIVING), CLOSE_LAST)
    s.update(EOS)
    assert not s.state.free.any()


def test_before_any_room_is_given_back_only_a_plan_lacking_no_required_room_writes_its_last_region():
    ends_without_living = written(room(RoomType.KITCHEN, 0, 0, 100, 0, 100, 40, 0, 40)
                                  + room(RoomType.BATHROOM, 50, 40, 100, 40, 100, 70, 50, 70)
                                  + room(RoomType.MASTER, 50, 70, 100, 70, 100, 100, 50, 100))
    ends_without_bathroom = written(room(RoomType.KITCHEN, 0, 0, 100, 0, 100, 40, 0, 40)
                                    + room(RoomType.MASTER, 50, 40, 100, 40, 100, 100, 50, 100))
    for s, written_now in ((ends_without_living, True), (ends_without_bathroom, False)):
        s.allowed(LEFT)
        tok = s.last_rooms(EOS, torch.zeros(1, tk.VOCAB_SIZE), LEFT, lacking=False)
        assert (int(tok[0]) != tk.EOS) == written_now and bool(s.state.retry.forced[0]) == written_now


def test_before_any_room_is_given_back_a_region_with_a_narrow_space_is_left_to_the_model():
    s = written(room(RoomType.KITCHEN, 0, 0, 100, 0, 100, 40, 0, 40) + room(RoomType.BATHROOM, 60, 40, 100, 40, 100, 70, 60, 70)
                + room(RoomType.MASTER, 60, 70, 100, 70, 100, 100, 60, 100)
                + room(RoomType.SECOND, 0, 70, 50, 70, 50, 100, 0, 100))    # a 0.7 m slot between the bedrooms
    s.allowed(LEFT)
    args = (EOS, torch.zeros(1, tk.VOCAB_SIZE), LEFT)
    assert int(s.last_rooms(*args, lacking=False)[0]) == tk.EOS
    assert int(s.last_rooms(*args)[0]) == tk.room_token(RoomType.LIVING)    # at the very end, it is taken



# a strip 10 high (under a passage) above the master room and the space beside it: one free
# region, a room there would have the strip's narrow end
NARROW_L = (room(RoomType.LIVING, 0, 0, 50, 0, 50, 100, 0, 100) + room(RoomType.BATHROOM, 50, 30, 100, 30, 100, 50, 50, 50)
            + room(RoomType.MASTER, 70, 60, 100, 60, 100, 100, 70, 100))


def test_a_region_a_last_room_would_take_only_with_a_narrow_space_goes_to_the_room_beside_it():
    kitchen = room(RoomType.KITCHEN, 50, 0, 100, 0, 100, 30, 50, 30)
    s = written(NARROW_L + kitchen)
    s.allowed(LEFT)
    rooms = [NARROW_L[:9], NARROW_L[9:18], NARROW_L[18:], kitchen]
    assert s.last_rooms(EOS, torch.zeros(1, tk.VOCAB_SIZE), LEFT)[0] == tk.EOS
    assert s.grow_rooms(EOS, LEFT) == {}   # no sequence: nothing before it grows
    grown = s.grow_rooms(EOS, LEFT, lambda r: rooms)
    assert grown == {0: (tk.room_token(RoomType.MASTER), 2)}            # the master room, and the kitchen again
    outline = [tk.COORD_BASE + c for c in (50, 50, 100, 50, 100, 100, 50, 100)]
    assert s.state.retry.forced[0] == [tk.room_token(RoomType.MASTER)] + outline + kitchen + [CLOSE]
    write_forced(s, grown[0][0], CLOSE)
    s.update(EOS)
    assert not s.state.free.any() and int(s.state.n_rooms[0]) == 4


def test_a_narrow_region_is_left_to_the_give_back_while_the_plan_lacks_a_room():
    s = written(NARROW_L)                          # no kitchen
    s.allowed(LEFT)
    counts = s.state.counts[0] + torch.eye(len(RoomType), dtype=torch.long)[RoomType.MASTER]   # the master closing
    assert tiling.narrow_last_regions(s.state, s.state.free[0] & ~s.step.close_interior[0], counts) == []
