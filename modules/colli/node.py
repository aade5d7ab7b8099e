"""The colli process: ROBOT-GOTO by the dynamic window, following the planner's policy (book §2.3.1, §3.2.1).

Action `rhino/colli/act/goto` — goal {goal: [x, y, theta|null] or place: NAME (a name of the map,
resolved by `SatdMap.resolve_pose`: furniture at its approach pose, a place, a room, a person's
desk, an exhibit at its presentation pose), via: [[x, y], ...], tolerance?: m,
require_localized?: bool (default true), subplans?: [{name, region, parameters}] (an SRNP's
parameterizations by region, `nav_params`)} → accepted → feedback {remaining
(NR-OF-REMAINING-DESTS), phase, mode, subplan (the active one's name or null), x, y, theta} →
success {x, y, theta} or failure `blocked` | `unreachable` | `bumper` | `localization-lost` |
`module-down` (data {module: ...}); cancellable at once (the robot stops).
A new goal pre-empts the active one (that one ends `cancelled`).

How a goto runs:

1. The plan: `srv/plan` of the planner with `values` from the current pose estimate; the stages
   (navigation functions to the via-points, then to the goal) become `GridNavFn`s, watched by a
   `GotoTracker`. When the planner publishes `replan` (its door beliefs changed) the rest of the
   route is planned again from where the robot is; an unreachable destination fails the goto.
   Blocked (no progress) on a route through doorways, the robot stands `door_recheck` sim s —
   the door estimator's word on a door the plan took for open may be on its way — and asks the
   planner once more: a route that is gone fails `unreachable`, a new one is driven.
2. One control step per laser scan (10 Hz sim; `ColliController.step` in controller.py): the
   pose is the latest localization estimate moved on by the odometry since the scan it was
   computed from (and up to the newest odometry reading: `maps.poses.OdometryHistory`); the
   scan's end points are placed with the pose at the scan, sonar echoes with the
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
has more than one maximum, or one wider than `lost_accuracy`, and the localization no longer
trusts it (`localized` false), for `lost_grace` sim seconds (an estimate a little too wide to
count as `localized`, as when looking through a doorway, still drives, and so does a parked
robot's belief scattered by visitors that the localization still trusts; goals with
`require_localized: false`, such as active localization's moves, drive on: the dynamic window
works in the robot's own frame, so it stays collision-free whatever the estimate).

Desk and table tops, which the low lasers pass under, join the dynamic window's obstacles as
outline points from the static map (a map-based virtual sensor). `srv/stop` {} cancels the
active goto and stops the robot (operators, benches).

Configuration for the HLI: {"travel_mode"}. The map (for travel modes by region) comes from
`maps/<map>.yaml` directly.
"""

from __future__ import annotations

import logging
import math
import time
from collections import Counter, deque
from typing import Any

import numpy as np

from maps.poses import OdometryHistory, Pose, Stamped, wrap_angle
from maps.satd import SatdMap, resolve_place
from modules.colli.controller import ColliController, ControlParams, Goto, StepInput
from modules.colli.dwa import GotoParams, GotoTracker
from modules.colli.nav_params import parse_subplans
from modules.colli.stages import GridNavFn, StageError
from modules.colli.travel_modes import MODES, doors_on_path
from tcx import keys, topics
from tcx.actions import ActionServer, GoalHandle
from tcx.messages import Bumpers, LaserScan, Odometry, PoseEstimate, Replan, SonarScan, Velocity, floats
from tcx.module import Module
from tcx.params import MAP, Param

log = logging.getLogger(__name__)

PLAN = keys.srv("planner", "plan")
NEEDED = ("localization", "laser_server", "sonar_server", "base_server")
TRAVEL_MODES = ("auto", *MODES)
PLAN_RETRIES = 2  # plan requests asked again when the planner is alive but did not answer in time
BEAMS = 360


def _finite(v: Any) -> bool:
    return not isinstance(v, bool) and isinstance(v, (int, float)) and math.isfinite(v)


class Colli(Module):
    """Collision avoidance executing ROBOT-GOTO along the planner's navigation functions."""

    NAME = "colli"
    PARAMS = {
        "map": MAP,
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
        "door_recheck": Param(
            3.0, min=0.0, max=30.0, doc="sim s blocked on a door route before the planner is asked again"
        ),
    }

    def setup(self) -> None:
        self.satd = SatdMap.load(self.params["map"])
        if self.params["travel_mode"] not in TRAVEL_MODES:
            raise ValueError(f"travel_mode must be one of {', '.join(TRAVEL_MODES)}")
        self.travel_mode = str(self.params["travel_mode"])
        self.controller = ColliController(self.satd, ControlParams.from_params(self.params))
        self.goal: Goto | None = None
        self.pose: PoseEstimate | None = None
        self.odom_hist = OdometryHistory(maxlen=100)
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
        self.sim_lag = 0.0
        self.mode_now = ""
        self._watch = None
        self._started_wall = time.monotonic()
        self.bus.on(topics.SCAN, self._on_scan, latest=True)
        self.bus.on(topics.SONAR, self._on_sonar, latest=True)
        self.bus.on(topics.ODOMETRY, self._on_odometry, latest=True)
        self.bus.on(topics.BUMPERS, self._on_bumpers, latest=True)
        self.bus.on(topics.POSE, self._on_pose, latest=True)
        self.bus.on(topics.REPLAN, self._on_replan)
        self.bus.serve(keys.srv(self.NAME, "set_travel_mode"), self._set_travel_mode)
        self.bus.serve(keys.srv(self.NAME, "stop"), self._stop_service)
        self.bus.watch_alive(self._on_alive)
        self.server = ActionServer(self.bus, self.NAME, "goto", self._on_goal, self._on_cancel)

    # ------------------------------------------------------------------ configuration
    def on_params_changed(self, names: set[str]) -> None:
        self.controller.params = ControlParams.from_params(self.params)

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
        if "place" in args:  # a name of the map: furniture, place, room, person, exhibit
            if goal is not None:
                raise ValueError("give goal or place, not both")
            goal = list(resolve_place(self.satd, args["place"]))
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
        subplans = parse_subplans(args.get("subplans"))  # a plan's parameterizations by region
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
            None if heading is None else wrap_angle(float(heading)),
            via,
            float(tol),
            bool(args.get("require_localized", True)),
            t,
            bumper_armed=not self.bumper,
            subplans=subplans,
        )
        if self._watch is None:
            self._watch = self.loop.call_every(0.25, self._watchdog)
        log.info(
            "goto (%.2f, %.2f%s) via %s%s",
            goal[0],
            goal[1],
            "" if heading is None else f", {math.degrees(heading):.0f} deg",
            via,
            f" with subplans {[sp.name for sp in subplans]}" if subplans else "",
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
                for step in self.controller.blackbox:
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
        self.controller.blackbox.clear()
        log.info("goto %s%s %s", outcome, f" ({reason})" if reason else "", data or "")

    def _stop(self) -> None:
        self.bus.send(topics.CMD_VEL, Velocity(0.0, 0.0))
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
        if g.door_recheck == "asking":
            g.door_recheck = "done"  # the new route gets its own chance; blocked again ends the goto
        g.passed = passed
        g.route_doors = doors_on_path(self.satd, data.get("path") or [])
        g.tracker = GotoTracker(stages, g.heading, GotoParams(tolerance=g.tolerance))
        log.info("plan: cost %.1f, %d stage(s)", data.get("cost") or 0.0, len(stages))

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
            self.bus.count_malformed(topics.SONAR.key, exc)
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
            self.bus.count_malformed(topics.SCAN.key, exc)
            return
        odom = (float(msg.odom[0]), float(msg.odom[1]), float(msg.odom[2]))
        if self.last_scan_t is not None and msg.t < self.last_scan_t - 1.0:
            self.odom_hist.clear()  # the world started again
        self.last_scan_t = msg.t
        self.odom_hist.append(msg.t, odom)
        if self.goal is not None:
            t0 = time.perf_counter()
            ranges = np.where(np.isfinite(ranges), ranges, msg.range_max)
            self._control(msg.t, ranges, msg.angle_min + msg.increment * np.arange(BEAMS), odom)
            self.step_costs.append(time.perf_counter() - t0)
        self.report_progress(msg.t)
        self.sim_lag = max(0.0, self.clock.now() - msg.t)

    # ------------------------------------------------------------------ poses
    def _estimate(self) -> Stamped | None:
        """The latest pose estimate as (t, pose)."""
        est = self.pose
        return None if est is None else (est.t, (est.x, est.y, est.theta))

    def _pose_now(self) -> Pose | None:
        """The latest estimate moved on by the odometry since, to the newest odometry reading."""
        od = self.odom
        return self.odom_hist.pose_now(
            self._estimate(), None if od is None else (od.t, (od.x, od.y, od.theta))
        )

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
        """One control step (`ColliController.step`) on the scan of `t`, and what it decides."""
        g = self.goal
        assert g is not None
        self.steps += 1
        od = self.odom
        cmd = self.controller.step(
            g,
            StepInput(
                t,
                self.clock.now(),
                ranges,
                angles,
                odom,
                self.odom_hist,
                self.pose,
                odom_now=None if od is None else (od.t, (od.x, od.y, od.theta)),
                velocity=self._velocity(),
                measured_turn=od.w if od is not None else 0.0,
                bumper=self.bumper,
                sonar=self.sonar,
                travel_mode=self.travel_mode,
            ),
        )
        if cmd.mode is not None:
            self.mode_now = cmd.mode
        if cmd.action == "brake":
            self._brake()
        elif cmd.action == "drive":
            self.bus.send(topics.CMD_VEL, Velocity(cmd.v, cmd.w))
            self.cmd, self.cmd_t = (cmd.v, cmd.w), t
        if cmd.feedback is not None:
            g.handle.feedback(**cmd.feedback)
        if cmd.recheck_doors:
            log.info("blocked on a route through %s: asking the planner again", sorted(g.route_doors))
            delay = self.clock.wall_delay(self.params["door_recheck"])
            self.loop.call_later(delay, lambda: self._request_plan() if self.goal is g else None)
        if cmd.outcome is not None:
            self._finish(cmd.outcome, cmd.reason, **cmd.data)

    def _velocity(self) -> tuple[float, float]:
        """The velocity the dynamic window starts from: the last command, or odometry's if stale."""
        if self.clock.now() - self.cmd_t <= 0.5:
            return self.cmd
        if self.odom is not None:
            return (max(0.0, self.odom.v), self.odom.w)
        return (0.0, 0.0)

    def _brake(self) -> None:
        self.bus.send(topics.CMD_VEL, Velocity(0.0, 0.0))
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
