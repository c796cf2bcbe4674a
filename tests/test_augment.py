import random

import pytest
from hypothesis import given, settings, strategies as st
from shapely.geometry import Polygon

from ergoshort.training import augment
from ergoshort.core.plan import canonical_polygon
from synthetic import guillotine_plan, l_shaped_plan


def adjacency(plan):
    polys = plan.room_polygons()
    return sorted((*sorted((plan.rooms[i].type, plan.rooms[j].type)), round(polys[i].intersection(polys[j]).length, 6))
                  for i in range(len(polys)) for j in range(len(polys)) if i < j and polys[i].touches(polys[j]))


def invariants(plan):
    return (plan.boundary_polygon().area, sorted((r.type, Polygon(r.polygon).area) for r in plan.rooms),
            adjacency(plan), plan.door_segment().length)


plans = st.builds(lambda s: guillotine_plan(random.Random(s), 6), st.integers(0, 10 ** 6))


@settings(max_examples=60, deadline=None)
@given(plans, st.integers(-5, 5), st.sampled_from(["x", "y", "xy"]), st.integers(0, 9))
def test_augmentations_keep_areas_adjacency_range_and_canonical_form(plan, k, axis, seed):
    base = invariants(plan)
    for p in (augment.rotate(plan, k), augment.mirror(plan, axis),
              augment.random_augment(plan, random.Random(seed))):
        assert invariants(p) == base
        for poly in [p.boundary] + [r.polygon for r in p.rooms]:
            assert canonical_polygon(poly) == poly
            assert all(0 <= v <= 255 for pt in poly for v in pt)


def test_rotations_compose_and_four_quarter_turns_are_identity():
    p = l_shaped_plan()
    assert augment.rotate(augment.rotate(p, 1), 1) == augment.rotate(p, 2)
    assert augment.rotate(p, 4) == p.canonical()
    assert augment.rotate(p, 1) != p
    assert augment.mirror(augment.mirror(p, "x"), "x") == p.canonical()
    assert augment.mirror(p, "xy") == augment.rotate(p, 2)


def test_permutation_keeps_rooms_and_changes_order():
    p = guillotine_plan(random.Random(1), 8)
    q = augment.permute_rooms(p, random.Random(0))
    assert sorted(map(repr, q.rooms)) == sorted(map(repr, p.rooms)) and q.rooms != p.rooms


def test_bad_axis():
    with pytest.raises(ValueError, match="axis"):
        augment.mirror(l_shaped_plan(), "z")
