"""The map server process.

Latched `rhino/map_server/map` (the map's description); services `srv/query` {query},
`srv/region` {x, y}, `srv/pose` {name}, `srv/grid` {height, resolution} (bit-packed rows).

Grid arguments are bounded (height within the map's vertical extent, resolution 0.02-1 m) and
the grids kept are an LRU of GRID_CACHE: caching every height asked for once took the server
from 191 to 737 MiB in 3000 calls.
"""

from __future__ import annotations

import math
from collections import OrderedDict
from typing import Any

import numpy as np

from maps.query import QueryError, select
from maps.satd import LASER_HEIGHT, MapError, SatdMap
from tcx import keys, topics
from tcx.messages import MapDescription
from tcx.module import Module
from tcx.params import MAP

GRID_CACHE = 8  # grids kept (~200 kB each at 0.02 m), least recently asked dropped
MIN_RESOLUTION, MAX_RESOLUTION = 0.02, 1.0  # m per cell


class Grids:
    """Occupancy grids of one map by (height, resolution): validated arguments, an LRU cache."""

    def __init__(self, satd: SatdMap, size: int = GRID_CACHE) -> None:
        self.satd = satd
        self.size = size
        # the map's vertical extent: above its tallest box (the walls) nothing is occupied
        self.top = max((b.z1 for b in satd.boxes()), default=3.0)
        self._grids: OrderedDict[tuple[float, float], dict[str, Any]] = OrderedDict()

    def __len__(self) -> int:
        return len(self._grids)

    def get(self, height: Any = LASER_HEIGHT, resolution: Any = 0.1) -> dict[str, Any]:
        for name, v in (("height", height), ("resolution", resolution)):
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise ValueError(f"{name} must be a number of metres, not {v!r:.20}")
        height, resolution = float(height), float(resolution)
        if not 0.0 <= height <= self.top:
            raise ValueError(f"height must be between 0 and {self.top:g} m (the map's vertical extent)")
        if not MIN_RESOLUTION <= resolution <= MAX_RESOLUTION:
            raise ValueError(f"resolution must be between {MIN_RESOLUTION} and {MAX_RESOLUTION} m")
        key = (height, resolution)
        grid = self._grids.get(key)
        if grid is None:
            cells = self.satd.occupancy_grid(height, resolution)
            grid = self._grids[key] = {
                "rows": cells.shape[0],
                "cols": cells.shape[1],
                "resolution": resolution,
                "origin": [self.satd.bounds[0], self.satd.bounds[1]],
                "height": height,
                "bits": np.packbits(cells, axis=None).tobytes(),
            }
            while len(self._grids) > self.size:
                self._grids.popitem(last=False)
        self._grids.move_to_end(key)
        return grid


class MapServer(Module):
    """Serves the SATD map of the environment to every other module."""

    NAME = "map_server"
    PARAMS = {"map": MAP}

    def setup(self) -> None:
        self.satd = SatdMap.load(self.params["map"])
        self.queries = 0
        self.grids = Grids(self.satd)
        self.bus.send(topics.MAP, MapDescription(**self.satd.to_dict()))
        self.bus.serve(keys.srv(self.NAME, "query"), self._query)
        self.bus.serve(keys.srv(self.NAME, "region"), self._region)
        self.bus.serve(keys.srv(self.NAME, "pose"), self._pose)
        self.bus.serve(keys.srv(self.NAME, "grid"), self._grid)

    def _query(self, args: dict[str, Any]) -> list[dict[str, Any]]:
        self.queries += 1
        try:
            return select(self.satd.objects(), str(args["query"]))
        except QueryError as exc:
            raise ValueError(f"bad query: {exc}") from None

    def _region(self, args: dict[str, Any]) -> dict[str, Any] | None:
        reg = self.satd.region_at(float(args["x"]), float(args["y"]))
        return (
            None
            if reg is None
            else {
                "name": reg.name,
                "kind": reg.kind,
                "room": self.satd.room_of(float(args["x"]), float(args["y"])),
            }
        )

    def _pose(self, args: dict[str, Any]) -> list[float]:
        try:
            return list(self.satd.resolve_pose(str(args["name"])))
        except MapError as exc:
            raise ValueError(str(exc)) from None

    def _grid(self, args: dict[str, Any]) -> dict[str, Any]:
        # ~3 ms at the finest resolution: cheap enough for the loop
        return self.grids.get(args.get("height", LASER_HEIGHT), args.get("resolution", 0.1))

    def info(self) -> dict[str, Any]:
        return {"map": self.satd.name, "queries": self.queries, "grids": len(self.grids)}
