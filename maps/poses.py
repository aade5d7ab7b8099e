"""Planar pose arithmetic shared by the modules that track the robot (localization, colli, ...).

Poses are (x, y, theta) in metres and radians; `compose(p, d)` applies a motion `d` given in
the frame of `p`; `relative(a, b)` is the motion from `a` to `b` in the frame of `a` (so
odometry deltas can be replayed onto an estimate: `carry`). `wrap_angle` brings angles (floats
or numpy arrays) into [-pi, pi).

`OdometryHistory` keeps the last odometry readings so that a pose estimate computed for the
scan of time t can be carried forward to another odometry reading (the pose at another scan,
at a sonar reading, or now): the estimate comes late, the odometry is current.
"""

from __future__ import annotations

import math
from collections import deque
from typing import TYPE_CHECKING, overload

if TYPE_CHECKING:
    import numpy as np

Pose = tuple[float, float, float]
Stamped = tuple[float, Pose]  # (t, pose): a pose at sim time t


@overload
def wrap_angle(a: float) -> float: ...


@overload
def wrap_angle(a: np.ndarray) -> np.ndarray: ...


def wrap_angle(a: float | np.ndarray) -> float | np.ndarray:
    """`a` (radians; a float or a numpy array, elementwise) wrapped into [-pi, pi).

    `(a + pi) % 2pi - pi`, the formula the modules always used (results unchanged). In floating
    point an angle a rounding error below an odd multiple of -pi (the float just below -pi,
    say) comes out as +pi: the modulo rounds up to 2pi.
    """
    return (a + math.pi) % (2 * math.pi) - math.pi


def compose(p: Pose, d: Pose) -> Pose:
    c, s = math.cos(p[2]), math.sin(p[2])
    return (p[0] + c * d[0] - s * d[1], p[1] + s * d[0] + c * d[1], wrap_angle(p[2] + d[2]))


def relative(a: Pose, b: Pose) -> Pose:
    dx, dy = b[0] - a[0], b[1] - a[1]
    c, s = math.cos(a[2]), math.sin(a[2])
    return (c * dx + s * dy, -s * dx + c * dy, wrap_angle(b[2] - a[2]))


def carry(pose: Pose, odom_then: Pose, odom_now: Pose) -> Pose:
    """`pose`, the map pose of the robot when odometry read `odom_then`, moved on by the
    odometry since: the map pose when odometry read `odom_now`."""
    return compose(pose, relative(odom_then, odom_now))


class OdometryHistory:
    """The last `maxlen` odometry readings (t, odometry pose), oldest first.

    `at(t)` finds the reading of time t (the one within `window` s closest to it); `pose_for`
    carries a pose estimate of time t to another odometry reading, `pose_now` to the newest.
    """

    def __init__(self, maxlen: int = 100, window: float = 0.15) -> None:
        self.readings: deque[Stamped] = deque(maxlen=maxlen)
        self.window = window

    def __len__(self) -> int:
        return len(self.readings)

    def append(self, t: float, odom: Pose) -> None:
        self.readings.append((t, odom))

    def clear(self) -> None:
        self.readings.clear()

    @property
    def latest(self) -> Stamped | None:
        return self.readings[-1] if self.readings else None

    def at(self, t: float) -> Pose | None:
        """The odometry pose read at `t` (or within `window` s of it, the closest), None if none."""
        best = None
        for ti, od in reversed(self.readings):
            if abs(ti - t) < 1e-6:
                return od
            if abs(ti - t) < self.window and (best is None or abs(ti - t) < best[0]):
                best = (abs(ti - t), od)
        return best[1] if best else None

    def pose_for(self, estimate: Stamped | None, odom: Pose) -> Pose | None:
        """The map pose of the robot when odometry read `odom`, from the estimate (t, pose);
        None without an estimate or when the odometry of the estimate's time is not known."""
        if estimate is None:
            return None
        ref = self.at(estimate[0])
        if ref is None:
            return None
        return carry(estimate[1], ref, odom)

    def pose_now(self, estimate: Stamped | None, newest: Stamped | None = None) -> Pose | None:
        """The map pose now: the estimate carried to `newest` (t, odometry pose; the latest
        odometry message) unless the history holds a newer reading, then to that one. Without
        any odometry, the estimate's own pose."""
        if newest is not None and (not self.readings or newest[0] >= self.readings[-1][0]):
            return self.pose_for(estimate, newest[1])
        if self.readings:
            return self.pose_for(estimate, self.readings[-1][1])
        return estimate[1] if estimate is not None else None
