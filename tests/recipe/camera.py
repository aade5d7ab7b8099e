"""A stand-in for the camera and its head: `rhino/camera_server/srv/grab` answered from the test
process with frames `world.camera.CameraRenderer` draws, and `rhino/pantilt_server/srv/point`
turning the head those frames are drawn with (camera and head are not what these tests are about)."""

from __future__ import annotations

import dataclasses
import math
import threading
from collections.abc import Callable
from typing import Any

from maps.satd import SatdMap
from tcx import keys
from tcx.bus import Bus
from world.camera import CameraRenderer, CameraView, ItemView, PersonView

SATD = SatdMap.load("a-wing")
SHELF_VIEW = CameraView(9.6, 16.2, math.atan2(17.0 - 16.2, 12.13 - 9.6))  # A-111, looking at wolfram-shelf
Scene = Callable[[int], tuple[CameraView, list[PersonView]]]


class CameraStandIn:
    def __init__(self, bus: Bus, seed: int = 0) -> None:
        self.renderer = CameraRenderer(SATD, seed=seed)
        self.doors = {n: math.pi / 2 for n in SATD.doors}
        self.scene: Scene = lambda n: (SHELF_VIEW, [])
        self.items: list[ItemView] = []
        self.head: tuple[float, float] | None = None  # (pan, tilt) once pointed; else the scene's
        self.light: float | None = 1.0
        self.grabs = 0
        self._lock = threading.Lock()
        bus.serve(keys.srv("camera_server", "grab"), self._grab)
        bus.serve(keys.srv("pantilt_server", "point"), self._point)

    def _point(self, args: dict[str, Any]) -> dict[str, float]:
        self.head = (float(args.get("pan", 0.0)), float(args.get("tilt", 0.0)))
        return {"pan": self.head[0], "tilt": self.head[1]}

    def _grab(self, args: dict[str, Any]) -> dict[str, Any]:
        width, height, colour = (
            int(args.get("width", 320)),
            int(args.get("height", 240)),
            bool(args.get("colour", True)),
        )
        with self._lock:
            n = self.grabs
            self.grabs += 1
        view, people = self.scene(n)
        if self.head is not None:
            view = dataclasses.replace(view, pan=self.head[0], tilt=self.head[1])
        img = self.renderer.render(
            view, self.doors, self.items, people, size=(height, width), colour=colour, light=self.light
        )
        return {
            "id": n + 1,
            "t": 0.1 * n,
            "width": width,
            "height": height,
            "channels": 3 if colour else 1,
            "data": img.tobytes(),
            "pan": view.pan,
            "tilt": view.tilt,
        }
