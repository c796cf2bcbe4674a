import json
import random

import pytest

from ergoshort.core.plan import (METRES_PER_UNIT, PlanError, RoomType, canonical_polygon, read_jsonl,
                                 signed_area2, write_jsonl)
from synthetic import guillotine_plan, l_shaped_plan


def test_room_types_follow_rplan_order_and_paper_colours():
    assert [t.value for t in RoomType] == list(range(13))
    assert RoomType(3).label == "bathroom" and RoomType.ENTRANCE == 10
    assert all(len(t.color) == 7 and t.color.startswith("#") for t in RoomType)
    assert len({t.color for t in RoomType}) == 13


def test_canonical_polygon_orientation_start_and_closing_vertex():
    sq = [(5, 5), (5, 0), (0, 0), (0, 5), (5, 5)]          # negative orientation, closed
    c = canonical_polygon(sq)
    assert c[0] == (0, 0) and len(c) == 4 and signed_area2(c) > 0
    assert canonical_polygon(c) == c


def test_shapely_in_grid_and_metres():
    p = l_shaped_plan()
    assert p.boundary_polygon().area == 100 * 40 + 60 * 60
    assert p.boundary_polygon("m").area == pytest.approx((100 * 40 + 60 * 60) * METRES_PER_UNIT ** 2)
    assert sum(r.area for r in p.room_polygons()) == p.boundary_polygon().area
    with pytest.raises(ValueError, match="unit"):
        p.boundary_polygon("ft")


def test_jsonl_round_trip_and_atomic_write(tmp_path):
    plans = [guillotine_plan(random.Random(i), pid=str(i)) for i in range(20)]
    path = write_jsonl(tmp_path / "p.jsonl", plans)
    assert read_jsonl(path) == plans
    assert not [f for f in tmp_path.iterdir() if f.name.startswith(".")]   # no temp file left


@pytest.mark.parametrize("mutate, message", [
    (lambda d: d["boundary"][0].__setitem__(0, 1.5), "non-integer coordinate 1.5"),
    (lambda d: d["boundary"][0].__setitem__(0, 300), "outside the grid"),
    (lambda d: d["rooms"][0].__setitem__("polygon", [[0, 0], [1, 1]]), "has 2 vertices"),
    (lambda d: d["rooms"][0].__setitem__("type", 13), "unknown room type 13"),
    (lambda d: d.__setitem__("door", [[0, 0]]), "front door must be two points"),
    (lambda d: d.__setitem__("door", [[0, 0], [1, 1], [2, 2]]), "front door must be two points"),
    (lambda d: d.pop("boundary"), "missing key 'boundary'"),
])
def test_validation_names_the_problem_the_plan_and_the_file(tmp_path, mutate, message):
    d = l_shaped_plan("bad7").to_dict()
    mutate(d)
    f = tmp_path / "bad.jsonl"
    f.write_text(json.dumps(l_shaped_plan("ok").to_dict()) + "\n" + json.dumps(d) + "\n")
    with pytest.raises(PlanError) as e:
        read_jsonl(f)
    assert message in str(e.value) and "bad7" in str(e.value) and f"{f}:2" in str(e.value)
    errors = []
    assert len(read_jsonl(f, skip_errors=True, errors=errors)) == 1 and len(errors) == 1


def test_malformed_json_line_is_reported_with_its_line(tmp_path):
    f = tmp_path / "m.jsonl"
    f.write_text("{not json\n")
    with pytest.raises(PlanError, match=r"m.jsonl:1: malformed JSON"):
        read_jsonl(f)


def test_generated_error_lines_are_skippable(tmp_path):
    f = tmp_path / "g.jsonl"
    f.write_text(json.dumps({"id": "4", "error": "missing_eos"}) + "\n" + json.dumps(l_shaped_plan().to_dict()) + "\n")
    errs = []
    assert len(read_jsonl(f, skip_errors=True, errors=errs)) == 1
    assert "did not parse" in errs[0]


def test_every_room_type_is_told_apart_with_and_without_colour_blindness():
    from ergoshort.evaluation.fid import RASTER_COLORS
    from ergoshort.io.cvd import hex_rgb, min_distance, srgb_to_lab
    palette = hex_rgb([t.color for t in RoomType])
    assert min_distance(palette) >= 15          # CIELAB ΔE, typical vision and three simulated deficiencies
    assert min_distance(hex_rgb(RASTER_COLORS)) < 5      # the palette before: master and bathroom alike
    assert srgb_to_lab(palette)[:, 0].min() >= 55        # black labels stay readable
