"""Viewpoints and looks: where the robot can stand and how likely each look there sees each cell.

A search action of the book navigates to a viewpoint, points the camera and runs the target
detection procedure (§6.4.3). Here the candidate viewpoints are a lattice over the free space of
the planner's occupancy grid (cells with at least `VIEWPOINT_CLEARANCE` m to the nearest obstacle
at robot height: the B21 can stand and turn there), one per `spacing` m of each room and of the
hallway. At a viewpoint the pan-tilt head turns the camera round in `LOOKS` looks of one field of
view each (60°: the head pans ±159°, so the camera sees the full circle without the base
turning), every look costing `LOOK_S` seconds.

A look detects an item in a cell with

    P_OPERATOR · ramp(letter image area)   if the cell is in the image and in sight, else 0.

* In the image: the letter's centre projects into the 320 x 240 frame of the camera model the
  Recipe operators use (`modules.recipe.tasks.camera.CameraModel`) at the look's bearing and
  `TILT` (the tilt of the letter checks in bench/recipe.py: floor cells from 1 m, desk tops
  from 0.4 m).
* In sight: ray casting from the camera (1.25 m up) over the occupancy heights of the map —
  walls, shelves, desk tops, wastebaskets and door leaves; a closed door is a wall
  (`Viewshed`).
* P_OPERATOR: the courier's desk-letter check (`modules.recipe.tasks.letter.letters_on_desk`,
  position on the desk unknown, owner behind it) was right 108 of 108 times in bench/recipe.py
  (light 0.7..1.3, pose off by σ = 10 cm / 3°); the 95 % lower confidence bound of 108/108 (rule
  of three) is 1 - 3/108 ≈ 0.97, which is what a look is credited with.
* ramp: the operators keep colour blobs of at least a fifth of the expected area and 4 pixels;
  rendered red letters found by `colour_mask` + `find_blobs` shrink from ~1400 px at 1 m to
  ~60 px at 5 m and ~20 px at 7 m (floor, tilt -0.5: docs/search.md). A look is credited in full
  down to `AREA_FULL_PX` and not at all below `AREA_MIN_PX` (find_blobs' default minimum).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from functools import cached_property
from typing import Any

import numpy as np
from scipy import ndimage, sparse

from maps.b21 import CAMERA_HEIGHT
from maps.satd import SatdMap
from modules.planner.navfn import NavGrid
from modules.recipe.tasks.camera import CameraModel
from modules.recipe.tasks.letter import LETTER_SIZE
from src_agent.search.space import SearchSpace
from world.camera import DOOR_HEIGHT
from world.devices import PAN_RATE

LOOKS = 6  # looks per viewpoint: one 60° field of view each, the full circle
TILT = -0.5  # rad: the camera looks down as in the letter checks (bench/recipe.py)
LOOK_DWELL_S = 1.0  # s: the head settles, an image is grabbed and segmented
LOOK_S = (2 * math.pi / LOOKS) / PAN_RATE + LOOK_DWELL_S  # one look: pan by a field of view, dwell
P_OPERATOR = 1.0 - 3.0 / 108  # 95 % lower bound of the desk-letter check's 108/108 (bench/recipe.py)
AREA_MIN_PX, AREA_FULL_PX = 20.0, 80.0  # letter image area (320 x 240): not credited .. fully credited
MAX_RANGE = 8.0  # m: beyond, a letter covers fewer than AREA_MIN_PX pixels even on the floor
VIEWPOINT_CLEARANCE = 0.35  # m to the nearest obstacle at robot height (radius 0.26 + margin)
RAYS = 720  # bearings of the line-of-sight sweep (0.5°: 7 cm apart at MAX_RANGE)
OPEN = math.pi / 2  # door angle of an open door


@dataclass(frozen=True)
class Viewpoint:
    id: int
    x: float
    y: float
    region: str  # the room (or hallway) it stands in

    @property
    def xy(self) -> tuple[float, float]:
        return (self.x, self.y)


@dataclass(frozen=True, eq=False)
class ViewpointSet:
    """Viewpoints with `looks` looks each; `detection[v * looks + k, i]` is the probability that
    look k at viewpoint v detects an item lying in cell i of `space` (a sparse looks x cells matrix)."""

    space: SearchSpace
    viewpoints: tuple[Viewpoint, ...]
    detection: Any  # scipy.sparse.csr_matrix (looks x cells)
    looks: int = LOOKS
    look_s: float = LOOK_S

    def __post_init__(self) -> None:
        if self.detection.shape != (len(self.viewpoints) * self.looks, self.space.size):
            raise ValueError("detection must have one row per look and one column per possible cell")
        if any(vp.id != i for i, vp in enumerate(self.viewpoints)):
            raise ValueError("viewpoint ids must be their positions in the set")

    @property
    def n_looks(self) -> int:
        return len(self.viewpoints) * self.looks

    def bearing(self, look: int) -> float:
        """World bearing (rad) the camera points at in `look`."""
        return 2 * math.pi * (look % self.looks) / self.looks

    def look_cells(self, look: int) -> tuple[np.ndarray, np.ndarray]:
        """The cells `look` can detect an item in, and the probabilities."""
        d = self.detection
        lo, hi = d.indptr[look], d.indptr[look + 1]
        return d.indices[lo:hi], d.data[lo:hi]

    @cached_property
    def coverage(self) -> np.ndarray:
        """Sparse (viewpoints x cells): P(one of the viewpoint's looks detects an item in the cell)."""
        miss = sparse.csr_matrix(self.detection, copy=True)
        miss.data = np.log1p(-np.minimum(miss.data, 1.0 - 1e-12))
        pooled = sparse.kron(sparse.identity(len(self.viewpoints)), np.ones((1, self.looks))) @ miss
        pooled = sparse.csr_matrix(pooled)
        pooled.data = -np.expm1(pooled.data)
        return pooled

    def p_detect(self, vp: Viewpoint | int, cell: int) -> float:
        """P(one of the viewpoint's looks detects an item lying in `cell`) (`space` order)."""
        v = vp.id if isinstance(vp, Viewpoint) else vp
        return float(self.coverage[v, cell])

    def in_region(self, region: str) -> list[int]:
        return [vp.id for vp in self.viewpoints if vp.region == region]


def occluder_heights(
    satd: SatdMap, resolution: float, door_angles: Mapping[str, float] | None = None
) -> np.ndarray:
    """Grid of the height (m) up to which each cell is filled: what hides what from the camera.

    Walls, shelves, desk tops (solid from the floor: what lies under a desk is out of sight) and
    wastebaskets come from the map's boxes, door leaves at `door_angles` (radians; every door
    open when omitted) from its occupancy grid: a closed door closes its doorway like a wall.
    """
    angles = {name: OPEN for name in satd.doors} if door_angles is None else dict(door_angles)
    leaves = satd.occupancy_grid(-1.0, resolution, angles)  # no box lies below the floor: doors only
    heights = np.where(leaves, DOOR_HEIGHT, 0.0)
    for z in sorted({b.z1 for b in satd.boxes()}):
        filled = satd.occupancy_grid(z, resolution)
        heights[filled] = np.maximum(heights[filled], z)
    return heights


class Viewshed:
    """Line of sight over a grid of occluder heights (`occluder_heights`), from many eye points.

    A sweep of `RAYS` rays samples the heights every half cell out to `max_range`; along each ray
    the steepest obstacle so far (its top's slope as seen from the eye) hides everything that
    lies lower. A target is seen when it lies above the steepest obstacle in front of it along
    the ray nearest its bearing — the cells within 0.75 cells of it do not count, so that the
    surface it lies on does not hide it. Targets beyond `max_range` are not seen.
    """

    def __init__(
        self,
        heights: np.ndarray,
        origin: tuple[float, float],
        resolution: float,
        max_range: float = MAX_RANGE,
    ) -> None:
        self.heights, self.origin, self.resolution, self.max_range = heights, origin, resolution, max_range
        self._step = resolution / 2
        self._s = self._step * np.arange(1, int(math.ceil(max_range / self._step)) + 1)
        ang = 2 * math.pi * np.arange(RAYS) / RAYS
        # Ray sample offsets in cells, the same for every eye (float32: the sweep is memory-bound).
        self._dc = (np.cos(ang)[:, None] * self._s[None, :] / resolution).astype(np.float32)
        self._dr = (np.sin(ang)[:, None] * self._s[None, :] / resolution).astype(np.float32)

    def visible(self, eye: tuple[float, float, float], targets: np.ndarray) -> np.ndarray:
        """Whether each target point (N, 3: x, y, z) can be seen from `eye` (x, y, z)."""
        ex, ey, ez = eye
        ny, nx = self.heights.shape
        res = self.resolution
        # Truncating toward zero floors the non-negative offsets; negative ones clip to 0 anyway.
        r = (self._dr + np.float32((ey - self.origin[1]) / res)).astype(np.int32)
        c = (self._dc + np.float32((ex - self.origin[0]) / res)).astype(np.int32)
        np.clip(r, 0, ny - 1, out=r)
        np.clip(c, 0, nx - 1, out=c)
        steepest = np.maximum.accumulate((self.heights[r, c] - ez) / self._s, axis=1)
        dx, dy = targets[:, 0] - ex, targets[:, 1] - ey
        dist = np.hypot(dx, dy)
        k = np.round(np.arctan2(dy, dx) / (2 * math.pi) * RAYS).astype(np.int64) % RAYS
        j = np.floor((dist - 0.75 * res) / self._step).astype(np.int64) - 1  # the last sample before
        hidden = steepest[k, np.clip(j, 0, self._s.size - 1)]
        slope = (targets[:, 2] - ez) / np.maximum(dist, 1e-9)
        return (dist <= self.max_range) & ((j < 0) | (slope >= hidden - 1e-9))


def letter_pixels(cam: CameraModel, pose: tuple[float, float, float], points: np.ndarray) -> np.ndarray:
    """Image area (pixels) of a letter lying at each point (N, 3) seen from `pose` at `TILT`; 0 where
    its centre is out of the image or a corner behind the camera."""
    sx, sy, sz = LETTER_SIZE
    n = len(points)
    corners = np.repeat(points, 4, axis=0)
    corners[:, 0] += np.tile([-sx / 2, sx / 2, sx / 2, -sx / 2], n)
    corners[:, 1] += np.tile([-sy / 2, -sy / 2, sy / 2, sy / 2], n)
    corners[:, 2] += sz
    uv, ok = cam.project(pose, 0.0, TILT, corners)
    u, v = uv[:, 0].reshape(n, 4), uv[:, 1].reshape(n, 4)
    area = 0.5 * np.abs(np.sum(u * np.roll(v, -1, axis=1) - np.roll(u, -1, axis=1) * v, axis=1))
    centre, centre_ok = cam.project(pose, 0.0, TILT, points + [0.0, 0.0, sz])
    seen = ok.reshape(n, 4).all(axis=1) & centre_ok & cam.inside(centre)
    return np.where(seen, area, 0.0)


def detection_probability(area: np.ndarray) -> np.ndarray:
    """P(a look detects a letter) from its image area: the operator's reliability, ramped down."""
    return P_OPERATOR * np.clip((area - AREA_MIN_PX) / (AREA_FULL_PX - AREA_MIN_PX), 0.0, 1.0)


def build_viewpoints(
    satd: SatdMap,
    space: SearchSpace,
    door_angles: Mapping[str, float] | None = None,
    spacing: float = 1.5,
) -> ViewpointSet:
    """Candidate viewpoints of `satd` every `spacing` m and the detection probabilities of their looks.

    `door_angles` (radians, every door open when omitted) are the doors as the robot believes
    them: closed doors hide the rooms behind them and leave no way in.
    """
    xy = _lattice(satd, space, door_angles, spacing)
    sight = Viewshed(occluder_heights(satd, space.resolution, door_angles), space.origin, space.resolution)
    cam = CameraModel()
    pts = space.centres
    rows, cols, vals = [], [], []
    for v, (x, y, _) in enumerate(xy):
        near = np.flatnonzero((np.abs(pts[:, 0] - x) <= MAX_RANGE) & (np.abs(pts[:, 1] - y) <= MAX_RANGE))
        near = near[sight.visible((x, y, CAMERA_HEIGHT), pts[near])]
        look = np.round(np.arctan2(pts[near, 1] - y, pts[near, 0] - x) / (2 * math.pi / LOOKS)).astype(int)
        look %= LOOKS
        for k in range(LOOKS):
            cells = near[look == k]
            p = detection_probability(letter_pixels(cam, (x, y, 2 * math.pi * k / LOOKS), pts[cells]))
            keep = p > 0
            rows.append(np.full(int(keep.sum()), v * LOOKS + k))
            cols.append(cells[keep])
            vals.append(p[keep])
    detection = sparse.csr_matrix(
        (np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
        shape=(len(xy) * LOOKS, space.size),
    )
    viewpoints = tuple(Viewpoint(i, x, y, space.regions[reg]) for i, (x, y, reg) in enumerate(xy))
    return ViewpointSet(space, viewpoints, detection)


def _lattice(
    satd: SatdMap, space: SearchSpace, door_angles: Mapping[str, float] | None, spacing: float
) -> list[tuple[float, float, int]]:
    """Lattice points of each room and of the hallway, each moved to the nearest cell where the
    robot can stand (within half a spacing, same region); points with no such cell are dropped."""
    nav = NavGrid(satd)
    nav.set_door_beliefs({name: OPEN for name in satd.doors} if door_angles is None else door_angles)
    ny, nx = nav.shape
    ys = nav.origin[1] + (np.arange(ny) + 0.5) * nav.resolution
    xs = nav.origin[0] + (np.arange(nx) + 0.5) * nav.resolution
    stand = nav.clearance >= VIEWPOINT_CLEARANCE
    _, (ri, ci) = ndimage.distance_transform_edt(~stand, return_indices=True)
    out: list[tuple[float, float, int]] = []
    for region, name in enumerate(space.regions):
        reg = satd.hallway if name == satd.hallway.name else satd.rooms[name].region
        w, h = reg.x1 - reg.x0, reg.y1 - reg.y0
        mx, my = max(1, round(w / spacing)), max(1, round(h / spacing))
        for i in range(mx):
            for j in range(my):
                r, c = nav.cell(reg.x0 + (i + 0.5) * w / mx, reg.y0 + (j + 0.5) * h / my)
                x, y = float(xs[ci[r, c]]), float(ys[ri[r, c]])
                moved = math.hypot(x - xs[c], y - ys[r])
                if moved <= spacing / 2 and reg.contains(x, y) and (x, y, region) not in out:
                    out.append((x, y, region))
    return out
