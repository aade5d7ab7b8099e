"""The main-axes Voronoi skeleton of a map and the perceived narrowness it defines (book §5.4.1, Fig. 5.5).

XFRMLEARN explains the robot's behaviour by where it was: in a narrow passage, close to an obstacle,
in free space. "Narrow" is not the clearance at the robot's own position — that changes as the robot
swerves — but the clearance of the closest point of the map's Voronoi skeleton: the width of the
passage the robot is in. The book uses the *main axes* skeleton, the Voronoi borderlines parallel to
the environment's main axes, because the diagonal branches an ordinary skeleton grows into every
corner come and go with sensor noise and map inaccuracy, while the main axes of rooms, hallway and
doorways do not.

Computed once per map on an occupancy grid (rows = y, cols = x): the distance transform of free space
gives every cell's clearance, skimage's medial axis gives the ordinary skeleton, and a local
direction test keeps its main-axes part.
"""

from __future__ import annotations

import math

import numpy as np
from scipy import ndimage
from scipy.spatial import cKDTree
from skimage.morphology import medial_axis

from maps import b21
from maps.satd import LASER_HEIGHT, SatdMap

ROBOT_DIAMETER = 2 * b21.RADIUS  # m: the book's threshold of perceived narrowness

# Heights (m) at which a B21 would hit something: its lasers' plane plus the body up to its top, so
# that table tops and shelves count as obstacles, not only the legs the lasers see.
BODY_HEIGHTS = (LASER_HEIGHT, *np.round(np.arange(0.05, 1.2001, 0.1), 3))


class Skeleton:
    """The main-axes Voronoi skeleton of an occupancy grid, with clearances.

    `occupied` is a bool grid (rows = y, cols = x); cell (r, c) covers
    x in [x0 + c*res, x0 + (c+1)*res) and likewise y, where (x0, y0) = `origin`. Cells outside
    the grid count as occupied: a map's border is a wall.

    Main-axes criterion: a medial-axis pixel is kept when the principal direction of the skeleton
    pixels within `window` m of it (the major axis of their scatter, i.e. the skeleton's local
    direction) lies within `axis_tolerance` of the grid's x or y axis. Straight passages, a
    half-cell wobble in a doorway and T-junctions pass; the 45-degree branches into room corners
    and the curved branches around furniture ends are dropped. Afterwards connected fragments
    shorter than `min_fragment` m (8-connected pixel count × resolution) are dropped too.
    """

    def __init__(
        self,
        occupied: np.ndarray,
        origin: tuple[float, float],
        resolution: float,
        *,
        window: float = 0.25,
        axis_tolerance: float = math.radians(20.0),
        min_fragment: float = 0.3,
    ) -> None:
        self.occupied = np.asarray(occupied, dtype=bool)
        self.origin = (float(origin[0]), float(origin[1]))
        self.resolution = float(resolution)
        # Pad with obstacle so that the grid's border bounds free space. The medial axis breaks
        # ties at random: a fixed seed makes the same map give the same skeleton, run after run.
        free = ~np.pad(self.occupied, 1, constant_values=True)
        medial, dist = medial_axis(free, return_distance=True, rng=0)
        self.medial: np.ndarray = medial[1:-1, 1:-1]  # the ordinary skeleton (all branches)
        # The transform measures centre to the nearest occupied cell's centre; the obstacle's
        # edge is half a cell nearer.
        self._clearance = np.clip(dist[1:-1, 1:-1] - 0.5, 0.0, None) * self.resolution
        self._clearance[self.occupied] = 0.0
        axes = _axis_parallel(self.medial, round(window / self.resolution), axis_tolerance)
        self.main_axes: np.ndarray = _drop_fragments(axes, max(1, math.ceil(min_fragment / self.resolution)))
        rows, cols = np.nonzero(self.main_axes)
        self._points = np.column_stack(
            (
                self.origin[0] + (cols + 0.5) * self.resolution,
                self.origin[1] + (rows + 0.5) * self.resolution,
                self._clearance[rows, cols],
            )
        )
        self._tree = cKDTree(self._points[:, :2]) if len(self._points) else None

    @classmethod
    def of_map(
        cls,
        satd: SatdMap,
        resolution: float = 0.05,
        door_angles: dict[str, float] | None = None,
    ) -> Skeleton:
        """The skeleton of what the robot's body would hit in `satd`.

        Doors are drawn at `door_angles`; by default all open (pi/2), the state in which the
        robot drives through them — pass {} for no door leaves at all.
        """
        if door_angles is None:
            door_angles = {name: math.pi / 2 for name in satd.doors}
        grid = satd.occupancy_grid(BODY_HEIGHTS[0], resolution, door_angles)
        for h in BODY_HEIGHTS[1:]:
            grid |= satd.occupancy_grid(float(h), resolution, door_angles)
        return cls(grid, (satd.bounds[0], satd.bounds[1]), resolution)

    # ------------------------------------------------------------------ queries
    def clearance(self, x: float, y: float) -> float:
        """Distance (m) from (x, y) to the nearest obstacle; 0 in obstacles and outside the map."""
        return float(self.clearance_many(np.array([x]), np.array([y]))[0])

    def clearance_many(self, xs: np.ndarray, ys: np.ndarray) -> np.ndarray:
        """`clearance` for arrays of positions (a whole trace at once)."""
        rows, cols, inside = self._cells(xs, ys)
        out = np.zeros(rows.shape, dtype=float)
        out[inside] = self._clearance[rows[inside], cols[inside]]
        return out

    def nearest(self, x: float, y: float) -> tuple[float, float, float]:
        """The main-axes skeleton point nearest (x, y): (sx, sy, its clearance).

        Raises LookupError when the map has no free space and so no skeleton.
        """
        if self._tree is None:
            raise LookupError("the skeleton is empty: the map has no free space")
        _, i = self._tree.query((x, y))
        sx, sy, c = self._points[i]
        return (float(sx), float(sy), float(c))

    def narrowness(self, x: float, y: float) -> float:
        """The book's perceived narrowness: the clearance (m) of the closest skeleton point."""
        return float(self.narrowness_many(np.array([x]), np.array([y]))[0])

    def narrowness_many(self, xs: np.ndarray, ys: np.ndarray) -> np.ndarray:
        """`narrowness` for arrays of positions; 0 everywhere when the skeleton is empty."""
        pts = np.column_stack((np.asarray(xs, dtype=float).ravel(), np.asarray(ys, dtype=float).ravel()))
        if self._tree is None:
            return np.zeros(len(pts))
        _, idx = self._tree.query(pts)
        return self._points[idx, 2]

    def is_narrow(self, x: float, y: float, threshold: float | None = None) -> bool:
        """Whether (x, y) is perceived as narrow: narrowness below `threshold` (one robot diameter)."""
        return self.narrowness(x, y) < (ROBOT_DIAMETER if threshold is None else threshold)

    def points(self) -> np.ndarray:
        """The main-axes skeleton as an N×3 array of x, y (cell centres, m) and clearance (m)."""
        return self._points.copy()

    def _cells(self, xs: np.ndarray, ys: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        cols = np.floor((np.asarray(xs, dtype=float) - self.origin[0]) / self.resolution).astype(int)
        rows = np.floor((np.asarray(ys, dtype=float) - self.origin[1]) / self.resolution).astype(int)
        ny, nx = self.occupied.shape
        inside = (rows >= 0) & (rows < ny) & (cols >= 0) & (cols < nx)
        return rows, cols, inside


def _axis_parallel(skeleton: np.ndarray, k: int, tolerance: float) -> np.ndarray:
    """The skeleton pixels whose local direction (principal axis of the skeleton pixels within
    a disc of radius `k` cells) is within `tolerance` rad of the x or the y axis."""
    rows, cols = np.nonzero(skeleton)
    out = np.zeros_like(skeleton)
    if len(rows) == 0:
        return out
    k = max(1, k)
    dy, dx = np.mgrid[-k : k + 1, -k : k + 1]
    disc = dx**2 + dy**2 <= k * k
    dx, dy = dx[disc].astype(float), dy[disc].astype(float)
    padded = np.pad(skeleton, k)
    w = padded[rows[:, None] + k + dy.astype(int), cols[:, None] + k + dx.astype(int)].astype(float)
    n = w.sum(axis=1)  # >= 1: the pixel itself
    mx, my = w @ dx / n, w @ dy / n
    cxx = w @ (dx * dx) / n - mx * mx
    cyy = w @ (dy * dy) / n - my * my
    cxy = w @ (dx * dy) / n - mx * my
    angle = np.abs(0.5 * np.arctan2(2 * cxy, cxx - cyy))  # 0..pi/2 from the x axis
    off_axis = np.minimum(angle, np.pi / 2 - angle)
    keep = off_axis <= tolerance
    out[rows[keep], cols[keep]] = True
    return out


def _drop_fragments(mask: np.ndarray, min_pixels: int) -> np.ndarray:
    """`mask` without its 8-connected fragments of fewer than `min_pixels` pixels."""
    labels, count = ndimage.label(mask, structure=np.ones((3, 3), dtype=bool))
    if count == 0:
        return mask
    sizes = np.bincount(labels.ravel())
    big = sizes >= min_pixels
    big[0] = False
    return big[labels]
