"""Travel times between points of the A-wing on the planner's occupancy grid.

The search planner asks for thousands of travel times between viewpoints. One navigation
function per viewpoint (`modules.planner.navfn.ValueIteration`, ~0.1 s on the whole grid) would
take longer than planning itself, so the times are composed from few, exact pieces, using that
every room of the A-wing opens onto the hallway through its one doorway:

* between two points of the same room (or both in the hallway): the navigation function from
  one of them over that region's window of the grid (a room is ~3000 cells: a millisecond);
* otherwise: the way leaves (or enters) the room through its doorway, so it is the navigation
  function from that doorway's centre at both ends — one function per door, computed once.

The functions run on travel time rather than path length: each free cell costs 1 / speed of the
travel mode colli drives there (`modules.colli.travel_modes.MODES`: doorway speed within
`DOORWAY_RADIUS` of a doorway, hallway speed in the hallway, office speed in the rooms). Free
cells are the planner's (`NavGrid`: obstacles at robot height inflated by the robot radius) with
the doors as believed: a closed door makes its room unreachable (infinite time).
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np
from scipy import ndimage

from maps.satd import SatdMap
from modules.colli.travel_modes import DOORWAY_RADIUS, MODES
from modules.planner.navfn import BLOCK_COST, NavGrid, ValueIteration

SNAP = 0.5  # m: a point inside the inflated border is moved to the nearest free cell this close


class GridTravelTime:
    """`travel_time(a, b)`: seconds for the robot to drive from point a to point b (inf: no way)."""

    def __init__(self, satd: SatdMap, door_angles: Mapping[str, float] | None = None) -> None:
        grid = NavGrid(satd)
        grid.set_door_beliefs(door_angles or {})
        self.grid = grid
        ny, nx = grid.shape
        ys = grid.origin[1] + (np.arange(ny) + 0.5) * grid.resolution
        xs = grid.origin[0] + (np.arange(nx) + 0.5) * grid.resolution
        speed = np.full(grid.shape, MODES["office"].max_speed)
        h = satd.hallway
        speed[((ys >= h.y0) & (ys <= h.y1))[:, None] & ((xs >= h.x0) & (xs <= h.x1))[None, :]] = MODES[
            "hallway"
        ].max_speed
        for door in satd.doors.values():
            cx, cy = door.centre
            speed[(ys[:, None] - cy) ** 2 + (xs[None, :] - cx) ** 2 < DOORWAY_RADIUS**2] = MODES[
                "doorway"
            ].max_speed
        self.cost = np.where(grid.free, 1.0 / speed, BLOCK_COST)  # s per metre
        dist, (self._ri, self._ci) = ndimage.distance_transform_edt(~grid.free, return_indices=True)
        self._snappable = dist * grid.resolution <= SNAP
        # Regions: each room with its doorway, then the hallway; label -1 elsewhere (walls).
        self._region = np.full(grid.shape, -1, dtype=np.int64)
        self._windows: list[tuple[slice, slice]] = []
        self._solvers: list[ValueIteration] = []
        self._rooms = list(satd.rooms)
        for i, name in enumerate([*self._rooms, h.name]):
            parts = [h] if name == h.name else [satd.rooms[name].region, satd.doors[name].doorway]
            rows = slice(*self._span([(p.y0, p.y1) for p in parts], grid.origin[1], ny))
            cols = slice(*self._span([(p.x0, p.x1) for p in parts], grid.origin[0], nx))
            for p in parts:
                inside = ((ys >= p.y0) & (ys <= p.y1))[:, None] & ((xs >= p.x0) & (xs <= p.x1))[None, :]
                self._region[inside] = i
            self._windows.append((rows, cols))
            self._solvers.append(ValueIteration(self.cost[rows, cols], grid.resolution))
        full = ValueIteration(self.cost, grid.resolution)
        self._door_fields = []
        for name in self._rooms:
            seeds = np.full(grid.shape, np.inf)
            seeds[grid.cell(*satd.doors[name].centre)] = 0.0
            self._door_fields.append(full.solve(seeds)[0])
        self._fields: dict[tuple[int, int, int], np.ndarray] = {}

    def _span(self, ranges: list[tuple[float, float]], origin: float, n: int) -> tuple[int, int]:
        res = self.grid.resolution
        lo = int(math.floor((min(r[0] for r in ranges) - origin) / res))
        hi = int(math.ceil((max(r[1] for r in ranges) - origin) / res))
        return max(lo, 0), min(hi, n)

    def _cell(self, x: float, y: float) -> tuple[int, int] | None:
        """The free cell the robot at (x, y) starts from (snapped off the inflated border), if any."""
        r, c = self.grid.cell(x, y)
        if not (self.grid.inside(r, c) and self._snappable[r, c]):
            return None
        return int(self._ri[r, c]), int(self._ci[r, c])

    def __call__(self, a: tuple[float, float], b: tuple[float, float]) -> float:
        ca, cb = self._cell(*a), self._cell(*b)
        if ca is None or cb is None:
            return math.inf
        ra, rb = int(self._region[ca]), int(self._region[cb])
        if ra < 0 or rb < 0:
            return math.inf
        if ra == rb:
            rows, cols = self._windows[ra]
            field = self._field(ra, ca)
            return float(field[cb[0] - rows.start, cb[1] - cols.start])
        # Through a room end's doorway (one end is a room); from room to room both doorways are
        # on the way, and the cheaper composition keeps travel times symmetric.
        rooms = [r for r in (ra, rb) if r < len(self._rooms)]
        return float(min(self._door_fields[r][ca] + self._door_fields[r][cb] for r in rooms))

    def _field(self, region: int, cell: tuple[int, int]) -> np.ndarray:
        """The navigation function from `cell` over its region's window (kept: asked again and again)."""
        key = (region, *cell)
        field = self._fields.get(key)
        if field is None:
            rows, cols = self._windows[region]
            seeds = np.full(self._solvers[region].shape, np.inf)
            seeds[cell[0] - rows.start, cell[1] - cols.start] = 0.0
            field = self._fields[key] = self._solvers[region].solve(seeds)[0]
        return field
