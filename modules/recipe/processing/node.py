"""The image processing server process: loads operator modules and runs requests on frames in
shared memory (book Fig. 2.9).

One service, `rhino/recipe_<name>/srv/control` (messages: `modules.recipe.protocol`). Requests
go through the control scheduler; a `process` request maps its frames from the capture server's
segment (no copy), runs the operator on the region of interest and writes an image result into
the output slot the request names. The server counts the bytes it maps and any result bytes it
has to copy (an operator that does not write into `inp.output()` costs one copy).

It watches its parent: when the capture server that started it is gone, it stops.
"""

from __future__ import annotations

import logging
import os
import sys
import time
from typing import Any

import numpy as np

from modules.recipe import operators
from modules.recipe.operators import NAME, Operator, OpInput, OpResult, Params, clip_rect, plain
from modules.recipe.operators import NAME as SERVER_NAME  # NAME is the module's name in the class body
from modules.recipe.protocol import Control, FrameRef, Load, Modules, Process, Unload, parse_control
from modules.recipe.scheduler import ControlScheduler
from modules.recipe.store import SlotReader
from tcx import keys
from tcx.bus import Bus, Deferred
from tcx.module import Module
from tcx.params import Param

log = logging.getLogger(__name__)
PARENT_CHECK = 0.5  # s


class ProcessingServer(Module):
    """Runs image processing operators on request, in the modules it has been told to load."""

    NAME = "recipe_processing"
    PARAMS = {  # the capture server passes them at start; fixed from then on
        "name": Param("ip1", pattern=SERVER_NAME.pattern, doc="server name; on the bus recipe_<name>"),
        "store": Param("", pattern=r"[A-Za-z0-9_.-]{0,200}", doc="the capture server's image segment"),
        "slot_bytes": Param(640 * 480 * 3, min=1024, max=64 * 2**20, doc="bytes per image slot of the store"),
        "parent": Param(0, min=0, max=2**31 - 1, doc="pid of the capture server; 0: none to watch"),
        "queue": Param(64, min=1, max=4096, doc="requests waiting at most; more are refused as busy"),
    }

    def __init__(self, bus: Bus, params: dict[str, Any] | None = None, name: str | None = None) -> None:
        super().__init__(bus, params, name)
        server = self.params["name"]
        if not isinstance(server, str) or not NAME.match(server):
            raise ValueError(f"bad server name {server!r} (lower-case letters, digits, _)")
        self.name = name or f"recipe_{server}"
        if not self.params["store"]:
            raise ValueError(
                f"{self.name}: no image store given (--set store=SEGMENT; the capture server passes it)"
            )
        self.reader = SlotReader(str(self.params["store"]), int(self.params["slot_bytes"]))
        self._accepted = dict(self.params)
        self._parent = int(self.params["parent"])
        self.modules: dict[str, dict[str, Operator]] = {}
        self.mapped_bytes = 0  # frame bytes operators read in place
        self.copied_bytes = 0  # result bytes copied into the output slot
        self.results = 0

    def on_params_changed(self, names: set[str]) -> None:
        self.params.clear()
        self.params.update(self._accepted)
        raise ValueError(f"{self.name}: parameters are fixed when the capture server starts it")

    def setup(self) -> None:
        self.scheduler = ControlScheduler(self.loop.post, self._execute, int(self.params["queue"]))
        self.bus.serve(keys.srv(self.name, "control"), self._control)
        if self._parent:
            self.loop.call_every(PARENT_CHECK, self._check_parent)

    def teardown(self) -> None:
        self.reader.close()

    def info(self) -> dict[str, Any]:
        return {
            "modules": sorted(self.modules),
            "queued": len(self.scheduler),
            "done": self.scheduler.done,
            "failed": self.scheduler.failed,
            "busy_s": round(self.scheduler.busy_s, 3),
            "mapped_bytes": self.mapped_bytes,
            "copied_bytes": self.copied_bytes,
            "results": self.results,
        }

    def _check_parent(self) -> None:
        if os.getppid() != self._parent:
            log.warning("%s: capture server %s is gone; stopping", self.name, self._parent)
            self.stop()

    # ------------------------------------------------------------------ control messages
    def _control(self, args: dict[str, Any]) -> Deferred:
        request = parse_control(args)  # a ValueError here is the caller's bad request
        pending = Deferred()
        self.scheduler.submit(request, pending.resolve, pending.reject)
        return pending

    def _execute(self, request: Control) -> dict[str, Any]:
        if isinstance(request, Process):
            return self._process(request)
        if isinstance(request, Load):
            return self._load(request)
        if isinstance(request, Unload):
            return self._unload(request)
        if isinstance(request, Modules):
            return self._listing()
        raise ValueError(f"unknown control message {request!r:.40}")

    def _listing(self) -> dict[str, Any]:
        return {
            "server": self.name,
            "pid": os.getpid(),
            "modules": sorted(self.modules),
            "operators": sorted(op for ops in self.modules.values() for op in ops),
        }

    def _load(self, req: Load) -> dict[str, Any]:
        if req.module not in self.modules:
            ops = operators.load(req.module)
            clash = {op for op in ops for m, known in self.modules.items() if op in known}
            if clash:
                raise ValueError(f"module {req.module} defines operators already loaded: {sorted(clash)}")
            self.modules[req.module] = ops
            log.info("%s: loaded %s (%s)", self.name, req.module, ", ".join(sorted(ops)))
        return self._listing()

    def _unload(self, req: Unload) -> dict[str, Any]:
        if self.modules.pop(req.module, None) is None:
            raise ValueError(f"module {req.module} is not loaded (loaded: {sorted(self.modules)})")
        sys.modules.pop(f"{operators.__name__}.{req.module}", None)  # a later load imports it afresh
        return self._listing()

    def _operator(self, name: str) -> Operator:
        for ops in self.modules.values():
            if name in ops:
                return ops[name]
        raise ValueError(
            f"operator {name!r} is not loaded on {self.name} (loaded modules: "
            f"{sorted(self.modules) or 'none'})"
        )

    def _map(self, ref: FrameRef) -> np.ndarray:
        frame = self.reader.frame(ref.slot, ref.height, ref.width, ref.channels)
        self.mapped_bytes += frame.nbytes
        return frame

    def _process(self, req: Process) -> dict[str, Any]:
        fn = self._operator(req.operator)
        frame = self._map(req.frame)
        extras = [self._map(e) for e in req.extras]
        h, w = req.frame.height, req.frame.width
        roi = req.roi or (0, 0, w, h)
        canvas: list[np.ndarray] = []

        def result_image(channels: int) -> np.ndarray:
            if req.output is None:
                raise ValueError(f"{req.operator} makes an image but the request has no output slot")
            if req.output == req.frame.slot or any(req.output == e.slot for e in req.extras):
                raise ValueError("the output slot must not be an input slot")
            if canvas:
                raise ValueError(f"{req.operator} asked for two result images")
            full = self.reader.frame(req.output, h, w, channels, writable=True)
            full.fill(0)
            canvas.append(full)
            return full

        inp = OpInput(frame, roi, extras, dict(req.meta), result_image)
        t0 = time.perf_counter()
        res = fn(inp, Params(req.operator, req.params))
        ms = (time.perf_counter() - t0) * 1000
        if not isinstance(res, OpResult):
            raise ValueError(f"{req.operator} returned {type(res).__name__}, not an OpResult")
        reply: dict[str, Any] = {
            "result": plain(res.data, req.operator),
            "ms": round(ms, 3),
            "image": None,
            "roi": None,
        }
        if res.image is not None:
            reply["image"] = self._place(res.image, roi, canvas, result_image)
        if res.roi is not None:
            r = clip_rect(*res.roi, w, h)
            if r is None:
                raise ValueError(f"{req.operator} returned an ROI outside the frame: {res.roi}")
            reply["roi"] = list(r)
        elif res.image is not None:
            reply["roi"] = list(roi)  # the result image's region is the one processed
        return reply

    def _place(
        self, img: np.ndarray, roi: tuple[int, int, int, int], canvas: list[np.ndarray], result_image: Any
    ) -> dict[str, int]:
        """Make sure the result image is in the output slot (copying it there if the operator did not)."""
        x, y, w, h = roi
        if (
            img.dtype != np.uint8
            or img.shape[:2] != (h, w)
            or img.ndim not in (2, 3)
            or (img.ndim == 3 and img.shape[2] != 3)
        ):
            raise ValueError(
                "result image must be uint8 of the region's size "
                f"{h}x{w} (x1 or x3), got {img.dtype} {img.shape}"
            )
        channels = 1 if img.ndim == 2 else 3
        if not (canvas and np.shares_memory(img, canvas[0])):
            if canvas and canvas[0].ndim != img.ndim:
                raise ValueError("result image has other channels than the canvas it asked for")
            full = canvas[0] if canvas else result_image(channels)
            np.copyto(full[y : y + h, x : x + w], img)
            self.copied_bytes += img.nbytes
        self.results += 1
        full = canvas[0]
        return {"height": full.shape[0], "width": full.shape[1], "channels": channels}
