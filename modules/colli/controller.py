"""One control step of colli's ROBOT-GOTO: the inputs of a laser scan in, a velocity command out.

`ColliController.step(goto, inputs)` is what the colli process does on every laser scan of an
active goto (book §2.3.1, §3.2.1): it checks the pose estimate (none or stale: brake, and fail
with `module-down` after `pose_timeout`; lost while the goal requires localization: brake, and
fail with `localization-lost` after `lost_grace`), carries the estimate forward by odometry to
the scan (where the laser's end points are placed), to the sonar reading and to now (the pose
the tracker and the dynamic window judge), lets the `GotoTracker` decide success, progress and
failure, picks the travel mode (`choose_travel_mode`) and gets (v, w) from the dynamic window —
or, aligning with the destination's heading, from the final turn in place. The answer is a
`Command`: what to send the base (drive (v, w), brake, or nothing), the outcome when the goto
ends, and the feedback due.

The dynamic window spans the real control period (an average of the time between steps: scans
are skipped when the process falls behind), and the reaction latency counts the age of the
scan, so that the distance driven before the next command takes effect is part of the stopping
distance. Desk and table tops, which the low lasers pass under, join the obstacles as outline
points from the static map (`hidden_obstacles`).

`Goto` is the state of one goto (the goal, its plan's tracker, the doorways of the route,
feedback and lost bookkeeping); the colli process creates it for an accepted goal, fills in
the plan and hands it to every step. Plain numpy; no middleware.
"""

from __future__ import annotations

import dataclasses
import math
from collections import deque
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Literal, Protocol

import numpy as np

from maps.poses import OdometryHistory, Pose, Stamped
from maps.satd import LASER_HEIGHT, SatdMap
from modules.colli.dwa import Dwa, GotoTracker, laser_points, sonar_points
from modules.colli.nav_params import ModeRegion, active, parameterized, parameters_at
from modules.colli.travel_modes import MODES, choose_travel_mode

if TYPE_CHECKING:
    from tcx.actions import GoalHandle

Sonar = tuple[float, np.ndarray, np.ndarray, Pose]  # (t, ranges, angles, odometry pose at the reading)


def hidden_obstacles(satd: SatdMap, body_height: float = 1.2, spacing: float = 0.05) -> np.ndarray:
    """Outline points (N, 2) of the map's obstacles the laser passes under but the body hits.

    The lasers are mounted low and see only the legs of desks and tables; the sonars see the
    tops only in some modes and with wide cones. The static map knows where the tops are, so
    they join the dynamic window's obstacles as points (a map-based virtual sensor).
    """
    pts: list[np.ndarray] = []
    for b in satd.boxes():
        if LASER_HEIGHT < b.z0 < body_height:
            n_x = max(2, int(math.ceil((b.x1 - b.x0) / spacing)) + 1)
            n_y = max(2, int(math.ceil((b.y1 - b.y0) / spacing)) + 1)
            xs, ys = np.linspace(b.x0, b.x1, n_x), np.linspace(b.y0, b.y1, n_y)
            pts += [
                np.c_[xs, np.full(n_x, b.y0)],
                np.c_[xs, np.full(n_x, b.y1)],
                np.c_[np.full(n_y, b.x0), ys],
                np.c_[np.full(n_y, b.x1), ys],
            ]
    return np.vstack(pts) if pts else np.zeros((0, 2))


@dataclass
class Goto:
    """One active goto: the goal, the tracker of its plan and what the steps keep between them."""

    handle: GoalHandle
    goal: tuple[float, float]
    heading: float | None
    via: list[tuple[float, float]]
    tolerance: float
    require_localized: bool
    started: float
    tracker: GotoTracker | None = None
    passed: int = 0  # via-points passed under earlier plans
    request: int = 0  # id of the plan request whose answer is awaited (0: none)
    lost_since: float | None = None
    bumper_armed: bool = True
    feedback_t: float = -math.inf
    feedback_key: tuple = ()
    mode: str = ""
    replans: int = 0
    plan_timeouts: int = 0  # unanswered plan requests while the planner was alive
    route_doors: set[str] = field(default_factory=set)  # doorways the planned path goes through
    subplans: tuple[ModeRegion, ...] = ()  # an SRNP's parameterizations by region (nav_params)
    door_recheck: str = ""  # "": not yet; "asking": standing while the planner is asked again; "done"


class PoseBelief(Protocol):
    """What a step reads of the localization's estimate (`tcx.messages.PoseEstimate`)."""

    t: float
    x: float
    y: float
    theta: float
    accuracy: float
    ambiguity: int
    localized: bool


@dataclass(frozen=True)
class ControlParams:
    """colli's parameters a control step reads (sim seconds and metres; see `Colli.PARAMS`)."""

    lost_grace: float  # lost this long before the goto fails with localization-lost
    lost_accuracy: float  # a single maximum wider than this counts as lost
    pose_timeout: float  # without a pose estimate this long: module-down
    sonar_age: float  # older sonar readings are not used
    feedback_period: float  # between feedback messages (and on every change)

    @classmethod
    def from_params(cls, params: Mapping[str, Any]) -> ControlParams:
        return cls(**{f.name: params[f.name] for f in dataclasses.fields(cls)})


@dataclass(frozen=True)
class StepInput:
    """What one control step sees: the scan that triggered it and the latest of everything else."""

    t: float  # sim time of the scan
    now: float  # sim time now (the scan's age adds to the reaction latency)
    ranges: np.ndarray  # laser ranges (m, no infinities), one per angle
    angles: np.ndarray  # beam angles in the robot frame (rad)
    odom: Pose  # the odometry pose at the scan
    odometry: OdometryHistory  # recent odometry readings (this scan's included)
    estimate: PoseBelief | None  # the latest pose estimate
    odom_now: Stamped | None = None  # the newest odometry reading (t, pose)
    velocity: tuple[float, float] = (0.0, 0.0)  # (v, w) the dynamic window starts from
    measured_turn: float = 0.0  # odometry's rate of turn (rad/s)
    bumper: bool = False  # a bumper is pressed
    sonar: Sonar | None = None  # the latest sonar reading
    travel_mode: str = "auto"  # auto | office | doorway | hallway


@dataclass(frozen=True)
class Command:
    """What the process does after a step.

    `action`: `drive` sends (v, w), `brake` sends a stop, `none` sends nothing (waiting for the
    plan, or the goto ends: the process stops the robot then anyway). `outcome` (succeeded |
    failed, with `reason` and the result `data`) ends the goto; `feedback` (remaining, phase,
    mode, x, y, theta) is due to the client; `mode` is the travel mode the step chose;
    `recheck_doors`: the robot is blocked on a route through doorways, and the planner is to be
    asked once more before the goto fails (see `ColliController.step`).
    """

    action: Literal["drive", "brake", "none"]
    v: float = 0.0
    w: float = 0.0
    outcome: Literal["succeeded", "failed"] | None = None
    reason: str = ""
    data: dict[str, Any] = field(default_factory=dict)
    feedback: dict[str, Any] | None = None
    mode: str | None = None
    recheck_doors: bool = False


BRAKE = Command("brake")
NOTHING = Command("none")


class ColliController:
    """The control steps of gotos: dynamic window, final turn, tracker and travel modes."""

    def __init__(self, satd: SatdMap, params: ControlParams, dwa: Dwa | None = None) -> None:
        self.satd = satd
        self.params = params
        self.dwa = dwa if dwa is not None else Dwa()
        self.dwa_params = self.dwa.p
        self.period = 0.1  # sim s between control steps (EMA): scans are skipped when the loop falls behind
        self.last_step_t: float | None = None
        self.hidden = hidden_obstacles(satd)
        self.blackbox: deque[tuple] = deque(maxlen=30)  # the last control steps, logged when a goto fails

    def step(self, g: Goto, s: StepInput) -> Command:
        """One control step of the goto `g` on the scan of `s` (updates `g`'s bookkeeping)."""
        t, p = s.t, self.params
        if self.last_step_t is not None and 0.0 < t - self.last_step_t < 1.0:
            self.period = min(max(0.7 * self.period + 0.3 * (t - self.last_step_t), 0.1), 0.5)
        self.last_step_t = t
        # The dynamic window spans what the base reaches before the next command, and a velocity is
        # admissible only if the robot can still stop after driving on until that command takes effect.
        latency = min(self.period + max(0.0, s.now - t), 0.8)
        self.dwa.p = dataclasses.replace(self.dwa_params, dt=self.period, latency=latency)
        est = s.estimate
        if est is None or t - est.t > 1.0:
            since = est.t if est is not None and est.t >= g.started else g.started
            if t - since > p.pose_timeout:
                return Command(
                    "brake", outcome="failed", reason="module-down", data={"module": "localization"}
                )
            return BRAKE
        # lost as the SRC's LOST? fluent has it: the belief's shape, unless the localization still
        # trusts it (a parked robot among visitors whose belief widened has not moved, see
        # modules/localization/trust.py); the trust ends as soon as the robot moves on a wide belief
        lost = not est.localized and (est.ambiguity != 1 or est.accuracy > p.lost_accuracy)
        if lost and g.require_localized:
            g.lost_since = t if g.lost_since is None else g.lost_since
            if t - g.lost_since > p.lost_grace:
                data = {"ambiguity": est.ambiguity, "accuracy": est.accuracy}
                return Command("none", outcome="failed", reason="localization-lost", data=data)
            return BRAKE
        g.lost_since = None
        if g.tracker is None or g.door_recheck == "asking":
            return NOTHING  # waiting for the plan; standing
        stamped = (est.t, (est.x, est.y, est.theta))
        pose_scan = s.odometry.pose_for(stamped, s.odom)
        pose = s.odometry.pose_now(stamped, s.odom_now)
        if pose_scan is None or pose is None:
            return BRAKE
        bumped = False
        if s.bumper:
            bumped = g.bumper_armed
        else:
            g.bumper_armed = True
        vel = s.velocity
        # the rate of turn: the commanded and odometry's
        status = g.tracker.update(t, pose, bumped, turn_rate=max(abs(vel[1]), abs(s.measured_turn)))
        at = {"x": pose[0], "y": pose[1], "theta": pose[2]}
        if status.phase == "succeeded":
            return Command("none", outcome="succeeded", data=at)
        if status.phase == "failed":
            if (status.reason or "blocked") == "blocked" and g.route_doors and not g.door_recheck:
                # Blocked on a route through doorways: most likely a door the plan took for open
                # is closed, and the door estimator's word may be on its way. The planner is
                # asked once more (after a look); a route that is gone fails as unreachable.
                g.door_recheck = "asking"
                return Command("brake", recheck_doors=True, data=at)
            return Command("none", outcome="failed", reason=status.reason or "blocked", data=at)
        mode, tmode = choose_travel_mode(
            self.satd, pose[0], pose[1], s.travel_mode, g.route_doors, lost or not est.localized
        )
        inside = active(g.subplans, pose[0], pose[1])
        subplan = inside[-1].name if inside else None
        if inside:  # a subplan's parameterization overwrites the mode's while the robot is in its region
            params = parameters_at(inside, pose[0], pose[1], {})
            if "travel-mode" in params:
                mode = params["travel-mode"]
                tmode = MODES[mode]
            tmode = parameterized(tmode, params)
        if status.phase == "aligning" and g.heading is not None:
            v, w = self.dwa.turn_to(pose, vel, g.heading, tmode)
        else:
            lx = laser_points(pose_scan, s.ranges, s.angles)
            near = self.hidden[
                np.abs(self.hidden[:, 0] - pose[0]) + np.abs(self.hidden[:, 1] - pose[1]) < 4.0
            ]
            if len(near):
                lx = np.vstack([lx, near])
            sx = None
            if tmode.use_sonar and s.sonar is not None and t - s.sonar[0] <= p.sonar_age:
                sp = s.odometry.pose_for(stamped, s.sonar[3])
                if sp is not None:
                    sx = sonar_points(sp, s.sonar[1], s.sonar[2])
            last = g.tracker.stage == len(g.tracker.stages) - 1
            v, w, info = self.dwa.choose(
                pose, vel, lx, g.tracker.navfn, tmode, sx, goal=g.goal if last else None
            )
            self.blackbox.append(
                (
                    t,
                    pose,
                    pose_scan,
                    vel,
                    (v, w),
                    mode,
                    info.admissible,
                    round(info.free_distance, 2),
                    round(info.clearance, 2),
                    info.emergency,
                    g.tracker.stage,
                )
            )
        feedback = None
        key = (status.remaining, status.phase, mode, subplan)
        if key != g.feedback_key or t - g.feedback_t >= p.feedback_period:
            g.feedback_key, g.feedback_t = key, t
            feedback = {
                "remaining": status.remaining,
                "phase": status.phase,
                "mode": mode,
                "subplan": subplan,
                **at,
            }
        return Command("drive", v, w, feedback=feedback, mode=mode)
