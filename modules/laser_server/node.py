"""The laser server process."""

from __future__ import annotations

import math
from typing import Any

from modules.laser_server.merge import ScanMerger
from tcx import topics
from tcx.messages import LaserScan, floats, pack_floats
from tcx.module import Module


class LaserServer(Module):
    """Publishes the merged 360-beam laser scan on rhino/laser_server/scan."""

    NAME = "laser_server"

    def setup(self) -> None:
        self.merger = ScanMerger()
        for side in ("front", "rear"):
            self.bus.on(topics.HW_LASER.of(side), lambda m, _k, s=side: self._on_half(s, m))

    def _on_half(self, side: str, msg: LaserScan) -> None:
        try:
            ranges = floats(msg.ranges)
        except ValueError as exc:
            self.bus.count_malformed(topics.HW_LASER.of(side).key, exc)
            return
        if ranges.shape[0] != 180:
            self.bus.count_malformed(
                topics.HW_LASER.of(side).key, ValueError(f"expected 180 beams, got {ranges.shape[0]}")
            )
            return
        out = self.merger.add(side, msg.t, ranges, msg.odom)
        if out is not None:
            t, merged, odom = out
            self.bus.send(
                topics.SCAN,
                LaserScan(t, -math.pi, math.radians(1.0), msg.range_max, pack_floats(merged), odom),
            )

    def info(self) -> dict[str, Any]:
        return {"merged": self.merger.merged, "dropped": self.merger.dropped}
