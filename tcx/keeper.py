"""`python -m tcx.keeper REGISTRY`: keeps supervisord running, and with it the whole system.

supervisord is the one process whose death takes everything down: its children die with it
(`tcx.process.die_with_parent`) instead of running on as orphans nobody restarts. `rhino up`
starts supervisord under this keeper (detached, in its own session). When supervisord dies
of anything but an orderly shutdown (exit status 0: `rhino down`), the keeper waits until its
children are gone, starts it again as the next *generation* (`RHINO_GENERATION`: the world
resumes from its checkpoint, the HLI hands the modules back the configurations they had,
the SRC resumes from its journal) and starts sim time again once every module is alive.

Restarts are budgeted (BUDGET within WINDOW wall seconds); a supervisord that dies within
MIN_UPTIME of its start is not restarted (a broken configuration, not a crash). SIGTERM (what
`rhino down` sends first) makes the keeper stand down: it restarts nothing more and exits
when supervisord has; a generation still coming up it stops itself (SIGKILL to supervisord,
whose children then stop cleanly), since `rhino down` may have looked before it was there.
REGISTRY names the module whose `HOSTED` and `INFRA` say which programs carry a liveliness
token (`modules.registry`), imported by name so tcx depends on no module.
"""

from __future__ import annotations

import importlib
import logging
import os
import signal
import subprocess
import sys
import threading
import time
from collections import deque
from collections.abc import Iterable
from pathlib import Path
from typing import Any

from tcx import keys
from tcx.bus import Bus, Unavailable
from tcx.config import PROJECT_ROOT, run_dir
from tcx.loop import EventLoop
from tcx.process import live_pids, pid_alive, remove_pid_file, write_pid_file
from tcx.supervisor import Supervisor, SupervisorDown

log = logging.getLogger("keeper")
CONF = PROJECT_ROOT / "deploy" / "supervisord.conf"
BUDGET, WINDOW = 5, 600.0  # restarts of supervisord per wall-clock window before the keeper gives up
MIN_UPTIME = 5.0  # wall s: a supervisord that dies sooner is not restarted
CHILDREN_GONE = 5.0  # wall s for supervisord's children to stop after it died, before SIGKILL
BRING_UP = 60.0  # wall s for every module to be alive again after a restart


def expected_modules(sup: Supervisor, hosted: Iterable[str], infra: Iterable[str]) -> list[str]:
    """Module names that should be alive: every started program, the in-process host expanded."""
    names: list[str] = []
    for p in sup.processes():
        if p["name"] == "inproc":
            if p["statename"] in ("RUNNING", "STARTING"):
                names += list(hosted)
        elif p["name"] not in infra and p["statename"] in (
            "RUNNING",
            "STARTING",
            "BACKOFF",
            "EXITED",
            "FATAL",
        ):
            names.append(p["name"])
    return names


def await_modules(
    sup: Supervisor, bus: Bus, expected: set[str], timeout: float
) -> tuple[set[str], list[str]]:
    """Wait until every `expected` module shows its liveliness token; returns (missing, exited)
    — both empty on success — as soon as a program exits or `timeout` wall seconds pass."""
    deadline = time.monotonic() + timeout
    while True:
        missing = expected - set(bus.alive_modules(0.3))
        if not missing:
            return set(), []
        dead = [p["name"] for p in sup.processes() if p["statename"] in ("EXITED", "FATAL", "BACKOFF")]
        if dead or time.monotonic() > deadline:
            return missing, dead
        time.sleep(0.1)  # the operator's bring-up, not plan time


class Keeper:
    def __init__(self, run: Path, hosted: list[str], infra: list[str], conf: Path = CONF) -> None:
        self.run, self.hosted, self.infra, self.conf = run, hosted, infra, conf
        self.generation = int(os.environ.get("RHINO_GENERATION") or 1)
        self.standing_down = threading.Event()
        self.proc: subprocess.Popen[bytes] | None = None
        self.restarts: deque[float] = deque()
        self.restarting = False  # from a death until the next generation is up

    def stand_down(self) -> None:
        """Restart nothing more; exit once supervisord has (signal-safe). A generation still
        coming up is stopped here: `rhino down` may have looked before it was there."""
        self.standing_down.set()
        if self.restarting and self.proc is not None and self.proc.poll() is None:
            self.proc.kill()  # its children stop cleanly by themselves (parent-death SIGTERM), at once

    def run_forever(self) -> int:
        while True:
            started = time.monotonic()
            self.proc = subprocess.Popen(
                [sys.executable, "-m", "supervisor.supervisord", "-n", "-c", str(self.conf)],
                env={**os.environ, "RHINO_GENERATION": str(self.generation)},
                cwd=PROJECT_ROOT,
            )
            if self.generation > 1:
                if self.standing_down.is_set():
                    self.proc.kill()
                threading.Thread(target=self._bring_up, name="bring-up", daemon=True).start()
            code = self.proc.wait()
            self.restarting = False
            if self.standing_down.is_set() or code == 0:
                log.info("supervisord ended (status %s): the keeper exits", code)
                return 0
            uptime = time.monotonic() - started
            log.error(
                "supervisord (generation %d) died: status %s after %.1f s", self.generation, code, uptime
            )
            if uptime < MIN_UPTIME:
                log.error(
                    "it died within %.0f s of its start: not restarted (see supervisord.log)", MIN_UPTIME
                )
                return 1
            now = time.monotonic()
            while self.restarts and now - self.restarts[0] > WINDOW:
                self.restarts.popleft()
            if len(self.restarts) >= BUDGET:
                log.error("%d restarts within %.0f s: the keeper gives up", BUDGET, WINDOW)
                return 1
            self.restarts.append(now)
            self.restarting = True
            self._wait_children_gone()
            if self.standing_down.is_set():
                return 0
            self.generation += 1
            log.info("starting supervisord again (generation %d)", self.generation)

    def _wait_children_gone(self) -> None:
        """The dead supervisord's children stop by themselves (parent-death signal); stragglers
        are killed, so the next generation never meets the last one on the bus."""
        deadline = time.monotonic() + CHILDREN_GONE
        while (left := live_pids(self.run)) and time.monotonic() < deadline:
            left.pop("keeper", None)
            if not left:
                return
            time.sleep(0.05)  # waiting for processes to exit
        for name, pid in live_pids(self.run).items():
            if name != "keeper" and pid_alive(pid):
                log.warning("%s (pid %d) outlived supervisord: killed", name, pid)
                os.kill(pid, signal.SIGKILL)

    def _bring_up(self) -> None:
        """After a restart: start sim time again once every module is alive (what `rhino up` does)."""
        sup = Supervisor(self.run)
        t0 = time.monotonic()
        while not sup.running():
            if time.monotonic() - t0 > BRING_UP or self.standing_down.is_set():
                log.error("supervisord did not come up again")
                return
            time.sleep(0.05)
        loop = EventLoop("keeper")
        bus = Bus("keeper", loop)
        thread = threading.Thread(target=loop.run, name="keeper-bus", daemon=True)
        thread.start()
        try:
            expected = set(expected_modules(sup, self.hosted, self.infra)) | {"world"}
            missing, dead = await_modules(sup, bus, expected, BRING_UP)
            if missing:
                log.error(
                    "not alive again: %s%s", ", ".join(sorted(missing)), f"; exited: {dead}" if dead else ""
                )
            bus.call(keys.srv("world", "pause"), {"paused": False}, timeout=5.0)
            self.restarting = False
            log.info(
                "generation %d is up after %.1f s: sim time runs again",
                self.generation,
                time.monotonic() - t0,
            )
        except (SupervisorDown, Unavailable) as exc:
            log.error("could not start sim time again: %s", exc)
        finally:
            loop.stop()
            thread.join(1.0)
            bus.close()


def main(argv: list[str] | None = None) -> int:
    args = sys.argv[1:] if argv is None else argv
    if len(args) != 1:
        raise SystemExit("usage: python -m tcx.keeper REGISTRY (e.g. modules.registry)")
    logging.basicConfig(level=logging.INFO, format="%(asctime)s keeper %(levelname)s %(message)s")
    registry: Any = importlib.import_module(args[0])
    run = run_dir()
    keeper = Keeper(run, list(registry.HOSTED), list(registry.INFRA))
    signal.signal(signal.SIGTERM, lambda *_: keeper.stand_down())
    signal.signal(signal.SIGINT, lambda *_: keeper.stand_down())
    pid_file = write_pid_file(run, "keeper")
    try:
        return keeper.run_forever()
    finally:
        remove_pid_file(pid_file)


if __name__ == "__main__":
    sys.exit(main())
