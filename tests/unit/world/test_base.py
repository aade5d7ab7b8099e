"""The synchro-drive base: limits, inertia, bumper stops, drifting odometry."""

from __future__ import annotations

import math

import numpy as np
import pytest

from maps import b21
from tests.unit.world.driving import drive_path, settle, wrap

DT = 0.05


def record(world, seconds: float, command: tuple[float, float] | None = None) -> np.ndarray:
    """Velocities over `seconds`, commanding `command` at every step (as a controller does)."""
    out = []
    for _ in range(int(round(seconds / DT))):
        if command is not None:
            world.set_base_command(*command)
        world.step(DT)
        out.append(world.velocity)
    return np.array(out)


def test_reaches_commanded_speed_within_acceleration_limits(make_world):
    w = make_world("name: t\nrobot: {pose: [3.0, 10.6, 0]}\n")
    v = record(w, 3.0, (0.8, 0.0))[:, 0]
    assert np.all(v <= 0.8 + 1e-6)
    assert np.all(np.diff(v) <= b21.MAX_ACCEL * DT + 1e-6)
    t_reach = (np.argmax(v >= 0.8 - 1e-6) + 1) * DT
    assert t_reach == pytest.approx(0.8 / b21.MAX_ACCEL, abs=2 * DT)
    assert np.all(v[int(1.5 / DT) :] == pytest.approx(0.8))
    v = record(w, 2.0, (0.0, 0.0))[:, 0]
    assert np.all(np.diff(v) >= -b21.MAX_ACCEL * DT - 1e-6)
    assert v[-1] == pytest.approx(0.0, abs=1e-9)


def test_never_exceeds_the_b21_limits(make_world):
    w = make_world("name: t\nrobot: {pose: [3.0, 10.6, 0]}\n")
    vw = record(w, 4.0, (5.0, 10.0))
    assert np.max(vw[:, 0]) == pytest.approx(b21.MAX_SPEED)
    assert np.max(np.abs(vw[:, 1])) <= b21.MAX_TURN_RATE + 1e-6
    assert np.max(np.abs(vw[:, 1])) == pytest.approx(b21.MAX_TURN_RATE, rel=1e-3)
    assert np.all(np.abs(np.diff(vw[:, 1])) <= b21.MAX_TURN_ACCEL * DT + 1e-6)


def test_bumper_fires_and_the_robot_stops_at_a_wall(make_world, satd):
    w = make_world("name: t\nrobot: {pose: [16.0, 11.5, 90]}\n")
    assert not any(w.bumpers())
    for _ in range(200):  # a stubborn controller that keeps commanding into the wall
        w.set_base_command(0.9, 0.0)
        w.step(DT)
    x, y, _ = w.truth_pose()
    assert y + b21.RADIUS == pytest.approx(satd.hallway.y1, abs=0.01)  # touching, not inside
    bump = w.bumpers()
    assert bump[0] and sum(bump) <= 2
    assert w.collisions and w.collisions[0]["kind"] == "wall"
    assert len(w.collisions) == 1  # one collision, however long it keeps pushing
    assert abs(w.velocity[0]) < 0.05
    settle(w, 1.0)
    record(w, 1.0, (-0.3, 0.0))
    assert not any(w.bumpers())


def test_bumper_stop_drops_the_translation_command(make_world):
    w = make_world("name: t\nrobot: {pose: [16.0, 12.0, 90]}\n")
    for _ in range(int(4.0 / DT)):  # command until the bumper fires, then no more
        if not w.collisions:
            w.set_base_command(0.5, 0.0)
        w.step(DT)
        if w.collisions:
            break
    assert w.collisions and w.base.v_cmd == 0.0
    events = [e for e in w.drain_world_events() if e["kind"] == "collision"]
    assert events and events[0]["obstacle"] == "wall" and events[0]["bumper"] == 0


def test_the_base_brakes_by_itself_when_commands_stop_coming(make_world):
    """A starved controller (and base_server) must not leave the robot driving on blind."""
    w = make_world("name: t\nrobot: {pose: [5.0, 10.6, 0]}\n")
    record(w, 2.0, (0.9, 0.0))
    assert w.velocity[0] == pytest.approx(0.9)
    x0 = w.truth_pose()[0]
    v = record(w, 3.0)[:, 0]  # no more commands
    watchdog = w.base.WATCHDOG
    assert np.all(
        v[: int(watchdog / DT) - 2] == pytest.approx(0.9)
    )  # a short gap between commands is ridden out
    assert v[-1] == 0.0 and w.base.watchdog_trips == 1
    assert w.truth_pose()[0] - x0 < 0.9 * watchdog + 0.9**2 / (2 * b21.MAX_ACCEL) + 0.05


def test_side_bumper_segment(make_world, satd):
    # Heading east, the north wall is on the left: segment 2 (90 deg, counter-clockwise).
    w = make_world("name: t\nrobot: {pose: [16.0, 12.5, 0]}\n")
    assert not any(w.bumpers())
    w.physics.teleport(16.0, satd.hallway.y1 - b21.RADIUS + 0.01, 0.0)  # 1 cm into the wall on its left
    w.step(DT)
    assert w.bumpers() == [False, False, True, False, False, False, False, False]


def test_odometry_drifts_but_stays_plausible(make_world):
    w = make_world("name: t\nrobot: {pose: [5.0, 10.6, 0]}\n", seed=3)
    x0, y0, th0, _, _ = w.odometry()
    assert (x0, y0, th0) == pytest.approx(w.truth_pose())
    tour = [(25.0, 10.6), (25.0, 12.0), (5.0, 12.0), (5.0, 10.6)]
    assert drive_path(w, tour, speed=0.9)
    settle(w, 2.0)
    x, y, th = w.truth_pose()
    ox, oy, oth, ov, ow = w.odometry()
    err = math.hypot(ox - x, oy - y)
    assert w.distance > 40
    assert 0.05 < err < 0.05 * w.distance  # drifted, but by at most 5 % of the way
    assert 0.001 < abs(wrap(oth - th)) < math.radians(20)
    assert abs(ov) < 0.05 and abs(ow) < 0.05  # standing still reads as standing still


def test_odometry_does_not_notice_a_kidnap(make_world):
    w = make_world(
        "name: t\nrobot: {pose: [16.0, 10.6, 0]}\n"
        "events:\n  - {at: 1.0, kidnap: {rotate: 70, move: [1.0, 0.5]}}\n"
    )
    settle(w, 2.0)
    x, y, th = w.truth_pose()
    ox, oy, oth, _, _ = w.odometry()
    assert (x, y) == pytest.approx((17.0, 11.1), abs=1e-6)
    assert th == pytest.approx(math.radians(70), abs=1e-6)
    assert (ox, oy, oth) == pytest.approx((16.0, 10.6, 0.0), abs=1e-6)
