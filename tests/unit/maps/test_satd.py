"""The SATD map: the A-wing as A-WING.md specifies it, queries, regions, grids."""

import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from maps.query import QueryError, parse, select
from maps.satd import LASER_HEIGHT, TABLE_HEIGHT, MapError, SatdMap

M = SatdMap.load()


def test_rooms_doors_and_the_book_numbers():
    assert len(M.rooms) == 13 and set(M.doors) == set(M.rooms)
    a120 = M.rooms["A-120"].region
    assert a120.x0 == pytest.approx(8.675) and a120.x1 == pytest.approx(12.575) and a120.y1 < 8.17  # Fig. 4.6
    assert M.hallway.y0 == pytest.approx(8.17) and M.hallway.y1 == pytest.approx(13.10)  # Fig. 2.11
    assert M.doors["A-120"].p_open == 0.5 and M.doors["A-113"].p_open == 0.3
    assert M.door_state(math.radians(75)) == "open"
    assert M.door_state(math.radians(5)) == "closed" and M.door_state(math.radians(30)) == "ajar"


def test_point_to_region():
    assert M.room_of(10.0, 3.0) == "A-120"
    assert M.region_at(10.6, 8.07).kind == "doorway"
    assert M.room_of(15.0, 10.6) == "hallway"
    assert M.room_of(-1.0, 3.0) is None


def test_approach_poses_face_their_furniture_and_lie_in_its_room():
    for f in M.furniture.values():
        x, y, th = f.approach_pose(M.approach_distance)
        assert M.room_of(x, y) == f.room, f.name
        fx, fy, _ = f.pose
        assert math.cos(math.atan2(fy - y, fx - x) - th) > 0.99, f.name


def test_queries_select_by_category_room_owner():
    def names(q):
        return sorted(o["name"] for o in select(M.objects(), q))

    assert names("select d where d.category = desk and d.room = A-120") == ["dieter-desk", "michael-desk"]
    assert names("select x where x.owner = michael") == ["michael-desk"]
    assert names("select r where r.category = room and r.role = library") == ["A-110"]
    assert "michael" in names("select p where p.category = person and p.room = A-120")
    assert names("select d where d.category = desk and d.colour = 'grey'") == ["michael-desk"]
    with pytest.raises(QueryError):
        parse("select d where d.category")
    with pytest.raises(QueryError):
        parse("select where")


@settings(max_examples=300, deadline=None)
@given(st.text(max_size=80))
def test_query_parser_raises_only_query_errors(text):
    try:
        parse(text)
    except QueryError:
        pass


def test_table_tops_are_in_the_table_height_grid_but_not_the_laser_grid():
    res = 0.1
    low, high = M.occupancy_grid(LASER_HEIGHT, res), M.occupancy_grid(TABLE_HEIGHT, res)
    x0, y0, x1, y1 = M.furniture["michael-desk"].footprint()
    r, c = int(((y0 + y1) / 2) / res), int(((x0 + x1) / 2) / res)
    assert high[r, c] and not low[r, c]


def test_door_leaves_are_drawn_only_when_given():
    res = 0.05
    cx, cy = M.doors["A-120"].centre
    r, c = int(cy / res), int(cx / res)
    assert not M.occupancy_grid(LASER_HEIGHT, res)[r, c]
    assert M.occupancy_grid(LASER_HEIGHT, res, {"A-120": 0.0})[r, c]


def test_unknown_names_are_clear_errors():
    with pytest.raises(MapError, match="unknown place"):
        M.resolve_pose("the-moon")
    with pytest.raises(MapError, match="not found"):
        SatdMap.load("no-such-map")
