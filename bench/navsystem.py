"""Shared machinery of the navigation benchmarks (bench/localization.py, doors.py, nav.py).

`System` starts the whole system with `rhino up --scenario` on its own router port and run
directory (so it never meets another running system), records on a test bus what the benches
compare — ground truth (`rhino/world/truth`, only benches and tests read it), the localization's
estimates, door states, world events, module status — and drives colli's goto. `down()` stops
everything.
"""

from __future__ import annotations

import math
import os
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time
from collections import defaultdict
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from tcx import keys  # noqa: E402
from tcx.actions import ActionClient  # noqa: E402
from tcx.bus import Bus  # noqa: E402
from tcx.loop import EventLoop  # noqa: E402
from tcx.messages import DoorState, PoseEstimate, Reply, Status, Truth, WorldEvent  # noqa: E402

CRITICAL = ("localization", "colli", "door_estimator")


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def isolate(fresh: bool = False) -> None:
    """Own router port and run directory for this benchmark (unless the caller chose them);
    `fresh`: new ones in any case (a system started again after it was killed)."""
    put = os.environ.__setitem__ if fresh else os.environ.setdefault
    put("RHINO_ROUTER", f"tcp/127.0.0.1:{_free_port()}")
    put("RHINO_RUN_DIR", tempfile.mkdtemp(prefix="rhino-bench-"))
    put("RHINO_SMTP_PORT", str(_free_port()))  # the mail stub's port, away from other systems
    os.environ.setdefault("RHINO_LOG_LEVEL", "WARNING")
    os.environ.setdefault("RHINO_SRC", "false")  # the functional layer alone: the SRC would park the robot


def _stop_on_sigterm() -> None:
    """A benchmark stopped by SIGTERM (timeout, CI) still runs its `finally: down()`; it says who sent it."""
    if getattr(_stop_on_sigterm, "done", False):
        return
    _stop_on_sigterm.done = True  # type: ignore[attr-defined]
    signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGTERM})  # threads started from now on inherit the mask

    def wait() -> None:
        info = signal.sigwaitinfo({signal.SIGTERM})
        try:
            sender = (
                Path(f"/proc/{info.si_pid}/cmdline")
                .read_bytes()
                .replace(b"\0", b" ")
                .decode(errors="replace")
            )
        except OSError:
            sender = "?"
        print(
            f"SIGTERM from pid {info.si_pid} ({sender.strip()[:200]}): stopping", file=sys.stderr, flush=True
        )
        import _thread

        _thread.interrupt_main()

    threading.Thread(target=wait, daemon=True, name="sigterm").start()


def rhino(*args: str, timeout: float = 90.0) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "rhino_cli.main", *args],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=timeout,
    )


def deg(a: float) -> float:
    return math.degrees(a)


def angle_diff(a: float, b: float) -> float:
    return abs((a - b + math.pi) % (2 * math.pi) - math.pi)


class System:
    def __init__(self, scenario_yaml: str, speed: float, name: str = "bench", fresh: bool = False) -> None:
        isolate(fresh)
        _stop_on_sigterm()
        self.path = Path(os.environ["RHINO_RUN_DIR"]) / f"{name}.yaml"
        self.path.write_text(scenario_yaml)
        res = rhino("up", "--scenario", str(self.path), "--speed", str(speed), "--timeout", "40")
        if res.returncode != 0:
            rhino("down")
            raise SystemExit(f"rhino up failed:\n{res.stderr}")
        self.loop = EventLoop(name)
        self.bus = Bus(name, self.loop)
        self._thread = threading.Thread(target=self.loop.run, daemon=True)
        self._thread.start()
        self.lock = threading.Lock()
        self.truth: list[dict[str, Any]] = []
        self.poses: list[PoseEstimate] = []
        self.doors: dict[str, list[DoorState]] = defaultdict(list)
        self.events: list[WorldEvent] = []
        self.status: dict[str, Status] = {}
        self.lag_samples: dict[str, list[float]] = defaultdict(list)
        self.pids: dict[str, set[int]] = {}
        self.bus.subscribe(keys.WORLD_TRUTH, Truth, self._on_truth)
        self.bus.subscribe(keys.data("localization", "pose"), PoseEstimate, self._on_pose)
        self.bus.subscribe(keys.data("door_estimator", "door/*"), DoorState, self._on_door)
        self.bus.subscribe(keys.WORLD_EVENTS, WorldEvent, lambda m, _k: self._add(self.events, m))
        self.bus.subscribe(keys.STATUS_ALL, Status, self._on_status)
        self.goto = ActionClient(self.bus, "colli", "goto")
        self.without_src()
        time.sleep(0.5)  # routes of the new session
        self.t_up = self.sim_time()

    @staticmethod
    def without_src() -> None:
        """Stop the SRC (it would park the robot and relocalize on its own) and keep the HLI from
        restarting it: the HLI, restarted after the SRC stopped, does not watch a module it never saw."""
        from rhino_cli import paths
        from tcx.supervisor import Supervisor

        sup = Supervisor(paths.run_dir())
        procs = {p["name"]: p for p in sup.processes()}
        if procs.get("src_agent", {}).get("statename") in (
            "RUNNING",
            "STARTING",
        ):  # RHINO_SRC=false did not take
            sup.stop("hli")
            sup.stop("src_agent")
            sup.start("hli")
            rhino("bus", "call", keys.srv("colli", "stop"), "{}")
            rhino(
                "bus", "call", keys.srv("colli", "set_travel_mode"), '{"mode": "auto"}'
            )  # the SRC may have fixed one

    # ------------------------------------------------------------------ recording
    def _add(self, lst: list, item: Any) -> None:
        with self.lock:
            lst.append(item)

    def _on_truth(self, m: Truth, _k: str) -> None:
        self._add(self.truth, m.data)

    def _on_pose(self, m: PoseEstimate, _k: str) -> None:
        self._add(self.poses, m)

    def _on_door(self, m: DoorState, _k: str) -> None:
        with self.lock:
            self.doors[m.door].append(m)

    def _on_status(self, m: Status, _k: str) -> None:
        with self.lock:
            self.pids.setdefault(m.name, set()).add(m.pid)
            self.status[m.name] = m
            lag = (m.info or {}).get("sim_lag")
            if isinstance(lag, (int, float)):
                self.lag_samples[m.name].append(float(lag))

    # ------------------------------------------------------------------ queries
    def sim_time(self) -> float:
        return float(self.bus.call(keys.srv("world", "info"), {}).data["t"])

    def world_info(self) -> dict[str, Any]:
        return self.bus.call(keys.srv("world", "info"), {}).data

    def last_truth(self) -> dict[str, Any]:
        with self.lock:
            return self.truth[-1] if self.truth else {}

    def last_pose(self) -> PoseEstimate | None:
        with self.lock:
            return self.poses[-1] if self.poses else None

    def wait_sim(self, seconds: float, wall_timeout: float = 300.0) -> None:
        end = self.sim_time() + seconds
        t0 = time.monotonic()
        while self.sim_time() < end and time.monotonic() - t0 < wall_timeout:
            time.sleep(0.05)

    def goto_place(
        self, goal: list[float | None], timeout: float = 300.0, **extra: Any
    ) -> tuple[Any, float, float]:
        """One colli goto; returns (result, sim seconds, wall seconds)."""
        done = threading.Event()
        out: list = []
        t0, w0 = self.sim_time(), time.monotonic()
        self.goto.send_goal({"goal": goal, **extra}, lambda r: (out.append(r), done.set()))
        if not done.wait(timeout):
            return None, self.sim_time() - t0, time.monotonic() - w0
        return out[0], self.sim_time() - t0, time.monotonic() - w0

    def call(self, key: str, args: dict[str, Any], timeout: float = 5.0) -> Reply:
        return self.bus.call(key, args, timeout=timeout)

    def lag_report(self) -> str:
        info = self.world_info()
        parts = []
        with self.lock:
            for name in CRITICAL:
                xs = self.lag_samples.get(name) or []
                if xs:
                    xs = sorted(xs)
                    parts.append(f"{name} sim_lag mean {sum(xs) / len(xs):.3f} s, max {xs[-1]:.3f} s")
        parts.append(
            f"world held {info['held_seconds']:.2f} wall s for lagging modules, "
            f"achieved speed {info['achieved']:.1f}x (ceiling {info['speed']:.0f}x)"
        )
        return "; ".join(parts)

    def foreign(self) -> dict[str, set[int]]:
        """Modules heard on this bus whose pids are not this system's processes (another system
        leaking in)."""
        from rhino_cli import paths
        from tcx.supervisor import Supervisor

        try:
            ours = {p["pid"] for p in Supervisor(paths.run_dir()).processes() if p["pid"]}
        except Exception:
            return {}
        with self.lock:
            return {n: ps - ours for n, ps in self.pids.items() if ps - ours and not n.startswith("recipe_")}

    def down(self) -> None:
        leak = self.foreign()
        if leak:
            print(
                f"  WARNING: heartbeats from processes of another system on this bus: {leak}", file=sys.stderr
            )
        self.loop.stop()
        self._thread.join(1.0)
        self.bus.close()
        rhino("down")


def truth_pose(tr: dict[str, Any]) -> tuple[float, float, float]:
    x, y, h = tr["pose"]
    return float(x), float(y), math.radians(float(h))


def match(
    poses: list[PoseEstimate], truth: list[dict[str, Any]]
) -> list[tuple[dict[str, Any], PoseEstimate]]:
    """Pairs of truth samples and the estimate computed from the scan of the same sim instant."""
    by_t = {round(p.t, 3): p for p in poses}
    out = []
    for tr in truth:
        p = by_t.get(round(float(tr["t"]), 3))
        if p is not None:
            out.append((tr, p))
    return out


def percentile(xs: list[float], q: float) -> float:
    if not xs:
        return math.nan
    s = sorted(xs)
    return s[min(len(s) - 1, int(math.ceil(q / 100.0 * len(s))) - 1)]
