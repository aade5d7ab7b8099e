"""`rhino chaos`: kill random modules at random sim times while a system runs (fault injection).

The rate is in kills per sim minute: the gap before each kill is drawn uniformly from 0.5 to
1.5 times 60/rate sim s, so `--rate 3` kills about every 20 sim s. Victims are drawn without
replacement from the module list (reshuffled when every one has had its turn), so each module
is hit equally often. Faults come one at a time: a kill falls due only when the last victim is
back (a new process, its liveliness token, and the HLI reporting it up); a kill that falls due
while one is still down waits for it. The world (the hardware), the router (the bus) and the
mail stub (the outside world's mail server) are never killed; the HLI is killed only with
SIGKILL, since nobody watches the watchdog's heartbeat (supervisord restarts it on exit).

The HLI reports each fault on `rhino/hli/modules`; the SRC turns the state changes into
`module-down` / `module-up` events of its trace. `Chaos` decides (plain, testable); `ChaosRun`
watches a running system over the bus and supervisord and carries the kills out.
"""

from __future__ import annotations

import json
import os
import random
import signal
import statistics
import sys
import threading
import time
from dataclasses import asdict, dataclass
from typing import Any

from modules import registry
from tcx.supervisor import SupervisorDown

NEVER = registry.NEVER_KILLED
NO_STOP = ("hli",)  # a stopped HLI would be noticed by nobody
SIGNALS = ("KILL", "STOP", "mixed")
BACK_WITHIN = 60.0  # wall s for a victim to come back before the run is given up as failed
POLL = 0.05  # wall s between looks at the system (the operator's tool, not the robot)


@dataclass
class Kill:
    t: float  # sim s of the kill
    module: str
    signal: str
    pid: int
    wall: float  # time.monotonic() of the kill
    back_after: float | None = None  # wall s from the kill until the module was back
    hli_latency: float | None = None  # the HLI's last_restart_latency: fault detected -> alive again


class Chaos:
    """When to kill which module with which signal; fed sim time and the set of modules up."""

    def __init__(
        self,
        modules: list[str],
        rate: float,
        sig: str = "KILL",
        seed: int | None = None,
        start: float = 0.0,
        duration: float | None = None,
        count: int | None = None,
    ) -> None:
        bad = sorted(set(modules) & set(NEVER))
        if bad:
            raise ValueError(f"never killed: {', '.join(bad)}")
        if not modules:
            raise ValueError("no module to kill")
        if rate <= 0:
            raise ValueError("the rate must be positive (kills per sim minute)")
        if sig not in SIGNALS:
            raise ValueError(f"signal must be one of {', '.join(SIGNALS)}")
        self.modules, self.rate, self.sig = list(dict.fromkeys(modules)), rate, sig
        self.rng = random.Random(seed)
        self.end = None if duration is None else start + duration
        self.count = count
        self.kills: list[Kill] = []
        self._bag: list[str] = []
        self.next_at = start + self._gap()

    def _gap(self) -> float:
        return self.rng.uniform(0.5, 1.5) * 60.0 / self.rate

    def finished(self, t: float) -> bool:
        return (self.end is not None and t >= self.end) or (
            self.count is not None and len(self.kills) >= self.count
        )

    @property
    def pending(self) -> Kill | None:
        """The last victim while it is not back yet."""
        return self.kills[-1] if self.kills and self.kills[-1].back_after is None else None

    def due(self, t: float, up: set[str]) -> tuple[str, str] | None:
        """The (module, signal) to kill at sim time `t`, or None: one fault at a time, never
        while a module of the list is down."""
        if self.finished(t) or t < self.next_at or self.pending is not None or not set(self.modules) <= up:
            return None
        if not self._bag:
            self._bag = self.rng.sample(self.modules, len(self.modules))
        module = self._bag.pop()
        sig = self.sig if self.sig != "mixed" else self.rng.choice(("KILL", "STOP"))
        if module in NO_STOP:
            sig = "KILL"
        self.next_at = t + self._gap()
        return module, sig

    def killed(self, t: float, module: str, sig: str, pid: int, wall: float) -> Kill:
        kill = Kill(round(t, 2), module, sig, pid, wall)
        self.kills.append(kill)
        return kill

    def back(self, wall: float, hli_latency: float | None) -> Kill:
        kill = self.kills[-1]
        kill.back_after, kill.hli_latency = round(wall - kill.wall, 3), hli_latency
        return kill

    def summary(self) -> dict[str, Any]:
        back = [k.back_after for k in self.kills if k.back_after is not None]
        hli = [k.hli_latency for k in self.kills if k.hli_latency is not None]
        return {
            "kills": len(self.kills),
            "survived": len(back),
            "not_back": [k.module for k in self.kills if k.back_after is None],
            "back_after": _stats(back),
            "hli_restart_latency": _stats(hli),
            "log": [{k: v for k, v in asdict(kill).items() if k != "wall"} for kill in self.kills],
        }


def _stats(values: list[float]) -> dict[str, float | None]:
    return {
        "median": round(statistics.median(values), 3) if values else None,
        "max": round(max(values), 3) if values else None,
    }


def _say(msg: str) -> None:
    print(msg, file=sys.stderr, flush=True)


class ChaosRun:
    """Watches a running system (sim clock, liveliness, HLI states, supervisord) and carries out
    what `Chaos` decides."""

    def __init__(self, bus: Any, supervisor: Any) -> None:
        from tcx import topics
        from tcx.schema import plain

        self.bus, self.supervisor = bus, supervisor
        self.lock = threading.Lock()
        self.t: float | None = None
        self.alive: set[str] = set()
        self.hli: dict[str, Any] = {}
        bus.on(topics.CLOCK, lambda m, _k: setattr(self, "t", m.t), latest=True)
        bus.on(topics.MODULES, lambda m, _k: self._on_hli(plain(m.modules)))
        bus.watch_alive(self._on_alive)

    def _on_alive(self, name: str, up: bool) -> None:
        with self.lock:
            (self.alive.add if up else self.alive.discard)(name)

    def _on_hli(self, data: Any) -> None:
        with self.lock:
            self.hli = dict(data or {})

    def candidates(self) -> list[str]:
        """Every module the HLI watches, and the HLI itself."""
        if any(p["name"] == "inproc" and p["statename"] == "RUNNING" for p in self.supervisor.processes()):
            raise ValueError("the modules run in one process (--inproc): a kill would take them all down")
        from tcx import topics
        from tcx.bus import Unavailable
        from tcx.schema import plain

        deadline = (
            time.monotonic() + 10.0
        )  # a new session needs a moment to find the router on a loaded machine
        while True:
            try:
                self.hli = plain(self.bus.last(topics.MODULES, timeout=2.0).modules)
                break
            except Unavailable:
                if time.monotonic() > deadline:
                    raise ValueError("the HLI does not answer (is the system up?)") from None
                time.sleep(0.2)
        return [m for m in self.hli if m not in NEVER] + ["hli"]

    def up(self) -> set[str]:
        """Modules up now: a liveliness token and, but for the HLI itself, the HLI's word."""
        with self.lock:
            ups = {m for m, h in self.hli.items() if h.get("state") == "up" and m in self.alive}
            return ups | ({"hli"} if "hli" in self.alive else set())

    def _is_back(self, kill: Kill) -> bool:
        if kill.module not in self.up():
            return False
        info = self.supervisor.process(kill.module)
        return info["statename"] == "RUNNING" and info["pid"] not in (0, kill.pid)

    def run(self, chaos: Chaos) -> int:
        """Inject faults until chaos is finished, the system goes down, or Ctrl-C; 0 unless a
        victim did not come back while the system was up."""
        lost = False
        world_gone: float | None = None
        try:
            while not lost:
                time.sleep(POLL)
                now = time.monotonic()
                if "world" not in self.alive:
                    world_gone = world_gone or now
                    if now - world_gone > 3.0:
                        _say("the system went down")
                        break
                    continue
                world_gone = None
                pending = chaos.pending
                if pending is not None:
                    lost = self._await(chaos, pending, now)
                elif self.t is not None and chaos.finished(self.t):
                    break
                elif self.t is not None and (decision := chaos.due(self.t, self.up())) is not None:
                    self._kill(chaos, *decision)
        except KeyboardInterrupt:
            _say("interrupted")
        except SupervisorDown:
            _say("the system went down (supervisord is gone)")
        s = chaos.summary()
        _say(
            f"chaos: {s['kills']} kills, {s['survived']} back; back after (wall s) "
            f"median {s['back_after']['median']}, max {s['back_after']['max']}"
        )
        return 1 if lost else 0

    def _await(self, chaos: Chaos, pending: Kill, now: float) -> bool:
        """Note the victim's return; True when it is given up."""
        if self._is_back(pending):
            kill = chaos.back(now, (self.hli.get(pending.module) or {}).get("last_restart_latency"))
            _say(
                f"  {kill.module} back after {kill.back_after:.2f} s wall"
                + (f" (HLI: {kill.hli_latency:.2f} s from detection)" if kill.hli_latency is not None else "")
            )
        elif now - pending.wall > BACK_WITHIN:
            _say(f"{pending.module} did not come back within {BACK_WITHIN:.0f} s")
            return True
        return False

    def _kill(self, chaos: Chaos, module: str, sig: str) -> None:
        pid = self.supervisor.process(module)["pid"]
        if not pid:
            return
        try:
            os.kill(pid, getattr(signal, f"SIG{sig}"))
        except ProcessLookupError:
            return  # it died by itself a moment ago: the HLI is on it, and the next kill waits for it
        kill = chaos.killed(self.t or 0.0, module, sig, pid, time.monotonic())
        _say(f"t={kill.t:8.1f}  kill -{sig} {module} (pid {kill.pid})")


def chaos_main(
    rate: float,
    modules: str | None,
    sig: str,
    duration: float | None,
    count: int | None,
    seed: int | None,
    as_json: bool,
) -> int:
    """`rhino chaos`: the command line around `ChaosRun`."""
    from rhino_cli import paths
    from rhino_cli.client import BusClient
    from tcx.supervisor import Supervisor

    try:
        supervisor = Supervisor(paths.run_dir())
        supervisor.processes()
    except SupervisorDown as exc:
        _say(f"rhino chaos: {exc} (start the system with `rhino up`)")
        return 1
    with BusClient("rhino-chaos") as client:
        runner = ChaosRun(client.bus, supervisor)
        try:
            known = runner.candidates()
            chosen = known if not modules else [m.strip() for m in modules.split(",") if m.strip()]
            unknown = sorted(set(chosen) - set(known) - set(NEVER))
            if unknown:
                raise ValueError(f"no such module: {', '.join(unknown)}; modules: {', '.join(known)}")
            deadline = time.monotonic() + 5.0
            while runner.t is None and time.monotonic() < deadline:
                time.sleep(POLL)  # the first clock message
            chaos = Chaos(chosen, rate, sig, seed, start=runner.t or 0.0, duration=duration, count=count)
        except ValueError as exc:
            _say(f"rhino chaos: {exc}")
            return 2
        _say(f"chaos: about {rate:g} kills per sim minute (SIG{sig}) among {', '.join(chaos.modules)}")
        code = runner.run(chaos)
    if as_json:
        print(json.dumps(chaos.summary(), indent=2))
    return code
