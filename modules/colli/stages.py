"""Navigation functions received from the planner, as the collision avoidance follows them.

The planner's `srv/plan` (with `values`) sends every stage of a plan as a cost-to-go grid and
the mask of its destination cells. `GridNavFn` gives the dynamic window (`value_at`, `descent`)
and the ROBOT-GOTO tracker (`in_target`, `reachable`, `goal_xy`) what they need from it. The
values are continued into blocked and unreachable cells (nearest reachable value plus a steep
slope) so that a predicted pose in the inflated border points back into free space. Plain
numpy; no middleware.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from scipy import ndimage

SLOPE = 10.0  # cost per metre of the continuation into blocked cells (2 x the border's cost)


class StageError(ValueError):
    """A stage description that does not make a navigation function."""


class GridNavFn:
    def __init__(
        self,
        values: np.ndarray,
        target: np.ndarray,
        origin: tuple[float, float],
        resolution: float,
        goal: tuple[float, float],
        radius: float = 0.0,
    ) -> None:
        self.values = values
        self.target = target
        self.origin = origin
        self.resolution = resolution
        self._goal = goal
        self.radius = radius
        finite = np.isfinite(values)
        if finite.any():
            dist, (ri, ci) = ndimage.distance_transform_edt(~finite, return_indices=True)
            self.ext = values[ri, ci] + SLOPE * dist * resolution
        else:
            self.ext = np.full(values.shape, np.inf)
        gy, gx = (
            np.gradient(self.ext, resolution)
            if finite.any()
            else (np.zeros(values.shape), np.zeros(values.shape))
        )
        self._gx, self._gy = gx, gy

    @classmethod
    def from_stage(cls, st: dict[str, Any]) -> GridNavFn:
        try:
            rows, cols, res = int(st["rows"]), int(st["cols"]), float(st["resolution"])
            origin = (float(st["origin"][0]), float(st["origin"][1]))
            goal = (float(st["goal"][0]), float(st["goal"][1]))
            values = np.frombuffer(st["data"], dtype="<f4").astype(float)
            bits = np.unpackbits(np.frombuffer(st["target"], dtype=np.uint8))
        except (KeyError, TypeError, ValueError, IndexError) as exc:
            raise StageError(f"bad stage: {exc}") from None
        if (
            not (0 < rows <= 5000 and 0 < cols <= 5000 and 0 < res <= 1.0)
            or values.size != rows * cols
            or bits.size < rows * cols
        ):
            raise StageError("stage grid sizes do not match")
        return cls(
            values.reshape(rows, cols),
            bits[: rows * cols].reshape(rows, cols).astype(bool),
            origin,
            res,
            goal,
            float(st.get("radius", 0.0) or 0.0),
        )

    # ------------------------------------------------------------------ what the tracker needs
    @property
    def goal_xy(self) -> tuple[float, float]:
        return self._goal

    def cell(self, x: float, y: float) -> tuple[int, int]:
        return (
            int(math.floor((y - self.origin[1]) / self.resolution)),
            int(math.floor((x - self.origin[0]) / self.resolution)),
        )

    def inside(self, r: int, c: int) -> bool:
        return 0 <= r < self.values.shape[0] and 0 <= c < self.values.shape[1]

    def cost_to_go(self, x: float, y: float) -> float:
        r, c = self.cell(x, y)
        return float(self.values[r, c]) if self.inside(r, c) else math.inf

    def in_target(self, x: float, y: float) -> bool:
        r, c = self.cell(x, y)
        return self.inside(r, c) and bool(self.target[r, c])

    def reachable(self, x: float, y: float, radius: float = 0.0) -> bool:
        r, c = self.cell(x, y)
        k = int(math.ceil(radius / self.resolution))
        window = self.values[max(r - k, 0) : max(r + k + 1, 0), max(c - k, 0) : max(c + k + 1, 0)]
        return bool(np.isfinite(window).any())

    # ------------------------------------------------------------------ what the dynamic window needs
    def value_at(self, x: np.ndarray | float, y: np.ndarray | float) -> np.ndarray:
        return self._bilinear(self.ext, x, y)

    def descent(self, x: np.ndarray | float, y: np.ndarray | float) -> tuple[np.ndarray, np.ndarray]:
        dx = -self._bilinear(self._gx, x, y)
        dy = -self._bilinear(self._gy, x, y)
        n = np.hypot(dx, dy)
        flat = n < 1e-9
        if np.any(flat):
            tx, ty = self._goal
            dx = np.where(flat, tx - np.asarray(x, dtype=float), dx)
            dy = np.where(flat, ty - np.asarray(y, dtype=float), dy)
            n = np.maximum(np.hypot(dx, dy), 1e-12)
        return dx / n, dy / n

    def _bilinear(self, field: np.ndarray, x: np.ndarray | float, y: np.ndarray | float) -> np.ndarray:
        fx = (np.asarray(x, dtype=float) - self.origin[0]) / self.resolution - 0.5
        fy = (np.asarray(y, dtype=float) - self.origin[1]) / self.resolution - 0.5
        ny, nx = field.shape
        fx = np.clip(fx, 0.0, nx - 1.000001)
        fy = np.clip(fy, 0.0, ny - 1.000001)
        c0 = np.floor(fx).astype(int)
        r0 = np.floor(fy).astype(int)
        tx, ty = fx - c0, fy - r0
        f00, f01 = field[r0, c0], field[r0, c0 + 1]
        f10, f11 = field[r0 + 1, c0], field[r0 + 1, c0 + 1]
        return (1 - ty) * ((1 - tx) * f00 + tx * f01) + ty * ((1 - tx) * f10 + tx * f11)
