"""The capture server as watchdog of its image processing servers (book §2.3.1).

The capture server starts each processing server as its own child process and watches three
signs of life: the process has not exited (poll), its liveliness token is there (it vanishes
within milliseconds of a crash), and its heartbeat keeps coming (zenoh's threads keep a hung
process's token alive, so only the heartbeat, sent from the server's own loop, shows a hang).
A server that exits, loses its token, stops beating for `hang_timeout` or does not come up
within `start_timeout` is killed (SIGKILL) and started again — at once the first time, then with
a growing back-off while it keeps failing. Coming up means its first heartbeat from the new
pid (or its answer to a probe the owner sends when its liveliness token appears: the first
heartbeat of a new peer is often lost); the owner then reconfigures it (reloads its operator
modules) before sending it work.

Plain class: the process spawning and the clock are passed in; the owner feeds it bus events.
"""

from __future__ import annotations

import logging
import signal
import subprocess
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

log = logging.getLogger(__name__)
STABLE = 30.0  # s up after which a failure counts as the first again
MAX_BACKOFF = 10.0


@dataclass
class Child:
    name: str  # server name (ip1)
    module: str  # its module name on the bus (recipe_ip1)
    proc: subprocess.Popen | None = None
    state: str = "down"  # down | starting | up
    started_at: float = 0.0
    up_at: float = 0.0
    last_beat: float = 0.0
    restarts: int = 0
    failures: int = 0  # consecutive
    next_start: float = 0.0
    reason: str = ""  # why it last went down

    @property
    def pid(self) -> int:
        return self.proc.pid if self.proc is not None else 0

    def describe(self) -> dict[str, Any]:
        return {
            "module": self.module,
            "state": self.state,
            "pid": self.pid,
            "restarts": self.restarts,
            "last_failure": self.reason,
        }


class Watchdog:
    def __init__(
        self,
        names: list[str],
        spawn: Callable[[str], subprocess.Popen],
        on_up: Callable[[Child], None],
        on_down: Callable[[Child, str], None],
        on_token: Callable[[Child], None] = lambda c: None,
        hang_timeout: float = 3.0,
        start_timeout: float = 15.0,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        self.children = {n: Child(n, f"recipe_{n}") for n in names}
        self._by_module = {c.module: c for c in self.children.values()}
        self._spawn_fn, self._on_up, self._on_down, self._on_token = spawn, on_up, on_down, on_token
        self.hang_timeout, self.start_timeout = hang_timeout, start_timeout
        self._clock = clock
        self._reaping: list[subprocess.Popen] = []
        self.stopping = False

    def start(self) -> None:
        for c in self.children.values():
            self._spawn(c)

    # ------------------------------------------------------------------ signs of life
    def heartbeat(self, module: str, pid: int) -> None:
        c = self._by_module.get(module)
        if c is None or c.proc is None or pid != c.proc.pid or c.state == "down":
            return  # an old incarnation's last beat, or not ours
        c.last_beat = self._clock()
        if c.state == "starting":
            c.state, c.up_at = "up", c.last_beat
            log.info("%s up (pid %d)", c.module, pid)
            self._on_up(c)

    def liveliness(self, module: str, alive: bool) -> None:
        c = self._by_module.get(module)
        if c is None:
            return
        if not alive and c.state == "up":
            self._fail(c, "lost its liveliness token")
        elif alive and c.state == "starting":
            self._on_token(c)  # probably the new incarnation: the owner asks it for its pid

    def tick(self) -> None:
        """Periodic check (the owner calls it a few times a second)."""
        now = self._clock()
        self._reaping = [p for p in self._reaping if p.poll() is None]
        for c in self.children.values():
            if c.state != "down" and c.proc is not None and c.proc.poll() is not None:
                self._fail(c, f"exited ({_exit_reason(c.proc.returncode)})")
            elif c.state == "up" and now - c.last_beat > self.hang_timeout:
                self._fail(c, f"hung (no heartbeat for {now - c.last_beat:.1f} s)")
            elif c.state == "starting" and now - c.started_at > self.start_timeout:
                self._fail(c, f"did not come up within {self.start_timeout:.0f} s")
            if c.state == "down" and not self.stopping and now >= c.next_start:
                self._spawn(c)

    # ------------------------------------------------------------------ actions
    def kill(self, name: str, reason: str) -> None:
        """Take a server down on purpose (the owner found it unusable)."""
        c = self.children[name]
        if c.state != "down":
            self._fail(c, reason)

    def _fail(self, c: Child, reason: str) -> None:
        now = self._clock()
        if c.proc is not None and c.proc.poll() is None:
            c.proc.kill()
            self._reaping.append(c.proc)
        c.failures = 1 if c.state == "up" and now - c.up_at > STABLE else c.failures + 1
        c.state, c.reason = "down", reason
        c.next_start = now + (0.0 if c.failures <= 1 else min(0.5 * 2 ** (c.failures - 2), MAX_BACKOFF))
        log.warning(
            "%s (pid %d) %s; restarting%s",
            c.module,
            c.pid,
            reason,
            f" in {c.next_start - now:.1f} s" if c.next_start > now else "",
        )
        self._on_down(c, reason)

    def _spawn(self, c: Child) -> None:
        now = self._clock()
        previous = c.proc
        try:
            c.proc = self._spawn_fn(c.name)
        except OSError as exc:
            c.reason, c.next_start = f"could not start: {exc}", now + 2.0
            log.error("%s %s", c.module, c.reason)
            return
        if previous is not None:
            c.restarts += 1
        c.state, c.started_at, c.last_beat = "starting", now, now

    def stop_all(self, timeout: float = 1.0) -> None:
        """SIGTERM every child, wait up to `timeout` in all, SIGKILL what is left."""
        self.stopping = True
        procs = [c.proc for c in self.children.values() if c.proc is not None] + self._reaping
        for p in procs:
            if p.poll() is None:
                p.send_signal(signal.SIGTERM)
        deadline = time.monotonic() + timeout
        for p in procs:
            try:
                p.wait(max(deadline - time.monotonic(), 0.01))
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait()
        for c in self.children.values():
            c.state = "down"


def _exit_reason(code: int | None) -> str:
    if code is None:
        return "running"
    if code < 0:
        try:
            return f"killed by {signal.Signals(-code).name}"
        except ValueError:
            return f"killed by signal {-code}"
    return f"exit code {code}"
