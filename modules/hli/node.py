"""The HLI process: watches liveliness and heartbeats, restarts modules through supervisord.

Restarts run on a worker thread (XML-RPC calls block); decisions are the `Watchdog`'s. After a
restart the HLI reconnects the module: it re-sends, through the module's `srv/restore`, the
configuration the module had published on `rhino/<module>/config` before it died (door
registrations, travel mode, last pose estimate, ...); a restarted HLI asks the modules that are
up for their latched configurations, so it can reconnect them after their next fault. Module
states go out latched on `rhino/hli/modules`. The world (the hardware) and the router are never restarted.
"""

from __future__ import annotations

import logging
import os
import queue
import signal
import threading
import time
from typing import Any

from modules import registry
from modules.hli.configs import STORE, ConfigStore
from modules.hli.sources import SourceCheck
from modules.hli.watchdog import Watchdog
from tcx import keys, topics
from tcx.config import run_dir
from tcx.messages import ModuleConfig, ModuleState, ModuleStates, Reply, Status
from tcx.module import Module
from tcx.params import Param
from tcx.supervisor import Supervisor, SupervisorDown

log = logging.getLogger(__name__)
NOT_WATCHED = tuple(p.name for p in registry.PROGRAMS if p.role != registry.MODULE)
INPROC_PROGRAM = "inproc"
RESTORE_WAIT = 5.0  # wall s a restarted module's srv/restore may take to become routable
SAVE_PERIOD = 1.0  # wall s: the module configurations reach the run directory at most this often


class Hli(Module):
    """Rhino's HLI: monitors module status, restarts and reconnects failed modules."""

    NAME = "hli"
    PARAMS = {
        # heartbeats come once per wall second: below 1.5 s a busy but healthy module is "hung"
        "hang_after": Param(3.0, min=1.5, max=60.0, doc="wall s without a heartbeat: hung (read at start)"),
        "tick": Param(0.1, min=0.01, max=1.0, doc="wall s between watchdog decisions (read at start)"),
    }

    def setup(self) -> None:
        self.supervisor = Supervisor(run_dir())
        procs = {p["name"]: p for p in self.supervisor.processes()}
        self.program_of: dict[str, str] = {}
        inproc = procs.get(INPROC_PROGRAM, {}).get("statename") == "RUNNING"
        for name, _p in procs.items():
            if (
                name not in NOT_WATCHED
                and registry.started(name, os.environ)
                and not (inproc and name in registry.HOSTED)
            ):
                self.program_of[name] = name
        if inproc:  # all hosted modules live and die with the one inproc process
            self.program_of.update({name: INPROC_PROGRAM for name in registry.HOSTED})
        self.watchdog = Watchdog(list(self.program_of), self.params["hang_after"])
        self.sources = SourceCheck()
        self.store = ConfigStore(run_dir() / STORE, int(os.environ.get("RHINO_GENERATION") or 1))
        self.configs: dict[str, Any] = self.store.load()  # a new generation: the last one's, to restore
        self.pending_restore: set[str] = set(self.configs) & set(self.program_of)
        if self.pending_restore:
            log.info(
                "restoring the configurations of the last generation: %s",
                ", ".join(sorted(self.pending_restore)),
            )
        self._save_due = False
        self._jobs: queue.Queue = queue.Queue()
        self._worker = threading.Thread(target=self._work, name="hli-restarts", daemon=True)
        self._worker.start()
        self.bus.watch_alive(self._on_alive)
        self.bus.on(topics.STATUS, self._on_status)
        self.bus.on(topics.CONFIG, self._on_config)
        self.loop.call_every(self.params["tick"], self._tick)
        self.loop.call_every(1.0, self._publish)
        self._publish()

    # ------------------------------------------------------------------ events
    def _on_alive(self, name: str, up: bool) -> None:
        if name not in self.watchdog.health:
            return
        before = self.watchdog.health[name].state
        self.watchdog.on_alive(name, up, time.monotonic())
        if not up:  # its process is gone: a restarted one's first words are not refused as foreign
            self.sources.learn(name, None)
        self._jobs.put(("pid", name))  # the process it runs in now: its heartbeats must come from there
        if up and name in self.pending_restore:
            self.pending_restore.discard(name)
            self._restore(name)
        elif (
            up and name not in self.configs
        ):  # a restarted HLI learns the configurations of the modules already up
            self.bus.last_async(topics.CONFIG.of(name), lambda c: self._fetched_config(name, c), timeout=2.0)
        if before != self.watchdog.health[name].state:
            log.info("%s: %s -> %s", name, before, self.watchdog.health[name].state)
            self._publish()

    def _on_status(self, msg: Status, key: str) -> None:
        module = keys.module_of(key)
        if self._believed("heartbeat", self.sources.refuse_heartbeat(msg, module), module):
            self.watchdog.on_heartbeat(msg.name, time.monotonic())

    def _on_config(self, msg: ModuleConfig, key: str) -> None:
        module = keys.module_of(key)
        if self._believed("config", self.sources.refuse_config(msg, module), module):
            self.configs[module] = msg.config
            self._save_soon()

    def _believed(self, kind: str, reason: str | None, module: str) -> bool:
        """Whether a heartbeat or configuration is believed; a refusal is logged at 1, 10, 100..."""
        if reason is None:
            return True
        n = self.sources.refused[kind][module]
        if n in (1, 10, 100, 1000):  # a flood is not a flood of log lines
            log.warning("not believed: %s (%d so far)", reason, n)
        return False

    def _save_soon(self) -> None:
        """Keep the configurations in the run directory, at most once a wall second."""
        if not self._save_due:
            self._save_due = True
            self.loop.call_later(SAVE_PERIOD, self._save)

    def _save(self) -> None:
        self._save_due = False
        try:
            self.store.save(self.configs)
        except OSError as exc:
            log.warning("could not keep the module configurations: %s", exc)

    def _fetched_config(self, name: str, msg: ModuleConfig | None) -> None:
        if msg is not None and self._believed("config", self.sources.refuse_config(msg, name), name):
            self.configs.setdefault(name, msg.config)  # a newer publication may have come first
            self._save_soon()

    def _restore(self, name: str) -> None:
        """Hand a restarted module its configuration back.

        Its liveliness token can reach the HLI a moment before zenoh routes queries to its
        `srv/restore`: the restore goes out once zenoh reports the route (within RESTORE_WAIT).
        """
        config = self.configs.get(name)
        if config is None:
            return
        key = keys.srv(name, "restore")

        def done(reply: Reply | None) -> None:
            log.info(
                "%s reconnected: %s",
                name,
                "restored"
                if reply and reply.ok
                else f"restore failed ({reply.error if reply else 'no reply'})",
            )

        def routed(ok: bool) -> None:
            if not ok:
                log.info("%s reconnected: restore failed (no route to %s)", name, key)
            elif self.watchdog.health[name].state == "up":  # not down again meanwhile
                self.bus.call_async(key, {"config": self.configs.get(name, config)}, done)

        self.bus.when_routable(key, routed, RESTORE_WAIT, queryable=True)

    # ------------------------------------------------------------------ decisions and actions
    def _tick(self) -> None:
        for action, name in self.watchdog.tick(time.monotonic()):
            if action == "failed":
                log.error("%s marked failed: %s", name, self.watchdog.health[name].reason)
                self._publish()
            else:
                self._jobs.put((action, name))
                if action == "restart":
                    self.pending_restore.add(name)
                if action != "check":
                    self._publish()

    def _work(self) -> None:
        while True:
            job = self._jobs.get()
            if job is None:
                return
            action, name = job
            program = self.program_of.get(name, name)
            try:
                info = self.supervisor.process(program)
                if action == "pid":
                    pid = info["pid"] if info["statename"] == "RUNNING" else None
                    self.loop.post(lambda n=name, p=pid: self.sources.learn(n, p))
                    continue
                if action == "kill":
                    _kill(info["pid"])
                    continue
                if action == "check":
                    if info["statename"] not in ("RUNNING", "STARTING"):
                        self.loop.post(lambda n=name: self.watchdog.on_exited(n, time.monotonic()))
                    continue
                if info["statename"] in ("RUNNING", "STARTING", "STOPPING"):
                    _kill(info["pid"])
                    self._wait_stopped(program)
                self.supervisor.start(program, False)
                log.info("restarted %s", name)
            except (SupervisorDown, OSError) as exc:
                log.warning("could not %s %s: %s", action, name, exc)
                self._failed(action, name)
            except Exception as exc:  # an XML-RPC fault (e.g. ALREADY_STARTED)
                log.warning("supervisord refused to %s %s: %s", action, name, exc)
                self._failed(action, name)

    def _failed(self, action: str, name: str) -> None:
        """A restart that did not go through is tried again after the back-off, not after START_CHECK."""
        if action == "restart":
            self.loop.post(lambda: self.watchdog.on_exited(name, time.monotonic()))

    def _wait_stopped(self, program: str, timeout: float = 3.0) -> None:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if self.supervisor.process(program)["statename"] not in ("RUNNING", "STARTING", "STOPPING"):
                return
            time.sleep(0.02)  # waiting for supervisord to reap the killed process

    def _publish(self) -> None:
        summary = self.watchdog.summary()
        self.bus.send(topics.MODULES, ModuleStates({n: ModuleState(**s) for n, s in summary.items()}))

    def teardown(self) -> None:
        self._jobs.put(None)

    def info(self) -> dict[str, Any]:
        return {
            "modules": {n: h["state"] for n, h in self.watchdog.summary().items()},
            "heartbeats_refused": dict(self.sources.refused["heartbeat"]),
            "configs_refused": dict(self.sources.refused["config"]),
        }


def _kill(pid: int) -> None:
    """SIGKILL a module's process; one that died a moment ago (supervisord has not reaped it yet) is fine."""
    if pid:
        try:
            os.kill(pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
