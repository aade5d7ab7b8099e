"""Range sensors of the B21: two merged 180-degree lasers and a ring of 24 sonars.

Both cast rays with `maps.raycast` against the map's boxes seen at their mounting height, plus
the dynamic obstacles the world hands in (door leaves, people). Ranges are measured from the
robot centre, in the robot frame angles of `maps.b21`.

Laser (LASER_HEIGHT, low): walls, table legs, shelves, wastebaskets, doors, people's legs;
Gaussian noise, rare max-range dropouts and rare spurious short readings.

Sonar (SONAR_HEIGHT, with a vertical spread of +-0.15 m, so it sees the table tops just below
the ring): each sonar is a cone of rays reporting the nearest echo. A flat surface hit at a
grazing angle reflects the ping away (specular miss: no echo on that ray), except near a
corner, which scatters sound back in every direction. Crosstalk: a neighbour's strong, near
echo may arrive at a transducer before its own; then it reads half the neighbour's echo path.
Next to two close surfaces — a doorway — this makes the passage look blocked, as on the real
robot.
"""

from __future__ import annotations

import math

import numpy as np

from maps import b21
from maps.raycast import Segments, cast
from maps.satd import LASER_HEIGHT, SONAR_HEIGHT, SatdMap

LASER_SIGMA = 0.015  # m
LASER_DROPOUT = 0.002  # probability of a max-range reading per beam
LASER_SPURIOUS = 0.001  # probability of a spurious short reading per beam

SONAR_SPREAD = 0.15  # m: vertical half-extent of the cone around SONAR_HEIGHT
SONAR_RAYS = 5
SPECULAR_ANGLE = math.radians(40.0)  # incidence beyond which a flat surface gives no echo
CORNER_ZONE = 0.05  # m: hits this close to a corner always echo
CROSSTALK_RANGE = 1.2  # m: only near echoes are strong enough to cross over
CROSSTALK_P = {1: 0.7, 2: 0.4}  # by ring distance of the neighbour


def _facing(segs: Segments, x: float, y: float) -> Segments:
    """Box faces that face (x, y): a ray from outside meets a front face before any back face.

    Valid for `Segments.from_boxes`, whose faces run counter-clockwise (outward normal on the right).
    """
    s = segs.q - segs.p
    keep = (x - segs.p[:, 0]) * s[:, 1] - (y - segs.p[:, 1]) * s[:, 0] > 0
    return Segments(segs.p[keep], segs.q[keep], segs.label[keep])


def _relabel(segs: Segments, start: int) -> Segments:
    return Segments(segs.p, segs.q, np.arange(start, start + len(segs.label), dtype=np.int64))


class SceneMemo:
    """The last noise-free reading and the scene it was cast in (pose and moving segments): a
    robot standing in a still office sees the same scene scan after scan, so the rays are cast
    once and only the noise is drawn anew (the random draws, and so every reading, are the
    same as when every scan was cast)."""

    def __init__(self) -> None:
        self._key: bytes | None = None
        self._value: np.ndarray | None = None

    @staticmethod
    def key(pose: tuple[float, float, float], dynamic: Segments, *extra: np.ndarray) -> bytes:
        parts = [np.asarray(pose, dtype=float).tobytes(), dynamic.p.tobytes(), dynamic.q.tobytes()]
        return b"|".join(parts + [np.asarray(e).tobytes() for e in extra])

    def get(self, key: bytes) -> np.ndarray | None:
        return self._value if key == self._key else None

    def put(self, key: bytes, value: np.ndarray) -> None:
        self._key, self._value = key, value


class Laser:
    """The merged 360-beam laser scan."""

    def __init__(self, satd: SatdMap, rng: np.random.Generator) -> None:
        self.static = Segments.from_boxes([b for b in satd.boxes() if b.seen_at(LASER_HEIGHT)])
        self.angles = b21.laser_angles()
        self._rng = rng
        self._ideal = SceneMemo()

    def scan(self, pose: tuple[float, float, float], dynamic: Segments, noise: bool = True) -> np.ndarray:
        x, y, th = pose
        key = self._ideal.key(pose, dynamic)
        ranges = self._ideal.get(key)
        if ranges is None:
            near = dynamic.near(x, y, b21.LASER_RANGE)
            segs = _facing(self.static.near(x, y, b21.LASER_RANGE), x, y) + near
            ranges, _ = cast((x, y), self.angles + th, segs, b21.LASER_RANGE)
            self._ideal.put(key, ranges)
        if not noise:
            return ranges.astype(np.float32)
        n = len(ranges)
        hit = ranges < b21.LASER_RANGE
        ranges = np.where(hit, ranges + self._rng.normal(0.0, LASER_SIGMA, n), ranges)
        u = self._rng.random(n)
        ranges = np.where(u < LASER_DROPOUT, b21.LASER_RANGE, ranges)
        spurious = u > 1.0 - LASER_SPURIOUS
        ranges = np.where(spurious, self._rng.uniform(0.05, 1.0, n) * ranges, ranges)
        return np.clip(ranges, 0.0, b21.LASER_RANGE).astype(np.float32)


class Sonar:
    """The 24-sonar ring with cones, specular misses and crosstalk."""

    def __init__(self, satd: SatdMap, rng: np.random.Generator) -> None:
        lo, hi = SONAR_HEIGHT - SONAR_SPREAD, SONAR_HEIGHT + SONAR_SPREAD
        self.static = _relabel(Segments.from_boxes([b for b in satd.boxes() if b.z0 <= hi and b.z1 >= lo]), 0)
        self.mount = b21.sonar_angles()
        offsets = np.linspace(-b21.SONAR_CONE / 2, b21.SONAR_CONE / 2, SONAR_RAYS)
        self.ray_angles = (self.mount[:, None] + offsets[None, :]).ravel()
        self._rng = rng
        self._ideal = SceneMemo()

    def scan(self, pose: tuple[float, float, float], dynamic: Segments, diffuse: np.ndarray) -> np.ndarray:
        """Readings (m from the robot centre); `diffuse[k]` marks dynamic segment k as never specular."""
        x, y, th = pose
        key = self._ideal.key(pose, dynamic, diffuse)
        r = self._ideal.get(key)
        if r is None:
            dyn = _relabel(dynamic, len(self.static.label))
            segs = _facing(self.static.near(x, y, b21.SONAR_RANGE), x, y) + dyn.near(x, y, b21.SONAR_RANGE)
            world = self.ray_angles + th
            ranges, labels = cast((x, y), world, segs, b21.SONAR_RANGE)
            echo = self._echoes(x, y, world, ranges, labels, dyn, diffuse)
            r = np.where(echo, ranges, np.inf).reshape(b21.SONAR_COUNT, SONAR_RAYS)
            self._ideal.put(key, r)
        best_ray = np.argmin(r, axis=1)
        own = r[np.arange(b21.SONAR_COUNT), best_ray]
        reading = self._crosstalk(x, y, th, own, best_ray)
        hit = np.isfinite(reading)
        noise = self._rng.normal(0.0, 1.0, b21.SONAR_COUNT) * (0.01 + 0.01 * np.where(hit, reading, 0.0))
        reading = np.where(hit, reading + noise, b21.SONAR_RANGE)
        return np.clip(reading, 0.0, b21.SONAR_RANGE).astype(np.float32)

    def _echoes(
        self,
        x: float,
        y: float,
        world: np.ndarray,
        ranges: np.ndarray,
        labels: np.ndarray,
        dyn: Segments,
        diffuse: np.ndarray,
    ) -> np.ndarray:
        """Which rays return an echo: hit, and not a grazing hit on a flat surface away from corners."""
        hit = labels >= 0
        lab = np.where(hit, labels, 0)
        p = np.vstack([self.static.p, dyn.p])[lab]
        q = np.vstack([self.static.q, dyn.q])[lab]
        s = q - p
        length = np.maximum(np.hypot(s[:, 0], s[:, 1]), 1e-12)
        d = np.stack([np.cos(world), np.sin(world)], axis=1)
        cos_inc = np.abs(d[:, 0] * s[:, 1] - d[:, 1] * s[:, 0]) / length
        point = np.array([x, y]) + ranges[:, None] * d
        corner = np.minimum(np.hypot(*(point - p).T), np.hypot(*(point - q).T)) < CORNER_ZONE
        never_specular = np.concatenate([np.zeros(len(self.static.label), dtype=bool), diffuse])[lab]
        return hit & ((cos_inc >= math.cos(SPECULAR_ANGLE)) | corner | never_specular)

    def _crosstalk(self, x: float, y: float, th: float, own: np.ndarray, best_ray: np.ndarray) -> np.ndarray:
        """Replace a reading by a neighbour's shorter echo path when that echo crosses over."""
        count = b21.SONAR_COUNT
        out = own.copy()
        face = own - b21.RADIUS
        ray = self.ray_angles.reshape(count, SONAR_RAYS)[np.arange(count), best_ray] + th
        hit_x = x + np.where(np.isfinite(own), own, 0.0) * np.cos(ray)
        hit_y = y + np.where(np.isfinite(own), own, 0.0) * np.sin(ray)
        tx = x + b21.RADIUS * np.cos(self.mount + th)
        ty = y + b21.RADIUS * np.sin(self.mount + th)
        for gap, p in CROSSTALK_P.items():
            for shift in (gap, -gap):
                j = (np.arange(count) + shift) % count
                strong = np.isfinite(own[j]) & (face[j] < CROSSTALK_RANGE)
                path = face[j] + np.hypot(hit_x[j] - tx, hit_y[j] - ty)
                crossed = np.where(strong, path / 2 + b21.RADIUS, np.inf)
                take = (self._rng.random(count) < p) & (crossed < out)
                out = np.where(take, crossed, out)
        return out


def leaf_segments(leaves: list[tuple[float, float, float, float]], thickness: float) -> Segments:
    """Door leaves (hinge -> end lines) as thin rectangles: both faces and the free end."""
    lines = []
    for hx, hy, ex, ey in leaves:
        length = max(math.hypot(ex - hx, ey - hy), 1e-9)
        nx, ny = -(ey - hy) / length * thickness / 2, (ex - hx) / length * thickness / 2
        lines += [
            (hx + nx, hy + ny, ex + nx, ey + ny),
            (hx - nx, hy - ny, ex - nx, ey - ny),
            (ex + nx, ey + ny, ex - nx, ey - ny),
        ]
    return Segments.from_lines(lines, 0) if lines else Segments.empty()


def square_segments(centres: list[tuple[float, float]], half: float) -> Segments:
    """Small squares (people's legs or torsos) around the given centres."""
    lines = []
    for x, y in centres:
        x0, y0, x1, y1 = x - half, y - half, x + half, y + half
        lines += [(x0, y0, x1, y0), (x1, y0, x1, y1), (x1, y1, x0, y1), (x0, y1, x0, y0)]
    return Segments.from_lines(lines, 0) if lines else Segments.empty()


OCTAGON = np.arange(8) * (np.pi / 4) + np.pi / 8  # corner angles, counter-clockwise
_CORNER = np.stack([np.cos(OCTAGON), np.sin(OCTAGON)], axis=1)  # (8, 2)
_NEXT = np.roll(_CORNER, -1, axis=0)
_NORMAL = np.stack(
    [np.cos(OCTAGON + np.pi / 8), np.sin(OCTAGON + np.pi / 8)], axis=1
)  # faces' outward normals


def circle_segments(centres: np.ndarray, radius: float, viewer: tuple[float, float]) -> Segments:
    """Round bodies (museum visitors) as octagons with their corners on the circle, only the
    faces a sensor at `viewer` can see (the far half of a convex body is never hit first)."""
    if len(centres) == 0:
        return Segments.empty()
    rel = np.asarray(viewer, dtype=float)[None, :] - centres  # (N, 2) from each centre to the viewer
    apothem = radius * math.cos(math.pi / 8)
    keep = rel @ _NORMAL.T > apothem  # (N, 8): the viewer is outside that face's line
    rows, faces = np.nonzero(keep)
    base = centres[rows]
    return Segments(
        base + radius * _CORNER[faces], base + radius * _NEXT[faces], np.zeros(len(rows), dtype=np.int64)
    )
