"""colli's control step and travel-mode choice, called directly (no process, no bus).

`ColliController.step` turns a scan's inputs (pose estimate carried forward by odometry, laser
ranges, goal state, travel mode) into a `Command`; `choose_travel_mode` is the Fig. 3.9 choice
with the speed cap ahead of a route doorway.
"""

from __future__ import annotations

import math
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

from maps import b21
from maps.poses import OdometryHistory
from maps.satd import SatdMap
from modules.colli.controller import ColliController, Command, ControlParams, Goto, StepInput
from modules.colli.dwa import GotoParams, GotoTracker
from modules.colli.travel_modes import (
    APPROACH_DECEL,
    DOORWAY_RADIUS,
    MODES,
    choose_travel_mode,
    doors_on_path,
)
from modules.planner.navfn import Planner

ROOT = Path(__file__).resolve().parents[3]
PARAMS = ControlParams(
    lost_grace=2.0, lost_accuracy=1.0, pose_timeout=3.0, sonar_age=0.6, feedback_period=0.5
)
HALLWAY_Y = 10.6  # the A-wing's hallway runs along x between the doorways at y = 8.07 and y = 13.2
ANGLES = b21.laser_angles()


@dataclass
class Estimate:
    """A pose estimate as the localization publishes it (the fields a step reads)."""

    t: float
    x: float
    y: float
    theta: float
    accuracy: float = 0.1
    ambiguity: int = 1
    localized: bool = True


def goto(
    planner: Planner | None, goal: tuple[float, float, float | None], tolerance: float = 0.15, **kw
) -> Goto:
    g = Goto(
        None,
        goal[:2],
        goal[2],
        [],
        tolerance,
        kw.pop("require_localized", True),
        kw.pop("started", 0.0),
        **kw,
    )
    if planner is not None:
        g.tracker = GotoTracker(planner.plan(goal[:2]).stages, goal[2], GotoParams(tolerance=tolerance))
    return g


def inputs(
    t: float,
    pose: tuple[float, float, float],
    ranges: np.ndarray | None = None,
    estimate: Estimate | None | bool = True,
    **kw,
) -> StepInput:
    """A scan at `t` from a robot standing at `pose` (odometry's frame is the map's here), with
    the estimate of the previous scan."""
    hist = OdometryHistory()
    hist.append(t - 0.1, pose)
    hist.append(t, pose)
    if estimate is True:
        estimate = Estimate(t - 0.1, *pose)
    return StepInput(
        t,
        t + 0.02,
        np.full(ANGLES.shape, b21.LASER_RANGE) if ranges is None else ranges,
        ANGLES,
        pose,
        hist,
        estimate or None,
        **kw,
    )


def wall_ahead(distance: float) -> np.ndarray:
    """Ranges of a flat wall `distance` m in front of the robot (across the whole front half)."""
    r = np.full(ANGLES.shape, b21.LASER_RANGE)
    front = np.abs(ANGLES) < math.radians(80.0)
    r[front] = distance / np.cos(ANGLES[front])
    return np.minimum(r, b21.LASER_RANGE)


# ---------------------------------------------------------------------- control step
def test_a_goal_reached_within_the_tolerance_succeeds_and_sends_no_velocity(
    satd: SatdMap, planner: Planner
) -> None:
    c = ColliController(satd, PARAMS)
    g = goto(planner, (24.0, 4.0, math.pi / 2))
    cmd = c.step(g, inputs(10.0, (24.05, 4.05, math.pi / 2 + 0.02)))  # 7 cm and 1 deg off
    assert cmd.outcome == "succeeded" and cmd.action == "none"  # the process stops the robot
    assert cmd.data == pytest.approx({"x": 24.05, "y": 4.05, "theta": math.pi / 2 + 0.02})


def test_at_the_goal_position_with_the_wrong_heading_it_turns_in_place(
    satd: SatdMap, planner: Planner
) -> None:
    c = ColliController(satd, PARAMS)
    g = goto(planner, (24.0, 4.0, math.pi / 2))
    cmd = c.step(g, inputs(10.0, (24.0, 4.0, 0.0)))
    assert cmd.outcome is None and cmd.action == "drive"
    assert cmd.v == 0.0 and cmd.w > 0.0  # towards +90 deg: counter-clockwise
    assert cmd.feedback is not None and cmd.feedback["phase"] == "aligning"


def test_an_obstacle_right_ahead_stops_the_robot(satd: SatdMap, planner: Planner) -> None:
    c = ColliController(satd, PARAMS)
    g = goto(planner, (12.0, HALLWAY_Y, None))
    pose = (20.0, HALLWAY_Y, math.pi)  # in the hallway, facing the goal down the hallway
    free = c.step(g, inputs(10.0, pose, velocity=(0.3, 0.0)))
    assert free.action == "drive" and free.v > 0.3  # speeding up in the free hallway
    c = ColliController(satd, PARAMS)
    g = goto(planner, (12.0, HALLWAY_Y, None))
    blocked = c.step(g, inputs(10.0, pose, wall_ahead(b21.RADIUS + 0.08), velocity=(0.0, 0.0)))
    assert blocked.action == "drive" and blocked.outcome is None
    assert blocked.v == 0.0  # at most a turn in place
    assert c.blackbox and c.blackbox[-1][4] == (blocked.v, blocked.w)


def blocked_steps(c: ColliController, g: Goto, start: float, seconds: float) -> list[Command]:
    """Steps of a robot standing before a wall across its way, one every 0.5 s from `start`."""
    pose = (20.0, HALLWAY_Y, math.pi)
    return [
        c.step(g, inputs(start + 0.5 * i, pose, wall_ahead(b21.RADIUS + 0.08), velocity=(0.0, 0.0)))
        for i in range(int(seconds / 0.5))
    ]


def test_blocked_on_a_route_through_a_doorway_asks_the_planner_once_before_failing(
    satd: SatdMap, planner: Planner
) -> None:
    """A door the plan took for open may be closed: the goto stands and the planner is asked
    again, instead of failing `blocked` before the door estimator's word arrives."""
    c = ColliController(satd, PARAMS)
    g = goto(planner, (12.0, HALLWAY_Y, None), route_doors={"A-120"})
    cmds = blocked_steps(c, g, 10.0, 15.0)
    asks = [i for i, cmd in enumerate(cmds) if cmd.recheck_doors]
    assert len(asks) == 1 and all(cmd.outcome is None for cmd in cmds)
    assert cmds[asks[0]].action == "brake"
    assert all(cmd.action == "none" for cmd in cmds[asks[0] + 1 :])  # standing until the plan comes
    g.tracker = GotoTracker(planner.plan((12.0, HALLWAY_Y)).stages, None, GotoParams(tolerance=0.15))
    g.door_recheck = "done"  # what the process does with the planner's new route
    again = blocked_steps(c, g, 30.0, 15.0)
    assert not any(cmd.recheck_doors for cmd in again)
    assert again[-1].outcome == "failed" and again[-1].reason == "blocked"
    c = ColliController(satd, PARAMS)
    plain = blocked_steps(c, goto(planner, (12.0, HALLWAY_Y, None)), 10.0, 15.0)  # no door on the route
    assert plain[-1].outcome == "failed" and plain[-1].reason == "blocked"
    assert not any(cmd.recheck_doors for cmd in plain)


def test_while_driving_at_an_obstacle_it_brakes_as_hard_as_allowed(satd: SatdMap, planner: Planner) -> None:
    c = ColliController(satd, PARAMS)
    g = goto(planner, (12.0, HALLWAY_Y, None))
    cmd = c.step(g, inputs(10.0, (20.0, HALLWAY_Y, math.pi), wall_ahead(0.6), velocity=(0.6, 0.0)))
    assert cmd.v == pytest.approx(0.6 - b21.MAX_ACCEL * c.dwa.p.dt)


def test_lost_localization_brakes_and_fails_after_the_grace(satd: SatdMap, planner: Planner) -> None:
    c = ColliController(satd, PARAMS)
    g = goto(planner, (12.0, HALLWAY_Y, None))
    pose = (20.0, HALLWAY_Y, math.pi)
    ambiguous = Estimate(9.9, *pose, ambiguity=2, localized=False)
    cmd = c.step(g, inputs(10.0, pose, estimate=ambiguous))
    assert cmd == Command("brake")
    assert g.lost_since == 10.0
    cmd = c.step(g, inputs(11.9, pose, estimate=Estimate(11.8, *pose, accuracy=1.5, localized=False)))
    assert cmd == Command("brake")  # a maximum wider than lost_accuracy is lost too
    cmd = c.step(g, inputs(12.1, pose, estimate=Estimate(12.0, *pose, ambiguity=3, localized=False)))
    assert cmd.outcome == "failed" and cmd.reason == "localization-lost" and cmd.action == "none"
    assert cmd.data == {"ambiguity": 3, "accuracy": 0.1}


def test_lost_for_less_than_the_grace_drives_on_afterwards(satd: SatdMap, planner: Planner) -> None:
    c = ColliController(satd, PARAMS)
    g = goto(planner, (12.0, HALLWAY_Y, None))
    pose = (20.0, HALLWAY_Y, math.pi)
    lost = Estimate(9.9, *pose, ambiguity=2, localized=False)
    assert c.step(g, inputs(10.0, pose, estimate=lost)) == Command("brake")
    cmd = c.step(g, inputs(10.1, pose))
    assert cmd.action == "drive" and g.lost_since is None


def test_a_widened_belief_the_localization_still_trusts_drives(satd: SatdMap, planner: Planner) -> None:
    """Visitors crowding a parked robot scatter its belief while it stands where it was: the
    localization keeps its trust (`localized`), and so do colli and the SRC's LOST?."""
    c = ColliController(satd, PARAMS)
    g = goto(planner, (12.0, HALLWAY_Y, None))
    pose = (20.0, HALLWAY_Y, math.pi)
    for t in (10.0, 11.0, 12.5):
        cmd = c.step(g, inputs(t, pose, estimate=Estimate(t - 0.1, *pose, accuracy=1.6, ambiguity=2)))
        assert cmd.action == "drive" and cmd.outcome is None and g.lost_since is None


def test_a_goal_that_does_not_require_localization_drives_lost_in_office_mode(
    satd: SatdMap, planner: Planner
) -> None:
    c = ColliController(satd, PARAMS)
    g = goto(planner, (12.0, HALLWAY_Y, None), require_localized=False)
    pose = (20.0, HALLWAY_Y, math.pi)
    cmd = c.step(g, inputs(10.0, pose, estimate=Estimate(9.9, *pose, ambiguity=4, localized=False)))
    assert cmd.action == "drive" and cmd.mode == "office"  # a guessed region: slow, sonars on
    assert cmd.v <= MODES["office"].max_speed


def test_without_a_recent_estimate_it_brakes_then_reports_localization_down(
    satd: SatdMap, planner: Planner
) -> None:
    c = ColliController(satd, PARAMS)
    g = goto(planner, (12.0, HALLWAY_Y, None), started=10.0)
    pose = (20.0, HALLWAY_Y, math.pi)
    assert c.step(g, inputs(10.5, pose, estimate=False)) == Command("brake")
    stale = Estimate(9.0, *pose)  # older than the goal and more than 1 s old
    assert c.step(g, inputs(12.9, pose, estimate=stale)) == Command("brake")
    cmd = c.step(g, inputs(13.1, pose, estimate=stale))
    assert cmd.action == "brake" and cmd.outcome == "failed" and cmd.reason == "module-down"
    assert cmd.data == {"module": "localization"}


def test_waiting_for_the_plan_it_sends_nothing(satd: SatdMap) -> None:
    c = ColliController(satd, PARAMS)
    assert c.step(goto(None, (12.0, HALLWAY_Y, None)), inputs(10.0, (20.0, HALLWAY_Y, 0.0))) == Command(
        "none"
    )


def test_no_odometry_of_the_estimates_time_brakes(satd: SatdMap, planner: Planner) -> None:
    c = ColliController(satd, PARAMS)
    g = goto(planner, (12.0, HALLWAY_Y, None))
    pose = (20.0, HALLWAY_Y, math.pi)
    assert c.step(g, inputs(10.0, pose, estimate=Estimate(9.5, *pose))) == Command("brake")


def test_the_pose_is_the_estimate_carried_forward_by_odometry(satd: SatdMap, planner: Planner) -> None:
    """The estimate is of the previous scan; since then odometry says the robot drove 0.3 m."""
    c = ColliController(satd, PARAMS)
    g = goto(planner, (12.0, HALLWAY_Y, None))
    hist = OdometryHistory()
    hist.append(9.9, (0.0, 0.0, 0.0))
    hist.append(10.0, (0.2, 0.0, 0.0))
    est = Estimate(9.9, 20.0, HALLWAY_Y, math.pi)  # odometry's +x is the map's -x here
    free = np.full(ANGLES.shape, b21.LASER_RANGE)
    s = StepInput(10.0, 10.0, free, ANGLES, (0.2, 0.0, 0.0), hist, est, odom_now=(10.04, (0.3, 0.0, 0.0)))
    cmd = c.step(g, s)
    assert cmd.feedback is not None
    assert (cmd.feedback["x"], cmd.feedback["y"]) == pytest.approx((19.7, HALLWAY_Y))
    assert c.blackbox[-1][2][:2] == pytest.approx((19.8, HALLWAY_Y))  # the pose at the scan


def test_a_bumper_fails_the_goto_unless_it_was_pressed_at_the_start(satd: SatdMap, planner: Planner) -> None:
    c = ColliController(satd, PARAMS)
    pose = (20.0, HALLWAY_Y, math.pi)
    g = goto(planner, (12.0, HALLWAY_Y, None))
    cmd = c.step(g, inputs(10.0, pose, bumper=True))
    assert cmd.outcome == "failed" and cmd.reason == "bumper"
    pressed = goto(planner, (12.0, HALLWAY_Y, None), bumper_armed=False)  # accepted while pressed
    assert c.step(pressed, inputs(10.1, pose, bumper=True)).action == "drive"
    assert c.step(pressed, inputs(10.2, pose)).action == "drive"  # released: armed again
    assert c.step(pressed, inputs(10.3, pose, bumper=True)).reason == "bumper"


def test_feedback_on_every_change_and_every_feedback_period(satd: SatdMap, planner: Planner) -> None:
    c = ColliController(satd, PARAMS)
    g = goto(planner, (12.0, HALLWAY_Y, None))
    pose = (20.0, HALLWAY_Y, math.pi)
    first = c.step(g, inputs(10.0, pose))
    assert (
        first.feedback is not None
        and first.feedback["remaining"] == 1
        and first.feedback["mode"] == "hallway"
    )
    assert set(first.feedback) == {"remaining", "phase", "mode", "subplan", "x", "y", "theta"}
    assert c.step(g, inputs(10.1, pose)).feedback is None
    assert c.step(g, inputs(10.5, pose)).feedback is not None  # feedback_period later
    assert c.step(g, inputs(10.6, pose, travel_mode="office")).feedback is not None  # the mode changed


def test_the_control_period_follows_the_time_between_steps(satd: SatdMap, planner: Planner) -> None:
    c = ColliController(satd, PARAMS)
    g = goto(planner, (12.0, HALLWAY_Y, None))
    pose = (20.0, HALLWAY_Y, math.pi)
    for i in range(20):  # every other scan skipped: 0.2 s between steps
        c.step(g, inputs(10.0 + 0.2 * i, pose))
    assert c.period == pytest.approx(0.2, abs=1e-3)
    assert c.dwa.p.dt == c.period and c.dwa.p.latency == pytest.approx(c.period + 0.02)


# ---------------------------------------------------------------------- travel modes
def _hallway_side(satd: SatdMap, door: str, distance: float) -> tuple[float, float]:
    cx, cy = satd.doors[door].centre
    for dy in (distance, -distance):
        region = satd.region_at(cx, cy + dy)
        if region is not None and region.kind == "hallway":
            return cx, cy + dy
    raise AssertionError(f"no hallway next to {door}")


def test_in_a_doorway_of_the_route_the_mode_is_doorway(satd: SatdMap) -> None:
    x, y = satd.doors["A-117"].centre
    name, mode = choose_travel_mode(satd, x, y, "auto", {"A-117"})
    assert name == "doorway" and mode == MODES["doorway"]
    assert not mode.use_sonar


def test_a_doorway_merely_passed_in_the_hallway_does_not_count(satd: SatdMap) -> None:
    x, y = _hallway_side(satd, "A-117", 0.5)  # within the doorway radius, on the hallway side
    assert choose_travel_mode(satd, x, y, "auto", set())[0] == "hallway"
    assert choose_travel_mode(satd, x, y, "auto", {"A-117"})[0] == "doorway"


def test_hallway_and_office_by_region(satd: SatdMap) -> None:
    assert choose_travel_mode(satd, 16.7, HALLWAY_Y) == ("hallway", MODES["hallway"])
    assert choose_travel_mode(satd, 24.0, 4.0) == ("office", MODES["office"])  # room A-117


def test_near_a_route_doorway_the_speed_is_capped_to_slow_down_in_time(satd: SatdMap) -> None:
    for distance, capped in ((1.2, True), (3.0, False)):
        x, y = _hallway_side(satd, "A-120", distance)
        name, mode = choose_travel_mode(satd, x, y, "auto", {"A-120"})
        assert name == "hallway"
        cap = math.sqrt(MODES["doorway"].max_speed ** 2 + 2.0 * APPROACH_DECEL * (distance - DOORWAY_RADIUS))
        if capped:
            assert mode.max_speed == pytest.approx(cap) and cap < MODES["hallway"].max_speed
            assert mode.max_turn == MODES["hallway"].max_turn  # only the speed changes
        else:
            assert mode == MODES["hallway"]
        # a door not on the route caps nothing
        assert choose_travel_mode(satd, x, y, "auto", set())[1] == MODES["hallway"]


def test_lost_means_office_and_a_client_mode_is_taken_as_it_is(satd: SatdMap) -> None:
    x, y = satd.doors["A-117"].centre
    assert choose_travel_mode(satd, x, y, "auto", {"A-117"}, lost=True)[0] == "office"
    assert choose_travel_mode(satd, 16.7, HALLWAY_Y, "doorway", set()) == ("doorway", MODES["doorway"])
    xh, yh = _hallway_side(satd, "A-120", 1.0)
    name, mode = choose_travel_mode(satd, xh, yh, "hallway", {"A-120"})
    assert name == "hallway" and mode.max_speed < MODES["hallway"].max_speed  # braking physics still


def test_the_doors_on_a_planned_path(satd: SatdMap) -> None:
    x, y = satd.doors["A-117"].centre
    path = [[x, y - 2.0 + 0.1 * i] for i in range(41)]  # from room A-117 out into the hallway
    assert doors_on_path(satd, path) == {"A-117"}
    assert doors_on_path(satd, [[16.7, HALLWAY_Y], [17.7, HALLWAY_Y]]) == set()
    assert doors_on_path(satd, []) == set()


# ---------------------------------------------------------------------- no middleware
def test_the_moved_code_and_its_tests_import_no_zenoh() -> None:
    """The plain classes (and these tests) run without the middleware: a fresh interpreter that
    imports them has no zenoh module loaded."""
    modules = [
        "maps.poses",
        "modules.colli.controller",
        "modules.colli.travel_modes",
        "modules.colli.dwa",
        "modules.localization.trust",
        "modules.localization.mcl",
        "tests.unit.nav.test_poses",
        "tests.unit.nav.test_colli_controller",
        "tests.unit.nav.test_localization_trust",
    ]
    code = (
        "import importlib, sys\n"
        f"for m in {modules!r}:\n"
        "    importlib.import_module(m)\n"
        "print(sorted(m for m in sys.modules if 'zenoh' in m))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "[]"
