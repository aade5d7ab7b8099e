"""Navigation functions: the cost-to-go from every grid cell to a destination (book §2.3.1, §5.1).

Rhino's planner turns a navigation task into a Markov decision problem and solves it by value
iteration; the solution is a policy that gives every location the heading towards the target,
and the collision avoidance executes that policy. Here the MDP is deterministic, so value
iteration is the Bellman recursion V(c) = min_n [edge(c, n) + V(n)] over the 8-connected grid.

Instead of relaxing one cell at a time, each pass relaxes whole grid lines exactly: along a
line with prefix sums S of the edge costs, V_j = S_j + min_{i<=j} (V_i - S_i), which is one
`np.minimum.accumulate`. Eight passes (rows, columns and both diagonals, each both ways) make
one iteration; iterating to the fixed point gives the same values as Dijkstra on the same graph
(the tests check this against `scipy.sparse.csgraph.dijkstra`); on the A-wing that takes about
ten iterations (bench/planner.py prints the CPU time).

Blocked cells get a huge but finite cost so that prefix sums stay finite; any value above
`unreachable_threshold` therefore means "no path". The grid (0.1 m cells) is the robot-height occupancy
of the SATD map plus the door leaves the planner believes in, inflated by the robot radius, with
an extra cost near obstacles so that paths keep their clearance (the middle of doorways).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
from scipy import ndimage

from maps import b21
from maps.satd import LASER_HEIGHT, Region, SatdMap

BLOCK_COST = 1e6  # per-metre cost of a blocked cell: finite, see the module docstring
# Converged when no value drops by more than this (m). Prefix sums across walls reach ~1e7, so
# rounding alone moves values by ~1e-9; a micron is far below anything the robot can act on.
CONVERGED = 1e-6
SQRT2 = math.sqrt(2.0)
# The 8 neighbour offsets (dr, dc).
NEIGHBOURS = ((-1, -1), (-1, 0), (-1, 1), (0, -1), (0, 1), (1, -1), (1, 0), (1, 1))


@dataclass(frozen=True)
class PlannerParams:
    resolution: float = 0.1  # m per cell: a 1 m doorway leaves 4-5 free cells for the B21
    robot_radius: float = b21.RADIUS
    robot_height: float = 1.2  # m: obstacles below this height block the body (desk tops too)
    clearance: float = 0.8  # m from obstacles beyond which travel costs nothing extra
    clearance_weight: float = 4.0  # extra cost factor at the inflated border (cost 1 + weight)
    waypoint_radius: float = 0.4  # m: an intermediate point counts as passed within this radius
    max_iterations: int = 200


def unreachable_threshold(resolution: float) -> float:
    """Values at or above this cannot come from a path through free cells only."""
    return BLOCK_COST * resolution / 4.0


class ValueIteration:
    """Exact line-relaxation value iteration for one cost field (reusable for many destinations).

    `cost[r, c]` is the per-metre cost of cell (r, c); an edge between neighbours costs its
    length times the mean of its two cells' costs. Cells with cost >= BLOCK_COST are obstacles.
    """

    def __init__(self, cost: np.ndarray, resolution: float, max_iterations: int = 200) -> None:
        self.shape = cost.shape
        self.resolution = resolution
        self.max_iterations = max_iterations
        ny, nx = cost.shape
        padded = np.append(cost.ravel(), BLOCK_COST)  # index n = ny * nx is the padding cell
        self._lines: list[tuple[np.ndarray, np.ndarray]] = []
        for idx, step in _line_layouts(ny, nx):
            c = padded[idx]
            e = np.zeros(idx.shape)
            e[:, 1:] = step * resolution * 0.5 * (c[:, 1:] + c[:, :-1])
            self._lines.append((idx, np.cumsum(e, axis=1)))

    def solve(self, seeds: np.ndarray) -> tuple[np.ndarray, int, bool]:
        """Values from `seeds` (cost-to-go at goal cells, inf elsewhere).

        Returns (values, iterations, converged). Stopped early (not converged), the values are
        still costs of real paths, only perhaps not the cheapest ones.
        """
        ny, nx = self.shape
        v = np.append(np.asarray(seeds, dtype=float).ravel(), np.inf)
        converged = False
        it = 0
        while it < self.max_iterations and not converged:
            it += 1
            before = v.copy()
            for idx, s in self._lines:
                line = v[idx]
                fwd = s + np.minimum.accumulate(line - s, axis=1)
                np.minimum(line, fwd, out=line)
                bwd = np.minimum.accumulate((line + s)[:, ::-1], axis=1)[:, ::-1] - s
                np.minimum(line, bwd, out=line)
                v[idx] = (
                    line  # the padding cell is written too (by many lines) and reset: cheaper than masking
                )
                v[-1] = np.inf
            converged = not np.any(v < before - CONVERGED)
        out = v[:-1].reshape(ny, nx)
        out[out >= unreachable_threshold(self.resolution)] = np.inf
        return out, it, converged


def _line_layouts(ny: int, nx: int) -> list[tuple[np.ndarray, float]]:
    """Gather indices for rows, columns, diagonals and anti-diagonals (padded with index ny*nx)."""
    n = ny * nx
    flat = np.arange(n).reshape(ny, nx)
    layouts: list[tuple[np.ndarray, float]] = [(flat, 1.0), (flat.T.copy(), 1.0)]
    length = min(ny, nx)
    p = np.arange(length)[None, :]
    k = np.arange(-(ny - 1), nx)[:, None]  # diagonal c - r = k
    r = p + np.maximum(0, -k)
    c = r + k
    layouts.append((np.where((r < ny) & (c < nx), r * nx + c, n), SQRT2))
    s = np.arange(ny + nx - 1)[:, None]  # anti-diagonal r + c = s
    r = p + np.maximum(0, s - (nx - 1))
    c = s - r
    layouts.append((np.where((r < ny) & (c >= 0), r * nx + np.clip(c, 0, nx - 1), n), SQRT2))
    return layouts


class NavGrid:
    """The planner's model of free space: robot-height obstacles and believed door leaves, inflated."""

    def __init__(self, satd: SatdMap, params: PlannerParams = PlannerParams()) -> None:
        self.satd = satd
        self.params = params
        self.resolution = params.resolution
        self.origin = (satd.bounds[0], satd.bounds[1])
        # Sampled heights plus every box's own extent: a desk top (0.71..0.75 m) lies between
        # samples 0.05 m apart (0.05 * 15 is 0.7500000000000001 in floating point).
        heights = sorted(
            {float(h) for h in np.arange(0.05, params.robot_height, 0.05)}
            | {z for b in satd.boxes() for z in (b.z0, b.z1) if 0.0 < z < params.robot_height}
        )
        static = np.zeros_like(satd.occupancy_grid(LASER_HEIGHT, self.resolution))
        for h in heights:
            static |= satd.occupancy_grid(float(h), self.resolution)
        self._static = static
        self.door_angles: dict[str, float] = {}
        self._rebuild()

    def set_door_beliefs(self, angles: Mapping[str, float]) -> None:
        """Draw the doors at the believed opening angles (radians); doors not named stay unknown
        (passable)."""
        self.door_angles = {k: float(v) for k, v in angles.items() if k in self.satd.doors}
        self._rebuild()

    def _rebuild(self) -> None:
        p = self.params
        doors = self.satd.occupancy_grid(-1.0, self.resolution, self.door_angles)  # no box lies below z=0
        self.occupied = self._static | doors
        self.clearance = ndimage.distance_transform_edt(~self.occupied) * self.resolution
        self.free = self.clearance > p.robot_radius
        span = max(p.clearance - p.robot_radius, 1e-6)
        closeness = np.clip((p.clearance - self.clearance) / span, 0.0, 1.0)
        self.cost = np.where(self.free, 1.0 + p.clearance_weight * closeness**2, BLOCK_COST)
        self.solver = ValueIteration(self.cost, self.resolution, p.max_iterations)

    @property
    def shape(self) -> tuple[int, int]:
        return self.occupied.shape

    def cell(self, x: float, y: float) -> tuple[int, int]:
        return (
            int(math.floor((y - self.origin[1]) / self.resolution)),
            int(math.floor((x - self.origin[0]) / self.resolution)),
        )

    def centre(self, r: int, c: int) -> tuple[float, float]:
        return (self.origin[0] + (c + 0.5) * self.resolution, self.origin[1] + (r + 0.5) * self.resolution)

    def inside(self, r: int, c: int) -> bool:
        return 0 <= r < self.shape[0] and 0 <= c < self.shape[1]

    def is_free(self, x: float, y: float) -> bool:
        r, c = self.cell(x, y)
        return self.inside(r, c) and bool(self.free[r, c])

    def target_cells(self, target: Target, radius: float = 0.0) -> np.ndarray:
        """Boolean mask of the free cells that make up a destination (a region, or a disk around a point)."""
        ny, nx = self.shape
        ys = self.origin[1] + (np.arange(ny) + 0.5) * self.resolution
        xs = self.origin[0] + (np.arange(nx) + 0.5) * self.resolution
        if isinstance(target, Region):
            mask = ((ys >= target.y0) & (ys <= target.y1))[:, None] & ((xs >= target.x0) & (xs <= target.x1))[
                None, :
            ]
            return mask & self.free
        x, y = float(target[0]), float(target[1])
        d2 = (ys[:, None] - y) ** 2 + (xs[None, :] - x) ** 2
        mask = (d2 <= radius**2) & self.free
        if not mask.any():  # a point target: its own cell, or the nearest free cell within 0.3 m
            near = np.where(self.free, d2, np.inf)
            i = np.unravel_index(np.argmin(near), near.shape)
            if near[i] <= max(radius, 0.3) ** 2:
                mask[i] = True
        return mask


Target = Region | Sequence[float]


class NavFn:
    """One navigation function: values (cost-to-go, metres weighted by clearance) and its policy."""

    def __init__(
        self,
        grid: NavGrid,
        target: Target,
        values: np.ndarray,
        seeds: np.ndarray,
        iterations: int,
        converged: bool,
    ) -> None:
        self.grid = grid
        self.target = target
        self.values = values
        self.seeds = seeds  # seed values at the destination cells, inf elsewhere
        self.iterations = iterations
        self.converged = converged
        self.free, self.cost = grid.free, grid.cost  # as planned: a later door belief rebuilds the grid
        self._extended: np.ndarray | None = None
        self._gradient: tuple[np.ndarray, np.ndarray] | None = None

    @property
    def goal_xy(self) -> tuple[float, float]:
        if isinstance(self.target, Region):
            return self.target.centre
        return (float(self.target[0]), float(self.target[1]))

    def cost_to_go(self, x: float, y: float) -> float:
        """The cell's value; inf if the destination cannot be reached from there."""
        r, c = self.grid.cell(x, y)
        return float(self.values[r, c]) if self.grid.inside(r, c) else math.inf

    def reachable(self, x: float, y: float, radius: float = 0.0) -> bool:
        """Whether the destination can be reached from (x, y), or from a cell within `radius`
        (a pose estimate next to a wall lies in the inflated border, yet the robot can leave it)."""
        g = self.grid
        r, c = g.cell(x, y)
        k = int(math.ceil(radius / g.resolution))
        window = self.values[max(r - k, 0) : max(r + k + 1, 0), max(c - k, 0) : max(c + k + 1, 0)]
        return bool(np.isfinite(window).any())

    def in_target(self, x: float, y: float) -> bool:
        r, c = self.grid.cell(x, y)
        return self.grid.inside(r, c) and bool(np.isfinite(self.seeds[r, c]))

    def extended(self) -> np.ndarray:
        """Values continued into blocked and unreachable cells (nearest reachable value plus a steep slope).

        The collision avoidance evaluates the function at predicted poses that may lie inside the
        inflated border (the estimate is never exact); there the continuation points back into
        free space instead of being infinite. Whether a place is reachable is `cost_to_go`'s
        business, not this field's. All-infinite only when nothing reaches the destination.
        """
        if self._extended is None:
            finite = np.isfinite(self.values)
            if not finite.any():
                self._extended = np.full(self.values.shape, np.inf)
            else:
                dist, (ri, ci) = ndimage.distance_transform_edt(~finite, return_indices=True)
                slope = 2.0 * (1.0 + self.grid.params.clearance_weight)
                self._extended = self.values[ri, ci] + slope * dist * self.grid.resolution
        return self._extended

    def value_at(self, x: np.ndarray | float, y: np.ndarray | float) -> np.ndarray:
        """Bilinear interpolation of the extended values at world points (vectorised)."""
        return _bilinear(self.extended(), self.grid, x, y)

    def descent(self, x: np.ndarray | float, y: np.ndarray | float) -> tuple[np.ndarray, np.ndarray]:
        """The policy at world points: unit directions of steepest descent of the values (vectorised).

        Where the field is flat (at the destination) the direction points at the goal.
        """
        if self._gradient is None:
            gy, gx = np.gradient(self.extended(), self.grid.resolution)
            self._gradient = (gx, gy)
        gx, gy = self._gradient
        dx = -_bilinear(gx, self.grid, x, y)
        dy = -_bilinear(gy, self.grid, x, y)
        n = np.hypot(dx, dy)
        flat = n < 1e-9
        if np.any(flat):
            tx, ty = self.goal_xy
            dx = np.where(flat, tx - np.asarray(x, dtype=float), dx)
            dy = np.where(flat, ty - np.asarray(y, dtype=float), dy)
            n = np.maximum(np.hypot(dx, dy), 1e-12)
        return dx / n, dy / n

    def path(self, x: float, y: float, max_steps: int = 100_000) -> np.ndarray:
        """Steepest-descent cell path (world cell centres) from (x, y) into the destination set.

        Empty when the start is unreachable. Each step moves to the neighbour minimising
        edge cost + value, i.e. follows the greedy policy of the Bellman equation.
        """
        g = self.grid
        r, c = g.cell(x, y)
        if not (g.inside(r, c) and math.isfinite(self.values[r, c])):
            return np.zeros((0, 2))
        cells = [(r, c)]
        ny, nx = g.shape
        for _ in range(max_steps):
            if math.isfinite(self.seeds[r, c]) and self.values[r, c] >= self.seeds[r, c] - 1e-9:
                break
            best, nxt = math.inf, None
            for dr, dc in NEIGHBOURS:
                rr, cc = r + dr, c + dc
                if 0 <= rr < ny and 0 <= cc < nx and self.free[rr, cc]:
                    step = SQRT2 if dr and dc else 1.0
                    q = self.values[rr, cc] + step * g.resolution * 0.5 * (
                        self.cost[r, c] + self.cost[rr, cc]
                    )
                    if q < best:
                        best, nxt = q, (rr, cc)
            if nxt is None:
                break
            r, c = nxt
            cells.append(nxt)
        return np.array([g.centre(rr, cc) for rr, cc in cells])


def _bilinear(field: np.ndarray, grid: NavGrid, x: np.ndarray | float, y: np.ndarray | float) -> np.ndarray:
    fx = (np.asarray(x, dtype=float) - grid.origin[0]) / grid.resolution - 0.5
    fy = (np.asarray(y, dtype=float) - grid.origin[1]) / grid.resolution - 0.5
    ny, nx = field.shape
    fx = np.clip(fx, 0.0, nx - 1.000001)
    fy = np.clip(fy, 0.0, ny - 1.000001)
    c0 = np.floor(fx).astype(int)
    r0 = np.floor(fy).astype(int)
    tx, ty = fx - c0, fy - r0
    f00, f01 = field[r0, c0], field[r0, c0 + 1]
    f10, f11 = field[r0 + 1, c0], field[r0 + 1, c0 + 1]
    return (1 - ty) * ((1 - tx) * f00 + tx * f01) + ty * ((1 - tx) * f10 + tx * f11)


class Plan:
    """Navigation functions chained backwards through intermediate destinations.

    Stage i leads to via-point i (seeded with the cost-to-go of stage i+1 there), the last stage
    to the final destination, so following the stages in order passes the via-points in order
    along the cheapest such route.
    """

    def __init__(self, stages: list[NavFn]) -> None:
        self.stages = stages

    def reachable(self, x: float, y: float) -> bool:
        return self.stages[0].reachable(x, y)

    def cost(self, x: float, y: float) -> float:
        return self.stages[0].cost_to_go(x, y)

    def path(self, x: float, y: float) -> np.ndarray:
        """The whole cell path from (x, y) through every via-point to the destination (empty if
        unreachable)."""
        pieces: list[np.ndarray] = []
        px, py = x, y
        for stage in self.stages:
            seg = stage.path(px, py)
            if len(seg) == 0:
                return np.zeros((0, 2))
            pieces.append(seg if not pieces else seg[1:])
            px, py = seg[-1]
        return np.vstack(pieces)


class Planner:
    """Navigation planning on the SATD map: destinations, via-points and door beliefs."""

    def __init__(self, satd: SatdMap, params: PlannerParams = PlannerParams()) -> None:
        self.params = params
        self.grid = NavGrid(satd, params)

    def set_door_beliefs(self, angles: Mapping[str, float]) -> None:
        """Block or unblock doorways from door angle beliefs; plans made afterwards use them."""
        self.grid.set_door_beliefs(angles)

    def navfn(self, target: Target, seed_values: np.ndarray | None = None, radius: float = 0.0) -> NavFn:
        """The navigation function to `target`; `seed_values` give a cost-to-go at its cells (chaining)."""
        mask = self.grid.target_cells(target, radius)
        seeds = np.full(self.grid.shape, np.inf)
        seeds[mask] = 0.0 if seed_values is None else seed_values[mask]
        values, its, converged = self.grid.solver.solve(seeds)
        return NavFn(self.grid, target, values, seeds, its, converged)

    def plan(self, goal: Target, via: Sequence[Target] = ()) -> Plan:
        """Navigation functions for reaching `goal` after passing the via-points in order."""
        stages = [self.navfn(goal)]
        for wp in reversed(list(via)):
            radius = 0.0 if isinstance(wp, Region) else self.params.waypoint_radius
            stages.insert(0, self.navfn(wp, stages[0].values, radius))
        return Plan(stages)
