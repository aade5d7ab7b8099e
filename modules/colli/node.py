"""The colli process: ROBOT-GOTO by the dynamic window, following the planner's policy (book §2.3.1, §3.2.1).

Action `rhino/colli/act/goto` — goal {goal: [x, y, theta|null], via: [[x, y], ...], tolerance?: m,
require_localized?: bool (default true)} → accepted → feedback {remaining (NR-OF-REMAINING-DESTS),
phase, mode, x, y, theta} → success {x, y, theta} or failure `blocked` | `unreachable` | `bumper` |
`localization-lost` | `module-down` (data {module: ...}); cancellable at once (the robot stops).
A new goal pre-empts the active one (that one ends `cancelled`).

How a goto runs:

1. The plan: `srv/plan` of the planner with `values` from the current pose estimate; the stages
   (navigation functions to the via-points, then to the goal) become `GridNavFn`s, watched by a
   `GotoTracker`. When the planner publishes `replan` (its door beliefs changed) the rest of the
   route is planned again from where the robot is; an unreachable destination fails the goto.
2. One control step per laser scan (10 Hz sim): the pose is the latest localization estimate
   moved on by the odometry since the scan it was computed from (and up to the newest odometry
   reading); the scan's end points are placed with the pose at the scan, sonar echoes with the
   pose at the sonar reading (in the modes that use sonar); the tracker decides success, progress
   and failure; the dynamic window (or the final turn in place) gives (v, w) for
   `rhino/base_server/cmd_vel`. The travel mode is `auto` (the book's Fig. 3.9 plan: doorway mode
   near a doorway the route goes through, hallway mode in the hallway, office mode elsewhere; on
   the way to a doorway the speed is capped so that the robot can slow down to doorway speed in
   time) unless `srv/set_travel_mode` fixes one. The scans are processed as they come: when the
   loop falls behind (a loaded machine, a high `--speed`) scans are skipped, and the dynamic
   window then spans the real control period and counts the distance driven before the next
   command as part of the stopping distance.
3. Without an active goal it sends nothing: the base server's dead-man switch stops the robot.

Failures because a module is down: localization, laser_server, sonar_server or base_server
losing its liveliness during a goto, no scan for `scan_timeout` or no pose estimate for
`pose_timeout` sim seconds, the planner not answering a (re)plan. `localization-lost`: the estimate
has more than one maximum, or one wider than `lost_accuracy`, for `lost_grace` sim seconds (an
estimate a little too wide to count as `localized`, as when looking through a doorway, still
drives; goals with `require_localized: false`, such as
active localization's moves, drive on: the dynamic window works in the robot's own frame, so it
stays collision-free whatever the estimate).

Desk and table tops, which the low lasers pass under, join the dynamic window's obstacles as
outline points from the static map (a map-based virtual sensor). `srv/stop` {} cancels the
active goto and stops the robot (operators, benches).

Configuration for the HLI: {"travel_mode"}. The map (for travel modes by region) comes from
`maps/<map>.yaml` directly.
"""

from __future__ import annotations

import dataclasses
import logging
import math
import time
from collections import Counter, deque
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from maps.poses import compose, relative, wrap
from maps.satd import LASER_HEIGHT, SatdMap
from modules.colli.dwa import Dwa, GotoParams, GotoTracker, laser_points, sonar_points
from modules.colli.stages import GridNavFn, StageError
from modules.colli.travel_modes import MODES, TravelMode, mode_for_position
from tcx import keys
from tcx.actions import ActionServer, GoalHandle
from tcx.messages import Bumpers, LaserScan, Odometry, PoseEstimate, Replan, SonarScan, Velocity, floats
from tcx.module import Module
from tcx.params import Param

log = logging.getLogger(__name__)

SCAN = keys.data("laser_server", "scan")
SONAR = keys.data("sonar_server", "scan")
ODOMETRY = keys.data("base_server", "odometry")
BUMPERS = keys.data("base_server", "bumpers")
CMD_VEL = keys.data("base_server", "cmd_vel")
POSE = keys.data("localization", "pose")
REPLAN = keys.data("planner", "replan")
PLAN = keys.srv("planner", "plan")
NEEDED = ("localization", "laser_server", "sonar_server", "base_server")
TRAVEL_MODES = ("auto", *MODES)
PLAN_RETRIES = 2  # plan requests asked again when the planner is alive but did not answer in time
DOORWAY_RADIUS = 0.8  # m from a doorway's centre where doorway mode starts (Fig. 3.9)
APPROACH_DECEL = 0.45  # m/s^2 planned when slowing down for a doorway (3/4 of the B21's: latency)
BEAMS = 360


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


def _finite(v: Any) -> bool:
    return not isinstance(v, bool) and isinstance(v, (int, float)) and math.isfinite(v)


@dataclass
class Goto:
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


class Colli(Module):
    """Collision avoidance executing ROBOT-GOTO along the planner's navigation functions."""

    NAME = "colli"
    PARAMS = {
        "map": "a-wing",
        "travel_mode": Param("auto", choices=TRAVEL_MODES, doc="travel mode at start (auto: by position)"),
        # sim s lost (see lost_accuracy) before a goto fails with localization-lost: longer drives blind
        "lost_grace": Param(2.0, min=0.0, max=30.0, doc="sim s lost before a goto fails"),
        # m: a single maximum wider than this counts as lost (0.5..1 m: drive on)
        "lost_accuracy": Param(1.0, min=0.1, max=5.0, doc="m: a wider maximum counts as lost"),
        "pose_timeout": Param(3.0, min=0.1, max=30.0, doc="sim s without a pose before module-down"),
        "scan_timeout": Param(2.0, min=0.1, max=30.0, doc="sim s without a scan before module-down"),
        "plan_timeout": Param(5.0, min=0.1, max=120.0, doc="wall s for the planner to answer"),
        # sim s between feedback messages (and on every change)
        "feedback_period": Param(0.5, min=0.01, max=60.0, doc="sim s between feedback messages"),
        "sonar_age": Param(0.6, min=0.0, max=5.0, doc="sim s: older sonar readings are not used"),
    }

    def setup(self) -> None:
        self.satd = SatdMap.load(self.params["map"])
        if self.params["travel_mode"] not in TRAVEL_MODES:
            raise ValueError(f"travel_mode must be one of {', '.join(TRAVEL_MODES)}")
        self.travel_mode = str(self.params["travel_mode"])
        self.dwa = Dwa()
        self.dwa_params = self.dwa.p
        self.period = 0.1  # sim s between control steps (EMA): scans are skipped when the loop falls behind
        self.last_step_t: float | None = None
        self.hidden = hidden_obstacles(self.satd)
        self.goal: Goto | None = None
        self.pose: PoseEstimate | None = None
        self.odom_hist: deque[tuple[float, tuple[float, float, float]]] = deque(maxlen=100)
        self.odom: Odometry | None = None
        self.sonar: tuple[float, np.ndarray, np.ndarray, tuple[float, float, float]] | None = None
        self.bumper = False
        self.cmd = (0.0, 0.0)
        self.cmd_t = -math.inf
        self.last_scan_t: float | None = None
        self.alive: set[str] = set()
        self.requests = 0
        self.outcomes: Counter[str] = Counter()
        self.steps = 0
        self.step_costs: deque[float] = deque(maxlen=100)
        self.blackbox: deque[tuple] = deque(maxlen=30)  # the last control steps, logged when a goto fails
        self.sim_lag = 0.0
        self.mode_now = ""
        self._watch = None
        self._started_wall = time.monotonic()
        self.bus.subscribe(SCAN, LaserScan, self._on_scan, latest=True)
        self.bus.subscribe(SONAR, SonarScan, self._on_sonar, latest=True)
        self.bus.subscribe(ODOMETRY, Odometry, self._on_odometry, latest=True)
        self.bus.subscribe(BUMPERS, Bumpers, self._on_bumpers, latest=True)
        self.bus.subscribe(POSE, PoseEstimate, self._on_pose, latest=True)
        self.bus.subscribe(REPLAN, Replan, self._on_replan)
        self.bus.serve(keys.srv(self.NAME, "set_travel_mode"), self._set_travel_mode)
        self.bus.serve(keys.srv(self.NAME, "stop"), self._stop_service)
        self.bus.watch_alive(self._on_alive)
        self.server = ActionServer(self.bus, self.NAME, "goto", self._on_goal, self._on_cancel)

    # ------------------------------------------------------------------ configuration
    def _set_travel_mode(self, args: dict[str, Any]) -> dict[str, Any]:
        mode = args.get("mode")
        if mode not in TRAVEL_MODES:
            raise ValueError(f"mode must be one of {', '.join(TRAVEL_MODES)}")
        self.travel_mode = str(mode)
        self.publish_config({"travel_mode": self.travel_mode})
        return {"mode": self.travel_mode}

    def _stop_service(self, _args: dict[str, Any]) -> dict[str, Any]:
        """Operator stop: cancel whatever goto runs (its client gets `cancelled`) and stop the robot."""
        active = self.goal is not None
        if active:
            self._finish("cancelled")
        else:
            self._stop()
        return {"cancelled": active}

    def restore(self, config: dict[str, Any]) -> None:
        if config.get("travel_mode") in TRAVEL_MODES:
            self.travel_mode = str(config["travel_mode"])

    # ------------------------------------------------------------------ goals
    def _on_goal(self, handle: GoalHandle) -> None:
        args = handle.args
        goal = args.get("goal")
        if (
            not isinstance(goal, (list, tuple))
            or len(goal) not in (2, 3)
            or not all(_finite(v) for v in goal[:2])
        ):
            raise ValueError("goal must be [x, y] or [x, y, theta|null] with finite numbers")
        heading = goal[2] if len(goal) == 3 else None
        if heading is not None and not _finite(heading):
            raise ValueError("goal theta must be a finite number or null")
        via_arg = args.get("via") or []
        if not isinstance(via_arg, (list, tuple)) or len(via_arg) > 20:
            raise ValueError("via must be a list of at most 20 [x, y] points")
        via = []
        for p in via_arg:
            if not isinstance(p, (list, tuple)) or len(p) < 2 or not all(_finite(v) for v in p[:2]):
                raise ValueError("every via point must be [x, y] with finite numbers")
            via.append((float(p[0]), float(p[1])))
        tol = args.get("tolerance", 0.15)
        if not _finite(tol) or not 0.02 <= tol <= 3.0:
            raise ValueError("tolerance must be between 0.02 and 3 m")
        b = self.satd.bounds
        for x, y in [goal[:2], *via]:
            if not (b[0] <= x <= b[2] and b[1] <= y <= b[3]):
                raise ValueError(f"({x:.2f}, {y:.2f}) lies outside the map")
        if self.goal is not None:  # pre-empted by the new goal
            old, self.goal = self.goal, None
            old.handle.cancelled()
            self.outcomes["preempted"] += 1
        t = self.clock.now()
        self.goal = Goto(
            handle,
            (float(goal[0]), float(goal[1])),
            None if heading is None else wrap(float(heading)),
            via,
            float(tol),
            bool(args.get("require_localized", True)),
            t,
            bumper_armed=not self.bumper,
        )
        if self._watch is None:
            self._watch = self.loop.call_every(0.25, self._watchdog)
        log.info(
            "goto (%.2f, %.2f%s) via %s",
            goal[0],
            goal[1],
            "" if heading is None else f", {math.degrees(heading):.0f} deg",
            via,
        )
        self.loop.post(lambda g=self.goal: self._start(g))  # after the acceptance went out

    def _start(self, g: Goto) -> None:
        if g is not self.goal:
            return
        if time.monotonic() - self._started_wall > 3.0:
            down = [m for m in NEEDED if m not in self.alive]
            if down:
                self._finish("failed", "module-down", module=down[0])
                return
        self._request_plan()

    def _on_cancel(self, handle: GoalHandle) -> None:
        if self.goal is not None and self.goal.handle is handle:
            self._finish("cancelled")
        else:
            handle.cancelled()

    def _finish(self, outcome: str, reason: str = "", **data: Any) -> None:
        g, self.goal = self.goal, None
        if self._watch is not None:
            self._watch.cancel()
            self._watch = None
        self._stop()
        if g is None:
            return
        self.outcomes[reason or outcome] += 1
        if outcome == "succeeded":
            g.handle.succeed(**data)
        elif outcome == "cancelled":
            g.handle.cancelled()
        else:
            g.handle.fail(reason, **data)
            if reason in ("bumper", "blocked"):
                for step in self.blackbox:
                    log.info(
                        "  step %s",
                        " ".join(
                            f"{v:.3f}"
                            if isinstance(v, float)
                            else str(tuple(round(x, 3) for x in v))
                            if isinstance(v, tuple)
                            else str(v)
                            for v in step
                        ),
                    )
        self.blackbox.clear()
        log.info("goto %s%s %s", outcome, f" ({reason})" if reason else "", data or "")

    def _stop(self) -> None:
        self.bus.publish(CMD_VEL, Velocity(0.0, 0.0))
        self.cmd, self.cmd_t = (0.0, 0.0), self.clock.now()

    # ------------------------------------------------------------------ plans
    def _request_plan(self) -> None:
        g = self.goal
        if g is None:
            return
        pose = self._pose_now()
        if pose is None:
            g.request = -1  # asked again when a pose estimate comes
            return
        self.requests += 1
        rid = self.requests
        g.request = rid
        passed = g.passed + (g.tracker.stage if g.tracker is not None else 0)  # via-points behind the robot
        via = g.via[passed:]
        args = {
            "start": [pose[0], pose[1]],
            "goal": [g.goal[0], g.goal[1], g.heading],
            "via": [list(v) for v in via],
            "values": True,
        }
        self.bus.call_async(
            PLAN, args, lambda r: self._on_plan(g, rid, passed, r), timeout=float(self.params["plan_timeout"])
        )

    def _on_plan(self, g: Goto, rid: int, passed: int, reply: Any) -> None:
        if g is not self.goal or g.request != rid:
            return  # an answer for a goal or a request that is over
        g.request = 0
        if reply is None:
            if (
                "planner" in self.alive and g.plan_timeouts < PLAN_RETRIES
            ):  # alive but slow (a loaded machine): ask again
                g.plan_timeouts += 1
                log.info(
                    "the planner did not answer within %.1f s: asking again", self.params["plan_timeout"]
                )
                self._request_plan()
                return
            self._finish("failed", "module-down", module="planner")
            return
        if not reply.ok:
            self._finish("failed", "unreachable", error=reply.error)
            return
        data = reply.data or {}
        if not data.get("reachable"):
            self._finish("failed", "unreachable", doors=data.get("doors", {}))
            return
        try:
            stages = [GridNavFn.from_stage(st) for st in data.get("stages") or []]
        except StageError as exc:
            self._finish("failed", "unreachable", error=str(exc))
            return
        if not stages:
            self._finish("failed", "unreachable", error="the planner sent no navigation function")
            return
        if g.tracker is not None:
            g.replans += 1
        g.passed = passed
        g.route_doors = self._route_doors(data.get("path") or [])
        g.tracker = GotoTracker(stages, g.heading, GotoParams(tolerance=g.tolerance))
        log.info("plan: cost %.1f, %d stage(s)", data.get("cost") or 0.0, len(stages))

    def _route_doors(self, path: list[Any]) -> set[str]:
        pts = np.asarray(
            [p[:2] for p in path if isinstance(p, (list, tuple)) and len(p) >= 2], dtype=float
        ).reshape(-1, 2)
        out = set()
        for name, door in self.satd.doors.items():
            r = door.doorway
            inside = (
                (pts[:, 0] >= r.x0)
                & (pts[:, 0] <= r.x1)
                & (pts[:, 1] >= r.y0 - 0.3)
                & (pts[:, 1] <= r.y1 + 0.3)
            )
            if inside.any():
                out.add(name)
        return out

    def _on_replan(self, msg: Replan, _key: str) -> None:
        g = self.goal
        if g is None or g.tracker is None:
            return
        log.info("replanning: %s", msg.reason)
        self._request_plan()

    # ------------------------------------------------------------------ inputs
    def _on_alive(self, name: str, up: bool) -> None:
        if up:
            self.alive.add(name)
            return
        self.alive.discard(name)
        g = self.goal
        if g is None:
            return
        if name in NEEDED or (name == "planner" and g.request not in (0, -1)):
            self._finish("failed", "module-down", module=name)

    def _on_pose(self, msg: PoseEstimate, _key: str) -> None:
        self.pose = msg
        if self.goal is not None and self.goal.request == -1:
            self._request_plan()

    def _on_odometry(self, msg: Odometry, _key: str) -> None:
        self.odom = msg

    def _on_bumpers(self, msg: Bumpers, _key: str) -> None:
        self.bumper = any(bool(c) for c in msg.contacts)

    def _on_sonar(self, msg: SonarScan, _key: str) -> None:
        try:
            ranges = floats(msg.ranges).astype(float)
            if ranges.shape[0] != 24 or len(msg.odom) != 3 or not (0 < msg.increment < 1.0):
                raise ValueError("expected 24 sonar ranges and an odometry pose")
        except ValueError as exc:
            self.bus.count_malformed(SONAR, exc)
            return
        ranges = np.where(np.isfinite(ranges), ranges, msg.range_max)
        self.sonar = (msg.t, ranges, msg.angle_min + msg.increment * np.arange(24), tuple(msg.odom))  # type: ignore[arg-type]

    def _on_scan(self, msg: LaserScan, _key: str) -> None:
        try:
            ranges = floats(msg.ranges).astype(float)
            if (
                ranges.shape[0] != BEAMS
                or len(msg.odom) != 3
                or not (0 < msg.increment < 0.1)
                or not (0 < msg.range_max <= 100)
            ):
                raise ValueError(f"expected {BEAMS} beams with a sane geometry")
        except ValueError as exc:
            self.bus.count_malformed(SCAN, exc)
            return
        odom = (float(msg.odom[0]), float(msg.odom[1]), float(msg.odom[2]))
        if self.last_scan_t is not None and msg.t < self.last_scan_t - 1.0:
            self.odom_hist.clear()  # the world started again
        self.last_scan_t = msg.t
        self.odom_hist.append((msg.t, odom))
        if self.goal is not None:
            t0 = time.perf_counter()
            ranges = np.where(np.isfinite(ranges), ranges, msg.range_max)
            self._control(msg.t, ranges, msg.angle_min + msg.increment * np.arange(BEAMS), odom)
            self.step_costs.append(time.perf_counter() - t0)
        self.report_progress(msg.t)
        self.sim_lag = max(0.0, self.clock.now() - msg.t)

    # ------------------------------------------------------------------ poses
    def _odom_at(self, t: float) -> tuple[float, float, float] | None:
        best = None
        for ti, od in reversed(self.odom_hist):
            if abs(ti - t) < 1e-6:
                return od
            if abs(ti - t) < 0.15 and (best is None or abs(ti - t) < best[0]):
                best = (abs(ti - t), od)
        return best[1] if best else None

    def _pose_for(self, odom: tuple[float, float, float]) -> tuple[float, float, float] | None:
        """The map pose of the robot when odometry read `odom`, from the latest estimate."""
        est = self.pose
        if est is None:
            return None
        ref = self._odom_at(est.t)
        if ref is None:
            return None
        return compose((est.x, est.y, est.theta), relative(ref, odom))

    def _pose_now(self) -> tuple[float, float, float] | None:
        if self.odom is not None and (not self.odom_hist or self.odom.t >= self.odom_hist[-1][0]):
            return self._pose_for((self.odom.x, self.odom.y, self.odom.theta))
        if self.odom_hist:
            return self._pose_for(self.odom_hist[-1][1])
        return (self.pose.x, self.pose.y, self.pose.theta) if self.pose is not None else None

    # ------------------------------------------------------------------ control
    def _watchdog(self) -> None:
        """Deadlines of an active goto that no input would reveal (wall timer, sim-time checks)."""
        g = self.goal
        if g is None:
            return
        now = self.clock.now()
        last = (
            self.last_scan_t
            if self.last_scan_t is not None and self.last_scan_t >= g.started - 1.0
            else g.started
        )
        if now - last > self.params["scan_timeout"]:
            self._finish("failed", "module-down", module="laser_server")

    def _control(
        self, t: float, ranges: np.ndarray, angles: np.ndarray, odom: tuple[float, float, float]
    ) -> None:
        g = self.goal
        assert g is not None
        self.steps += 1
        if self.last_step_t is not None and 0.0 < t - self.last_step_t < 1.0:
            self.period = min(max(0.7 * self.period + 0.3 * (t - self.last_step_t), 0.1), 0.5)
        self.last_step_t = t
        # The dynamic window spans what the base reaches before the next command, and a velocity is
        # admissible only if the robot can still stop after driving on until that command takes effect.
        latency = min(self.period + max(0.0, self.clock.now() - t), 0.8)
        self.dwa.p = dataclasses.replace(self.dwa_params, dt=self.period, latency=latency)
        est = self.pose
        if est is None or t - est.t > 1.0:
            self._brake()
            since = est.t if est is not None and est.t >= g.started else g.started
            if t - since > self.params["pose_timeout"]:
                self._finish("failed", "module-down", module="localization")
            return
        lost = est.ambiguity != 1 or est.accuracy > self.params["lost_accuracy"]
        if lost and g.require_localized:
            g.lost_since = t if g.lost_since is None else g.lost_since
            if t - g.lost_since > self.params["lost_grace"]:
                self._finish("failed", "localization-lost", ambiguity=est.ambiguity, accuracy=est.accuracy)
            else:
                self._brake()
            return
        g.lost_since = None
        if g.tracker is None:
            return  # waiting for the plan; standing
        pose_scan = self._pose_for(odom)
        pose = self._pose_now()
        if pose_scan is None or pose is None:
            self._brake()
            return
        bumped = False
        if self.bumper:
            bumped = g.bumper_armed
        else:
            g.bumper_armed = True
        vel = self._velocity()
        measured = self.odom.w if self.odom is not None else 0.0
        status = g.tracker.update(
            t, pose, bumped, turn_rate=max(abs(vel[1]), abs(measured))
        )  # commanded and odometry's
        if status.phase == "succeeded":
            self._finish("succeeded", x=pose[0], y=pose[1], theta=pose[2])
            return
        if status.phase == "failed":
            self._finish("failed", status.reason or "blocked", x=pose[0], y=pose[1], theta=pose[2])
            return
        mode, tmode = self._mode(g, pose, lost or not est.localized)
        self.mode_now = mode
        if status.phase == "aligning" and g.heading is not None:
            v, w = self.dwa.turn_to(pose, vel, g.heading, tmode)
        else:
            lx = laser_points(pose_scan, ranges, angles)
            near = self.hidden[
                np.abs(self.hidden[:, 0] - pose[0]) + np.abs(self.hidden[:, 1] - pose[1]) < 4.0
            ]
            if len(near):
                lx = np.vstack([lx, near])
            sx = None
            if (
                MODES[mode].use_sonar
                and self.sonar is not None
                and t - self.sonar[0] <= self.params["sonar_age"]
            ):
                sp = self._pose_for(self.sonar[3])
                if sp is not None:
                    sx = sonar_points(sp, self.sonar[1], self.sonar[2])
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
        self.bus.publish(CMD_VEL, Velocity(v, w))
        self.cmd, self.cmd_t = (v, w), t
        key = (status.remaining, status.phase, mode)
        if key != g.feedback_key or t - g.feedback_t >= self.params["feedback_period"]:
            g.feedback_key, g.feedback_t = key, t
            g.handle.feedback(
                remaining=status.remaining, phase=status.phase, mode=mode, x=pose[0], y=pose[1], theta=pose[2]
            )

    def _mode(self, g: Goto, pose: tuple[float, float, float], lost: bool = False) -> tuple[str, TravelMode]:
        """The travel mode here (and its parameters, the speed capped ahead of a doorway).

        `auto` is the book's Fig. 3.9 navigation plan: doorway mode near a doorway the route goes
        through, hallway mode in the hallway, office mode elsewhere. A doorway merely passed in the
        hallway does not count. Driving while not localized (active localization's moves), the
        region is a guess: office mode, slow and with sonars, since a doorway the belief does not
        know of may be right ahead. A mode set by a client (the SRC's own Fig. 3.9 policy) is
        taken as it is.

        Whatever the mode, on the way to a doorway of the route the speed is capped so that the
        robot can slow down to doorway speed by the time it reaches the doorway: that is braking
        physics, not policy, and a client that switches to doorway mode only at the doorway
        region would otherwise arrive at hallway speed.
        """
        x, y = pose[0], pose[1]
        if self.travel_mode != "auto":
            name = self.travel_mode
        elif lost:
            name = "office"
        else:
            name = mode_for_position(self.satd, x, y, DOORWAY_RADIUS)
            if name == "doorway":
                door = min(
                    self.satd.doors.values(), key=lambda d: math.hypot(x - d.centre[0], y - d.centre[1])
                )
                if door.name not in g.route_doors:
                    region = self.satd.region_at(x, y)
                    name = (
                        "hallway"
                        if region is not None and region.kind in ("hallway", "doorway")
                        else "office"
                    )
        mode = MODES[name]
        ahead = [
            math.hypot(x - self.satd.doors[d].centre[0], y - self.satd.doors[d].centre[1])
            for d in g.route_doors
        ]
        if ahead and name != "doorway":
            d = min(ahead)
            door_speed = MODES["doorway"].max_speed
            cap = math.sqrt(door_speed**2 + 2.0 * APPROACH_DECEL * max(0.0, d - DOORWAY_RADIUS))
            if cap < mode.max_speed:
                mode = dataclasses.replace(mode, max_speed=cap)
        return name, mode

    def _velocity(self) -> tuple[float, float]:
        """The velocity the dynamic window starts from: the last command, or odometry's if stale."""
        if self.clock.now() - self.cmd_t <= 0.5:
            return self.cmd
        if self.odom is not None:
            return (max(0.0, self.odom.v), self.odom.w)
        return (0.0, 0.0)

    def _brake(self) -> None:
        self.bus.publish(CMD_VEL, Velocity(0.0, 0.0))
        self.cmd, self.cmd_t = (0.0, 0.0), self.clock.now()

    def info(self) -> dict[str, Any]:
        g = self.goal
        return {
            "travel_mode": self.travel_mode,
            "mode": self.mode_now,
            "active": g is not None,
            "goal": None if g is None else [g.goal[0], g.goal[1], g.heading],
            "remaining": None if g is None or g.tracker is None else g.tracker.status.remaining,
            "outcomes": dict(self.outcomes),
            "steps": self.steps,
            "step_ms": round(1e3 * float(np.mean(self.step_costs)), 2) if self.step_costs else None,
            "sim_lag": round(self.sim_lag, 3),
        }
