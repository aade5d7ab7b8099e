"""Routes for projected navigation: the planner's own paths, as polylines (book §4.2, §4.4.2).

The hybrid model of a navigation task lets the robot follow the path the real planner would
plan — through doorways, around furniture — approximated by a polyline ("linear flow
conditions are sufficient because the robot's paths can be approximated accurately enough
using polylines"). The planner's navigation functions are computed once per destination and
set of doors believed closed, and each path once per start cell: a projection samples
hundreds of execution scenarios whose robots start their tasks at the same few places, so
after the first scenarios every route is a dictionary lookup. A robot that starts where an
earlier route passed (stopped on its way by a revision) follows the rest of that route: the
planner's descent is greedy, one step per cell, so that rest is what it would descend.

Most new sets of closed doors come from a robot in a room whose door it has just seen
closed: there is no way out, and computing a navigation function (tens of ms) only to find
its value infinite at the start is spared. Whether any path of free cells joins the start's
cell to the destination's is looked up in the connected components of the planner's free
space (8-neighbour, as its value iteration relaxes): a path that must cross a blocked cell
costs more than `unreachable_threshold`, so where there is none the planner's answer is
"unreachable" for certain; where there is one, the navigation function decides as before.
"""

from __future__ import annotations

import math
from functools import lru_cache

import numpy as np
from scipy import ndimage

from maps.satd import SatdMap
from modules.planner.navfn import NavFn, Planner, PlannerParams, unreachable_threshold

Point = tuple[float, float]
TOLERANCE = 0.15  # m: a polyline vertex is dropped when the path stays this close to the chord
MAX_STEPS = 3000  # cells: the longest A-wing path has about 600
START_CELL = 0.25  # m: starts this close share a route (the first leg is drawn from the true start)
MAX_DOOR_SETS = 128  # sets of closed doors whose free-space components are kept


class Unreachable(ValueError):
    """The planner finds no path to a destination (with the doors believed closed)."""


def simplify(points: list[Point], tolerance: float = TOLERANCE) -> list[Point]:
    """Douglas–Peucker: the fewest vertices that keep the polyline within `tolerance`."""
    if len(points) < 3:
        return list(points)
    keep = [False] * len(points)
    keep[0] = keep[-1] = True
    stack = [(0, len(points) - 1)]
    while stack:
        i, j = stack.pop()
        (ax, ay), (bx, by) = points[i], points[j]
        dx, dy = bx - ax, by - ay
        norm = math.hypot(dx, dy) or 1e-12
        worst, at = -1.0, -1
        for k in range(i + 1, j):
            px, py = points[k]
            d = abs(dy * (px - ax) - dx * (py - ay)) / norm
            if d > worst:
                worst, at = d, k
        if worst > tolerance:
            keep[at] = True
            stack += [(i, at), (at, j)]
    return [p for p, k in zip(points, keep) if k]


class RouteCache:
    """The planner's polyline route from a point to a destination, given doors believed closed."""

    def __init__(self, map_name: str = "a-wing") -> None:
        self.satd = SatdMap.load(map_name)
        self.planner = Planner(self.satd, PlannerParams())
        self._blocked = unreachable_threshold(self.planner.params.resolution)
        self._doors: frozenset[str] | None = None
        self._navfns: dict[tuple[Point, frozenset[str]], NavFn] = {}
        self._routes: dict[tuple[int, int, Point, frozenset[str]], list[Point]] = {}
        # per set of closed doors: the connected components of free space (labels, 0: blocked);
        # per destination and set: the components its cells lie in
        self._components: dict[frozenset[str], np.ndarray] = {}
        self._target_components: dict[tuple[Point, frozenset[str]], frozenset[int]] = {}
        # per navigation function: every cell of its descents so far -> (that path, where in it)
        self._descents: dict[tuple[Point, frozenset[str]], dict[tuple[int, int], tuple[np.ndarray, int]]] = {}
        self.plans = 0  # navigation functions computed (the expensive part)
        self.paths = 0  # paths descended on them (one per start cell, destination and doors)

    def route(self, start: Point, goal: Point, closed: frozenset[str]) -> list[Point]:
        """Polyline from `start` to `goal`; raises Unreachable when the planner finds no path."""
        cell = (round(start[0] / START_CELL), round(start[1] / START_CELL))
        key = (*cell, goal, closed)
        cached = self._routes.get(key)
        if cached is None:
            nf, path = None, np.zeros((0, 2))
            # no path of free cells: the navigation function would be infinite at the start
            if (goal, closed) in self._navfns or self._joined(start, goal, closed):
                nf = self._navfn(goal, closed)
                if nf.cost_to_go(*start) < self._blocked:
                    path = self._descend(goal, closed, nf, start)
            if nf is None or len(path) == 0 or not nf.in_target(*path[-1]):
                raise Unreachable(
                    f"no path from ({start[0]:.1f}, {start[1]:.1f}) to ({goal[0]:.1f}, {goal[1]:.1f})"
                )
            cached = simplify([(float(x), float(y)) for x, y in np.asarray(path)])
            self._routes[key] = cached
        return [start, *cached[1:-1], goal] if len(cached) > 1 else [start, goal]

    def warm(self, goals: list[Point]) -> None:
        """Compute the navigation functions to `goals` with every door open ahead of time (a
        planning worker at its start, so that its first round is as fast as the rest)."""
        for goal in goals:
            self._navfn(goal, frozenset())

    def _descend(self, goal: Point, closed: frozenset[str], nf: NavFn, start: Point) -> np.ndarray:
        """`nf.path(start)`: the planner's steepest descent from the cell of `start`, or the rest
        of an earlier descent that passed that cell. Each step of the descent depends on the
        cell it is in alone, so from a cell on an earlier path it is that path's rest (kept
        only for paths that ended in the destination within MAX_STEPS)."""
        cells = self._descents.setdefault((goal, closed), {})
        found = cells.get(nf.grid.cell(*start))
        if found is not None:
            path, i = found
            return path[i:]
        path = nf.path(*start, max_steps=MAX_STEPS)
        self.paths += 1
        if 0 < len(path) <= MAX_STEPS and nf.in_target(*path[-1]):
            for i, (x, y) in enumerate(path):
                cells.setdefault(nf.grid.cell(x, y), (path, i))
        return path

    def _joined(self, start: Point, goal: Point, closed: frozenset[str]) -> bool:
        """Whether a path of free cells joins the cell of `start` to a cell of `goal` with the
        doors `closed` (see the module docstring: if not, the planner finds no path)."""
        key = (goal, closed)
        targets = self._target_components.get(key)
        if targets is None:
            labels = self._components.get(closed)
            if labels is None:
                if len(self._components) >= MAX_DOOR_SETS:
                    self._components.clear()
                    self._target_components.clear()
                self._believe(closed)
                labels, n = ndimage.label(self.planner.grid.free, structure=np.ones((3, 3), dtype=bool))
                self._components[closed] = labels = labels.astype(np.uint16) if n < 1 << 16 else labels
            self._believe(closed)  # the destination's cells as the navigation function seeds them
            cells = labels[self.planner.grid.target_cells(goal)]
            targets = self._target_components[key] = frozenset(int(c) for c in np.unique(cells) if c)
        grid = self.planner.grid
        r, c = grid.cell(*start)
        return grid.inside(r, c) and int(self._components[closed][r, c]) in targets

    def _believe(self, closed: frozenset[str]) -> None:
        """Make the planner believe exactly the doors `closed` closed (the rest open)."""
        if closed != self._doors:
            self.planner.set_door_beliefs({d: (0.0 if d in closed else math.pi / 2) for d in self.satd.doors})
            self._doors = closed

    def _navfn(self, goal: Point, closed: frozenset[str]) -> NavFn:
        key = (goal, closed)
        nf = self._navfns.get(key)
        if nf is None:
            self._believe(closed)
            nf = self.planner.navfn(goal)
            self._navfns[key] = nf
            self.plans += 1
        return nf


@lru_cache(maxsize=4)
def routes_for(map_name: str) -> RouteCache:
    """One route cache per map and process (projections of every scenario share it)."""
    return RouteCache(map_name)
