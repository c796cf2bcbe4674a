from ergoshort.knowledge.criteria import blind_corridor_area, inaccessible_bathrooms
from ergoshort.core.plan import (METRES_PER_UNIT as S, FloorPlan, FrontDoor, Room, RoomType as T,
                                 canonical_polygon)
from synthetic import rect


def plan(*rooms):
    return FloorPlan(rect(0, 0, 200, 200), FrontDoor((0, 0), (0, 10)), tuple(Room(t, p) for t, p in rooms))


def test_bathroom_reachable_only_through_a_bedroom_is_inaccessible():
    reachable = plan((T.LIVING, rect(0, 0, 100, 100)), (T.BATHROOM, rect(100, 0, 140, 40)))
    assert inaccessible_bathrooms(reachable) == 0
    hidden = plan((T.LIVING, rect(0, 0, 100, 100)), (T.MASTER, rect(100, 0, 160, 100)), (T.BATHROOM, rect(160, 0, 200, 40)))
    assert inaccessible_bathrooms(hidden) == 1
    corner = plan((T.LIVING, rect(0, 0, 100, 100)), (T.BATHROOM, rect(100, 100, 140, 140)))   # touch at a point
    assert inaccessible_bathrooms(corner) == 1


def test_blind_corridor_area_is_the_narrow_part_of_the_living_room():
    w = int(1.0 / S)            # a 1 m wide, 40-unit long corridor sticking out of a square living room
    living = canonical_polygon([(0, 0), (100, 0), (100, 40), (140, 40), (140, 40 + w), (100, 40 + w), (100, 100), (0, 100)])
    p = plan((T.LIVING, living))
    assert abs(blind_corridor_area(p) - 40 * w * S * S) < 0.05
    assert blind_corridor_area(plan((T.LIVING, rect(0, 0, 100, 100)))) < 1e-9
