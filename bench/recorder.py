"""Recorder benchmark: what recording the whole bus costs, at each sim speed asked for.

For every speed, starts the whole system (`rhino up --record`, the SRC included) on its own
router port and run directory, lets it settle, then samples the recorder process's CPU time
(psutil) over a window while the bus runs at that speed, and prints messages recorded per wall
second, bytes written and the recorder's load as a percentage of one core (target ≤ 5 % at the
sensors' full rate, speed 1), beside the load of a module that only beats its heartbeat (the
speech server: what any process on the bus costs).

Usage: python bench/recorder.py [--speeds 1,10] [--window 20]
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

import psutil

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from bench.navsystem import isolate, rhino  # noqa: E402
from modules.recorder.recording import Recording  # noqa: E402
from rhino_cli import paths  # noqa: E402
from tcx.supervisor import Supervisor  # noqa: E402

BASELINE = "speech_server"  # a module that does nothing but its heartbeat and clock: the floor


def measure(speed: float, window: float, settle: float) -> dict[str, float]:
    isolate(fresh=True)
    os.environ["RHINO_SRC"] = "true"
    path = Path(tempfile.mkdtemp(prefix="rhino-rec-")) / "bench.mcap"
    res = rhino("up", "--speed", str(speed), "--record", str(path), "--timeout", "60")
    if res.returncode != 0:
        raise SystemExit(f"rhino up failed: {res.stderr[-400:]}")
    try:
        time.sleep(settle)
        sup = Supervisor(paths.run_dir())
        procs = [psutil.Process(sup.process(name)["pid"]) for name in ("recorder", BASELINE)]
        c0, s0, t0 = [p.cpu_times() for p in procs], path.stat().st_size, time.monotonic()
        time.sleep(window)
        c1, s1, t1 = [p.cpu_times() for p in procs], path.stat().st_size, time.monotonic()
    finally:
        rhino("down")
    info = Recording(path).info()
    raw = sum(n for topic, n in info.counts.items() if info.encodings[topic] == "msgpack")
    cpu = [100.0 * (b.user + b.system - a.user - a.system) / (t1 - t0) for a, b in zip(c0, c1)]
    return {
        "speed": speed,
        "cpu_percent": cpu[0],
        "baseline_percent": cpu[1],
        "raw_per_s": raw / max(info.duration / speed, 1e-9),
        "kib_per_s": (s1 - s0) / 1024 / (t1 - t0),
        "messages": info.messages,
        "channels": len(info.counts),
        "sim_s": info.duration,
    }


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--speeds", default="1,10", help="comma-separated sim speeds (default 1,10)")
    ap.add_argument("--window", type=float, default=20.0, help="wall s of CPU sampling per speed")
    ap.add_argument("--settle", type=float, default=5.0, help="wall s after start before sampling")
    args = ap.parse_args()
    print(
        f"{'speed':>6} {'recorder CPU':>13} {'idle module':>12} {'raw msg/s':>10} {'KiB/s':>8} "
        f"{'messages':>9} {'channels':>8}"
    )
    for speed in (float(s) for s in args.speeds.split(",")):
        r = measure(speed, args.window, args.settle)
        verdict = "" if speed != 1 else ("  PASS (<= 5 %)" if r["cpu_percent"] <= 5.0 else "  MISS (> 5 %)")
        print(
            f"{r['speed']:>6g} {r['cpu_percent']:>12.1f}% {r['baseline_percent']:>11.1f}% "
            f"{r['raw_per_s']:>10.0f} {r['kib_per_s']:>8.0f} {r['messages']:>9d} {r['channels']:>8d}"
            + verdict,
            flush=True,
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
