"""Viewpoints, lines of sight and the detection model; travel times on the small two-room map."""

from __future__ import annotations

import math

import numpy as np
import pytest

from maps.b21 import CAMERA_HEIGHT
from modules.recipe.tasks.camera import CameraModel
from src_agent.search.space import SearchSpace
from src_agent.search.travel import GridTravelTime
from src_agent.search.viewpoints import (
    LOOKS,
    P_OPERATOR,
    VIEWPOINT_CLEARANCE,
    Viewshed,
    build_viewpoints,
    detection_probability,
    letter_pixels,
    occluder_heights,
)
from tests.unit.search.conftest import tiny

RES = 0.1
EYE = (1.0, 5.0, CAMERA_HEIGHT)


def _open_floor() -> np.ndarray:
    return np.zeros((100, 120))  # 12 m x 10 m of floor, origin (0, 0)


def _fill(grid: np.ndarray, x0: float, y0: float, x1: float, y1: float, h: float) -> None:
    grid[round(y0 / RES) : round(y1 / RES), round(x0 / RES) : round(x1 / RES)] = h


def test_a_wall_hides_what_lies_behind_it() -> None:
    heights = _open_floor()
    _fill(heights, 3.0, 4.0, 3.2, 6.0, 3.0)  # a 2 m wall across the line of sight
    sight = Viewshed(heights, (0.0, 0.0), RES)
    targets = np.array([[5.0, 5.0, 0.0], [5.0, 8.0, 0.0], [2.5, 5.0, 0.0], [5.0, 5.0, 0.75]])
    assert sight.visible(EYE, targets).tolist() == [False, True, True, False]


def test_a_desk_hides_the_floor_just_behind_it_but_not_its_top_or_the_far_floor() -> None:
    heights = _open_floor()
    _fill(heights, 2.0, 4.5, 2.8, 5.5, 0.75)  # a desk top 1..1.8 m ahead
    sight = Viewshed(heights, (0.0, 0.0), RES)
    # Over the desk's far edge (1.8 m ahead, 0.5 m below the eye) the floor reappears 4.5 m ahead.
    targets = np.array([[3.2, 5.0, 0.0], [5.0, 5.0, 0.0], [2.5, 5.0, 0.75], [6.0, 5.0, 0.0], [2.5, 6.5, 0.0]])
    assert sight.visible(EYE, targets).tolist() == [False, False, True, True, True]


def test_nothing_is_seen_beyond_the_range() -> None:
    sight = Viewshed(_open_floor(), (0.0, 0.0), RES, max_range=4.0)
    assert sight.visible(EYE, np.array([[4.9, 5.0, 0.0], [5.1, 5.0, 0.0]])).tolist() == [True, False]


def test_a_closed_door_is_a_wall() -> None:
    satd = tiny()
    inside = np.array([[4.0, 2.5, 0.0]])  # in S-1, straight through its doorway
    eye = (4.0, 5.6, CAMERA_HEIGHT)  # in the hallway
    for angles, seen in (({"S-1": math.pi / 2}, True), ({"S-1": 0.0}, False)):
        sight = Viewshed(occluder_heights(satd, RES, angles), (0.0, 0.0), RES)
        assert sight.visible(eye, inside).tolist() == [seen]


def test_detection_falls_with_the_letters_image_size() -> None:
    cam = CameraModel()
    pts = np.array([[d, 0.0, 0.0] for d in (0.5, 1.5, 3.0, 5.0, 6.0, 7.5)])
    p = detection_probability(letter_pixels(cam, (0.0, 0.0, 0.0), pts))
    assert p[0] == 0  # below the image at tilt -0.5
    assert p[1] == pytest.approx(P_OPERATOR) and p[2] == pytest.approx(P_OPERATOR)
    assert p[2] >= p[3] >= p[4] >= p[5] and p[5] == 0
    behind = letter_pixels(cam, (0.0, 0.0, math.pi), pts[1:2])
    assert behind.tolist() == [0.0]


def test_viewpoints_stand_in_free_space_and_see_their_room_only() -> None:
    satd = tiny()
    space = SearchSpace.from_map(satd)
    vs = build_viewpoints(satd, space, {"S-1": 0.0, "N-1": 0.0})  # both doors closed
    assert {vp.region for vp in vs.viewpoints} == {"S-1", "N-1", "hallway"}
    assert vs.detection.shape == (len(vs.viewpoints) * LOOKS, space.size)
    south = next(vp for vp in vs.viewpoints if vp.region == "S-1")
    for vp in vs.viewpoints:
        x0, y0, x1, y1 = satd.furniture["desk"].footprint()
        assert not (x0 - VIEWPOINT_CLEARANCE < vp.x < x1 + VIEWPOINT_CLEARANCE and y0 < vp.y < y1)
    seen = np.asarray(vs.coverage[south.id].todense()).ravel() > 0
    regions = set(space.cell_region[seen].tolist())
    assert regions == {space.region_index("S-1")}
    cell = space.cell_at(south.x + 2.0, south.y)
    assert vs.p_detect(south, cell) == pytest.approx(P_OPERATOR)
    assert vs.p_detect(south.id, space.cell_at(4.0, 8.0)) == 0


def test_travel_times_go_through_the_doorways_at_the_modes_speeds() -> None:
    satd = tiny()
    travel = GridTravelTime(satd)
    assert travel((6.0, 2.0), (6.0, 3.0)) == pytest.approx(1.0 / 0.45, rel=0.02)  # office speed
    through = travel((6.0, 2.0), (6.0, 8.0))
    assert through == pytest.approx(travel((6.0, 8.0), (6.0, 2.0)))
    assert through > math.hypot(2.0, 2.0) * 2 / 0.45  # round by the doorways, slower there
    assert GridTravelTime(satd, {"N-1": 0.0})((6.0, 2.0), (6.0, 8.0)) == math.inf
