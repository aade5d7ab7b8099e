"""HLI benchmark: how fast the watchdog notices a crash and a hang, and how fast a module is back.

Starts the functional layer (`rhino up`, no SRC) on its own router port and run directory,
then, rotating over the hardware servers and skills (so no module runs into the HLI's restart
budget), SIGKILLs a module N times and SIGSTOPs one N times. A listener on the bus timestamps
what the HLI publishes on `rhino/hli/modules` and the liveliness tokens. Per fault:

- detection: the fault -> the HLI publishing the module not up (crash: liveliness lost; hang:
  3 s after the last heartbeat, so 2-3 s after the stop by design);
- restart-to-alive: the HLI publishing `restarting` -> the new process's liveliness token;
- fault-to-back: the fault -> the HLI publishing the module up again (a new pid).

Usage: python bench/hli.py [--kills N] [--hangs N] [--speed K]
"""

from __future__ import annotations

import argparse
import os
import signal
import statistics
import sys
import threading
import time
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from bench.navsystem import isolate, rhino  # noqa: E402
from rhino_cli import paths  # noqa: E402
from tcx import topics  # noqa: E402
from tcx.bus import Bus  # noqa: E402
from tcx.loop import EventLoop  # noqa: E402
from tcx.messages import ModuleStates  # noqa: E402
from tcx.supervisor import Supervisor  # noqa: E402

VICTIMS = (
    "map_server",
    "base_server",
    "laser_server",
    "sonar_server",
    "camera_server",
    "pantilt_server",
    "buttons_server",
    "speech_server",
    "planner",
    "door_estimator",
    "colli",
    "localization",
)


class Listener:
    """Timestamps (wall, monotonic) of the HLI's module states and of liveliness tokens."""

    def __init__(self, bus: Bus) -> None:
        self.lock = threading.Lock()
        self.states: list[tuple[float, str, str]] = []  # (t, module, state) on every change
        self.tokens: list[tuple[float, str, bool]] = []
        self._last: dict[str, str] = {}
        bus.on(topics.MODULES, self._on_modules)
        bus.watch_alive(self._on_alive)

    def _on_modules(self, msg: ModuleStates, _key: str) -> None:
        now = time.monotonic()
        with self.lock:
            for name, info in msg.modules.items():
                if self._last.get(name) != info.state:
                    self._last[name] = info.state
                    self.states.append((now, name, info.state))

    def _on_alive(self, name: str, up: bool) -> None:
        with self.lock:
            self.tokens.append((time.monotonic(), name, up))

    def state(self, name: str) -> str | None:
        with self.lock:
            return self._last.get(name)

    def first_state(self, name: str, since: float, pred: Any) -> float | None:
        with self.lock:
            return next((t for t, n, s in self.states if n == name and t >= since and pred(s)), None)

    def first_token(self, name: str, since: float, up: bool) -> float | None:
        with self.lock:
            return next((t for t, n, u in self.tokens if n == name and t >= since and u == up), None)


def wait(pred: Any, timeout: float, what: str) -> Any:
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout:
        value = pred()
        if value:
            return value
        time.sleep(0.01)
    raise SystemExit(f"timed out after {timeout} s waiting for {what}")


def fault(sup: Supervisor, ls: Listener, name: str, sig: int) -> dict[str, float]:
    wait(lambda: ls.state(name) == "up", 30, f"{name} up")
    pid = sup.process(name)["pid"]
    t0 = time.monotonic()
    os.kill(pid, sig)
    detected = wait(lambda: ls.first_state(name, t0, lambda s: s != "up"), 30, f"the HLI to notice {name}")
    restarting = wait(
        lambda: ls.first_state(name, t0, lambda s: s == "restarting"), 30, f"the HLI to restart {name}"
    )
    back = wait(lambda: ls.first_state(name, restarting, lambda s: s == "up"), 30, f"{name} back")
    alive = ls.first_token(name, restarting, True) or back
    assert sup.process(name)["pid"] != pid
    return {"detection": detected - t0, "restart_to_alive": alive - restarting, "fault_to_back": back - t0}


def stats(rows: list[dict[str, float]], key: str) -> str:
    xs = [r[key] for r in rows]
    return f"median {statistics.median(xs) * 1000:7.0f} ms   max {max(xs) * 1000:7.0f} ms"


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--kills", type=int, default=12)
    ap.add_argument("--hangs", type=int, default=10)
    ap.add_argument("--speed", type=float, default=10.0)
    args = ap.parse_args()
    isolate()
    res = rhino("up", "--speed", str(args.speed), "--timeout", "60", timeout=120)
    if res.returncode != 0:
        rhino("down")
        raise SystemExit(f"rhino up failed:\n{res.stderr}")
    loop = EventLoop("bench-hli")
    bus = Bus("bench-hli", loop)
    threading.Thread(target=loop.run, daemon=True).start()
    try:
        ls = Listener(bus)
        sup = Supervisor(paths.run_dir())
        wait(lambda: all(ls.state(n) == "up" for n in VICTIMS), 60, "the HLI to see every module up")
        crashes = [fault(sup, ls, VICTIMS[i % len(VICTIMS)], signal.SIGKILL) for i in range(args.kills)]
        hangs = [fault(sup, ls, VICTIMS[(i + 5) % len(VICTIMS)], signal.SIGSTOP) for i in range(args.hangs)]
    finally:
        loop.stop()
        bus.close()
        rhino("down")
    print(
        f"HLI over {len(VICTIMS)} modules (rotating), "
        f"system at speed {args.speed:g}, load {os.getloadavg()[0]:.1f}"
    )
    print(f"  crash (SIGKILL, n={len(crashes)}): detection        {stats(crashes, 'detection')}")
    print(f"                             restart-to-alive {stats(crashes, 'restart_to_alive')}")
    print(f"                             fault-to-back    {stats(crashes, 'fault_to_back')}")
    print(
        f"  hang  (SIGSTOP, n={len(hangs)}): detection"
        f"        {stats(hangs, 'detection')}   (3 s after the last heartbeat)"
    )
    print(f"                             restart-to-alive {stats(hangs, 'restart_to_alive')}")
    print(f"                             fault-to-back    {stats(hangs, 'fault_to_back')}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
