"""Vectorised 2-D ray casting against line segments.

The world's lasers and sonars, the door estimator's ideal scans and the camera renderer all
need "how far along this ray is the first surface"; they share this one implementation so
that the sensors and the models of the sensors agree on the geometry.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass

import numpy as np

from maps.satd import Box


@dataclass
class Segments:
    """A set of segments p→q with one label index per segment (which object it belongs to)."""

    p: np.ndarray  # (M, 2)
    q: np.ndarray  # (M, 2)
    label: np.ndarray  # (M,) int

    @classmethod
    def empty(cls) -> Segments:
        return cls(np.zeros((0, 2)), np.zeros((0, 2)), np.zeros(0, dtype=np.int64))

    @classmethod
    def from_boxes(cls, boxes: Sequence[Box], labels: Sequence[int] | None = None) -> Segments:
        if not boxes:
            return cls.empty()
        b = np.array([[x.x0, x.y0, x.x1, x.y1] for x in boxes], dtype=float)
        x0, y0, x1, y1 = b.T
        p = np.concatenate([np.c_[x0, y0], np.c_[x1, y0], np.c_[x1, y1], np.c_[x0, y1]])
        q = np.concatenate([np.c_[x1, y0], np.c_[x1, y1], np.c_[x0, y1], np.c_[x0, y0]])
        lab = np.arange(len(boxes)) if labels is None else np.asarray(labels)
        return cls(p, q, np.tile(lab, 4))

    @classmethod
    def from_lines(cls, lines: Iterable[tuple[float, float, float, float]], label: int) -> Segments:
        arr = np.array(list(lines), dtype=float).reshape(-1, 4)
        return cls(arr[:, :2], arr[:, 2:], np.full(len(arr), label, dtype=np.int64))

    def __add__(self, other: Segments) -> Segments:
        return Segments(
            np.vstack([self.p, other.p]),
            np.vstack([self.q, other.q]),
            np.concatenate([self.label, other.label]),
        )

    def near(self, x: float, y: float, radius: float) -> Segments:
        """The segments whose bounding box comes within `radius` of (x, y): a cheap cull."""
        lo = np.minimum(self.p, self.q)
        hi = np.maximum(self.p, self.q)
        keep = (
            (lo[:, 0] <= x + radius)
            & (hi[:, 0] >= x - radius)
            & (lo[:, 1] <= y + radius)
            & (hi[:, 1] >= y - radius)
        )
        return Segments(self.p[keep], self.q[keep], self.label[keep])

    def in_wedge(self, x: float, y: float, centre: float, lo: float, hi: float) -> Segments:
        """The segments that a ray from (x, y) with bearing in `centre` + [lo, hi] can hit
        (-pi < lo <= hi < pi).

        A segment is kept when the bearing interval of its end points (relative to `centre`)
        overlaps the wedge, or when it passes behind the origin (the interval wraps).
        """
        a = np.arctan2(self.p[:, 1] - y, self.p[:, 0] - x) - centre
        b = np.arctan2(self.q[:, 1] - y, self.q[:, 0] - x) - centre
        a = (a + np.pi) % (2 * np.pi) - np.pi
        b = (b + np.pi) % (2 * np.pi) - np.pi
        wraps = np.abs(a - b) > np.pi
        keep = wraps | ((np.maximum(a, b) >= lo) & (np.minimum(a, b) <= hi))
        return Segments(self.p[keep], self.q[keep], self.label[keep])


def cast(
    origin: tuple[float, float], angles: np.ndarray, segs: Segments, max_range: float
) -> tuple[np.ndarray, np.ndarray]:
    """Distances along rays from `origin` at world `angles` to the first segment hit.

    Returns (ranges, labels): `max_range` and -1 where nothing is hit within range.
    """
    angles = np.asarray(angles, dtype=float)
    n = angles.shape[0]
    if segs.p.shape[0] == 0:
        return np.full(n, max_range), np.full(n, -1, dtype=np.int64)
    o = np.asarray(origin, dtype=float)
    d = np.stack([np.cos(angles), np.sin(angles)], axis=1)  # (N, 2)
    s = segs.q - segs.p  # (M, 2)
    w = segs.p - o  # (M, 2)
    denom = d[:, 0:1] * s[None, :, 1] - d[:, 1:2] * s[None, :, 0]  # cross(d, s): (N, M)
    with np.errstate(
        divide="ignore", invalid="ignore", over="ignore"
    ):  # near-parallel rays: huge t, filtered below
        t = (w[None, :, 0] * s[None, :, 1] - w[None, :, 1] * s[None, :, 0]) / denom
        u = (w[None, :, 0] * d[:, 1:2] - w[None, :, 1] * d[:, 0:1]) / denom
    valid = (np.abs(denom) > 1e-12) & (t > 1e-9) & (u >= 0.0) & (u <= 1.0)
    t = np.where(valid, t, np.inf)
    idx = np.argmin(t, axis=1)
    best = t[np.arange(n), idx]
    hit = best <= max_range
    ranges = np.where(hit, best, max_range)
    labels = np.where(hit, segs.label[idx], -1)
    return ranges, labels
