"""Planar pose arithmetic shared by the modules that track the robot (localization, colli).

Poses are (x, y, theta) in metres and radians; `compose(p, d)` applies a motion `d` given in
the frame of `p`; `relative(a, b)` is the motion from `a` to `b` in the frame of `a` (so
odometry deltas can be replayed onto an estimate).
"""

from __future__ import annotations

import math

Pose = tuple[float, float, float]


def wrap(a: float) -> float:
    return (a + math.pi) % (2 * math.pi) - math.pi


def compose(p: Pose, d: Pose) -> Pose:
    c, s = math.cos(p[2]), math.sin(p[2])
    return (p[0] + c * d[0] - s * d[1], p[1] + s * d[0] + c * d[1], wrap(p[2] + d[2]))


def relative(a: Pose, b: Pose) -> Pose:
    dx, dy = b[0] - a[0], b[1] - a[1]
    c, s = math.cos(a[2]), math.sin(a[2])
    return (c * dx + s * dy, -s * dx + c * dy, wrap(b[2] - a[2]))
