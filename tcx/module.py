"""The `Module` base class: the lifecycle every Rhino process shares.

A module declares its liveliness token `rhino/alive/<name>`, serves its parameters
(`srv/params`), and sends a heartbeat on `rhino/<name>/status` from its own main loop once
per wall second, with a sequence number and the loop's lag — zenoh's threads keep a hung
process's token alive, so only this heartbeat shows a hang. The beat comes from the thread
that does the module's work: a module whose work runs elsewhere (the SRC's plan interpreter)
routes it there (`heartbeat_via`), so a dead or stuck worker stops the heartbeat and the HLI
restarts the process; a worker that dies calls `fail`, which ends the process with an error.
SIGTERM stops the loop; the module undeclares and closes its session within 2 s, or the
process exits hard. A module that cannot start (setup raised) exits at once with status 1,
so the HLI's restart budget sees it fail instead of a process that hangs on its open session.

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
from pathlib import Path
from typing import Any, ClassVar, NoReturn

import yaml

from tcx import keys, topics
from tcx.bus import Bus
from tcx.clock import Clock
from tcx.config import run_dir
from tcx.loop import EventLoop
from tcx.memtrace import install as trace_memory
from tcx.messages import ModuleConfig, Progress, Status
from tcx.params import Schema, describe, schema_of, spec_of, validate
from tcx.params import defaults as param_defaults
from tcx.process import die_with_parent, remove_pid_file, write_pid_file

log = logging.getLogger(__name__)
HEARTBEAT_PERIOD = 1.0
PROGRESS_PERIOD = 0.1  # sim s between progress reports
SHUTDOWN_GRACE = 1.8  # s: hard exit after this, so SIGTERM always ends a module within 2 s


class Module:
    """Base of every module process (see the module docstring for the lifecycle).

    Parameters: `PARAMS` maps each name to its declaration, a plain default (a parameter of
    that value's type) or a `tcx.params.Param` with a range, choices or a pattern and a doc
    (`"max_speed": Param(0.95, min=0.0, max=b21.MAX_SPEED, doc="m/s ceiling")`); `self.params`
    is a plain dict name → value. A parameter the whole system shares (`tcx.params.MAP`, env
    `RHINO_MAP`) starts from its environment variable. Values given at start (`--set
    key=value`) and at run time are checked against the declarations: a bad start value is a
    ValueError (the process exits with the reason); `srv/params {set: {name: value, ...}}`
    applies all of its values or, if any is unknown or refused, none and answers the reason
    (`max_speed: expected a number in [0, 0.95], got 'fast'`). `srv/params {}` answers the
    current values; `srv/params {describe: true}` the
    schema, name → {type, expected, min?, max?, choices?, pattern?, length?, nullable, doc,
    default, value}: what an operator can set, and to what (`rhino bus call
    rhino/<module>/srv/params '{"describe": true}'`).
    """

    NAME: ClassVar[str] = ""
    PARAMS: ClassVar[dict[str, Any]] = {}
    OWNS_CLOCK: ClassVar[bool] = False  # the world: it makes sim time rather than reading it

    def __init__(self, bus: Bus, params: dict[str, Any] | None = None, name: str | None = None) -> None:
        self.name = name or self.NAME
        self.param_schema: Schema = schema_of(self.PARAMS)
        try:
            given = validate(self.param_schema, params or {})
            start = param_defaults(self.PARAMS)  # a shared parameter's value from the environment
        except ValueError as exc:  # run_module turns it into an exit with this message
            raise ValueError(f"{self.name}: {exc}") from None
        self.params: dict[str, Any] = {**start, **given}
        self.bus = bus
        self.loop: EventLoop = bus.loop
        self.clock = Clock(None if self.OWNS_CLOCK else bus)
        self.state = "starting"
        self._seq = 0
        self._started = time.monotonic()
        self._next_beat = 0.0
        self.lag = 0.0
        self._progress_t = -1e9
        self.exit_code = 0

    # ------------------------------------------------------------------ lifecycle
    def start(self) -> None:
        self.bus.serve(keys.srv(self.name, "params"), self._params_service)
        self.bus.serve(keys.srv(self.name, "restore"), self._restore_service)
        self.setup()
        self.bus.declare_alive(self.name)
        self.state = "running"
        self._next_beat = time.monotonic()
        self.loop.call_every(HEARTBEAT_PERIOD, lambda: self.heartbeat_via(self._heartbeat), first=0.0)

    def heartbeat_via(self, beat: Any) -> None:
        """Run `beat` on the thread that does this module's work (override where that is not
        the event loop: the beat must prove the work goes on, not only that the loop does)."""
        beat()

    def fail(self, reason: str) -> None:
        """End the process with an error (thread-safe): a part of the module died and it cannot
        go on; the HLI restarts it."""
        log.critical("%s failed: %s", self.name, reason)
        self.exit_code = 1
        self.stop()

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
        self.bus.send(topics.CONFIG.of(self.name), ModuleConfig(self.name, config, os.getpid()))

    def restore(self, config: dict[str, Any]) -> None:
        """Take back a configuration published before a restart (override)."""

    def report_progress(self, t: float) -> None:
        """Tell the world this module has processed its inputs up to sim time `t`.

        Modules that matter for behaviour (localization, colli, door estimator, the SRC) call
        this after each input; the world holds sim time while one of them falls behind.
        """
        if t - self._progress_t >= PROGRESS_PERIOD or t < self._progress_t:
            self._progress_t = t
            self.bus.send(topics.PROGRESS.of(self.name), Progress(self.name, t))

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
        self.bus.send(topics.STATUS.of(self.name), status)

    def _params_service(self, args: dict[str, Any]) -> dict[str, Any]:
        """`srv/params {set?, describe?}`: set parameters, all or none; answer the values, or with
        `describe: true` the schema (type, range, doc, default and current value per parameter).

        Every value is checked against the schema before any is stored, so a refused request
        (unknown name, wrong type, out of range) changes nothing, not even its valid names; a
        subclass's `on_params_changed` that raises also leaves the parameters as they were.
        """
        if not isinstance(args, dict):
            raise ValueError("arguments must be a map {set?: {name: value}, describe?: bool}")
        updates = args.get("set") or {}
        if not isinstance(updates, dict):
            raise ValueError("'set' must be a map of parameter names to values")
        show = args.get("describe", False)
        if not isinstance(show, bool):
            raise ValueError("'describe' must be true or false")
        checked = validate(self.param_schema, updates)
        if checked:
            before = dict(self.params)
            self.params.update(checked)
            try:
                self.on_params_changed(set(checked))
            except Exception:
                self.params.clear()
                self.params.update(before)
                raise
        return describe(self.param_schema, self.params) if show else dict(self.params)

    def _restore_service(self, args: dict[str, Any]) -> bool:
        """`srv/restore {config}`: hand `restore` the configuration the HLI kept; anything but a
        map is refused with the reason (subclasses read it with `config.get`)."""
        config = args.get("config") if isinstance(args, dict) else None
        if not isinstance(config, dict):
            raise ValueError(
                f"config must be a map (the configuration the module published), got {config!r:.60}"
            )
        self.restore(config)
        return True

    def on_params_changed(self, names: set[str]) -> None:
        """React to parameters set at run time (override)."""


def parse_params(pairs: list[str], defaults: dict[str, Any] | None = None) -> dict[str, Any]:
    """`--set key=value` pairs; values are YAML scalars/lists (`speed=20`, `doors=[a, b]`),
    except for parameters declared as strings (a str default, or `Param(..., type=str)`): those
    keep the text as given ("clock=12:00" stays "12:00", not YAML 1.1's sexagesimal 720; a
    segment name "123" stays a string), and an empty text of a nullable one is None (as YAML
    says: `--set "scenario="` is no scenario). `defaults` is the module's `PARAMS`; the
    values are checked against it when the module is constructed."""
    out: dict[str, Any] = {}
    for pair in pairs:
        key, sep, value = pair.partition("=")
        if not sep or not key:
            raise SystemExit(f"bad --set {pair!r}: expected key=value")
        spec = spec_of((defaults or {}).get(key))
        if spec is not None and spec.type is str:
            out[key] = None if value == "" and spec.nullable else value
            continue
        try:
            out[key] = yaml.safe_load(value)
        except yaml.YAMLError as exc:
            raise SystemExit(f"bad --set {pair!r}: not a YAML value ({exc})".replace("\n", " ")) from None
    return out


def run_module(cls: type[Module], argv: list[str] | None = None) -> None:
    """Process entry point: parse arguments, run the module until SIGTERM, exit within 2 s."""
    die_with_parent()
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
    if trace_memory(cls.NAME, run_dir()):
        log.info("%s traces its allocations (RHINO_TRACEMALLOC): SIGUSR2 writes a report", cls.NAME)
    loop = EventLoop(cls.NAME)
    bus = Bus(cls.NAME, loop)
    try:
        module = cls(bus, parse_params(args.set, cls.PARAMS))
    except ValueError as exc:
        bus.close()
        raise SystemExit(str(exc)) from None
    signal.signal(signal.SIGTERM, lambda *_: module.stop())
    signal.signal(signal.SIGINT, lambda *_: module.stop())
    pid_file = write_pid_file(run_dir(), module.name) if os.environ.get("SUPERVISOR_ENABLED") else None
    try:
        module.start()
    except BaseException as exc:  # SystemExit of a setup too: the process must end
        log.error("%s could not start: %s", module.name, exc, exc_info=not isinstance(exc, SystemExit))
        _hard_exit_after(SHUTDOWN_GRACE, 1)
        bus.close()
        _exit(1, pid_file)
    log.info("%s running (pid %d)", module.name, os.getpid())
    loop.run()
    _hard_exit_after(SHUTDOWN_GRACE, module.exit_code)
    module.close()
    log.info("%s stopped", module.name)
    _exit(module.exit_code, pid_file)


def _exit(code: int, pid_file: Path | None) -> NoReturn:
    """End the process now, without Python's finalization: it would close the plans' generators
    (whose cleanups talk to the closed bus) and stop the daemon guard thread, and a process
    once hung there for ever after SIGTERM — invisible, its pid file already removed."""
    logging.shutdown()
    if pid_file is not None:
        remove_pid_file(pid_file)
    os._exit(code)


def _hard_exit_after(seconds: float, code: int) -> None:
    """Exit with `code` after `seconds` whatever is still running (zenoh's threads, a stuck teardown)."""
    guard = threading.Timer(seconds, lambda: os._exit(code))
    guard.daemon = True
    guard.start()
