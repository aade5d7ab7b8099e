"""Synthetic sensor data for the navigation tests: a noisy B21 laser in the SATD A-wing.

The scans come from `maps.raycast` against the boxes seen at laser height plus the door leaves
(which the localization does not know), with 1.5 cm Gaussian noise and a few max-range and short
outliers, like the world's emulated laser.
"""

from __future__ import annotations

import math

import numpy as np

from maps import b21
from maps.raycast import Segments, cast
from maps.satd import LASER_HEIGHT, SONAR_HEIGHT, Box, SatdMap

NOISE = 0.015


def segments(satd: SatdMap, doors: dict[str, float], extra: list[Box] | None = None) -> Segments:
    """Everything the laser can hit: walls and furniture at laser height, door leaves, extra boxes."""
    boxes = [b for b in satd.boxes() if b.seen_at(LASER_HEIGHT)] + list(extra or [])
    segs = Segments.from_boxes(boxes)
    for i, (name, angle) in enumerate(sorted(doors.items())):
        d = satd.doors[name]
        segs = segs + Segments.from_lines([(*d.hinge, *d.leaf_end(angle))], label=10_000 + i)
    return segs


def scan(
    segs: Segments, pose: tuple[float, float, float], rng: np.random.Generator, outliers: float = 0.02
) -> tuple[np.ndarray, np.ndarray]:
    """A 360-beam scan (ranges, robot-frame angles) from the true `pose`."""
    x, y, th = pose
    angles = b21.laser_angles()
    r, label = cast((x, y), angles + th, segs.near(x, y, b21.LASER_RANGE), b21.LASER_RANGE)
    r = np.where(label >= 0, r + rng.normal(0.0, NOISE, r.shape), b21.LASER_RANGE)  # no return: max range
    u = rng.random(r.shape)
    r = np.where(u < outliers / 2, b21.LASER_RANGE, r)
    r = np.where((u >= outliers / 2) & (u < outliers), r * rng.random(r.shape), r)
    return np.clip(r, 0.0, b21.LASER_RANGE), angles


def compose(
    pose: tuple[float, float, float], delta: tuple[float, float, float]
) -> tuple[float, float, float]:
    """pose ⊕ delta (delta in the frame of pose)."""
    x, y, th = pose
    dx, dy, dth = delta
    c, s = math.cos(th), math.sin(th)
    return (x + c * dx - s * dy, y + s * dx + c * dy, (th + dth + math.pi) % (2 * math.pi) - math.pi)


def relative(a: tuple[float, float, float], b: tuple[float, float, float]) -> tuple[float, float, float]:
    """The motion from pose a to pose b, in the frame of a."""
    dx, dy = b[0] - a[0], b[1] - a[1]
    c, s = math.cos(a[2]), math.sin(a[2])
    return (c * dx + s * dy, -s * dx + c * dy, (b[2] - a[2] + math.pi) % (2 * math.pi) - math.pi)


def waypoints_path(points: list[tuple[float, float]], step: float) -> list[tuple[float, float, float]]:
    """Poses every `step` metres along a polyline, heading along the current segment."""
    out: list[tuple[float, float, float]] = []
    for (x0, y0), (x1, y1) in zip(points[:-1], points[1:]):
        n = max(1, int(round(math.hypot(x1 - x0, y1 - y0) / step)))
        th = math.atan2(y1 - y0, x1 - x0)
        out += [(x0 + (x1 - x0) * i / n, y0 + (y1 - y0) * i / n, th) for i in range(n)]
    x0, y0 = points[-2]
    x1, y1 = points[-1]
    out.append((x1, y1, math.atan2(y1 - y0, x1 - x0)))
    return out


def angle_diff(a: float, b: float) -> float:
    return abs((a - b + math.pi) % (2 * math.pi) - math.pi)


def sonar(segs: Segments, pose: tuple[float, float, float]) -> tuple[np.ndarray, np.ndarray]:
    """24 sonar ranges (nearest echo within each 15° cone, 5 rays) and their robot-frame angles."""
    x, y, th = pose
    angles = b21.sonar_angles()
    spread = np.linspace(-b21.SONAR_CONE / 2, b21.SONAR_CONE / 2, 5)
    rays = (angles[:, None] + spread[None, :]).ravel() + th
    r, _ = cast((x, y), rays, segs.near(x, y, b21.SONAR_RANGE), b21.SONAR_RANGE)
    return r.reshape(len(angles), -1).min(axis=1), angles


def sonar_segments(satd: SatdMap, doors: dict[str, float], extra: list[Box] | None = None) -> Segments:
    boxes = [b for b in satd.boxes() if b.seen_at(SONAR_HEIGHT)] + list(extra or [])
    segs = Segments.from_boxes(boxes)
    lines = [(*satd.doors[n].hinge, *satd.doors[n].leaf_end(a)) for n, a in doors.items()]
    return segs + Segments.from_lines(lines, label=10_000) if lines else segs


class Body:
    """The robot's disc against everything below its height (desk tops too) and the door leaves."""

    def __init__(
        self, satd: SatdMap, doors: dict[str, float], extra: list[Box] | None = None, height: float = 1.2
    ) -> None:
        boxes = [b for b in satd.boxes() if b.z0 < height] + list(extra or [])
        self.boxes = np.array([[b.x0, b.y0, b.x1, b.y1] for b in boxes])
        self.leaves = np.array(
            [(*satd.doors[n].hinge, *satd.doors[n].leaf_end(a)) for n, a in doors.items()]
        ).reshape(-1, 4)

    def clearance(self, x: float, y: float) -> float:
        """Distance from the robot's edge to the nearest surface (negative: collision)."""
        b = self.boxes
        dx = np.maximum(np.maximum(b[:, 0] - x, 0.0), x - b[:, 2])
        dy = np.maximum(np.maximum(b[:, 1] - y, 0.0), y - b[:, 3])
        d = float(np.hypot(dx, dy).min())
        if len(self.leaves):
            p, q = self.leaves[:, :2], self.leaves[:, 2:]
            s = q - p
            t = np.clip(((x - p[:, 0]) * s[:, 0] + (y - p[:, 1]) * s[:, 1]) / (s**2).sum(axis=1), 0.0, 1.0)
            d = min(d, float(np.hypot(p[:, 0] + t * s[:, 0] - x, p[:, 1] + t * s[:, 1] - y).min()))
        return d - b21.RADIUS


def integrate(pose: tuple[float, float, float], v: float, w: float, dt: float) -> tuple[float, float, float]:
    """Exact unicycle motion for one cycle."""
    x, y, th = pose
    if abs(w) < 1e-9:
        return (x + v * dt * math.cos(th), y + v * dt * math.sin(th), th)
    th2 = th + w * dt
    return (
        x + v / w * (math.sin(th2) - math.sin(th)),
        y - v / w * (math.cos(th2) - math.cos(th)),
        (th2 + math.pi) % (2 * math.pi) - math.pi,
    )


def execute_legs(
    mcl, pose: tuple[float, float, float], legs, segs: Segments, rng: np.random.Generator
) -> tuple[float, float, float]:
    """Drive relative legs (turn, distance) in 10° / 10 cm steps, feeding odometry and scans to `mcl`."""
    for turn, dist in legs:
        n_turn = max(1, int(abs(turn) / math.radians(10.0)))
        n_drive = max(1, int(dist / 0.1))
        for d in [(0.0, 0.0, turn / n_turn)] * n_turn + [(dist / n_drive, 0.0, 0.0)] * n_drive:
            pose = compose(pose, d)
            mcl.move(d)
            mcl.update_scan(*scan(segs, pose, rng))
    return pose
