"""The B21 camera as the vision tasks model it: the projection `world.camera` renders with.

The renderer casts one horizontal ray per column and tilts only the vertical direction, so a
world point's column depends on its horizontal bearing alone, and its row on its height and
forward distance along the (tilted) optical axis. Recognition predicts edges with exactly this
model; a textbook pinhole would bend vertical edges that the camera shows straight.

Image coordinates are OpenCV's: pixel centres at integers, `u` to the right, `v` down.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from maps.b21 import CAMERA_FOV, CAMERA_HEIGHT

NEAR = 0.05  # m: points closer to the camera plane than this do not project


@dataclass(frozen=True)
class CameraModel:
    width: int = 320
    height: int = 240
    fov: float = CAMERA_FOV  # horizontal field of view (rad)
    mount: float = CAMERA_HEIGHT  # m above the floor

    @property
    def focal(self) -> float:
        """Focal length in pixels (square pixels: the same vertically)."""
        return (self.width / 2) / math.tan(self.fov / 2)

    def project(
        self, pose: np.ndarray | tuple[float, float, float], pan: float, tilt: float, points: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """Image coordinates (N, 2) of world points (N, 3) and whether each one projects.

        `pose` is the robot's (x, y, heading); pan and tilt are the head's angles (rad).
        """
        pts = np.asarray(points, dtype=float).reshape(-1, 3)
        x, y, heading = float(pose[0]), float(pose[1]), float(pose[2])
        yaw = heading + pan
        c, s = math.cos(yaw), math.sin(yaw)
        ct, st = math.cos(tilt), math.sin(tilt)
        dx, dy, dz = pts[:, 0] - x, pts[:, 1] - y, pts[:, 2] - self.mount
        fwd = dx * c + dy * s
        lat = -dx * s + dy * c
        depth = fwd * ct + dz * st
        ok = (fwd > NEAR) & (depth > NEAR)
        f = self.focal
        with np.errstate(divide="ignore", invalid="ignore"):
            u = self.width / 2 - 0.5 - f * lat / np.where(ok, fwd, 1.0)
            v = self.height / 2 - 0.5 - f * (dz * ct - fwd * st) / np.where(ok, depth, 1.0)
        return np.stack([u, v], axis=1), ok

    def inside(self, uv: np.ndarray, margin: float = 0.0) -> np.ndarray:
        return (
            (uv[:, 0] >= -margin)
            & (uv[:, 0] <= self.width - 1 + margin)
            & (uv[:, 1] >= -margin)
            & (uv[:, 1] <= self.height - 1 + margin)
        )
