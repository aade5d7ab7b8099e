"""The `Module` base class: the lifecycle every Rhino process shares.

A module declares its liveliness token `rhino/alive/<name>`, serves its parameters
(`srv/params`), and sends a heartbeat on `rhino/<name>/status` from its own main loop once
per wall second, with a sequence number and the loop's lag — zenoh's threads keep a hung
process's token alive, so only this heartbeat shows a hang. SIGTERM stops the loop; the
module undeclares and closes its session within 2 s, or the process exits hard.

Subclasses implement `setup()` (declare subscriptions, services, timers), optionally
`info()` (extra status fields) and `teardown()`. They run as processes with
`run_module(MyModule)` from their package's `__main__.py`.
"""

from __future__ import annotations

import argparse
import logging
import os
import signal
import sys
import threading
import time
from typing import Any, ClassVar

import yaml

from tcx import keys
from tcx.bus import Bus
from tcx.clock import Clock
from tcx.loop import EventLoop
from tcx.messages import Progress, Reply, Status

log = logging.getLogger(__name__)
HEARTBEAT_PERIOD = 1.0
PROGRESS_PERIOD = 0.1  # sim s between progress reports
SHUTDOWN_GRACE = 1.8  # s: hard exit after this, so SIGTERM always ends a module within 2 s


class Module:
    NAME: ClassVar[str] = ""
    PARAMS: ClassVar[dict[str, Any]] = {}
    OWNS_CLOCK: ClassVar[bool] = False  # the world: it makes sim time rather than reading it

    def __init__(self, bus: Bus, params: dict[str, Any] | None = None, name: str | None = None) -> None:
        self.name = name or self.NAME
        unknown = set(params or {}) - set(self.PARAMS)
        if unknown:
            raise ValueError(
                f"{self.name}: unknown parameters {sorted(unknown)} (known: {sorted(self.PARAMS)})"
            )
        self.params: dict[str, Any] = {**self.PARAMS, **(params or {})}
        self.bus = bus
        self.loop: EventLoop = bus.loop
        self.clock = Clock(None if self.OWNS_CLOCK else bus)
        self.state = "starting"
        self._seq = 0
        self._started = time.monotonic()
        self._next_beat = 0.0
        self.lag = 0.0
        self._progress_t = -1e9

    # ------------------------------------------------------------------ lifecycle
    def start(self) -> None:
        self.bus.serve(keys.srv(self.name, "params"), self._params_service)
        self.bus.serve(keys.srv(self.name, "restore"), lambda args: self.restore(args["config"]) or True)
        self.setup()
        self.bus.declare_alive(self.name)
        self.state = "running"
        self._next_beat = time.monotonic()
        self.loop.call_every(HEARTBEAT_PERIOD, self._heartbeat, first=0.0)

    def setup(self) -> None:
        """Declare subscriptions, services and timers (override)."""

    def teardown(self) -> None:
        """Release resources on shutdown (override)."""

    def info(self) -> dict[str, Any]:
        """Module-specific status fields, published with the heartbeat (override)."""
        return {}

    def publish_config(self, config: dict[str, Any]) -> None:
        """Latch what other modules configured in this one (registrations, modes, estimates).

        The HLI caches it and, after restarting this module, hands it back to `restore`, so
        a restarted module resumes where it was instead of starting from scratch.
        """
        self.bus.latch(keys.data(self.name, "config"), Reply(ok=True, data=config))

    def restore(self, config: dict[str, Any]) -> None:
        """Take back a configuration published before a restart (override)."""

    def report_progress(self, t: float) -> None:
        """Tell the world this module has processed its inputs up to sim time `t`.

        Modules that matter for behaviour (localization, colli, door estimator, the SRC) call
        this after each input; the world holds sim time while one of them falls behind.
        """
        if t - self._progress_t >= PROGRESS_PERIOD or t < self._progress_t:
            self._progress_t = t
            self.bus.publish(keys.progress(self.name), Progress(self.name, t))

    def stop(self) -> None:
        self.state = "stopping"
        self.loop.stop()

    def close(self) -> None:
        try:
            self.teardown()
        finally:
            self.bus.close()

    # ------------------------------------------------------------------ heartbeat and params
    def _heartbeat(self) -> None:
        now = time.monotonic()
        self.lag = max(0.0, now - self._next_beat)
        self._next_beat = max(self._next_beat + HEARTBEAT_PERIOD, now)
        self._seq += 1
        status = Status(
            name=self.name,
            seq=self._seq,
            state=self.state,
            pid=os.getpid(),
            lag=self.lag,
            uptime=now - self._started,
            malformed=sum(self.bus.malformed.values()),
            info=self.info(),
        )
        self.bus.publish(keys.status(self.name), status)

    def _params_service(self, args: dict[str, Any]) -> dict[str, Any]:
        updates = args.get("set") or {}
        if not isinstance(updates, dict):
            raise ValueError("'set' must be a map of parameter names to values")
        unknown = set(updates) - set(self.params)
        if unknown:
            raise ValueError(f"unknown parameters {sorted(unknown)}")
        self.params.update(updates)
        if updates:
            self.on_params_changed(set(updates))
        return dict(self.params)

    def on_params_changed(self, names: set[str]) -> None:
        """React to parameters set at run time (override)."""


def parse_params(pairs: list[str], defaults: dict[str, Any] | None = None) -> dict[str, Any]:
    """`--set key=value` pairs; values are YAML scalars/lists (`speed=20`, `doors=[a, b]`),
    except for parameters whose default is a string: those keep the text as given
    ("clock=12:00" stays "12:00", not YAML 1.1's sexagesimal 720)."""
    out: dict[str, Any] = {}
    for pair in pairs:
        key, sep, value = pair.partition("=")
        if not sep or not key:
            raise SystemExit(f"bad --set {pair!r}: expected key=value")
        out[key] = value if isinstance((defaults or {}).get(key), str) else yaml.safe_load(value)
    return out


def run_module(cls: type[Module], argv: list[str] | None = None) -> None:
    """Process entry point: parse arguments, run the module until SIGTERM, exit within 2 s."""
    parser = argparse.ArgumentParser(
        prog=f"python -m modules.{cls.NAME}", description=(cls.__doc__ or "").strip().split("\n")[0]
    )
    parser.add_argument(
        "--set", action="append", default=[], metavar="KEY=VALUE", help="override a parameter"
    )
    parser.add_argument("--log-level", default=os.environ.get("RHINO_LOG_LEVEL", "INFO"))
    args = parser.parse_args(argv)
    logging.basicConfig(
        level=args.log_level.upper(),
        format=f"%(asctime)s {cls.NAME} %(levelname)s %(message)s",
        stream=sys.stderr,
    )
    loop = EventLoop(cls.NAME)
    bus = Bus(cls.NAME, loop)
    try:
        module = cls(bus, parse_params(args.set, cls.PARAMS))
    except ValueError as exc:
        bus.close()
        raise SystemExit(str(exc)) from None
    signal.signal(signal.SIGTERM, lambda *_: module.stop())
    signal.signal(signal.SIGINT, lambda *_: module.stop())
    module.start()
    log.info("%s running (pid %d)", module.name, os.getpid())
    loop.run()
    guard = threading.Timer(SHUTDOWN_GRACE, lambda: os._exit(0))
    guard.daemon = True
    guard.start()
    module.close()
    log.info("%s stopped", module.name)
