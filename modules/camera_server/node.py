"""The camera server process: `srv/grab` {camera, width, height, colour} → image id + image."""

from __future__ import annotations

from typing import Any

from modules.camera_server.store import ImageStore
from tcx import keys
from tcx.bus import Deferred
from tcx.messages import Reply
from tcx.module import Module

SIZES = {(320, 240), (160, 120), (640, 480)}


class CameraServer(Module):
    """Grabs images of the pan-tilt camera on request and keeps the recent ones by id."""

    NAME = "camera_server"
    PARAMS = {"capacity": 32}

    def setup(self) -> None:
        self.store = ImageStore(self.params["capacity"])
        self.grabs = 0
        self.bus.serve(keys.srv(self.NAME, "grab"), self._grab)
        self.bus.serve(keys.srv(self.NAME, "image"), lambda a: self.store.get(int(a["id"])))

    def _grab(self, args: dict[str, Any]) -> Deferred:
        camera = args.get("camera", "pantilt")
        width, height = int(args.get("width", 320)), int(args.get("height", 240))
        colour = bool(args.get("colour", True))
        if camera != "pantilt":
            raise ValueError(f"unknown camera {camera!r} (the B21 has one: pantilt)")
        if (width, height) not in SIZES:
            raise ValueError(f"unsupported size {width}x{height}; use one of {sorted(SIZES)}")
        pending = Deferred()

        def on_image(reply: Reply | None) -> None:
            if reply is None:
                pending.reject("camera hardware unavailable")
            elif not reply.ok:
                pending.reject(reply.error)
            else:
                self.grabs += 1
                image = dict(reply.data)
                image["id"] = self.store.add(image)
                pending.resolve(image)

        self.bus.call_async(
            keys.HW_CAMERA_GRAB, {"width": width, "height": height, "colour": colour}, on_image, timeout=2.0
        )
        return pending

    def info(self) -> dict[str, Any]:
        return {"grabs": self.grabs, "stored": len(self.store)}
