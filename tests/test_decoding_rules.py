"""Each rule module of the decoder package on hand-built states (one small case per rule), the
masks writing no state, and the transformers adapter writing the loop's plans."""
import dataclasses

import pytest
import torch

from ergoshort.core import tokens as tk
from ergoshort.decoding import DecoderConfig, PlanState as _PlanState, Prompts, backtrack
from ergoshort.decoding.masks import step_masks
from ergoshort.decoding.rules import capacity, closing, path, preferences, programme, rectangle
from ergoshort.decoding.rules.capacity import Memo
from ergoshort.core.plan import RoomType
from ergoshort.knowledge.programme import Programme
from ergoshort.decoding.room_sizes import RoomSizes
from synthetic import rect

LOOSE = RoomSizes([4] * 13, [2] * 13, "test")


def PlanState(*args, **settings):
    """These cases pin the rules of rule set 8; the plausible programme and the last region have
    their own (`test_plausible.py`)."""
    return _PlanState(*args, **{"plausible": False, "last_region": False, **settings})
LEFT = torch.tensor([300])
ROW = torch.tensor([0])


def written(tokens, sizes=LOOSE, boundary=rect(0, 0, 100, 100), **settings):
    """A hand-stepped state after `tokens` (each asserted allowed)."""
    s = PlanState([boundary], "cpu", sizes, **settings)
    for t in tokens:
        ok, _ = s.allowed(LEFT)
        assert ok[0, t], f"{tk.token_name(t)} was not allowed"
        s.update(torch.tensor([t]))
    return s


def room(t, *xy):
    return [tk.room_token(t)] + [tk.coord_token(v) for v in xy]


def test_a_horizontal_edge_stops_at_an_earlier_room_and_never_left_of_the_start():
    s = written(room(2, 50, 0, 100, 0, 100, 40, 50, 40) + room(0, 10, 0))   # a kitchen at x 50..100
    ends = path.edge_targets(s.state, ROW, path.HORIZONTAL)[0].nonzero().flatten().tolist()
    assert max(ends) == 50 and min(ends) > 10       # up to the kitchen's wall, right of the start


def test_a_vertical_edge_runs_along_free_cells_only_and_is_the_same_rule_on_the_other_axis():
    s = written(room(2, 0, 60, 40, 60, 40, 100, 0, 100) + room(0, 0, 0, 40, 0))   # a kitchen on top
    ends = path.edge_targets(s.state, ROW, path.VERTICAL)[0].nonzero().flatten().tolist()
    assert max(ends) == 60 and 0 not in ends         # up to the kitchen's floor; not back down
    fwd, bwd = path.edge_ends(s.state, ROW, path.VERTICAL)
    assert not bwd.any() and fwd[0, 60] and not fwd[0, 61]


def test_a_vertex_written_again_goes_on_along_the_wall_only_where_the_wall_goes_on():
    s = written(room(0, 0, 0, 40, 0, 40, 0, 100, 0))        # (40, 0) twice: on along y = 0 to x = 100
    assert (int(s.state.path.back_x[0]), int(s.state.path.back2_x[0])) == (40, 0)
    s = written(room(2, 40, 0, 100, 0, 100, 40, 40, 40) + room(0, 0, 0, 40, 0, 40))   # a kitchen ahead
    ok, _ = s.allowed(LEFT)
    assert not ok[0, tk.coord_token(0)] and ok[0, tk.coord_token(40)]   # no length and nowhere on: a turn


def test_a_room_closes_only_around_free_cells_and_takes_its_interior():
    s = written(room(3, 10, 10, 30, 10, 30, 40, 10, 40))
    ok, interiors = closing.close_check(s.state, Memo(), ROW)
    assert ok.tolist() == [True] and int(interiors[0].sum()) == 20 * 30
    s.state.free[0, 20, 20] = False                              # an earlier room inside
    assert closing.close_check(s.state, Memo(), ROW)[0].tolist() == [False]


def test_a_room_closes_no_larger_than_its_types_largest_area():
    capped = RoomSizes([4] * 13, [2] * 13, "test", [20 * 30] * 13)
    s = written(room(3, 10, 10, 30, 10, 30, 40, 10, 40), capped, largest=True)       # 20 x 30 cells
    assert closing.close_check(s.state, Memo(), ROW)[0].tolist() == [True]
    s = written(room(3, 10, 10, 31, 10, 31, 40, 10, 40), capped, largest=True)       # one column more
    assert closing.close_check(s.state, Memo(), ROW)[0].tolist() == [False]
    s = written(room(3, 10, 10, 31, 10, 31, 40, 10, 40), capped, largest=False)
    assert closing.close_check(s.state, Memo(), ROW)[0].tolist() == [True]
    for t, closes in ((2, False), (3, True)):                  # only the kitchen capped
        s = written(room(t, 10, 10, 31, 10, 31, 40, 10, 40), capped, largest=("kitchen",))
        assert closing.close_check(s.state, Memo(), ROW)[0].tolist() == [closes]
    with pytest.raises(ValueError, match="largest: unknown room type 'kitchens'"):
        DecoderConfig().replace(largest=["kitchens"])


def test_a_room_keeps_a_place_for_an_always_there_room_until_the_plan_has_one():
    # the living room needs a 50-square; a second bedroom 60 wide leaves a 40 x 100 strip
    sizes = RoomSizes([2500] + [4] * 12, [50] + [2] * 12, "test")
    wide = room(int(RoomType.SECOND), 0, 0, 60, 0, 60, 100, 0, 100)
    closes = lambda tokens, keep: closing.close_check(
        written(tokens, sizes, plausible=True, keep_always=keep).state, Memo(), ROW)[0].tolist()
    assert closes(wide, True) == [False] and closes(wide, False) == [True]
    assert closes(room(int(RoomType.SECOND), 0, 0, 40, 0, 40, 100, 0, 100), True) == [True]
    # with the living room in, the second bedroom still leaves a place for a bathroom, also
    # always there
    living = room(int(RoomType.LIVING), 40, 0, 100, 0, 100, 100, 40, 100) + [tk.room_token(int(RoomType.SECOND))]
    assert closes(living + [tk.coord_token(v) for v in (0, 0, 40, 0, 40, 100, 0, 100)], False) == [True]
    assert closes(living + [tk.coord_token(v) for v in (0, 0, 40, 0, 40, 100, 0, 100)], True) == [False]
    assert closes(living + [tk.coord_token(v) for v in (0, 0, 30, 0, 30, 100, 0, 100)], True) == [True]


def test_a_row_down_to_its_last_iterations_ends_instead_of_retrying():
    def stuck_with(iterations_left):
        s = written(room(3, 10, 10, 30, 10), last_try=False, backtrack=3)
        backtrack.wind_down(s.state, backtrack.late_rows(s.state, torch.tensor([iterations_left])))
        return s.rollback(ROW).tolist(), int(s.state.retry.backtrack_left[0])
    reserve = backtrack.last_rooms_reserve(DecoderConfig())
    assert stuck_with(reserve + 1) == ([True], 3)
    assert stuck_with(reserve) == ([False], 0)


def test_a_type_fits_where_its_area_and_its_square_do():
    tables = PlanState([rect(0, 0, 100, 100)], "cpu", RoomSizes([100] * 13, [10] * 12 + [20])).state.tables
    free = torch.zeros(1, 256, 256, dtype=torch.bool)
    free[0, :15, :15] = True                                     # 225 cells, a 15-square
    fit = capacity.types_that_fit(free, tables)[0]
    assert fit[:12].all() and not fit[12]                        # wall-in needs a 20-square
    free[0, :15, :15] = False
    free[0, :2, :200] = True                                     # 400 cells but a sliver: nothing fits
    assert not capacity.types_that_fit(free, tables).any()


def test_a_type_fits_only_where_one_region_holds_its_area():
    tables = PlanState([rect(0, 0, 100, 100)], "cpu", RoomSizes([300] * 13, [10] * 13)).state.tables
    free = torch.zeros(1, 256, 256, dtype=torch.bool)
    free[0, :15, :15] = free[0, 20:35, :15] = True          # two 15-squares: 450 cells, 225 each
    assert not capacity.types_that_fit(free, tables).any()
    free[0, 15:20, :15] = True                               # joined into one region
    assert capacity.types_that_fit(free, tables).all()


def test_a_type_fits_only_where_its_area_and_its_square_lie_in_one_region():
    tables = PlanState([rect(0, 0, 100, 100)], "cpu", RoomSizes([300] * 13, [15] * 13)).state.tables
    free = torch.zeros(2, 256, 256, dtype=torch.bool)
    free[:, :15, :15] = True                                 # a 15-square, 225 cells
    free[:, 40:50, :40] = True                               # 400 cells, 10 cells wide
    assert not capacity.types_that_fit(free[:1], tables).any()
    free[1, 15:40, :5] = True                                # joined into one region
    assert capacity.types_that_fit(free, tables).tolist() == [[False] * 13, [True] * 13]
    free[0, 50:55, :40] = True                               # the wide region holds both now
    assert capacity.types_that_fit(free[:1], tables).all()


def test_a_used_up_type_is_masked_and_a_missing_one_comes_first():
    tables = PlanState([rect(0, 0, 100, 100)], "cpu", LOOSE,
                       programme=Programme.parse("bathroom<=1,kitchen>=1")).state.tables
    counts = torch.zeros(1, 13, dtype=torch.long)
    counts[0, RoomType.BATHROOM] = 1
    allowed = programme.programme_types(tables, counts, torch.ones(1, 13, dtype=torch.bool))[0]
    assert allowed.nonzero().flatten().tolist() == [int(RoomType.KITCHEN)]


def test_preferences_narrow_a_mask_but_never_empty_it():
    ok = torch.tensor([[True, True, False]])
    assert preferences.prefer(ok, torch.tensor([[False, True, True]])).tolist() == [[False, True, False]]
    assert preferences.prefer(ok, torch.tensor([[False, False, True]])).tolist() == ok.tolist()


def test_a_room_does_not_start_a_sliver_off_a_wall_while_it_has_another_start():
    s = written([tk.room_token(0)], gap=8)
    xs = s.allowed(LEFT)[0][0, tk.COORD_BASE:].nonzero().flatten().tolist()
    assert 0 in xs and 8 in xs and not set(range(1, 8)) & set(xs)       # at the wall or 8 cells off
    s.update(torch.tensor([tk.coord_token(20)]))
    ys = s.allowed(LEFT)[0][0, tk.COORD_BASE:].nonzero().flatten().tolist()
    assert 0 in ys and 8 in ys and not set(range(1, 8)) & set(ys)


def test_rectangle_mode_offers_only_widths_and_heights_of_a_room_that_fits():
    sizes = RoomSizes([600] * 13, [20] * 13)
    s = written(room(2, 0, 0), sizes=sizes)
    widths = rectangle.rectangle_width(s.state, 0).nonzero().flatten().tolist()
    assert min(widths) == 20 and max(widths) == 100
    s = written(room(2, 0, 0, 20, 0), sizes=sizes)
    heights = rectangle.rectangle_height(s.state, 0).nonzero().flatten().tolist()
    assert min(heights) == 30 and max(heights) == 100            # 600 cells at width 20: 30 high


def _snapshot(state):
    out = {}
    for part in (state, state.path, state.retry):
        for f in dataclasses.fields(part):
            v = getattr(part, f.name)
            if isinstance(v, torch.Tensor):
                out[f"{type(part).__name__}.{f.name}"] = v.clone()
    return out


def test_working_out_the_masks_changes_no_state():
    s = written(room(3, 10, 10, 30, 10, 30, 40, 10, 40), reserve=True, required_first=True)
    before = _snapshot(s.state)
    a = step_masks(s.state, s.memo, LEFT)
    b = step_masks(s.state, s.memo, LEFT)
    after = _snapshot(s.state)
    assert all(torch.equal(before[k], after[k]) for k in before)
    assert torch.equal(a.ok, b.ok) and a.closable.tolist() == b.closable.tolist() == [True]


def test_a_rollback_forbids_the_start_and_prefers_another_type():
    s = written(room(3, 10, 10, 30, 10))
    assert s.rollback(ROW).tolist() == [True]
    assert s.state.retry.forbidden[0, 10, 10] and s.state.retry.banned[0, RoomType.BATHROOM]
    assert not s.state.path.in_room[0] and int(s.state.retry.retries_left[0]) == DecoderConfig().max_retries - 1


def test_the_config_rejects_unknown_settings():
    with pytest.raises(ValueError, match="unknown decoder setting 'reserved'"):
        DecoderConfig().replace(reserved=True)


def test_the_transformers_adapter_writes_the_loops_plans_where_nothing_is_rolled_back():
    from transformers import LogitsProcessorList

    from ergoshort.decoding.processor import ConstrainedProcessor
    from ergoshort.apps.demo import demo_prompts
    from ergoshort.generation.generate import generate_ids
    from ergoshort.training.model import load_model
    model = load_model("ce")
    compared = 0
    for p in demo_prompts():
        ids = tk.encode_ids(p, rooms=False, eos=False)
        stats: dict = {}
        ours = generate_ids(model, Prompts([ids], [list(p.boundary)]), "constrained", stats=stats)[0]
        if stats["rolled_back"][0] or stats["given_back"][0]:
            continue
        proc = ConstrainedProcessor([list(p.boundary)], prompt_length=len(ids))
        theirs = model.generate(torch.tensor([ids]), logits_processor=LogitsProcessorList([proc]), do_sample=False,
                                max_length=tk.CONTEXT_LENGTH, eos_token_id=tk.EOS, pad_token_id=tk.PAD)[0].tolist()
        assert theirs == ours
        compared += 1
    assert compared >= 3


def test_the_decoder_package_stays_in_small_pieces():
    import ast
    from pathlib import Path

    import ergoshort.decoding as pkg
    long = []
    for f in Path(pkg.__file__).parent.rglob("*.py"):
        for node in ast.walk(ast.parse(f.read_text())):
            size = getattr(node, "end_lineno", 0) - getattr(node, "lineno", 0) + 1
            if (isinstance(node, ast.FunctionDef) and size > 60) or (isinstance(node, ast.ClassDef) and size > 250):
                long.append(f"{f.name}:{node.name} ({size} lines)")
    assert not long, f"split these: {long}"


def test_the_decoders_reference_stays_a_reference():
    """docs/decoding.md describes the rules as they are, in at most a third of the 5,479 words
    it had when it told the history of versions (that history is in git; release notes: docs/changelog.md)."""
    from pathlib import Path
    text = (Path(__file__).resolve().parents[1] / "docs" / "decoding.md").read_text()
    assert len(text.split()) <= 5479 // 3, "trim docs/decoding.md: what changed belongs in docs/changelog.md and git history"
    assert "version 2" not in text.lower() and "v2" not in text.split()


def test_the_release_notes_stay_release_notes():
    """docs/changelog.md says what changed for a user, per version; the measurements' history is
    in git."""
    from pathlib import Path
    text = (Path(__file__).resolve().parent.parent / "docs" / "changelog.md").read_text()
    assert len(text.split()) <= 1500, "trim docs/changelog.md to what changed for a user"
    assert text.count("\n## ") >= 5
