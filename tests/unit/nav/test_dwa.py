"""Dynamic window collision avoidance following the navigation function, on a simulated kinematic B21."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import pytest

from maps import b21
from maps.satd import Box, SatdMap
from modules.colli.dwa import Dwa, DwaParams, GotoStatus, GotoTracker, laser_points, sonar_points
from modules.colli.travel_modes import MODES, mode_for_position
from modules.planner.navfn import Planner

from . import synth

DT = 0.1


@dataclass
class Run:
    status: GotoStatus
    pose: tuple[float, float, float]
    t: float
    min_clearance: float
    speeds: list[tuple[float, float, float, str]] = field(default_factory=list)  # (t, v, w, mode)
    path: list[tuple[float, float, int]] = field(default_factory=list)  # (x, y, remaining destinations)


def drive(satd: SatdMap, planner: Planner, start, goal, doors, extra=(), t_max: float = 90.0, via=()) -> Run:
    """Closed loop: synthetic laser + sonar -> DWA -> exact unicycle motion, modes set by region
    (Fig. 3.9)."""
    rng = np.random.default_rng(0)
    laser = synth.segments(satd, doors, list(extra))
    sonar = synth.sonar_segments(satd, doors, list(extra))
    body = synth.Body(satd, doors, list(extra))
    planner.set_door_beliefs(doors)
    plan = planner.plan(goal[:2], via=via)
    tracker = GotoTracker(plan.stages, goal[2])
    dwa = Dwa()
    pose, vel, t = start, (0.0, 0.0), 0.0
    run = Run(tracker.status, pose, t, math.inf)
    while t < t_max:
        status = tracker.update(t, pose)
        if status.phase in ("succeeded", "failed"):
            break
        mode = mode_for_position(satd, pose[0], pose[1])
        if status.phase == "aligning":
            v, w = dwa.turn_to(pose, vel, goal[2], mode)
        else:
            lx = laser_points(pose, *synth.scan(laser, pose, rng))
            sx = sonar_points(pose, *synth.sonar(sonar, pose))
            v, w, _ = dwa.choose(pose, vel, lx, tracker.navfn, mode, sx, goal=goal[:2])
        run.speeds.append((t, v, w, mode))
        run.path.append((pose[0], pose[1], status.remaining))
        vel = (v, w)
        pose = synth.integrate(pose, v, w, DT)
        t += DT
        run.min_clearance = min(run.min_clearance, body.clearance(pose[0], pose[1]))
    run.status, run.pose, run.t = tracker.status, pose, t
    return run


def assert_dynamics(run: Run) -> None:
    """Accelerations within the B21's limits; speed within the mode's cap (or braking down to it)."""
    prev_v, prev_w = 0.0, 0.0
    for t, v, w, mode in run.speeds:
        assert abs(v - prev_v) <= b21.MAX_ACCEL * DT + 1e-9, f"t={t:.1f}: linear acceleration"
        assert abs(w - prev_w) <= b21.MAX_TURN_ACCEL * DT + 1e-9, f"t={t:.1f}: angular acceleration"
        assert 0.0 <= v <= max(MODES[mode].max_speed, prev_v - b21.MAX_ACCEL * DT) + 1e-9, (
            f"t={t:.1f}: {v:.2f} m/s in {mode}"
        )
        assert abs(w) <= b21.MAX_TURN_RATE + 1e-9
        prev_v, prev_w = v, w


@pytest.fixture()
def open_doors(satd: SatdMap) -> dict[str, float]:
    return {n: math.radians(90.0) for n in satd.doors}


def test_hallway_to_michaels_desk(satd: SatdMap, planner: Planner, open_doors) -> None:
    goal = satd.resolve_pose("michael-desk")
    run = drive(satd, planner, (18.0, 10.6, math.pi), goal, open_doors)
    dist = math.hypot(run.pose[0] - goal[0], run.pose[1] - goal[1])
    herr = math.degrees(synth.angle_diff(run.pose[2], goal[2]))
    print(
        f"desk reached in {run.t:.1f} s: {dist * 100:.1f} cm, "
        f"{herr:.1f} deg off; min clearance {run.min_clearance:.2f} m"
    )
    assert run.status.phase == "succeeded" and run.status.remaining == 0
    assert dist <= 0.15 and herr <= 10.0
    assert run.min_clearance > 0.0, "collision"
    assert_dynamics(run)
    modes = {m for _, _, _, m in run.speeds}
    assert modes == {"hallway", "doorway", "office"}
    assert max(v for _, v, _, m in run.speeds if m == "hallway") > 0.8  # it does drive fast in the hallway


def test_drives_through_a_via_point(satd: SatdMap, planner: Planner, open_doors) -> None:
    via = (13.0, 12.3)  # near the north wall, off the direct route to Oleg's desk
    run = drive(satd, planner, (18.0, 10.6, math.pi), satd.resolve_pose("oleg-desk"), open_doors, via=[via])
    assert run.status.phase == "succeeded" and run.min_clearance > 0.0
    remaining = [r for _, _, r in run.path]
    assert remaining[0] == 2 and remaining[-1] == 1 and remaining == sorted(remaining, reverse=True)
    switch = remaining.index(1)
    x, y, _ = run.path[switch]
    assert math.hypot(x - via[0], y - via[1]) <= planner.params.waypoint_radius + 0.1


def test_stops_in_front_of_an_unexpected_obstacle(satd: SatdMap, planner: Planner, open_doors) -> None:
    wall = Box(
        15.0, 8.17, 15.3, 13.1, 0.0, 1.0, "wall", "cabinets across the hallway"
    )  # not in the planner's map
    run = drive(
        satd, planner, (18.0, 10.6, math.pi), satd.resolve_pose("michael-desk"), open_doors, extra=[wall]
    )
    print(f"blocked after {run.t:.1f} s at x = {run.pose[0]:.2f}; min clearance {run.min_clearance:.2f} m")
    assert run.status.phase == "failed" and run.status.reason == "blocked"
    assert run.min_clearance > 0.05, "drove into the obstacle"
    assert run.pose[0] > 15.3 + b21.RADIUS
    assert all(v == 0.0 for _, v, _, _ in run.speeds[-20:])  # standing still before it gave up
    assert_dynamics(run)


def test_unreachable_destination_fails_at_once(satd: SatdMap, planner: Planner, open_doors) -> None:
    doors = dict(open_doors, **{"A-120": 0.0})
    run = drive(satd, planner, (18.0, 10.6, math.pi), satd.resolve_pose("michael-desk"), doors, t_max=5.0)
    assert run.status.phase == "failed" and run.status.reason == "unreachable" and run.t == 0.0


def test_bumper_fails_the_goto(satd: SatdMap, planner: Planner) -> None:
    tracker = GotoTracker(planner.plan((10.6, 10.6)).stages)
    assert tracker.update(0.0, (18.0, 10.6, 0.0)).phase == "driving"
    status = tracker.update(0.1, (18.0, 10.6, 0.0), bumper=True)
    assert status.phase == "failed" and status.reason == "bumper"


def test_remaining_destinations_decrease(satd: SatdMap, planner: Planner) -> None:
    plan = planner.plan((10.6, 10.6), via=[(16.0, 10.6), (13.0, 10.6)])
    tracker = GotoTracker(plan.stages)
    assert tracker.update(0.0, (18.0, 10.6, math.pi)).remaining == 3
    assert tracker.update(1.0, (16.0, 10.6, math.pi)).remaining == 2
    assert tracker.update(2.0, (13.0, 10.6, math.pi)).remaining == 1
    assert tracker.update(3.0, (10.6, 10.6, math.pi)).phase == "succeeded"


def test_window_respects_acceleration_and_mode(satd: SatdMap) -> None:
    dwa = Dwa()
    vs, ws = dwa.window((0.9, 0.0), MODES["doorway"])  # entering a doorway too fast: brake as hard as allowed
    assert vs.max() == pytest.approx(0.9 - b21.MAX_ACCEL * DT)
    assert ws.max() <= MODES["doorway"].max_turn + 1e-12
    vs, ws = dwa.window((0.2, 0.0), MODES["hallway"])
    assert vs.min() == pytest.approx(0.2 - b21.MAX_ACCEL * DT) and vs.max() == pytest.approx(
        0.2 + b21.MAX_ACCEL * DT
    )
    assert ws.max() == pytest.approx(b21.MAX_TURN_ACCEL * DT)


def test_doorway_mode_ignores_sonar(satd: SatdMap, planner: Planner) -> None:
    """Sonar echoes fill the cone: in doorway mode they are not obstacles (book Fig. 3.9)."""
    nf = planner.navfn(satd.resolve_pose("michael-desk")[:2])
    dwa = Dwa()
    pose = (10.6, 8.9, -math.pi / 2)
    phantom = np.array([[10.6, 8.5]])  # a sonar "echo" straight ahead, 0.4 m away
    v_door, _, _ = dwa.choose(pose, (0.3, 0.0), np.zeros((0, 2)), nf, "doorway", phantom)
    v_office, _, _ = dwa.choose(pose, (0.3, 0.0), np.zeros((0, 2)), nf, "office", phantom)
    assert v_door > 0.25 and v_office < v_door


def test_a_robot_wedged_against_a_doorway_jamb_drives_away(
    satd: SatdMap, planner: Planner, open_doors
) -> None:
    """Where bench/nav.py left the robot after a bump at the library's doorway: touching its east
    jamb (x = 8.0). Every arc starts closer to the jamb than the robot's radius; arcs that do not
    get closer still must stay admissible, or the robot stands there, blocked, for every goto."""
    run = drive(satd, planner, (7.74, 13.22, -2.4), satd.resolve_pose("michael-desk"), open_doors)
    assert run.status.phase == "succeeded", (run.status, run.pose)


class AtGoal:
    """A one-stage plan whose destination is where the robot stands (only the final turn is left)."""

    goal_xy = (5.0, 5.0)

    def in_target(self, x: float, y: float) -> bool:
        return True

    def reachable(self, x: float, y: float, radius: float = 0.0) -> bool:
        return True

    def value_at(self, x, y):
        return np.zeros_like(np.asarray(x, dtype=float))


@pytest.mark.parametrize("latency", [0.1, 0.3, 0.5])
@pytest.mark.parametrize("start_deg", [60.0, 120.0, 175.0, -90.0])
def test_the_final_turn_comes_to_rest_within_the_heading_tolerance(latency: float, start_deg: float) -> None:
    """Commands take effect `latency` s late (a loaded machine), the estimate runs ahead of the
    true heading while the robot turns (by the turn of 0.35 s, as seen on the whole system), and
    the B21 brakes its turn at its limit: the goal's heading must be judged once the turn has
    settled, not while passing it (seen: 16.5 deg off the desk's heading, with 10 deg tolerance)."""
    dwa, heading = Dwa(DwaParams(dt=0.1, latency=latency)), 0.0
    tracker = GotoTracker([AtGoal()], heading)
    dt, t, th, w, cmd = 0.1, 0.0, math.radians(start_deg), 0.0, 0.0
    queue = [0.0] * round(latency / dt)  # commands on their way to the base
    while t < 30.0:
        status = tracker.update(t, (5.0, 5.0, th + 0.35 * w), turn_rate=cmd)
        if status.phase == "succeeded":
            break
        cmd = dwa.turn_to((5.0, 5.0, th + 0.35 * w), (0.0, cmd), heading, "office")[1]
        queue.append(cmd)
        w = queue.pop(0)
        th += w * dt
        t += dt
    assert status.phase == "succeeded"
    for _ in queue:  # the commands already sent still arrive, then the base brakes to a stand
        th += w * dt
    th += w * abs(w) / (2.0 * b21.MAX_TURN_ACCEL)
    assert abs(math.degrees(synth.angle_diff(th, heading))) <= 10.0, f"{t:.1f} s"
