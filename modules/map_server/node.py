"""The map server process.

Latched `rhino/map_server/map` (the map's description); services `srv/query` {query},
`srv/region` {x, y}, `srv/pose` {name}, `srv/grid` {height, resolution} (bit-packed rows).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from maps.query import QueryError, select
from maps.satd import LASER_HEIGHT, MapError, SatdMap
from tcx import keys
from tcx.messages import Reply
from tcx.module import Module

MAP = keys.data("map_server", "map")


class MapServer(Module):
    """Serves the SATD map of the environment to every other module."""

    NAME = "map_server"
    PARAMS = {"map": "a-wing"}

    def setup(self) -> None:
        self.satd = SatdMap.load(self.params["map"])
        self.queries = 0
        self._grids: dict[tuple[float, float], dict[str, Any]] = {}
        self.bus.latch(MAP, Reply(ok=True, data=self.satd.to_dict()))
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
        height = float(args.get("height", LASER_HEIGHT))
        resolution = float(args.get("resolution", 0.1))
        if not 0.02 <= resolution <= 1.0:
            raise ValueError("resolution must be between 0.02 and 1.0 m")
        key = (height, resolution)
        if key not in self._grids:
            grid = self.satd.occupancy_grid(height, resolution)
            self._grids[key] = {
                "rows": grid.shape[0],
                "cols": grid.shape[1],
                "resolution": resolution,
                "origin": [self.satd.bounds[0], self.satd.bounds[1]],
                "height": height,
                "bits": np.packbits(grid, axis=None).tobytes(),
            }
        return self._grids[key]

    def info(self) -> dict[str, Any]:
        return {"map": self.satd.name, "queries": self.queries}
