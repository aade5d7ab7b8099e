"""The image-processing process modules of the SRC, bound to Recipe and the pan-tilt server.

Images never travel to the controller: GRAB-IMAGE gives the index of the image in Recipe's
image table, PROCESS-IMAGE gives indices of the result image and region and the operator's
result fields — all into the fluents the calling plan created for them (Fig. 2.13).
"""

from __future__ import annotations

from typing import Any

from src_agent.binding.process_modules import ServiceProcessModule, VisualEventProcessModule
from src_agent.rpl import ProcessModule
from src_agent.vision.requests import (
    create_roi_request,
    grab_request,
    module_request,
    process_request,
    watch_request,
)
from tcx import keys
from tcx.bus import Bus

RECIPE = "recipe"
PROCESS_TIMEOUT = 15.0  # s: more than Recipe's request deadline (10 s), which covers one retry


def _point(params: dict[str, Any]) -> dict[str, Any]:
    return {"pan": float(params.get("pan", 0.0)), "tilt": float(params.get("tilt", 0.0))}


def vision_process_modules(bus: Bus) -> list[ProcessModule]:
    """GRAB-IMAGE, PROCESS-IMAGE (and the book's RPL-PROCESS-IMAGE), RPL-CREATE-ROI,
    LOAD-/UNLOAD-RECIPE-MODULE, POINT-CAMERA, START-/STOP-WATCHING-OUT-FOR-VISUAL-EVENTS."""

    def srv(name: str) -> str:
        return keys.srv(RECIPE, name)

    start = VisualEventProcessModule("START-WATCHING-OUT-FOR-VISUAL-EVENTS", bus, RECIPE, watch_request)

    def stop_request(params: dict[str, Any]) -> dict[str, Any]:
        watch = params.get("watch")
        if isinstance(watch, bool) or not isinstance(watch, int):
            raise ValueError(f":watch is the id START-WATCHING-OUT-FOR-VISUAL-EVENTS gave, got {watch!r:.30}")
        return {"action": "stop", "watch": watch}

    modules: list[ProcessModule] = [
        ServiceProcessModule(
            "GRAB-IMAGE",
            bus,
            srv("grab"),
            grab_request,
            timeout=5.0,
            outputs={"grabbed-image": "image", "image-out": "image"},
        ),
        *(
            ServiceProcessModule(name, bus, srv("process"), process_request, timeout=PROCESS_TIMEOUT)
            for name in ("PROCESS-IMAGE", "RPL-PROCESS-IMAGE")
        ),
        ServiceProcessModule(
            "RPL-CREATE-ROI", bus, srv("process"), create_roi_request, timeout=PROCESS_TIMEOUT
        ),
        ServiceProcessModule(
            "LOAD-RECIPE-MODULE", bus, srv("load_module"), module_request, timeout=PROCESS_TIMEOUT
        ),
        ServiceProcessModule(
            "UNLOAD-RECIPE-MODULE", bus, srv("unload_module"), module_request, timeout=PROCESS_TIMEOUT
        ),
        ServiceProcessModule("POINT-CAMERA", bus, keys.srv("pantilt_server", "point"), _point),
        start,
        ServiceProcessModule(
            "STOP-WATCHING-OUT-FOR-VISUAL-EVENTS",
            bus,
            srv("watch"),
            stop_request,
            on_reply=lambda data: start.interpreter.post(start.stopped, data.get("watch")),
        ),
    ]
    return modules
