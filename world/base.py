"""The B21's synchro-drive base: velocity commands with acceleration limits, and drifting odometry.

A synchro drive turns and translates independently and cannot move sideways. The base keeps
the commanded (v, w), and each physics substep moves its velocity toward them within
MAX_ACCEL / MAX_TURN_ACCEL, starting from the velocity the physics actually left (so a wall
that stopped the body stops the base: inertia without tunnelling).

Odometry integrates the true wheel motion with a systematic scale error per robot (a worn
wheel, a miscalibrated gear ratio: fixed for the run) and random per-distance errors, in an
odom frame that starts at the true start pose — the drift localization has to correct.
"""

from __future__ import annotations

import math

import numpy as np

from maps import b21
from maps.poses import wrap_angle


def _clamp(x: float, lim: float) -> float:
    return max(-lim, min(lim, x))


class SynchroBase:
    """Commanded and current velocities of the base (m/s, rad/s).

    The base has its own watchdog: a command older than `WATCHDOG` s of its clock is dropped and
    the base brakes. base_server's dead-man (0.5 s) is the usual stop; this one holds when the
    whole machine is starved and base_server itself falls silent — the robot must not drive on
    blind at hallway speed into a wall.
    """

    WATCHDOG = 0.75  # s without a command before the base brakes by itself

    def __init__(self) -> None:
        self.v_cmd = 0.0
        self.w_cmd = 0.0
        self.v = 0.0
        self.w = 0.0
        self.since_command = 0.0
        self.watchdog_trips = 0

    def command(self, v: float, w: float) -> None:
        """Set the target velocities, clamped to the B21's limits; non-finite values mean stop."""
        self.v_cmd = _clamp(v, b21.MAX_SPEED) if math.isfinite(v) else 0.0
        self.w_cmd = _clamp(w, b21.MAX_TURN_RATE) if math.isfinite(w) else 0.0
        self.since_command = 0.0

    def halt(self) -> None:
        """Bumper stop: drop the translational command (the caller must command again)."""
        self.v_cmd = 0.0

    def advance(self, h: float, v_actual: float, powered: bool = True) -> tuple[float, float]:
        """New (v, w) for a substep of `h` s, starting from the physically achieved speed."""
        self.since_command += h
        if self.since_command > self.WATCHDOG and (self.v_cmd or self.w_cmd):
            self.v_cmd = self.w_cmd = 0.0
            self.watchdog_trips += 1
        v_target, w_target = (self.v_cmd, self.w_cmd) if powered else (0.0, 0.0)
        v0 = _clamp(v_actual, b21.MAX_SPEED)
        self.v = _clamp(v0 + _clamp(v_target - v0, b21.MAX_ACCEL * h), b21.MAX_SPEED)
        self.w = _clamp(self.w + _clamp(w_target - self.w, b21.MAX_TURN_ACCEL * h), b21.MAX_TURN_RATE)
        return self.v, self.w


class Odometry:
    """Dead reckoning from wheel motion, with systematic and random errors.

    Errors: translational scale 1-2 % (sign random), rotational scale 0.5-1 %, a heading drift of
    up to 0.1 deg per metre (uneven wheel wear), and random noise growing with the square root
    of distance (1 cm and 0.2 deg per sqrt(m)) and of rotation (1 % of a radian per sqrt(rad)).
    """

    SIGMA_TRANS = 0.01  # m per sqrt(m)
    SIGMA_ROT_PER_M = math.radians(0.2)  # rad per sqrt(m)
    SIGMA_ROT_PER_RAD = 0.01  # rad per sqrt(rad)

    def __init__(self, pose: tuple[float, float, float], rng: np.random.Generator) -> None:
        self.x, self.y, self.theta = pose
        self.v = 0.0
        self.w = 0.0
        self._rng = rng
        sign = rng.choice([-1.0, 1.0], size=2)
        self.scale_trans = 1.0 + sign[0] * rng.uniform(0.01, 0.02)
        self.scale_rot = 1.0 + sign[1] * rng.uniform(0.005, 0.01)
        self.drift_per_m = rng.uniform(-1.0, 1.0) * math.radians(0.1)

    def update(self, ds: float, dth: float, h: float) -> None:
        """Integrate one substep: true signed distance `ds` along the heading, true turn `dth`."""
        n = self._rng.standard_normal(2)
        ds_o = ds * self.scale_trans + n[0] * self.SIGMA_TRANS * math.sqrt(abs(ds))
        dth_o = (
            dth * self.scale_rot
            + abs(ds) * self.drift_per_m
            + n[1] * math.sqrt(self.SIGMA_ROT_PER_M**2 * abs(ds) + self.SIGMA_ROT_PER_RAD**2 * abs(dth))
        )
        mid = self.theta + dth_o / 2
        self.x += ds_o * math.cos(mid)
        self.y += ds_o * math.sin(mid)
        self.theta = wrap_angle(self.theta + dth_o)
        if h > 0:  # encoder speeds: scaled but free of the random-walk position noise
            self.v = ds * self.scale_trans / h
            self.w = (dth * self.scale_rot + abs(ds) * self.drift_per_m) / h

    def reading(self) -> tuple[float, float, float, float, float]:
        return (self.x, self.y, self.theta, self.v, self.w)
