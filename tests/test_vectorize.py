import numpy as np
import pytest
from shapely.geometry import Polygon
from shapely.ops import unary_union

from data_prep.readers import (EXTERIOR_WALL, FRONT_DOOR, INTERIOR_WALL, OUTSIDE, SourceError,
                               colour_to_categories, open_source, raw_to_categories)
from data_prep.vectorize import Rejected, outline, vectorise
from ergoshort.core.plan import RoomType


def apartment(x0=40, y0=40, x1=200, y1=180, wall=3):
    """Category map with a `wall`-thick exterior ring around the interior [x0, x1) x [y0, y1)."""
    cat = np.full((256, 256), OUTSIDE, np.uint8)
    cat[y0 - wall:y1 + wall, x0 - wall:x1 + wall] = EXTERIOR_WALL
    cat[y0:y1, x0:x1] = INTERIOR_WALL
    return cat


def two_rooms(cat, split_x, left, right, wall=3, box=(40, 40, 200, 180)):
    x0, y0, x1, y1 = box
    cat[y0:y1, x0:split_x] = left
    cat[y0:y1, split_x + wall:x1] = right
    return cat


def tiles_exactly(plan):
    b = Polygon(plan.boundary)
    rooms = [Polygon(r.polygon) for r in plan.rooms]
    assert all(r.is_valid for r in rooms) and b.is_valid
    assert sum(r.area for r in rooms) == pytest.approx(b.area)
    assert unary_union(rooms).symmetric_difference(b).area == pytest.approx(0)


def with_door(cat, side, box=(40, 40, 200, 180), wall=3, at=(100, 112)):
    x0, y0, x1, y1 = box
    a, b = at
    if side == "top":
        cat[y0 - wall:y0, a:b] = FRONT_DOOR
    elif side == "bottom":
        cat[y1:y1 + wall, a:b] = FRONT_DOOR
    elif side == "left":
        cat[a:b, x0 - wall:x0] = FRONT_DOOR
    else:
        cat[a:b, x1:x1 + wall] = FRONT_DOOR
    return cat


def test_two_rooms_of_one_type_side_by_side_are_split_at_the_wall_middle():
    cat = two_rooms(apartment(), 100, RoomType.BATHROOM, RoomType.BATHROOM)
    cat[40:180, 167:170] = INTERIOR_WALL
    cat[40:180, 170:200] = RoomType.KITCHEN
    p = vectorise(with_door(cat, "top"), "t")
    baths = p.rooms_of(RoomType.BATHROOM)
    assert len(baths) == 2
    # the wall occupies x in [100, 103): 2 pixels go left, 1 right -> split at x = 102
    assert Polygon(baths[0].polygon).bounds == (40, 40, 102, 180)
    tiles_exactly(p)


@pytest.mark.parametrize("side, expected", [
    ("top", ((100, 40), (112, 40))), ("bottom", ((100, 180), (112, 180))),
    ("left", ((40, 100), (40, 112))), ("right", ((200, 100), (200, 112))),
])
def test_front_door_on_each_side(side, expected):
    cat = two_rooms(apartment(), 100, RoomType.BATHROOM, RoomType.KITCHEN)
    p = vectorise(with_door(cat, side), "d")
    assert p.door.points == expected
    assert Polygon(p.boundary).exterior.distance(p.door_segment()) == 0


def test_l_shaped_room_is_traced_without_redundant_vertices():
    cat = apartment()
    cat[40:180, 40:200] = RoomType.LIVING
    cat[40:100, 120:123] = INTERIOR_WALL          # a kitchen cut out of the top-right corner
    cat[100:103, 120:200] = INTERIOR_WALL
    cat[40:100, 123:200] = RoomType.KITCHEN
    cat[150:180, 40:60] = RoomType.BATHROOM
    p = vectorise(with_door(cat, "left"), "L")
    living = p.rooms_of(RoomType.LIVING)[0]
    assert len(living.polygon) == 8    # L-shape minus a bathroom notch: 8 corners, no collinear ones
    for (xa, ya), (xb, yb), (xc, yc) in zip(living.polygon, living.polygon[1:] + living.polygon[:1],
                                            living.polygon[2:] + living.polygon[:2]):
        assert (xb - xa) * (yc - yb) - (yb - ya) * (xc - xb) != 0
    tiles_exactly(p)


def test_speck_merges_into_its_neighbour():
    cat = two_rooms(apartment(), 100, RoomType.BATHROOM, RoomType.KITCHEN)
    cat[120:122, 150:152] = RoomType.BALCONY       # 4 pixels of noise inside the kitchen
    p = vectorise(with_door(cat, "top"), "s")
    assert not p.rooms_of(RoomType.BALCONY) and len(p.rooms) == 2
    tiles_exactly(p)


def test_room_inside_another_is_dropped():
    cat = two_rooms(apartment(), 100, RoomType.BATHROOM, RoomType.KITCHEN)
    cat[120:140, 150:170] = RoomType.STORAGE        # storage floating inside the kitchen
    with pytest.raises(Rejected) as e:
        vectorise(with_door(cat, "top"), "h")
    assert e.value.reason == "room_inside_another"


@pytest.mark.parametrize("build, reason", [
    (lambda c: c, "no_front_door"),
    (lambda c: with_door(c, "top") if False else _door_away(c), "zero_width_door"),
    (lambda c: with_door(_fill(c, RoomType.KITCHEN, RoomType.LIVING), "top"), "no_bathroom"),
])
def test_filters_name_their_reason(build, reason):
    cat = two_rooms(apartment(), 100, RoomType.BATHROOM, RoomType.KITCHEN)
    with pytest.raises(Rejected) as e:
        vectorise(build(cat), "f")
    assert e.value.reason == reason


def _fill(cat, a, b):
    return two_rooms(cat, 100, a, b)


def _door_away(cat):
    cat[10:12, 10:14] = FRONT_DOOR     # door pixels far from the interior
    return cat


def test_too_long_sequences_are_dropped():
    cat = apartment()
    cat[40:180, 40:200] = RoomType.LIVING
    for k in range(40):                # a saw-toothed kitchen: many vertices
        cat[40:60 + (k % 2) * 6, 40 + 4 * k:44 + 4 * k] = RoomType.KITCHEN
    cat[150:180, 180:200] = RoomType.BATHROOM
    with pytest.raises(Rejected) as e:
        vectorise(with_door(cat, "bottom"), "long", max_tokens=100)
    assert e.value.reason == "too_long"


def test_outline_rejects_pinches_and_holes():
    m = np.zeros((5, 5), bool)
    m[1, 1] = m[2, 2] = True
    with pytest.raises(Rejected, match="pinch"):
        outline(m)
    ring = np.zeros((6, 6), bool)
    ring[1:5, 1:5] = True
    ring[2:4, 2:4] = False
    with pytest.raises(Rejected) as e:
        outline(ring)
    assert e.value.reason == "hole"


def test_unknown_colour_names_file_pixel_and_value():
    rgb = np.full((4, 4, 3), 255, np.uint8)
    rgb[2, 3] = (1, 2, 3)
    with pytest.raises(SourceError, match=r"plan9.png: pixel \(x=3, y=2\) has colour \(1, 2, 3\)"):
        colour_to_categories(rgb, "plan9.png")


def test_raw_category_out_of_range():
    rgba = np.zeros((4, 4, 4), np.uint8)
    rgba[1, 0, 1] = 40
    with pytest.raises(SourceError, match=r"pixel \(x=0, y=1\) has category 40"):
        raw_to_categories(rgba, "r.png")


def test_graph2plan_mat_reader(tmp_path):
    from scipy.io import savemat
    boundary = np.array([[100, 40, 0, 1], [112, 40, 0, 1], [200, 40, 0, 0], [200, 180, 0, 0],
                         [40, 180, 0, 0], [40, 40, 0, 0]], float)
    rec = {"name": "77", "boundary": boundary, "rType": np.array([3, 2]),
           "rBoundary": np.array([np.array([[40, 40], [100, 40], [100, 180], [40, 180]], float),
                                  np.array([[100, 40], [200, 40], [200, 180], [100, 180]], float)], dtype=object)}
    savemat(tmp_path / "data.mat", {"data": np.array([tuple(rec.values())], dtype=[(k, object) for k in rec])})
    src = open_source(tmp_path / "data.mat")
    pid, cat = src.load(src.items()[0])
    p = vectorise(cat, pid)
    assert pid == "77" and sorted(r.type for r in p.rooms) == [RoomType.KITCHEN, RoomType.BATHROOM]
    assert Polygon(p.boundary).area == 160 * 140
    assert p.door.points == ((100, 40), (112, 40))


def test_missing_source_is_a_clear_error(tmp_path):
    with pytest.raises(SourceError, match="no such file"):
        open_source(tmp_path / "nope.zip")


def test_plans_without_kitchen_are_kept_and_flagged_unless_asked():
    cat = with_door(_fill(two_rooms(apartment(), 100, 0, 0), RoomType.BATHROOM, RoomType.LIVING), "top")
    assert vectorise(cat, "k").extra == {"imperfect": "no_kitchen"}
    with pytest.raises(Rejected) as e:
        vectorise(cat, "k", drop_imperfect=True)
    assert e.value.reason == "no_kitchen"
