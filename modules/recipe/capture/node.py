"""Recipe's capture server process (module `recipe`; book §2.3.1, §3.1.4).

It grabs images through the camera server and stores each one once, in a shared-memory slot;
it keeps the image and ROI tables whose indices plans pass around, and all of Recipe's
configuration (which processing servers exist, which operator modules each has loaded); it
starts the processing servers as its children and restarts and reconfigures one that crashes
or hangs (`Watchdog`); it forwards PROCESS-IMAGE requests to them (`Dispatcher`: a request a
dying server had in hand is retried once on its successor, a second death fails it with the
reason) and runs the visual event watchers.

Services (`rhino/recipe/srv/...`):

    grab           {camera?, width?, height?, colour?}
                   -> {image, t, width, height, channels, pan, tilt}
    roi            {image, x, y, w, h}                        -> {roi, image, x, y, w, h}
    process        {server?, image | roi, operator, params?, images?, timeout?}
                   -> {done, image?, roi?, result, server, operator, retried, ms}
    load_module    {server?, module}                          -> {server, modules, operators}
    unload_module  {server?, module}                          -> {server, modules, operators}
    watch          {action: start, class, server?, period?, width?, height?, params?} -> {watch, ...}
                   {action: stop, watch} | {action: list}
    image          {image, data?}                             -> the entry (and its pixels if data)
    config         {}                                         -> servers, modules, store, copies, watches

Events: `rhino/recipe/event` (`VisualEvent`). The operator modules loaded on each server are
published as the module's configuration (`rhino/recipe/config`): when the HLI restarts the
capture server, it hands them back (`srv/restore`) and they are loaded again.
"""

from __future__ import annotations

import itertools
import logging
import math
import os
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from modules.recipe.dispatch import Dispatcher, Job
from modules.recipe.events import MOTION_EVENT, Watch, next_reference
from modules.recipe.names import NAME
from modules.recipe.names import NAME as SERVER_NAME  # NAME is the module's name in the class body
from modules.recipe.store import PREFIX, SlotStore, remove_stale_segments
from modules.recipe.tables import ImageEntry, Tables
from modules.recipe.watchdog import Child, Watchdog
from tcx import keys, topics
from tcx.bus import Bus, Deferred
from tcx.messages import Reply, VisualEvent
from tcx.module import Module
from tcx.params import MODULE_NAME, Param

log = logging.getLogger(__name__)
ROOT = Path(__file__).resolve().parents[3]
MODULE = "recipe"
TICK = 0.25  # s between watchdog checks
CONFIG_RETRIES = 5
WATCH_CLASSES = (MOTION_EVENT,)


class CaptureServer(Module):
    """Recipe's capture server: image store and tables, configuration, watchdog of the processing servers."""

    NAME = MODULE
    PARAMS = {
        "servers": Param(["ip1"], pattern=SERVER_NAME.pattern, doc="processing servers (recipe_<name>)"),
        "slots": Param(32, min=4, max=256, doc="images in shared memory"),
        "slot_bytes": Param(640 * 480 * 3, min=1024, max=64 * 2**20, doc="bytes of the largest frame"),
        "camera": Param("camera_server", pattern=MODULE_NAME, doc="module whose srv/grab delivers frames"),
        # processing servers beat once per second: a shorter timeout kills healthy ones
        "hang_timeout": Param(3.0, min=1.5, max=600.0, doc="s without a heartbeat: hung"),
        "start_timeout": Param(15.0, min=1.0, max=600.0, doc="s for a processing server to come up"),
        "request_timeout": Param(10.0, min=0.1, max=3600.0, doc="s, default deadline of a request"),
        "max_watches": Param(4, min=0, max=64, doc="visual-event watches running at once"),
    }

    FIXED = ("servers", "slots", "slot_bytes")  # set at start; the others may change at run time

    def __init__(self, bus: Bus, params: dict[str, Any] | None = None, name: str | None = None) -> None:
        super().__init__(bus, params, name)
        self._check_params(self.params)
        self._accepted = dict(self.params)

    @staticmethod
    def _check_params(p: dict[str, Any]) -> None:
        servers = p["servers"]
        if (
            not isinstance(servers, list)
            or not 1 <= len(servers) <= 8
            or len(set(servers)) != len(servers)
            or not all(isinstance(s, str) and NAME.match(s) for s in servers)
        ):
            raise ValueError(
                f"servers must be 1..8 distinct names (lower-case letters, digits, _), got {servers!r:.80}"
            )
        for key, lo in (("slots", 4), ("slot_bytes", 1024), ("max_watches", 0)):
            if isinstance(p[key], bool) or not isinstance(p[key], int) or p[key] < lo:
                raise ValueError(f"{key} must be an integer >= {lo}")
        for key in ("hang_timeout", "start_timeout", "request_timeout"):
            if isinstance(p[key], bool) or not isinstance(p[key], (int, float)) or not 0 < p[key] < 1e6:
                raise ValueError(f"{key} must be a positive number of seconds")
        if not isinstance(p["camera"], str) or not NAME.match(p["camera"]):
            raise ValueError("camera must be the name of the module that grabs (camera_server)")

    def on_params_changed(self, names: set[str]) -> None:
        """Take new run-time parameters if they are valid; otherwise keep the old ones."""
        try:
            if any(self.params[k] != self._accepted[k] for k in self.FIXED):
                raise ValueError(f"{', '.join(self.FIXED)} are fixed when the capture server starts")
            self._check_params(self.params)
        except ValueError:
            self.params.clear()
            self.params.update(self._accepted)
            raise
        self._accepted = dict(self.params)
        self.watchdog.hang_timeout = float(self.params["hang_timeout"])
        self.watchdog.start_timeout = float(self.params["start_timeout"])

    # ------------------------------------------------------------------ lifecycle
    def setup(self) -> None:
        for stale in remove_stale_segments():
            log.info("removed stale image store %s", stale)
        self.store = SlotStore(f"{PREFIX}{os.getpid()}", self.params["slots"], self.params["slot_bytes"])
        self.tables = Tables(self.store)
        servers: list[str] = self.params["servers"]
        self.modules: dict[str, list[str]] = {
            s: [] for s in servers
        }  # loaded operator modules, in load order
        self.dispatch = {s: Dispatcher(s, self._sender(s), self.loop.call_later) for s in servers}
        self.watchdog = Watchdog(
            servers,
            self._spawn,
            self._server_up,
            self._server_down,
            self._probe,
            float(self.params["hang_timeout"]),
            float(self.params["start_timeout"]),
        )
        self.watches: dict[int, Watch] = {}
        self._watch_ids = itertools.count(1)
        self.exported_bytes = 0
        for s in servers:
            self.bus.on(topics.STATUS.of(f"recipe_{s}"), lambda m, _k: self.watchdog.heartbeat(m.name, m.pid))
        self.bus.watch_alive(self.watchdog.liveliness)
        for name, handler in (
            ("grab", self._grab),
            ("roi", self._roi),
            ("process", self._process),
            ("load_module", self._load_module),
            ("unload_module", self._unload_module),
            ("watch", self._watch),
            ("image", self._image),
            ("config", lambda _a: self._config()),
        ):
            self.bus.serve(keys.srv(MODULE, name), handler)
        self.watchdog.start()
        self.loop.call_every(TICK, self._tick)

    def teardown(self) -> None:
        for w in self.watches.values():
            if w.timer is not None:
                w.timer.cancel()
        self.watchdog.stop_all(timeout=1.0)
        for d in self.dispatch.values():
            d.fail_all("the capture server is stopping")
        self.store.close()

    def info(self) -> dict[str, Any]:
        return {
            "images": len(self.tables.images),
            "servers": {s: c.state for s, c in self.watchdog.children.items()},
            "restarts": sum(c.restarts for c in self.watchdog.children.values()),
            "frames": self.store.frames_copied,
            "copied_bytes": self.store.bytes_copied,
            "watches": len(self.watches),
        }

    def _tick(self) -> None:
        self.watchdog.tick()
        for d in self.dispatch.values():
            d.expire()

    # ------------------------------------------------------------------ processing servers
    def _spawn(self, server: str) -> subprocess.Popen:
        cmd = [
            sys.executable,
            "-m",
            "modules.recipe.processing",
            "--set",
            f"name={server}",
            "--set",
            f"store={self.store.segment.name}",
            "--set",
            f"slot_bytes={self.params['slot_bytes']}",
            "--set",
            f"parent={os.getpid()}",
        ]
        return subprocess.Popen(cmd, cwd=ROOT, stdin=subprocess.DEVNULL, close_fds=True)

    def _sender(self, server: str) -> Callable[[dict[str, Any], float, Callable[[Any], None]], None]:
        key = keys.srv(f"recipe_{server}", "control")
        return lambda request, timeout, on_reply: self.bus.call_async(key, request, on_reply, timeout=timeout)

    def _probe(self, child: Child) -> None:
        """Ask a starting server who it is: its answer counts as its first heartbeat."""
        pid = child.pid

        def on_reply(reply: Reply | None) -> None:
            if (
                reply is not None
                and reply.ok
                and isinstance(reply.data, dict)
                and reply.data.get("pid") == pid
            ):
                self.watchdog.heartbeat(child.module, pid)

        self._sender(child.name)({"op": "modules"}, 2.0, on_reply)

    def _server_down(self, child: Child, reason: str) -> None:
        self.dispatch[child.name].server_down(child.pid, reason)

    def _server_up(self, child: Child) -> None:
        """Reconfigure a server that has (re)started: LOAD-RECIPE-MODULE for what it had, then work."""
        d = self.dispatch[child.name]
        d.set_state("configuring")
        pid = child.pid
        todo = list(self.modules[child.name])
        send = self._sender(child.name)

        def current() -> bool:
            return child.pid == pid and child.state == "up"

        def next_module(tries: int = 0) -> None:
            if not current():
                return
            if not todo:
                d.set_ready(pid)
                if self.modules[child.name]:
                    log.info("recipe_%s reconfigured: %s", child.name, ", ".join(self.modules[child.name]))
                return
            module = todo[0]

            def on_reply(reply: Reply | None) -> None:
                if not current():
                    return
                if reply is None and tries < CONFIG_RETRIES:
                    self.loop.call_later(0.2, lambda: next_module(tries + 1))
                    return
                if reply is None or not reply.ok:
                    log.error(
                        "recipe_%s: reloading %s failed: %s",
                        child.name,
                        module,
                        reply.error if reply else "no reply",
                    )
                todo.pop(0)
                next_module()

            send({"op": "load", "module": module}, 5.0, on_reply)

        next_module()

    def _server(self, name: Any) -> str:
        if name is None:
            return self.params["servers"][0]
        if isinstance(name, str) and name.removeprefix("recipe_") in self.dispatch:
            return name.removeprefix("recipe_")
        raise ValueError(f"unknown processing server {name!r:.40} (servers: {self.params['servers']})")

    def _timeout(self, args: dict[str, Any]) -> float:
        t = args.get("timeout", self.params["request_timeout"])
        if isinstance(t, bool) or not isinstance(t, (int, float)) or not (0 < t <= 120):
            raise ValueError(f"timeout must be a number of seconds in (0, 120], got {t!r:.30}")
        return float(t)

    # ------------------------------------------------------------------ grab
    def _grab(self, args: dict[str, Any]) -> Deferred:
        camera, width, height, colour = self._grab_args(args)
        pending = Deferred()
        self._grab_frame(
            camera, width, height, colour, lambda e: pending.resolve(self._describe_grab(e)), pending.reject
        )
        return pending

    @staticmethod
    def _grab_args(args: dict[str, Any]) -> tuple[str, int, int, bool]:
        camera = args.get("camera", "pantilt")
        width, height, colour = args.get("width", 320), args.get("height", 240), args.get("colour", True)
        if not isinstance(camera, str) or len(camera) > 32:
            raise ValueError("camera must be a camera name (the B21 has one: pantilt)")
        if not all(isinstance(v, int) and not isinstance(v, bool) and 0 < v <= 4096 for v in (width, height)):
            raise ValueError(
                f"width and height must be positive integers, got {width!r:.20} x {height!r:.20}"
            )
        if not isinstance(colour, bool):
            raise ValueError("colour must be true or false")
        return camera, width, height, colour

    def _grab_frame(
        self,
        camera: str,
        width: int,
        height: int,
        colour: bool,
        on_image: Callable[[ImageEntry], None],
        on_fail: Callable[[str], None],
    ) -> None:
        def on_reply(reply: Reply | None) -> None:
            if reply is None:
                on_fail(f"{self.params['camera']} unavailable")
            elif not reply.ok:
                on_fail(f"{self.params['camera']}: {reply.error}")
            else:
                try:
                    entry = self._store_frame(reply.data)
                except ValueError as exc:  # a bad camera reply, or StoreFull
                    on_fail(str(exc))
                    return
                on_image(entry)

        self.bus.call_async(
            keys.srv(self.params["camera"], "grab"),
            {"camera": camera, "width": width, "height": height, "colour": colour},
            on_reply,
            timeout=3.0,
        )

    def _store_frame(self, data: Any) -> ImageEntry:
        """Validate a camera reply and copy its pixels into a slot: the one copy of the frame."""
        if not isinstance(data, dict):
            raise ValueError("camera reply is not a map")
        h, w, c, pixels = data.get("height"), data.get("width"), data.get("channels"), data.get("data")
        if not all(isinstance(v, int) and not isinstance(v, bool) and v > 0 for v in (h, w, c)) or c not in (
            1,
            3,
        ):
            raise ValueError(f"camera reply has a bad shape {h!r:.10} x {w!r:.10} x {c!r:.10}")
        if not isinstance(pixels, bytes) or len(pixels) != h * w * c:
            raise ValueError(
                f"camera reply carries {len(pixels) if isinstance(pixels, bytes) else 'no'} bytes "
                f"for a {w}x{h}x{c} image"
            )
        if len(pixels) > self.store.slot_bytes:
            raise ValueError(f"a {w}x{h}x{c} frame does not fit the {self.store.slot_bytes}-byte slots")
        meta = [data.get(k, 0.0) for k in ("t", "pan", "tilt")]
        t, pan, tilt = (
            float(v) if isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) else 0.0
            for v in meta
        )
        slot = self.tables.reserve()
        self.store.write(slot, pixels)
        return self.tables.add(slot, h, w, c, t, pan, tilt, "camera")

    @staticmethod
    def _describe_grab(e: ImageEntry) -> dict[str, Any]:
        return {
            "image": e.id,
            "t": e.t,
            "width": e.width,
            "height": e.height,
            "channels": e.channels,
            "pan": e.pan,
            "tilt": e.tilt,
        }

    # ------------------------------------------------------------------ tables
    def _roi(self, args: dict[str, Any]) -> dict[str, Any]:
        return self.tables.add_roi(args["image"], args["x"], args["y"], args["w"], args["h"]).describe()

    def _image(self, args: dict[str, Any]) -> dict[str, Any]:
        e = self.tables.image(args["image"])
        out = {
            **e.describe(),
            "segment": self.store.segment.name,
            "slot": e.slot,
            "slot_bytes": self.store.slot_bytes,
        }
        if args.get("data"):
            out["data"] = self.store.frame(
                e.slot, e.height, e.width, e.channels
            ).tobytes()  # a copy for the bus
            self.exported_bytes += len(out["data"])
        return out

    def _config(self) -> dict[str, Any]:
        frames = self.store.frames_copied
        return {
            "servers": {
                s: {
                    **c.describe(),
                    "modules": list(self.modules[s]),
                    "dispatch": {
                        "state": self.dispatch[s].state,
                        "waiting": len(self.dispatch[s].waiting),
                        "inflight": len(self.dispatch[s].inflight),
                        "retries": self.dispatch[s].retries,
                    },
                }
                for s, c in self.watchdog.children.items()
            },
            "store": {
                "segment": self.store.segment.name,
                "slots": self.store.slots,
                "slot_bytes": self.store.slot_bytes,
                "images": len(self.tables.images),
                "rois": len(self.tables.rois),
                "pinned": sum(1 for p in self.store.pins if p),
            },
            "copies": {
                "frames": frames,
                "bytes": self.store.bytes_copied,
                "exported_bytes": self.exported_bytes,
            },
            "watches": [w.describe() for w in self.watches.values()],
            "params": dict(self.params),
        }

    # ------------------------------------------------------------------ processing
    def _process(self, args: dict[str, Any]) -> Deferred:
        server = self._server(args.get("server"))
        operator = args.get("operator")
        if not isinstance(operator, str) or not NAME.match(operator):
            raise ValueError(f"bad operator name {operator!r:.40}")
        params = args.get("params") or {}
        if not isinstance(params, dict):
            raise ValueError("params must be a map")
        if args.get("roi") is not None:
            roi = self.tables.roi(args["roi"])
            image, rect = self.tables.image(roi.image), roi.rect
        elif args.get("image") is not None:
            image, rect = self.tables.image(args["image"]), None
        else:
            raise ValueError("process needs an image or an roi index")
        extra_ids = args.get("images") or []
        if not isinstance(extra_ids, list) or len(extra_ids) > 4:
            raise ValueError("images must be a list of at most 4 image indices")
        extras = [self.tables.image(i) for i in extra_ids]
        pending = Deferred()
        self._submit(
            server,
            operator,
            image,
            rect,
            extras,
            params,
            self._timeout(args),
            pending.resolve,
            pending.reject,
        )
        return pending

    def _submit(
        self,
        server: str,
        operator: str,
        image: ImageEntry,
        rect: tuple[int, int, int, int] | None,
        extras: list[ImageEntry],
        params: dict[str, Any],
        timeout: float,
        on_done: Callable[[dict[str, Any]], None],
        on_fail: Callable[[str], None],
    ) -> None:
        """Send PROCESS-IMAGE to a server, with a reserved output slot and the inputs pinned."""
        inputs = [image.slot] + [e.slot for e in extras]
        for slot in inputs:  # first, so that reserving the output cannot recycle an input
            self.store.pin(slot)
        try:
            output = self.tables.reserve()
        except ValueError:  # StoreFull
            for slot in inputs:
                self.store.unpin(slot)
            raise
        self.store.pin(output)
        pinned = inputs + [output]
        request = {
            "op": "process",
            "operator": operator,
            "frame": image.ref(),
            "roi": list(rect) if rect else None,
            "extras": [e.ref() for e in extras],
            "output": output,
            "params": params,
            "meta": {"t": image.t, "pan": image.pan, "tilt": image.tilt, "image": image.id},
        }

        def release() -> None:
            for slot in pinned:
                self.store.unpin(slot)

        def done(data: dict[str, Any], job: Job) -> None:
            release()
            try:
                reply = self._result(server, operator, image, output, data)
            except ValueError as exc:
                self.store.release(output)
                on_fail(f"bad reply from recipe_{server}: {exc}")
                return
            reply["retried"] = job.retried
            on_done(reply)

        def fail(reason: str) -> None:
            release()
            self.store.release(output)
            on_fail(reason)

        job = Job(request, f"{operator} on image {image.id}", time.monotonic() + timeout, done, fail)
        self.dispatch[server].submit(job)

    def _result(
        self, server: str, operator: str, image: ImageEntry, output: int, data: dict[str, Any]
    ) -> dict[str, Any]:
        """Enter a processing server's result into the tables (a result image is already in `output`)."""
        reply: dict[str, Any] = {
            "done": True,
            "server": server,
            "operator": operator,
            "result": data.get("result"),
            "ms": data.get("ms"),
        }
        img, roi = data.get("image"), data.get("roi")
        on = image.id
        if isinstance(img, dict):
            h, w, c = img.get("height"), img.get("width"), img.get("channels")
            if (h, w) != (image.height, image.width) or c not in (1, 3):
                raise ValueError(f"result image {h!r:.10}x{w!r:.10}x{c!r:.10} does not match its input")
            entry = self.tables.add(
                output, h, w, c, image.t, image.pan, image.tilt, f"{server}:{operator}", image.id
            )
            reply["image"] = on = entry.id
        else:
            self.store.release(output)
        if isinstance(roi, list) and len(roi) == 4:
            reply["roi"] = self.tables.add_roi(on, *roi).id
        return reply

    # ------------------------------------------------------------------ operator modules
    def _module_job(self, args: dict[str, Any], op: str) -> Deferred:
        server = self._server(args.get("server"))
        module = args.get("module")
        if not isinstance(module, str) or not NAME.match(module):
            raise ValueError(f"bad operator module name {module!r:.40}")
        pending = Deferred()

        def done(data: dict[str, Any], _job: Job) -> None:
            loaded = self.modules[server]
            if op == "load" and module not in loaded:
                loaded.append(module)
            elif op == "unload" and module in loaded:
                loaded.remove(module)
            self.publish_config({"modules": {s: list(m) for s, m in self.modules.items()}})
            pending.resolve(
                {"server": server, "modules": list(loaded), "operators": data.get("operators", [])}
            )

        self.dispatch[server].submit(
            Job(
                {"op": op, "module": module},
                f"{op} {module}",
                time.monotonic() + self._timeout(args),
                done,
                pending.reject,
            )
        )
        return pending

    def restore(self, config: dict[str, Any]) -> None:
        """After the HLI restarted this capture server: load again what its servers had loaded."""
        modules = config.get("modules") if isinstance(config, dict) else None
        if not isinstance(modules, dict):
            raise ValueError("a Recipe configuration is {modules: {server: [module, ...]}}")
        for server, names in modules.items():
            if server in self.modules and isinstance(names, list):
                for name in names:
                    if isinstance(name, str) and NAME.match(name) and name not in self.modules[server]:
                        self._module_job({"server": server, "module": name}, "load")

    def _load_module(self, args: dict[str, Any]) -> Deferred:
        return self._module_job(args, "load")

    def _unload_module(self, args: dict[str, Any]) -> Deferred:
        return self._module_job(args, "unload")

    # ------------------------------------------------------------------ visual events
    def _watch(self, args: dict[str, Any]) -> dict[str, Any]:
        action = args.get("action", "start")
        if action == "list":
            return {"watches": [w.describe() for w in self.watches.values()]}
        if action == "stop":
            wid = args.get("watch")
            w = self.watches.pop(wid, None) if isinstance(wid, int) and not isinstance(wid, bool) else None
            if w is None:
                raise ValueError(f"no watch {args.get('watch')!r:.20} (watches: {sorted(self.watches)})")
            if w.timer is not None:
                w.timer.cancel()
            return {**w.describe(), "stopped": True}
        if action != "start":
            raise ValueError(f"unknown action {action!r:.20} (start, stop, list)")
        kind = args.get("class", MOTION_EVENT)
        if kind not in WATCH_CLASSES:
            raise ValueError(f"unknown visual event class {kind!r:.40} (known: {list(WATCH_CLASSES)})")
        if len(self.watches) >= self.params["max_watches"]:
            raise ValueError(
                f"already {len(self.watches)} watches running (at most {self.params['max_watches']})"
            )
        server = self._server(args.get("server"))
        period = args.get("period", 0.5)
        if isinstance(period, bool) or not isinstance(period, (int, float)) or not 0.05 <= period <= 60:
            raise ValueError("period must be a number of seconds in [0.05, 60]")
        _, width, height, _ = self._grab_args(
            {"width": args.get("width", 320), "height": args.get("height", 240)}
        )
        params = args.get("params") or {}
        if not isinstance(params, dict):
            raise ValueError("params must be a map")
        if "motion" not in self.modules[server]:
            self._module_job({"server": server, "module": "motion"}, "load")
        w = Watch(next(self._watch_ids), kind, server, float(period), width, height, params)
        w.timer = self.loop.call_every(w.period, lambda: self._watch_step(w), first=0.0)
        self.watches[w.id] = w
        return w.describe()

    def _watch_step(self, w: Watch) -> None:
        if w.busy:
            w.skipped += 1  # processing is slower than the period: skip this frame
            return
        w.busy = True
        self._grab_frame(
            "pantilt",
            w.width,
            w.height,
            False,
            lambda e: self._watch_frame(w, e),
            lambda r: self._watch_error(w, r),
        )

    def _watch_frame(self, w: Watch, entry: ImageEntry) -> None:
        if w.id not in self.watches:
            return
        w.frames += 1
        ref = w.reference
        if ref is None or ref not in self.tables.images:  # first frame, or its slot was recycled
            w.reference, w.age, w.busy = entry.id, 0, False
            return

        def done(reply: dict[str, Any]) -> None:
            w.busy = False
            if w.id not in self.watches:
                return
            regions = (reply.get("result") or {}).get("regions", [])
            w.age += 1
            if next_reference(bool(regions), w.age):
                w.reference, w.age = entry.id, 0
            for region in regions:
                w.events += 1
                self.bus.send(
                    topics.VISUAL_EVENT,
                    VisualEvent(
                        f"watch-{w.id}/{w.events}",
                        w.kind,
                        list(region["bbox"]),
                        entry.t,
                        entry.id,
                        w.id,
                        {"area": region.get("area"), "reference": ref},
                    ),
                )

        try:
            self._submit(
                w.server,
                "motion",
                entry,
                None,
                [self.tables.image(ref)],
                w.params,
                max(2.0, 2 * w.period),
                done,
                lambda r: self._watch_error(w, r),
            )
        except ValueError as exc:  # StoreFull
            self._watch_error(w, str(exc))

    def _watch_error(self, w: Watch, reason: str) -> None:
        w.busy = False
        w.errors += 1
        w.last_error = reason
        if w.errors == 1 or w.errors % 20 == 0:
            log.warning("watch %d: %s", w.id, reason)
