"""The search space: the grid cells of the map where a searched item can lie.

A letter lies on the floor of a room or of the hallway, or on the top of a desk or a table; it
does not lie inside a wall, a shelf or a wastebasket, nor under a desk top (the camera, 1.25 m
up, cannot see it there). The prior (`hints`) and the viewpoints' detection probabilities
(`viewpoints`) are both defined over these cells, so both take the same `SearchSpace`: the
planner multiplies them cell by cell. Each possible cell knows its region (a room or the
hallway), the height of the surface the item lies on there, and the furniture top it is part of.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from maps.satd import SatdMap

TOP_CATEGORIES = ("desk", "table")  # furniture whose top an item can lie on and the camera can see


@dataclass(frozen=True, eq=False)
class SearchSpace:
    """The grid (rows = y, columns = x, as `SatdMap.occupancy_grid`) and its possible cells.

    `region[r, c]` indexes `regions` (-1: no room or hallway, e.g. walls and doorways);
    `surface[r, c]` is the height (m) an item lies at, NaN where no item can lie;
    `top[r, c]` indexes `tops`, the furniture whose top the cell is on (-1: the floor).
    """

    origin: tuple[float, float]
    resolution: float
    regions: tuple[str, ...]
    region: np.ndarray
    surface: np.ndarray
    tops: tuple[str, ...]
    top: np.ndarray

    @classmethod
    def from_map(cls, satd: SatdMap, resolution: float = 0.1) -> SearchSpace:
        """The rooms and the hallway of `satd`: floor outside furniture, plus desk and table tops."""
        if not resolution > 0:
            raise ValueError(f"resolution must be positive, got {resolution!r}")
        bx0, by0, bx1, by1 = satd.bounds
        ny, nx = int(math.ceil((by1 - by0) / resolution)), int(math.ceil((bx1 - bx0) / resolution))
        xs = bx0 + (np.arange(nx) + 0.5) * resolution
        ys = by0 + (np.arange(ny) + 0.5) * resolution

        def inside(x0: float, y0: float, x1: float, y1: float) -> np.ndarray:
            return ((ys >= y0) & (ys <= y1))[:, None] & ((xs >= x0) & (xs <= x1))[None, :]

        areas = [r.region for r in satd.rooms.values()] + [satd.hallway]
        region = np.full((ny, nx), -1, dtype=np.int64)
        for i, reg in enumerate(areas):
            region[inside(reg.x0, reg.y0, reg.x1, reg.y1)] = i
        surface = np.where(region >= 0, 0.0, np.nan)
        top = np.full((ny, nx), -1, dtype=np.int64)
        tops = tuple(f.name for f in satd.furniture.values() if f.category in TOP_CATEGORIES)
        for f in satd.furniture.values():
            cells = inside(*f.footprint()) & (region >= 0)
            if f.category in TOP_CATEGORIES:
                surface[cells] = f.size[2]
                top[cells] = tops.index(f.name)
            else:
                surface[cells] = np.nan
        return cls((bx0, by0), resolution, tuple(r.name for r in areas), region, surface, tops, top)

    @property
    def shape(self) -> tuple[int, int]:
        ny, nx = self.region.shape
        return (ny, nx)

    @cached_property
    def possible(self) -> np.ndarray:
        """Boolean grid of the cells an item can lie in."""
        return np.isfinite(self.surface) & (self.region >= 0)

    @cached_property
    def flat(self) -> np.ndarray:
        """Flat indices (row-major) of the possible cells: the order of every per-cell vector."""
        return np.flatnonzero(self.possible.ravel())

    @property
    def size(self) -> int:
        return int(self.flat.size)

    @cached_property
    def centres(self) -> np.ndarray:
        """(size, 3) world points x, y, surface height of the possible cells, in `flat` order."""
        ny, nx = self.shape
        r, c = np.divmod(self.flat, nx)
        return np.column_stack(
            [
                self.origin[0] + (c + 0.5) * self.resolution,
                self.origin[1] + (r + 0.5) * self.resolution,
                self.surface.ravel()[self.flat],
            ]
        )

    @cached_property
    def cell_region(self) -> np.ndarray:
        """Region index of each possible cell, in `flat` order."""
        return self.region.ravel()[self.flat]

    @cached_property
    def _index(self) -> np.ndarray:
        index = np.full(self.region.size, -1, dtype=np.int64)
        index[self.flat] = np.arange(self.size)
        return index

    def cell_at(self, x: float, y: float) -> int:
        """Index (in `flat` order) of the possible cell containing (x, y); -1 if none does."""
        ny, nx = self.shape
        r = int(math.floor((y - self.origin[1]) / self.resolution))
        c = int(math.floor((x - self.origin[0]) / self.resolution))
        if not (0 <= r < ny and 0 <= c < nx):
            return -1
        return int(self._index[r * nx + c])

    def region_index(self, name: str) -> int:
        """The index of a room (or the hallway) in `regions`; ValueError names the known ones."""
        try:
            return self.regions.index(name)
        except ValueError:
            raise ValueError(f"unknown room {name!r} (known: {', '.join(self.regions)})") from None

    def compatible(self, other: SearchSpace) -> bool:
        """Whether two spaces have the same cells (a prior and a viewpoint set must agree)."""
        return (
            self is other
            or self.origin == other.origin
            and self.resolution == other.resolution
            and self.regions == other.regions
            and np.array_equal(self.possible, other.possible)
        )
