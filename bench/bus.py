"""Bus benchmark: two processes on loopback, through the tcx layer (zenoh + msgpack).

Prints publish→callback latency p50/p99 of a 3 KB scan at 100 Hz, request/reply round trip
p50/p99, and the sustained rate of 230 KB images (no backlog = latency stays flat).
Targets (issue 2): p50 ≤ 0.3 ms, p99 ≤ 2 ms, round trip p50 ≤ 1 ms, images ≥ 30/s.

For scale it first measures bare zenoh between the same two sessions — raw bytes, the callback
on zenoh's own thread, no msgpack, no hand-off to the module's loop — and prints what the tcx
layer adds on top. On a machine where bare zenoh already misses a target, tcx cannot meet it.

    .venv/bin/python bench/bus.py
"""

from __future__ import annotations

import os
import socket
import struct
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from tcx.bus import Bus
from tcx.loop import EventLoop
from tcx.messages import Image, LaserScan, pack_floats

SCAN_KEY, IMAGE_KEY, ECHO_SRV = "rhino/bench/scan", "rhino/bench/image", "rhino/bench/srv/echo"
RAW_KEY = "rhino/bench/raw"
SCAN_BYTES = 2900


def peer() -> None:
    """The other process: publishes scans and images on command, serves an echo."""
    loop = EventLoop("bench-peer")
    bus = Bus("bench-peer", loop)
    bus.serve(ECHO_SRV, lambda args: args)
    bus.declare_alive("bench-peer")
    scan_ranges = pack_floats(np.random.default_rng(0).uniform(0, 8, 720))  # 2.9 KB
    image_data = bytes(240 * 320 * 3)

    def run(args: dict) -> bool:
        kind, rate, n = args["kind"], float(args["rate"]), int(args["n"])

        raw = bus.session.declare_publisher(RAW_KEY) if kind == "raw" else None

        def go() -> None:
            period = 1.0 / rate
            start = time.monotonic()
            for i in range(n):
                target = start + i * period
                delay = target - time.monotonic()
                if delay > 0:
                    time.sleep(delay)  # pacing the benchmark's sender, not plan semantics
                if raw is not None:
                    raw.put(struct.pack("<d", time.monotonic()) + bytes(SCAN_BYTES))
                elif kind == "scan":
                    bus.publish(
                        SCAN_KEY, LaserScan(time.monotonic(), 0.0, 0.0, 8.19, scan_ranges, [0.0, 0.0, 0.0])
                    )
                else:
                    bus.publish(IMAGE_KEY, Image(i, time.monotonic(), 320, 240, 3, image_data, 0.0, 0.0))

        threading.Thread(target=go, daemon=True).start()
        return True

    bus.serve("rhino/bench/srv/run", run)
    loop.run()


def pct(values: list[float], q: float) -> float:
    return float(np.percentile(np.array(values) * 1000.0, q))


def main() -> None:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        os.environ["RHINO_ROUTER"] = f"tcp/127.0.0.1:{s.getsockname()[1]}"
    router = subprocess.Popen([sys.executable, "-m", "tcx.router"], stderr=subprocess.DEVNULL)
    other = subprocess.Popen([sys.executable, __file__, "--peer"], stderr=subprocess.DEVNULL)
    loop = EventLoop("bench")
    bus = Bus("bench", loop)
    threading.Thread(target=loop.run, daemon=True).start()
    try:
        while "bench-peer" not in bus.alive_modules(0.3):
            time.sleep(0.1)
        time.sleep(0.5)
        lat: list[float] = []
        bus.subscribe(SCAN_KEY, LaserScan, lambda m, _k: lat.append(time.monotonic() - m.t))
        img_lat: list[float] = []
        bus.subscribe(IMAGE_KEY, Image, lambda m, _k: img_lat.append(time.monotonic() - m.t))
        time.sleep(0.3)

        raw_lat: list[float] = []
        raw_sub = bus.session.declare_subscriber(
            RAW_KEY,
            lambda s: raw_lat.append(time.monotonic() - struct.unpack_from("<d", s.payload.to_bytes())[0]),
        )
        time.sleep(0.3)
        bus.call("rhino/bench/srv/run", {"kind": "raw", "rate": 100, "n": 1000})
        time.sleep(10.5)
        raw_sub.undeclare()
        q50, q99 = pct(raw_lat[50:], 50), pct(raw_lat[50:], 99)
        print(
            f"bare zenoh, 2.9 KB @100 Hz, callback on zenoh's thread: received {len(raw_lat)}/1000, "
            f"latency p50 {q50:.3f} ms, p99 {q99:.3f} ms (this machine's floor)"
        )

        bus.call("rhino/bench/srv/run", {"kind": "scan", "rate": 100, "n": 1000})
        time.sleep(10.5)
        p50, p99 = pct(lat[50:], 50), pct(lat[50:], 99)
        print(
            f"scan 2.9 KB @100 Hz through tcx: received {len(lat)}/1000, "
            f"latency p50 {p50:.3f} ms (target ≤ 0.3) {'PASS' if p50 <= 0.3 else 'MISS'}, "
            f"p99 {p99:.3f} ms (target ≤ 2) {'PASS' if p99 <= 2 else 'MISS'}; "
            f"tcx adds {p50 - q50:+.3f} ms at p50 ({p50 / max(q50, 1e-9):.2f}x bare zenoh)"
        )

        rtt: list[float] = []
        for i in range(1000):
            t0 = time.perf_counter()
            bus.call(ECHO_SRV, {"i": i})
            rtt.append(time.perf_counter() - t0)
        r50, r99 = pct(rtt[50:], 50), pct(rtt[50:], 99)
        print(
            f"request/reply round trip: p50 {r50:.3f} ms (target ≤ 1) "
            f"{'PASS' if r50 <= 1 else 'MISS'}, p99 {r99:.3f} ms"
        )

        for rate in (30, 60, 120):
            img_lat.clear()
            n = rate * 3
            t0 = time.monotonic()
            bus.call("rhino/bench/srv/run", {"kind": "image", "rate": rate, "n": n})
            while len(img_lat) < n and time.monotonic() - t0 < 6:
                time.sleep(0.05)
            span = time.monotonic() - t0
            got = len(img_lat)
            tail = pct(img_lat[-max(1, got // 10) :], 99) if got else float("nan")
            head = pct(img_lat[: max(1, got // 10)], 99) if got else float("nan")
            backlog = got < n or tail > head + 20
            print(
                f"images 230 KB @{rate}/s: received {got}/{n} in {span:.1f} s "
                f"({got / max(span, 1e-9):.1f}/s), latency p99 first 10% "
                f"{head:.2f} ms, last 10% {tail:.2f} ms -> {'backlog' if backlog else 'no backlog'}"
                + (
                    ""
                    if rate != 30
                    else f" (target ≥ 30/s without backlog: {'PASS' if not backlog else 'MISS'})"
                )
            )
    finally:
        other.terminate()
        router.terminate()
        loop.stop()
        bus.close()


if __name__ == "__main__":
    if "--peer" in sys.argv:
        peer()
    else:
        main()
