"""Interior doors placed from the access graph: a tree from the front door's room, private
rooms off circulation, an en-suite through its bedroom, each door on a shared wall, clear of
its corners; and drawn."""
import math

import matplotlib
import shapely

from ergoshort.knowledge.doors import CLEAR_M, WIDTH_M, door_on, door_tree, interior_doors
from ergoshort.core.plan import METRES_PER_UNIT, RoomType
from synthetic import rect_plan

matplotlib.use("Agg")
L, M, K, B, S = RoomType.LIVING, RoomType.MASTER, RoomType.KITCHEN, RoomType.BATHROOM, RoomType.SECOND
# living on the left with the front door; master, kitchen and an en-suite bathroom (off the master) on the right
FLAT = [(L, (0, 0, 150, 250)), (M, (150, 0, 250, 150)), (K, (150, 150, 200, 250)), (B, (200, 150, 250, 250))]
DOOR = ((0, 100), (0, 115))


def test_doors_reach_every_room_private_ones_from_circulation_the_ensuite_through_its_bedroom():
    plan = rect_plan(*FLAT, door=DOOR)
    assert door_tree(plan) == [(0, 1), (0, 2), (1, 3)]
    # a bathroom beside the kitchen alone is reached through it, last
    off_kitchen = rect_plan((L, (0, 0, 150, 250)), (K, (150, 0, 250, 200)), (B, (200, 200, 250, 250)), door=DOOR)
    assert door_tree(off_kitchen) == [(0, 1), (1, 2)]
    # a room that no wall a door fits in reaches gets none
    closet = rect_plan((L, (0, 0, 150, 250)), (S, (150, 240, 160, 250)), door=DOOR)
    assert door_tree(closet) == []


def test_each_door_lies_on_the_wall_its_rooms_share_clear_of_the_corners():
    plan = rect_plan(*FLAT, door=DOOR)
    doors = interior_doors(plan)
    assert [d.rooms for d in doors] == [(0, 1), (0, 2), (1, 3)]
    for d in doors:
        assert math.isclose(d.width_m, WIDTH_M, abs_tol=1e-9)
        i, j = d.rooms
        wall = shapely.Polygon(plan.rooms[i].polygon).exterior.intersection(shapely.Polygon(plan.rooms[j].polygon).exterior)
        opening = shapely.LineString([d.a, d.b])
        assert wall.buffer(1e-6).contains(opening)
        ends = shapely.MultiPoint(list(wall.coords) if wall.geom_type == "LineString" else [])
        assert opening.distance(ends) >= CLEAR_M / METRES_PER_UNIT - 1e-6
    # a wall piece shorter than the door with its clearances: the door is centred, as wide as the piece
    a, b = door_on((0.0, 0.0), (12.0, 0.0))
    assert (a, b) == ((0.0, 0.0), (12.0, 0.0))
    a, b = door_on((0.0, 0.0), (0.0, 100.0))
    assert math.isclose(a[1] + b[1], 100.0) and math.isclose(b[1] - a[1], WIDTH_M / METRES_PER_UNIT)


def test_a_plan_is_drawn_with_its_doors_as_gaps_in_the_walls():
    from ergoshort.io.draw import draw_plan
    plan = rect_plan(*FLAT, door=DOOR)
    with_doors, without = draw_plan(plan), draw_plan(plan, doors=False)
    # each door: the gap, the leaf and its arc
    assert len(with_doors.lines) - len(without.lines) == 3 * len(interior_doors(plan))


def test_every_export_carries_the_interior_doors_and_reads_back_with_its_front_door(tmp_path):
    import json

    import pytest
    from ergoshort.io.export import export_plans
    from ergoshort.io.importer import read_outline
    plan = rect_plan(*FLAT, door=DOOR)
    n = len(interior_doors(plan))
    svg = export_plans([plan], tmp_path / "svg", "svg")[0].read_text()
    assert svg.count('class="interior-door"') == n
    geo = json.loads(export_plans([plan], tmp_path / "geojson", "geojson")[0].read_text())
    assert sorted(f["properties"]["rooms"] for f in geo["features"] if f["properties"]["kind"] == "interior door") \
        == sorted(list(d.rooms) for d in interior_doors(plan))
    formats = ["svg", "geojson"]
    if pytest.importorskip("ezdxf"):
        import ezdxf
        dxf = export_plans([plan], tmp_path / "dxf", "dxf")[0]
        assert len(ezdxf.readfile(dxf).modelspace().query("LINE[layer=='INTERIOR_DOORS']")) == n
        formats.append("dxf")
    for fmt in formats:            # the front door is still the one the readers find
        f = next((tmp_path / fmt).iterdir())
        assert read_outline(f).door is not None
