"""Lasers and sonars see what the A-wing map says they should, with realistic imperfections."""

from __future__ import annotations

import math

import numpy as np
import pytest

from maps import b21


def beam(heading_rel: float) -> int:
    """Index of the laser beam at a robot-frame angle."""
    return int(round((heading_rel - b21.LASER_ANGLE_MIN) / b21.LASER_INCREMENT)) % b21.LASER_BEAMS


def median_beams(scans: np.ndarray, rel: float) -> float:
    i = beam(rel)
    return float(np.median(scans[:, [i - 1, i, (i + 1) % 360]]))


@pytest.mark.parametrize("heading_deg", [90, -90, 0])
def test_laser_sees_hallway_walls_where_the_map_puts_them(make_world, satd, heading_deg):
    # (25.0, 10.0) is in the hallway, clear of every doorway (A-117 door 23.5-24.5, A-114 22.9-23.9).
    w = make_world(f"name: t\nrobot: {{pose: [25.0, 10.0, {heading_deg}]}}\n")
    scans = np.array([w.laser_scan() for _ in range(5)])
    assert scans.dtype == np.float32 and scans.shape == (5, 360)
    north = satd.hallway.y1 - 10.0  # 3.10
    south = 10.0 - satd.hallway.y0  # 1.83
    east = satd.bounds[2] - satd.outer_wall - 25.0  # 4.80
    expected = {90: (north, south, east), -90: (south, north, None), 0: (east, None, south)}[heading_deg]
    ahead, behind, right = expected
    assert median_beams(scans, 0.0) == pytest.approx(ahead, abs=0.03)
    if behind is not None:
        assert median_beams(scans, math.pi) == pytest.approx(behind, abs=0.03)
    else:  # 25 m to the west wall: out of range
        assert median_beams(scans, math.pi) == pytest.approx(b21.LASER_RANGE)
    if right is not None:
        assert median_beams(scans, -math.pi / 2) == pytest.approx(right, abs=0.03)


def test_laser_noise_is_centimetres_with_rare_outliers(make_world):
    w = make_world("name: t\nrobot: {pose: [16.0, 10.6, 30]}\n")
    ideal = w.laser_scan(noise=False)
    hit = np.tile(ideal < b21.LASER_RANGE, 40)
    r = np.concatenate([w.laser_scan() - ideal for _ in range(40)])
    good = np.abs(r) < 0.1
    assert 0.008 < np.std(r[hit & good]) < 0.025
    assert 0.0 < np.mean(~good[hit]) < 0.01  # dropouts and spurious readings exist, but are rare


def test_sonar_sees_the_table_top_the_laser_misses(make_world, satd):
    # In front of Michael's desk, facing it: the top is 0.6 m ahead; the laser beam ahead passes
    # between the legs and hits the wall behind the desk.
    w = make_world("name: t\nrobot: {at: michael-desk}\n")
    x, y, th = w.truth_pose()
    assert satd.room_of(x, y) == "A-120" and abs(math.cos(th) + 1) < 1e-9
    sonar = np.median([w.sonar_scan() for _ in range(5)], axis=0)
    laser = np.median([w.laser_scan() for _ in range(5)], axis=0)
    assert sonar[0] == pytest.approx(satd.approach_distance, abs=0.06)
    wall_behind = x - satd.rooms["A-120"].region.x0
    assert laser[beam(0.0)] == pytest.approx(wall_behind, abs=0.05)
    assert laser[beam(0.0)] > sonar[0] + 0.8


def test_sonar_specular_miss_at_grazing_angles(make_world):
    # 1.5 m north of the south hallway wall, heading east: the sonar facing the wall squarely
    # echoes; the one at -30 deg meets the (plain, door-free) wall at 52-68 deg and hears nothing.
    w = make_world("name: t\nrobot: {pose: [6.0, 9.67, 0]}\n")
    scans = np.array([w.sonar_scan() for _ in range(10)])
    assert np.median(scans[:, 18]) == pytest.approx(1.5, abs=0.05)  # 270 deg
    assert np.all(scans[:, 22] == pytest.approx(b21.SONAR_RANGE))  # 330 deg: specular miss
    assert w.laser_scan(noise=False)[beam(math.radians(-30))] == pytest.approx(3.0, abs=0.01)


def test_sonar_crosstalk_makes_a_doorway_look_blocked(make_world, satd):
    # 0.6 m in front of the A-120 doorway, facing it: the laser sees through it far into the
    # room, but the front sonar often gets a neighbour's echo off the jambs and reads short.
    cx, cy = satd.doors["A-120"].centre
    w = make_world(f"name: t\nrobot: {{pose: [{cx}, {cy + 0.6}, -90]}}\n")
    scans = np.array([w.sonar_scan() for _ in range(40)])
    assert np.mean(scans[:, 0] < 1.0) > 0.4
    assert np.all(np.min(scans[:, [0, 1, 2, 22, 23]], axis=1) < 1.0)  # something always "ahead"
    assert w.laser_scan(noise=False)[beam(0.0)] > 5.0


def test_sonar_reads_max_range_in_the_open(make_world):
    w = make_world("name: t\nrobot: {pose: [10.6, 10.6, 0]}\n")
    s = w.sonar_scan()
    assert s.dtype == np.float32 and s.shape == (24,)
    assert np.all(s <= b21.SONAR_RANGE) and np.all(s > 0)
