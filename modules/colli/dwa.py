"""The dynamic window approach (Fox, Burgard & Thrun 1997) following the planner's policy.

Every control cycle the collision avoidance picks a translational and rotational velocity
(v, w) for the synchro-drive B21:

* the *dynamic window*: only velocities reachable from the current ones within one cycle under
  the acceleration limits (`maps.b21`), capped by the travel mode's speeds;
* *admissible* velocities: the robot, driving the circular arc of (v, w), can still brake to a
  stop before the first obstacle on that arc (v <= sqrt(2 a d); with a reaction `latency`, the
  distance driven before the next command takes effect counts too);
* the *objective*: progress along the planner's navigation function (the drop in cost-to-go
  from here to where the arc leads), alignment with the policy's heading there, clearance to
  obstacles, and speed; the travel mode sets the weights and the safety margin.

Using the navigation-function values as the goal term makes the reactive layer follow the
planner's global policy instead of a straight line to the goal, so it does not get trapped in
local minima. Obstacles are points in the world frame: laser end points, and sonar echoes
only where the travel mode uses sonars.

`GotoTracker` watches a ROBOT-GOTO: it advances through the intermediate destinations,
counts the remaining ones (NR-OF-REMAINING-DESTS), decides success, and signals failure when the
destination is unreachable, the robot makes no progress for a while, or a bumper fires.
Plain numpy; no middleware.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from maps import b21
from maps.poses import wrap_angle
from modules.colli.travel_modes import TravelMode
from modules.colli.travel_modes import mode as get_mode


class NavigationFunction(Protocol):
    """What the collision avoidance needs from a planner's navigation function."""

    def value_at(self, x: np.ndarray | float, y: np.ndarray | float) -> np.ndarray: ...

    def descent(self, x: np.ndarray | float, y: np.ndarray | float) -> tuple[np.ndarray, np.ndarray]: ...


@dataclass(frozen=True)
class DwaParams:
    dt: float = 0.1  # s: control cycle
    # s from sensing to the next command taking effect: the robot drives on that long before it brakes
    latency: float = 0.0
    horizon: float = 2.0  # s: arcs are checked this far ahead
    step: float = 0.1  # s: arc sampling
    lookahead: float = 1.0  # s: progress and heading are judged where the arc is after this
    v_samples: int = 7
    w_samples: int = 15
    radius: float = b21.RADIUS
    accel: float = b21.MAX_ACCEL
    turn_accel: float = b21.MAX_TURN_ACCEL
    stop_distance: float = 0.6  # m: below this distance to the goal the speed is capped to stop there


@dataclass(frozen=True)
class DwaInfo:
    admissible: int  # admissible candidates in the window
    free_distance: float  # m along the chosen arc before an obstacle (horizon length if none)
    clearance: float  # m from the robot's edge to the nearest obstacle point now
    score: float
    emergency: bool  # nothing admissible: braking as hard as allowed


def laser_points(
    pose: Sequence[float],
    ranges: np.ndarray,
    angles: np.ndarray,
    max_range: float = b21.LASER_RANGE,
    isolated: float = 0.15,
) -> np.ndarray:
    """World (x, y) of the laser end points that hit something, (N, 2).

    A reading whose end point lies farther than `isolated` from both neighbouring beams' end
    points is a spurious return (no real obstacle is narrower than a beam gap at short range)
    and is dropped, so that a phantom does not stop the robot.
    """
    r = np.asarray(ranges, dtype=float)
    a = np.asarray(angles, dtype=float) + pose[2]
    x, y = pose[0] + r * np.cos(a), pose[1] + r * np.sin(a)
    gap_prev = np.hypot(x - np.roll(x, 1), y - np.roll(y, 1))
    gap_next = np.hypot(x - np.roll(x, -1), y - np.roll(y, -1))
    keep = (r < max_range - 0.01) & ((gap_prev <= isolated) | (gap_next <= isolated))
    return np.c_[x[keep], y[keep]]


def sonar_points(
    pose: Sequence[float],
    ranges: np.ndarray,
    angles: np.ndarray,
    cone: float = b21.SONAR_CONE,
    max_range: float = b21.SONAR_RANGE,
    per_cone: int = 5,
) -> np.ndarray:
    """World (x, y) of sonar echoes, spread across each cone: a sonar only knows that something
    lies at that range somewhere within its cone, so the whole arc counts as an obstacle."""
    r = np.asarray(ranges, dtype=float)
    hit = r < max_range - 0.01
    spread = np.linspace(-cone / 2, cone / 2, per_cone)
    a = (np.asarray(angles, dtype=float)[hit][:, None] + spread[None, :] + pose[2]).ravel()
    rr = np.repeat(r[hit], per_cone)
    return np.c_[pose[0] + rr * np.cos(a), pose[1] + rr * np.sin(a)]


class Dwa:
    """Velocity selection in the dynamic window."""

    def __init__(self, params: DwaParams = DwaParams()) -> None:
        self.p = params
        self.times = np.arange(1, int(round(params.horizon / params.step)) + 1) * params.step

    def window(self, vel: tuple[float, float], m: TravelMode) -> tuple[np.ndarray, np.ndarray]:
        """Candidate (v, w) grids reachable within one cycle, capped by the mode."""
        v0, w0 = vel
        p = self.p
        v_lo = max(0.0, v0 - p.accel * p.dt)
        v_hi = max(v_lo, min(m.max_speed, v0 + p.accel * p.dt))
        w_lo = max(-m.max_turn, w0 - p.turn_accel * p.dt)
        w_hi = min(m.max_turn, w0 + p.turn_accel * p.dt)
        if w_lo > w_hi:  # turning faster than the mode allows (after a mode change): slow down
            w_lo = w_hi = w0 - math.copysign(min(abs(w0) - m.max_turn, p.turn_accel * p.dt), w0)
        vs = np.unique(np.linspace(v_lo, v_hi, p.v_samples))
        ws = np.unique(
            np.r_[np.linspace(w_lo, w_hi, p.w_samples), np.clip(0.0, w_lo, w_hi)]
        )  # straight if possible
        return vs, ws

    def choose(
        self,
        pose: Sequence[float],
        vel: tuple[float, float],
        laser_xy: np.ndarray,
        navfn: NavigationFunction,
        mode: str | TravelMode,
        sonar_xy: np.ndarray | None = None,
        goal: tuple[float, float] | None = None,
    ) -> tuple[float, float, DwaInfo]:
        """The best admissible (v, w) for this cycle; obstacles in world coordinates.

        `goal` (the final destination) caps the speed so that the robot can stop on it.
        """
        m = get_mode(mode) if isinstance(mode, str) else mode
        p = self.p
        x0, y0, th0 = float(pose[0]), float(pose[1]), float(pose[2])
        obstacles = np.asarray(laser_xy, dtype=float).reshape(-1, 2)
        if m.use_sonar and sonar_xy is not None:
            obstacles = np.vstack([obstacles, np.asarray(sonar_xy, dtype=float).reshape(-1, 2)])
        vs, ws = self.window(vel, m)
        V, W = (a.ravel() for a in np.meshgrid(vs, ws, indexing="ij"))
        xs, ys, ths = _arcs(x0, y0, th0, V, W, self.times)  # (C, K)

        reach = m.max_speed * p.horizon + p.radius + m.security + 0.5
        near = (
            obstacles[np.hypot(obstacles[:, 0] - x0, obstacles[:, 1] - y0) < reach]
            if len(obstacles)
            else obstacles
        )
        now = float(np.min(np.hypot(near[:, 0] - x0, near[:, 1] - y0))) - p.radius if len(near) else math.inf
        # Already closer than the mode's security (or touching, now <= 0): never get closer still,
        # but arcs that keep or grow the distance stay admissible, so a robot wedged against a
        # jamb can turn and drive away instead of standing there blocked.
        margin = p.radius + (min(m.security, now) if now > 0.0 else now)
        if len(near):
            d = np.hypot(
                xs[:, :, None] - near[None, None, :, 0], ys[:, :, None] - near[None, None, :, 1]
            ).min(axis=2)
        else:
            d = np.full(xs.shape, math.inf)
        hit = d < margin
        first = np.where(
            hit.any(axis=1), hit.argmax(axis=1), len(self.times)
        )  # index of the first colliding step
        t_free = np.where(first > 0, self.times[np.maximum(first - 1, 0)], 0.0)
        t_free = np.where(first == len(self.times), p.horizon, t_free)
        free = V * t_free
        stopping = V * p.latency + V**2 / (2.0 * p.accel)  # reaction distance plus braking distance
        admissible = (stopping <= free + 1e-9) & ((first > 0) | (V == 0.0))
        if goal is not None:
            dist = math.hypot(goal[0] - x0, goal[1] - y0)
            if dist < p.stop_distance:
                admissible &= V <= max(math.sqrt(2.0 * p.accel * dist) * 0.7, 0.05)

        k = min(int(round(p.lookahead / p.step)), len(self.times)) - 1
        kk = np.minimum(k, np.maximum(first - 1, 0))  # do not judge progress beyond a collision
        idx = np.arange(len(V))
        ex, ey, eth = xs[idx, kk], ys[idx, kk], ths[idx, kk]
        ex = np.where(first == 0, x0, ex)
        ey = np.where(first == 0, y0, ey)
        v_here = float(np.asarray(navfn.value_at(x0, y0)))
        progress = np.clip(
            (v_here - np.asarray(navfn.value_at(ex, ey))) / (m.max_speed * p.lookahead), -1.0, 1.0
        )
        dx, dy = navfn.descent(ex, ey)
        heading = 0.5 * (1.0 + np.cos(eth) * dx + np.sin(eth) * dy)
        clearance = np.clip((d.min(axis=1) - p.radius) / m.clearance_cap, 0.0, 1.0)
        velocity = V / max(m.max_speed, 1e-9)
        score = (
            m.progress_weight * progress
            + m.heading_weight * heading
            + m.clearance_weight * clearance
            + m.velocity_weight * velocity
        )
        if not admissible.any():  # brake as hard as allowed, keep turning towards the policy
            i = int(np.argmax(np.where(V == V.min(), heading, -np.inf)))
            return float(V[i]), float(W[i]), DwaInfo(0, 0.0, now, float(score[i]), True)
        score = np.where(admissible, score, -np.inf)
        i = int(np.argmax(score))
        return (
            float(V[i]),
            float(W[i]),
            DwaInfo(int(admissible.sum()), float(free[i]), now, float(score[i]), False),
        )

    def turn_to(
        self, pose: Sequence[float], vel: tuple[float, float], heading: float, mode: str | TravelMode
    ) -> tuple[float, float]:
        """Stop and rotate in place towards `heading` (the destination's orientation).

        The error is taken where the robot will be when this command takes effect (`latency` s
        at the present rate later): judged on the pose of now, the turn overshoots and, with
        half a second of latency, swings around the heading without ever settling."""
        m = get_mode(mode) if isinstance(mode, str) else mode
        p = self.p
        v = max(0.0, vel[0] - p.accel * p.dt)
        err = wrap_angle(heading - pose[2] - vel[1] * p.latency)
        w_stop = math.sqrt(2.0 * p.turn_accel * abs(err)) * 0.8  # can still stop on the heading
        w_target = math.copysign(min(m.max_turn, w_stop), err)
        w = min(max(w_target, vel[1] - p.turn_accel * p.dt), vel[1] + p.turn_accel * p.dt)
        return v, w


def _arcs(
    x0: float, y0: float, th0: float, v: np.ndarray, w: np.ndarray, t: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Poses along the circular arcs of (v, w) at times t: (C, K) arrays x, y, theta."""
    v, w, t = v[:, None], w[:, None], t[None, :]
    th = th0 + w * t
    straight = np.abs(w) < 1e-6
    ws = np.where(straight, 1.0, w)
    x = np.where(straight, x0 + v * t * math.cos(th0), x0 + v / ws * (np.sin(th) - math.sin(th0)))
    y = np.where(straight, y0 + v * t * math.sin(th0), y0 - v / ws * (np.cos(th) - math.cos(th0)))
    return x, y, th


# ---------------------------------------------------------------------------- ROBOT-GOTO tracking
class GotoStage(Protocol):
    """One leg of a plan (a navigation function to an intermediate or the final destination)."""

    def in_target(self, x: float, y: float) -> bool: ...

    def reachable(self, x: float, y: float, radius: float = 0.0) -> bool: ...

    def value_at(self, x: np.ndarray | float, y: np.ndarray | float) -> np.ndarray: ...

    @property
    def goal_xy(self) -> tuple[float, float]: ...


@dataclass(frozen=True)
class GotoParams:
    tolerance: float = 0.15  # m from the final destination
    heading_tolerance: float = math.radians(10.0)
    settled_turn_rate: float = 0.15  # rad/s: the final turn has (nearly) come to rest
    stuck_time: float = 10.0  # s without progress: blocked
    progress: float = 0.15  # m of cost-to-go that count as progress
    reach_radius: float = 0.5  # m: the destination counts as reachable from cells this close


@dataclass(frozen=True)
class GotoStatus:
    phase: str  # driving | aligning | succeeded | failed
    remaining: int  # NR-OF-REMAINING-DESTS: destinations (intermediate + final) still to reach
    reason: str | None  # failure reason: unreachable | blocked | bumper
    stage: int  # index of the navigation function being followed


class GotoTracker:
    """Success, progress and failure of one ROBOT-GOTO along a chain of navigation functions."""

    def __init__(
        self, stages: Sequence[GotoStage], heading: float | None = None, params: GotoParams = GotoParams()
    ) -> None:
        self.stages = list(stages)
        self.heading = heading
        self.p = params
        self.stage = 0
        self._status = GotoStatus("driving", len(self.stages), None, 0)
        self._best = math.inf
        self._best_t: float | None = None

    @property
    def navfn(self) -> GotoStage:
        """The navigation function the collision avoidance should follow now."""
        return self.stages[self.stage]

    @property
    def status(self) -> GotoStatus:
        return self._status

    def update(
        self, t: float, pose: Sequence[float], bumper: bool = False, turn_rate: float = 0.0
    ) -> GotoStatus:
        """`turn_rate`: the robot's rate of turn (rad/s; the caller passes the larger of the
        commanded and the measured one). The heading counts as reached
        only once the final turn has settled (below `settled_turn_rate`): while the robot turns
        fast, the estimate runs ahead of the true heading and braking adds more turn, and
        judging the heading then left the robot 16-19 deg off a desk's heading under load."""
        if self._status.phase in ("succeeded", "failed"):
            return self._status
        x, y, th = float(pose[0]), float(pose[1]), float(pose[2])
        if bumper:
            return self._finish("failed", "bumper")
        while self.stage < len(self.stages) - 1 and self.stages[self.stage].in_target(x, y):
            self.stage += 1
            self._best, self._best_t = math.inf, None
        nf = self.stages[self.stage]
        if not nf.reachable(x, y, self.p.reach_radius):
            return self._finish("failed", "unreachable")
        remaining = len(self.stages) - self.stage
        last = self.stage == len(self.stages) - 1
        gx, gy = nf.goal_xy
        if last and math.hypot(gx - x, gy - y) <= self.p.tolerance:
            err = abs(wrap_angle(self.heading - th)) if self.heading is not None else 0.0
            if err <= self.p.heading_tolerance and (
                self.heading is None or abs(turn_rate) <= self.p.settled_turn_rate
            ):
                return self._finish("succeeded", None)
            self._status = GotoStatus("aligning", remaining, None, self.stage)
            self._best_t = t  # turning in place is progress of its own
            return self._status
        value = float(np.asarray(nf.value_at(x, y)))
        if self._best_t is None or value < self._best - self.p.progress:
            self._best, self._best_t = value, t
        elif t - self._best_t > self.p.stuck_time:
            return self._finish("failed", "blocked")
        self._status = GotoStatus("driving", remaining, None, self.stage)
        return self._status

    def _finish(self, phase: str, reason: str | None) -> GotoStatus:
        remaining = 0 if phase == "succeeded" else len(self.stages) - self.stage
        self._status = GotoStatus(phase, remaining, reason, self.stage)
        return self._status
