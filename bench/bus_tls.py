"""What the secure bus costs: scan latency through a TLS router against a plain TCP one.

The secure bus (docs/security.md) puts a router with TLS, mutual TLS and access control
between every two modules, and makes every module a client of it. This bench measures that
path against the same path without security, side by side in one run so both see the same
machine: one process hosts two routers (plain TCP; TLS + mTLS + default-deny ACL, certificates
made for the run in a temporary directory); another process publishes a 2.9 KB tcx scan at
100 Hz through each, half a period apart, from a robot-role client; this process receives both
through the tcx layer (decode and handler on the module's loop) as a station-role client. It
prints p50/p99 of each and the ratio TLS / TCP (target ≤ 1.3×). `--runs N` repeats and adds
the medians (this 2-core machine is noisy).

    .venv/bin/python bench/bus_tls.py [--runs N] [--n N]
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from tcx import certs
from tcx.bus import Bus
from tcx.loop import EventLoop
from tcx.messages import LaserScan, pack_floats
from tcx.security import client_json5, router_config

SCAN_KEY = "rhino/laser_server/scan"  # a key every role may publish and subscribe to
RATE = 100.0
TARGET = 1.3


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def plain_json5(mode: str, endpoint: str) -> str:
    """The unsecured twin of the secure configurations: the same topology over plain TCP."""
    cfg = {"mode": mode, "scouting": {"multicast": {"enabled": False}}}
    if mode == "router":
        cfg["listen"] = {"endpoints": [endpoint]}
    else:
        cfg |= {"connect": {"endpoints": [endpoint]}, "listen": {"endpoints": []}}
    return json.dumps(cfg)


def bus(name: str, config_file: Path) -> Bus:
    """A tcx Bus on a configuration file (RHINO_ZENOH_CONFIG, as a deployment would set it)."""
    os.environ["RHINO_ZENOH_CONFIG"] = str(config_file)
    loop = EventLoop(name)
    b = Bus(name, loop)
    threading.Thread(target=loop.run, daemon=True).start()
    return b


def routers(tcp: str, tls: str, pki: str) -> None:
    """The routers' process: both routers until SIGTERM."""
    import zenoh

    stop = threading.Event()
    signal.signal(signal.SIGTERM, lambda *_: stop.set())
    sessions = [
        zenoh.open(zenoh.Config.from_json5(plain_json5("router", tcp))),
        zenoh.open(router_config(tls, pki, "station")),
    ]
    print("ready", flush=True)
    stop.wait()
    for s in sessions:
        s.close()


def publisher(tmp: str, n: int) -> None:
    """The publishing process: a scan through each router, half a period apart."""
    buses = [bus(f"pub-{kind}", Path(tmp) / f"{kind}-robot.json5") for kind in ("tcp", "tls")]
    for b in buses:
        if not b.wait_routable(SCAN_KEY, 10.0):
            raise SystemExit(f"{b.name}: nobody subscribes to {SCAN_KEY}")
    ranges = pack_floats(np.random.default_rng(0).uniform(0, 8, 720))  # 2.9 KB
    period = 1.0 / RATE
    start = time.monotonic()
    for i in range(n):
        for j, b in enumerate(buses):
            delay = start + (i + j / 2) * period - time.monotonic()
            if delay > 0:
                time.sleep(delay)  # pacing the benchmark's sender
            b.publish(SCAN_KEY, LaserScan(time.monotonic(), 0.0, 0.0, 8.19, ranges, [0.0, 0.0, 0.0]))
    time.sleep(0.5)
    for b in buses:
        b.loop.stop()
        b.close()


def pct(values: list[float], q: float) -> float:
    return float(np.percentile(np.array(values) * 1000.0, q)) if values else float("nan")


def run_once(tmp: Path, n: int) -> dict[str, float]:
    lat: dict[str, list[float]] = {"tcp": [], "tls": []}
    subs = []
    for kind in lat:
        b = bus(f"sub-{kind}", tmp / f"{kind}-station.json5")
        b.subscribe(SCAN_KEY, LaserScan, lambda m, _k, got=lat[kind]: got.append(time.monotonic() - m.t))
        subs.append(b)
    pub = subprocess.Popen([sys.executable, __file__, "--publisher", str(tmp), str(n)])
    try:
        pub.wait(timeout=n / RATE + 30)
    finally:
        if pub.poll() is None:
            pub.kill()
            pub.wait()
        for b in subs:
            b.loop.stop()
            b.close()
    out: dict[str, float] = {}
    for kind, values in lat.items():
        tail = values[50:]  # the first half second warms up
        out[f"{kind} p50"], out[f"{kind} p99"] = pct(tail, 50), pct(tail, 99)
        out[f"{kind} n"] = len(values)
    out["p50 x"] = out["tls p50"] / max(out["tcp p50"], 1e-9)
    out["p99 x"] = out["tls p99"] / max(out["tcp p99"], 1e-9)
    return out


def verdict(ok: bool) -> str:
    return "PASS" if ok else "MISS"


def report(r: dict[str, float], n: int, label: str = "") -> None:
    print(
        f"{label}scan 2.9 KB @100 Hz through a router, client to client, tcx on both ends:\n"
        f"  plain TCP:            received {r['tcp n']:.0f}/{n}, p50 {r['tcp p50']:.3f} ms, "
        f"p99 {r['tcp p99']:.3f} ms\n"
        f"  TLS + mTLS + ACL:     received {r['tls n']:.0f}/{n}, p50 {r['tls p50']:.3f} ms, "
        f"p99 {r['tls p99']:.3f} ms\n"
        f"  TLS / TCP: p50 {r['p50 x']:.2f}x (target ≤ {TARGET}) {verdict(r['p50 x'] <= TARGET)}, "
        f"p99 {r['p99 x']:.2f}x (target ≤ {TARGET}) {verdict(r['p99 x'] <= TARGET)}"
    )


def main() -> None:
    parser = argparse.ArgumentParser(description="the secure bus's latency against the plain one")
    parser.add_argument("--runs", type=int, default=1, help="side-by-side runs (medians over them)")
    parser.add_argument("--n", type=int, default=1000, help="scans through each router per run")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory(prefix="rhino-bus-tls-") as name:
        tmp = Path(name)
        pki = tmp / "certs"
        certs.init_certs(pki, roles=("robot", "station"))
        tcp, tls = f"tcp/127.0.0.1:{free_port()}", f"tls/127.0.0.1:{free_port()}"
        for role in ("robot", "station"):
            (tmp / f"tcp-{role}.json5").write_text(plain_json5("client", tcp))
            (tmp / f"tls-{role}.json5").write_text(client_json5(tls, pki, role))
        hosts = subprocess.Popen(
            [sys.executable, __file__, "--routers", tcp, tls, str(pki)], stdout=subprocess.PIPE, text=True
        )
        try:
            assert hosts.stdout is not None and hosts.stdout.readline().strip() == "ready"
            runs = []
            for run in range(args.runs):
                runs.append(run_once(tmp, args.n))
                report(runs[-1], args.n, f"-- run {run + 1}/{args.runs}: " if args.runs > 1 else "")
            if args.runs > 1:
                med = {k: float(np.median([r[k] for r in runs])) for k in runs[0]}
                print(
                    f"medians over {args.runs} runs: TCP p50 {med['tcp p50']:.3f} / p99 "
                    f"{med['tcp p99']:.3f} ms, TLS p50 {med['tls p50']:.3f} / p99 "
                    f"{med['tls p99']:.3f} ms; ratio p50 "
                    f"{med['p50 x']:.2f}x {verdict(med['p50 x'] <= TARGET)}, "
                    f"p99 {med['p99 x']:.2f}x {verdict(med['p99 x'] <= TARGET)}"
                )
        finally:
            hosts.terminate()
            try:
                hosts.wait(5)
            except subprocess.TimeoutExpired:
                hosts.kill()
                hosts.wait()


if __name__ == "__main__":
    if sys.argv[1:2] == ["--routers"]:
        routers(*sys.argv[2:5])
    elif sys.argv[1:2] == ["--publisher"]:
        publisher(sys.argv[2], int(sys.argv[3]))
    else:
        main()
