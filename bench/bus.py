"""Bus benchmark: two processes on loopback, through the tcx layer (zenoh + msgpack).

Prints publish→callback latency p50/p99 of a 3 KB scan at 100 Hz, request/reply round trip
p50/p99, and the sustained rate of 230 KB images (no backlog = latency stays flat).
Targets (issue 2): p50 ≤ 0.3 ms, p99 ≤ 2 ms, round trip p50 ≤ 1 ms, images ≥ 30/s.

For scale it measures bare zenoh side by side with tcx, in the same run: the other process
publishes a raw 2.9 KB payload (the callback on zenoh's own thread, no msgpack, no hand-off to
the module's loop) and, 5 ms later, a tcx scan of the same size, each at 100 Hz, so both see
the same machine. It prints both distributions, their ratios (targets: tcx p50 ≤ 1.15×, p99 ≤
1.5× bare zenoh) and where tcx's time goes (`Bus.trace`): send → zenoh callback (msgpack
encoding on the sender, and zenoh), callback → loop (the hand-off: the loop thread waking),
decode (msgpack and schema validation) and the handler. On a machine where bare zenoh already
misses a target, tcx cannot meet it. `--runs N` repeats the side-by-side measurement and adds
the medians over the runs (this 2-core machine is noisy).

    .venv/bin/python bench/bus.py [--runs N]
"""

from __future__ import annotations

import argparse
import os
import socket
import struct
import subprocess
import sys
import threading
import time
import timeit
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from tcx.bus import Bus
from tcx.codec import decode, encode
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

        raw = bus.session.declare_publisher(RAW_KEY) if kind == "side-by-side" else None
        filler = bytes(SCAN_BYTES)

        def pace(target: float) -> None:
            delay = target - time.monotonic()
            if delay > 0:
                time.sleep(delay)  # pacing the benchmark's sender, not plan semantics

        def go() -> None:
            period = 1.0 / rate
            start = time.monotonic()
            for i in range(n):
                pace(start + i * period)
                if raw is not None:  # bare zenoh, then half a period later the same through tcx
                    raw.put(struct.pack("<d", time.monotonic()) + filler)
                    pace(start + (i + 0.5) * period)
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
    return float(np.percentile(np.array(values) * 1000.0, q)) if values else float("nan")


def verdict(ok: bool) -> str:
    return "PASS" if ok else "MISS"


class SideBySide:
    """One side-by-side run: bare zenoh and tcx latencies, and tcx's breakdown per stage."""

    STAGES = ("send → zenoh callback", "callback → loop (hand-off)", "decode + validate", "handler")

    def __init__(self) -> None:
        self.raw: list[float] = []
        self.tcx: list[float] = []
        self.stages: list[tuple[float, float, float, float]] = []
        self._sent = 0.0

    def on_raw(self, sample) -> None:  # on zenoh's thread
        self.raw.append(time.monotonic() - struct.unpack_from("<d", sample.payload.to_bytes())[0])

    def on_scan(self, msg: LaserScan, _key: str) -> None:  # on the loop
        self.tcx.append(time.monotonic() - msg.t)
        self._sent = msg.t

    def on_trace(self, _key: str, arrived: float, dequeued: float, decoded: float, handled: float) -> None:
        self.stages.append((arrived - self._sent, dequeued - arrived, decoded - dequeued, handled - decoded))

    def report(self, n: int) -> dict[str, float]:
        raw, tcx, stages = self.raw[50:], self.tcx[50:], self.stages[50:]
        q50, q99, p50, p99 = pct(raw, 50), pct(raw, 99), pct(tcx, 50), pct(tcx, 99)
        print(
            f"bare zenoh, 2.9 KB @100 Hz, callback on zenoh's thread: received {len(self.raw)}/{n}, "
            f"latency p50 {q50:.3f} ms, p99 {q99:.3f} ms (this machine's floor)"
        )
        print(
            f"scan 2.9 KB @100 Hz through tcx: received {len(self.tcx)}/{n}, "
            f"latency p50 {p50:.3f} ms (target ≤ 0.3) {verdict(p50 <= 0.3)}, "
            f"p99 {p99:.3f} ms (target ≤ 2) {verdict(p99 <= 2)}; tcx adds {p50 - q50:+.3f} ms at p50"
        )
        r50, r99 = p50 / max(q50, 1e-9), p99 / max(q99, 1e-9)
        print(
            f"  tcx / bare zenoh, side by side: p50 {r50:.2f}x (target ≤ 1.15) {verdict(r50 <= 1.15)}, "
            f"p99 {r99:.2f}x (target ≤ 1.5) {verdict(r99 <= 1.5)}"
        )
        print("  where tcx's time goes, p50 / p99 ms:")
        for i, stage in enumerate(self.STAGES):
            column = [s[i] for s in stages]
            print(f"    {stage:<28} {pct(column, 50):7.3f} / {pct(column, 99):7.3f}")
        return {"bare p50": q50, "bare p99": q99, "tcx p50": p50, "tcx p99": p99, "p50 x": r50, "p99 x": r99}


def codec_costs() -> None:
    """What msgpack and the schema cost per scan, on this thread (µs, best of 5)."""
    scan = LaserScan(time.monotonic(), 0.0, 0.0, 8.19, pack_floats(np.zeros(720)), [0.0, 0.0, 0.0])
    data = encode(scan)
    n = 2000
    enc = min(timeit.repeat(lambda: encode(scan), number=n, repeat=5)) / n * 1e6
    dec = min(timeit.repeat(lambda: decode(data, LaserScan), number=n, repeat=5)) / n * 1e6
    print(f"  codec alone (best of 5): encode {enc:.1f} µs, decode + validate {dec:.1f} µs per scan")


def main() -> None:
    parser = argparse.ArgumentParser(description="tcx bus benchmark")
    parser.add_argument("--runs", type=int, default=1, help="side-by-side latency runs (medians over them)")
    parser.add_argument("--n", type=int, default=1000, help="samples of each kind per run")
    args = parser.parse_args()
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
        run_srv = "rhino/bench/srv/run"
        if not bus.wait_routable(run_srv, 10.0):
            raise SystemExit("the benchmark's peer does not serve")
        img_lat: list[float] = []
        bus.subscribe(IMAGE_KEY, Image, lambda m, _k: img_lat.append(time.monotonic() - m.t))
        current = [SideBySide()]  # the run being measured
        bus.trace = lambda *stamps: current[0].on_trace(*stamps)  # subscriptions made now are timed
        bus.subscribe(SCAN_KEY, LaserScan, lambda m, k: current[0].on_scan(m, k))
        bus.trace = None

        runs: list[dict[str, float]] = []
        for run in range(args.runs):
            side = current[0] = SideBySide()
            raw_sub = bus.session.declare_subscriber(RAW_KEY, side.on_raw)
            # the subscriptions reach the peer before the call that starts its publishing
            bus.call(run_srv, {"kind": "side-by-side", "rate": 100, "n": args.n})
            deadline = time.monotonic() + args.n / 100 + 3.0
            while len(side.tcx) < args.n and time.monotonic() < deadline:
                time.sleep(0.1)
            time.sleep(0.1)
            raw_sub.undeclare()
            if args.runs > 1:
                print(f"-- run {run + 1}/{args.runs}")
            runs.append(side.report(args.n))
        codec_costs()
        if args.runs > 1:
            med = {k: float(np.median([r[k] for r in runs])) for k in runs[0]}
            print(
                f"medians over {args.runs} runs: bare zenoh p50 {med['bare p50']:.3f} ms, p99 "
                f"{med['bare p99']:.3f} ms; tcx p50 {med['tcx p50']:.3f} ms, p99 {med['tcx p99']:.3f} ms; "
                f"ratio p50 {med['p50 x']:.2f}x {verdict(med['p50 x'] <= 1.15)}, "
                f"p99 {med['p99 x']:.2f}x {verdict(med['p99 x'] <= 1.5)}"
            )

        rtt: list[float] = []
        for i in range(1000):
            t0 = time.perf_counter()
            bus.call(ECHO_SRV, {"i": i})
            rtt.append(time.perf_counter() - t0)
        r50, r99 = pct(rtt[50:], 50), pct(rtt[50:], 99)
        print(
            f"request/reply round trip: p50 {r50:.3f} ms (target ≤ 1) {verdict(r50 <= 1)}, p99 {r99:.3f} ms"
        )

        for rate in (30, 60, 120):
            img_lat.clear()
            n = rate * 3
            t0 = time.monotonic()
            bus.call(run_srv, {"kind": "image", "rate": rate, "n": n})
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
                + ("" if rate != 30 else f" (target ≥ 30/s without backlog: {verdict(not backlog)})")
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
