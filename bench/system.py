"""Where the whole system's CPU goes: per module, idle and busy.

Busy: runs a courier scenario (`rhino run SCENARIO --speed S --json`, default fig-1-3-b at
×40) and samples every supervised process (supervisord's pids, psutil) twice a second. Idle:
`rhino up --speed S` with the robot parked and no request, measured over a wall window. For
each module it prints CPU seconds per sim second, % of one core, wake-ups per sim second (the
voluntary context switches of all its threads: each is one block-and-wake) and RSS; then the
whole system's achieved speed and CPU seconds per sim second, the machine-independent figure
(issue 14 targets: ×20 achieved on fig-1-3-b, idle ≤ 40 % of a core at ×10 and ≤ 10 % at ×1,
whole system ≤ 0.1 CPU s per sim s).

Every run is isolated (its own router port, SMTP port and run directory), so the bench can run
beside a system that is up.

    .venv/bin/python bench/system.py [--scenario scenarios/fig-1-3-b.yaml] [--speed 40]
                                     [--idle-speeds 10,1] [--idle-seconds 20] [--skip-busy]
"""

from __future__ import annotations

import argparse
import json
import os
import socket
import sys
import tempfile
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path

import psutil

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from navsystem import rhino  # noqa: E402  (after the path insert)

from tcx.supervisor import Supervisor, SupervisorDown  # noqa: E402


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def isolate() -> Path:
    """Point this process (and the commands it starts) at a router, SMTP port and run dir of its own."""
    run_dir = Path(tempfile.mkdtemp(prefix="rhino-bench-system-"))
    os.environ.update(
        {
            "RHINO_ROUTER": f"tcp/127.0.0.1:{free_port()}",
            "RHINO_SMTP_PORT": str(free_port()),
            "RHINO_RUN_DIR": str(run_dir),
            "RHINO_LOG_LEVEL": "WARNING",
        }
    )
    return run_dir


def wakeups(pid: int) -> int:
    """Voluntary context switches summed over the threads of `pid` (Linux /proc)."""
    total = 0
    try:
        tasks = os.listdir(f"/proc/{pid}/task")
    except OSError:
        return 0
    for tid in tasks:
        try:
            with open(f"/proc/{pid}/task/{tid}/status") as fh:
                for line in fh:
                    if line.startswith("voluntary_ctxt_switches"):
                        total += int(line.split()[1])
                        break
        except OSError:
            continue
    return total


@dataclass
class Usage:
    """What one program used, summed over the processes it had (a restart gets a new pid)."""

    cpu: dict[int, float] = field(default_factory=dict)  # pid → CPU s (latest reading)
    wake: dict[int, int] = field(default_factory=dict)
    rss: int = 0
    rss_series: dict[int, list[tuple[float, int]]] = field(default_factory=dict)  # pid → (monotonic, RSS)

    def total_cpu(self) -> float:
        return sum(self.cpu.values())

    def total_wake(self) -> int:
        return sum(self.wake.values())


class Sampler:
    """Reads the CPU, wake-ups and RSS of supervisord's programs every `period` wall s."""

    def __init__(self, run_dir: Path, period: float = 0.5) -> None:
        self.run_dir, self.period = run_dir, period
        self.usage: dict[str, Usage] = {}
        self._base: dict[int, tuple[float, int]] = {}  # readings at `mark()`, subtracted
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)

    def start(self) -> None:
        self._thread.start()

    def stop(self) -> None:
        self._stop.set()
        self._thread.join()

    def mark(self) -> None:
        """Start the window now: what was used before does not count."""
        self.sample()
        self._base = {
            pid: (u.cpu[pid], u.wake[pid]) for u in self.usage.values() for pid in u.cpu if pid in u.wake
        }
        for u in self.usage.values():
            u.cpu = {pid: 0.0 for pid in u.cpu}
            u.wake = {pid: 0 for pid in u.wake}

    def _run(self) -> None:
        while not self._stop.wait(self.period):
            self.sample()

    def sample(self) -> None:
        try:
            procs = Supervisor(self.run_dir).processes()
        except (SupervisorDown, OSError):
            return
        for info in procs:
            pid = int(info.get("pid") or 0)
            if not pid:
                continue
            try:
                proc = psutil.Process(pid)
                times = proc.cpu_times()
                cpu = times.user + times.system
                rss = proc.memory_info().rss
            except psutil.Error:
                continue
            base_cpu, base_wake = self._base.get(pid, (0.0, 0))
            u = self.usage.setdefault(info["name"], Usage())
            u.cpu[pid] = cpu - base_cpu
            u.wake[pid] = wakeups(pid) - base_wake
            u.rss = max(u.rss, rss)
            u.rss_series.setdefault(pid, []).append((time.monotonic(), rss))


def sim_time() -> float:
    from rhino_cli.client import BusClient
    from tcx import keys

    with BusClient("bench-system") as client:
        return float(client.bus.call(keys.srv("world", "info"), {}).data["t"])


def table(title: str, usage: dict[str, Usage], sim_s: float, wall_s: float) -> float:
    """Print one table; returns the whole system's CPU s."""
    print(f"\n{title}: {sim_s:.1f} sim s in {wall_s:.1f} wall s (x{sim_s / max(wall_s, 1e-9):.1f})")
    print(f"  {'module':<22} {'CPU s/sim s':>11} {'% core':>7} {'wake/sim s':>10} {'RSS MB':>7}")
    rows = sorted(usage.items(), key=lambda kv: -kv[1].total_cpu())
    total = 0.0
    for name, u in rows:
        cpu = u.total_cpu()
        total += cpu
        print(
            f"  {name:<22} {cpu / max(sim_s, 1e-9):11.4f} {100 * cpu / max(wall_s, 1e-9):7.1f} "
            f"{u.total_wake() / max(sim_s, 1e-9):10.1f} {u.rss / 2**20:7.1f}"
        )
    print(
        f"  {'whole system':<22} {total / max(sim_s, 1e-9):11.4f} {100 * total / max(wall_s, 1e-9):7.1f} "
        f"{sum(u.total_wake() for u in usage.values()) / max(sim_s, 1e-9):10.1f} "
        f"{sum(u.rss for u in usage.values()) / 2**20:7.1f}"
    )
    return total


def busy(scenario: str, speed: float, run_dir: Path) -> None:
    sampler = Sampler(run_dir)
    sampler.start()
    t0 = time.monotonic()
    proc = rhino("run", scenario, "--speed", str(speed), "--json", timeout=3600)
    sampler.stop()
    try:
        result = json.loads(proc.stdout)
    except json.JSONDecodeError:
        raise SystemExit(f"rhino run failed ({proc.returncode}):\n{proc.stderr[-2000:]}") from None
    wall = float(result.get("wall_time") or time.monotonic() - t0)
    sim_s = float(result.get("sim_time") or 0.0)
    delivered = sum(1 for r in result.get("requests") or [] if r["status"] == "delivered")
    print(
        f"\nbusy: {result['scenario']} at --speed {speed}: end {result.get('end')}, {delivered} delivered, "
        f"achieved x{result.get('achieved_speed')} (target ≥ 20) "
        f"{'PASS' if (result.get('achieved_speed') or 0) >= 20 else 'MISS'}"
    )
    print("  (wall time includes start-up and shutdown; CPU is counted from the first sample on)")
    total = table(f"busy, {Path(scenario).stem} --speed {speed}", sampler.usage, sim_s, wall)
    print(f"  whole system: {total / max(sim_s, 1e-9):.3f} CPU s per sim s (target ≤ 0.1)")


def idle(speed: float, seconds: float, run_dir: Path) -> None:
    up = rhino("up", "--speed", str(speed))
    if up.returncode != 0:
        raise SystemExit(f"rhino up failed:\n{up.stderr[-2000:]}")
    try:
        sampler = Sampler(run_dir)
        time.sleep(3.0)  # start-up transients (map loading, first localization) settle
        sampler.mark()
        s0, w0 = sim_time(), time.monotonic()
        sampler.start()
        time.sleep(seconds)
        sampler.stop()
        sampler.sample()
        s1, w1 = sim_time(), time.monotonic()
    finally:
        rhino("down")
    total = table(f"idle, robot parked, --speed {speed}", sampler.usage, s1 - s0, w1 - w0)
    target = 40.0 if speed >= 10 else 10.0
    pct = 100 * total / (w1 - w0)
    print(
        f"  whole system idle at x{speed}: {pct:.1f} % of one core (target ≤ {target:.0f} %) "
        f"{'PASS' if pct <= target else 'MISS'}"
    )


def main() -> None:
    parser = argparse.ArgumentParser(description="per-module CPU of the whole system, idle and busy")
    parser.add_argument("--scenario", default="scenarios/fig-1-3-b.yaml")
    parser.add_argument("--speed", type=float, default=40.0, help="sim speed of the busy run")
    parser.add_argument("--idle-speeds", default="10,1", help="comma-separated speeds of the idle runs")
    parser.add_argument("--idle-seconds", type=float, default=20.0, help="wall seconds of each idle window")
    parser.add_argument("--skip-busy", action="store_true")
    parser.add_argument("--skip-idle", action="store_true")
    args = parser.parse_args()
    run_dir = isolate()
    print(f"isolated run: router {os.environ['RHINO_ROUTER']}, cores {psutil.cpu_count()}")
    if not args.skip_busy:
        busy(
            str((ROOT / args.scenario) if not Path(args.scenario).is_absolute() else args.scenario),
            args.speed,
            run_dir,
        )
    if not args.skip_idle:
        for speed in (float(s) for s in args.idle_speeds.split(",") if s.strip()):
            idle(speed, args.idle_seconds, run_dir)


if __name__ == "__main__":
    main()
