"""The pan-tilt server process: `srv/point` {pan, tilt} in radians, state on `state`."""

from __future__ import annotations

import math
from typing import Any

from tcx import keys, topics
from tcx.messages import PanTilt
from tcx.module import Module

PAN_LIMIT = math.radians(160.0)
TILT_LIMITS = (math.radians(-45.0), math.radians(30.0))


class PanTiltServer(Module):
    """Points the pan-tilt unit within its mechanical limits and reports where it points."""

    NAME = "pantilt_server"

    def setup(self) -> None:
        self.bus.serve(keys.srv(self.NAME, "point"), self._point)
        self.bus.on(topics.HW_PANTILT_STATE, lambda m, _k: self.bus.send(topics.PANTILT, m), latest=True)

    def _point(self, args: dict[str, Any]) -> dict[str, float]:
        pan, tilt = float(args.get("pan", 0.0)), float(args.get("tilt", 0.0))
        if not (math.isfinite(pan) and math.isfinite(tilt)):
            raise ValueError("pan and tilt must be finite numbers (radians)")
        pan = max(-PAN_LIMIT, min(PAN_LIMIT, pan))
        tilt = max(TILT_LIMITS[0], min(TILT_LIMITS[1], tilt))
        self.bus.send(topics.HW_PANTILT_CMD, PanTilt(pan, tilt))
        return {"pan": pan, "tilt": tilt}
