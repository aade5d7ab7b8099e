"""A stand-in for the camera server: `rhino/camera_server/srv/grab` answered from the test process
with frames `world.camera.CameraRenderer` draws (the camera is not what these tests are about)."""

from __future__ import annotations

import math
import threading
from typing import Any, Callable

from maps.satd import SatdMap
from tcx import keys
from tcx.bus import Bus
from world.camera import CameraRenderer, CameraView, PersonView

SATD = SatdMap.load("a-wing")
SHELF_VIEW = CameraView(9.6, 16.2, math.atan2(17.0 - 16.2, 12.13 - 9.6))  # A-111, looking at wolfram-shelf
Scene = Callable[[int], tuple[CameraView, list[PersonView]]]


class CameraStandIn:
    def __init__(self, bus: Bus, seed: int = 0) -> None:
        self.renderer = CameraRenderer(SATD, seed=seed)
        self.doors = {n: math.pi / 2 for n in SATD.doors}
        self.scene: Scene = lambda n: (SHELF_VIEW, [])
        self.light: float | None = 1.0
        self.grabs = 0
        self._lock = threading.Lock()
        bus.serve(keys.srv("camera_server", "grab"), self._grab)

    def _grab(self, args: dict[str, Any]) -> dict[str, Any]:
        width, height, colour = int(args.get("width", 320)), int(args.get("height", 240)), bool(args.get("colour", True))
        with self._lock:
            n = self.grabs
            self.grabs += 1
        view, people = self.scene(n)
        img = self.renderer.render(view, self.doors, [], people, size=(height, width), colour=colour, light=self.light)
        return {"id": n + 1, "t": 0.1 * n, "width": width, "height": height, "channels": 3 if colour else 1,
                "data": img.tobytes(), "pan": view.pan, "tilt": view.tilt}
