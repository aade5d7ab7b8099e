"""The camera server process: `srv/grab` {camera, width, height, colour} → image id + image.

It grabs the sizes of the B21's frame grabber (SIZES, all within the camera's limits of
`world.camera`) and refuses any other size or ill-typed argument at once, naming what it
takes; the camera's own refusal (the world's `ValueError`) is passed on unchanged.
"""

from __future__ import annotations

from typing import Any

from modules.camera_server.store import ImageStore
from tcx import keys
from tcx.bus import Deferred
from tcx.messages import Reply
from tcx.module import Module
from tcx.params import Param

SIZES = {(320, 240), (160, 120), (640, 480)}


def grab_args(args: dict[str, Any]) -> tuple[str, int, int, bool]:
    """(camera, width, height, colour) of a grab request, or a `ValueError` saying what is taken."""
    camera = args.get("camera", "pantilt")
    width, height, colour = args.get("width", 320), args.get("height", 240), args.get("colour", True)
    if camera != "pantilt":
        raise ValueError(f"unknown camera {camera!r:.40} (the B21 has one: pantilt)")
    if not all(isinstance(v, int) and not isinstance(v, bool) for v in (width, height)):
        raise ValueError(f"image width and height must be integers, got {width!r:.20} x {height!r:.20}")
    if (width, height) not in SIZES:
        sizes = ", ".join(f"{w}x{h}" for w, h in sorted(SIZES))
        raise ValueError(f"unsupported size {width}x{height}: the camera grabs {sizes}")
    if not isinstance(colour, bool):
        raise ValueError(f"colour must be true or false, not {colour!r:.20}")
    return camera, width, height, colour


class CameraServer(Module):
    """Grabs images of the pan-tilt camera on request and keeps the recent ones by id."""

    NAME = "camera_server"
    PARAMS = {"capacity": Param(32, min=1, max=256, doc="recent images kept by id (0.9 MB each at most)")}

    def setup(self) -> None:
        self.store = ImageStore(self.params["capacity"])
        self.grabs = 0
        self.bus.serve(keys.srv(self.NAME, "grab"), self._grab)
        self.bus.serve(keys.srv(self.NAME, "image"), lambda a: self.store.get(int(a["id"])))

    def _grab(self, args: dict[str, Any]) -> Deferred:
        _camera, width, height, colour = grab_args(args)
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
