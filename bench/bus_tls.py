"""What the secure bus and a second host cost: scan latency through TLS routers and through two
routers in series, against one plain TCP router.

The secure bus (docs/security.md) puts a router with TLS, mutual TLS and access control
between every two modules, and makes every module a client of it; a deployment on two hosts
(robot and station, issue #20) puts a router on each host, linked router to router, so a scan
from the robot's laser server to a station module crosses both. This bench measures those paths
side by side in one run, so all see the same machine: one process hosts the routers — plain TCP;
TLS + mTLS + default-deny ACL (certificates made for the run in a temporary directory); and each
of them as two routers on two loopback addresses (127.0.0.2 the robot's, 127.0.0.3 the
station's, the station's connecting to the robot's) — another process publishes a 2.9 KB tcx
scan at 100 Hz on each path, a quarter period apart, from a robot-role client of the first
router; this process receives all through the tcx layer (decode and handler on the module's
loop) as a station-role client of the last. It prints p50/p99 of each path and the ratios
TLS / TCP (target ≤ 1.3×) and two routers / one (target ≤ 2×). `--runs N` repeats and adds the
medians (this 2-core machine is noisy).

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
from tcx.security import client_json5, router_json5

SCAN_KEY = "rhino/laser_server/scan"  # a key every role may publish and subscribe to
RATE = 100.0
TARGET = 1.3  # TLS / TCP
TARGET_HOSTS = 2.0  # two routers / one
KINDS = ("tcp", "tls", "tcp2", "tls2")  # one router, plain and secure; two in series, plain and secure


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def plain_json5(mode: str, endpoint: str, connect: tuple[str, ...] = ()) -> str:
    """The unsecured twin of the secure configurations: the same topology over plain TCP."""
    cfg: dict = {"mode": mode, "scouting": {"multicast": {"enabled": False}}}
    if mode == "router":
        cfg["listen"] = {"endpoints": [endpoint]}
        cfg["connect"] = {"endpoints": list(connect)}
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


def routers(tmp: str) -> None:
    """The routers' process: every router of `tmp`/routers.json until SIGTERM, the ones others
    connect to first."""
    import zenoh

    stop = threading.Event()
    signal.signal(signal.SIGTERM, lambda *_: stop.set())
    sessions = []
    for text in json.loads((Path(tmp) / "routers.json").read_text()):
        sessions.append(zenoh.open(zenoh.Config.from_json5(text)))
        time.sleep(0.3)  # the next may connect to it
    print("ready", flush=True)
    stop.wait()
    for s in sessions:
        s.close()


def publisher(tmp: str, n: int) -> None:
    """The publishing process: a scan on each path, a quarter period apart."""
    buses = [bus(f"pub-{kind}", Path(tmp) / f"{kind}-robot.json5") for kind in KINDS]
    for b in buses:
        if not b.wait_routable(SCAN_KEY, 10.0):
            raise SystemExit(f"{b.name}: nobody subscribes to {SCAN_KEY}")
    ranges = pack_floats(np.random.default_rng(0).uniform(0, 8, 720))  # 2.9 KB
    period = 1.0 / RATE
    start = time.monotonic()
    for i in range(n):
        for j, b in enumerate(buses):
            delay = start + (i + j / len(buses)) * period - time.monotonic()
            if delay > 0:
                time.sleep(delay)  # pacing the benchmark's sender
            b.publish(SCAN_KEY, LaserScan(time.monotonic(), 0.0, 0.0, 8.19, ranges, [0.0, 0.0, 0.0]))
    time.sleep(0.5)
    for b in buses:
        b.loop.stop()
        b.close()


def deployment(tmp: Path, pki: Path) -> None:
    """The routers (routers.json) and each path's robot-side and station-side client files."""
    port = {k: free_port() for k in ("tcp", "tls", "tcp2", "tls2")}
    tcp, tls = f"tcp/127.0.0.1:{port['tcp']}", f"tls/127.0.0.1:{port['tls']}"
    tcp_r, tcp_s = f"tcp/127.0.0.2:{port['tcp2']}", f"tcp/127.0.0.3:{port['tcp2']}"
    tls_r, tls_s = f"tls/127.0.0.2:{port['tls2']}", f"tls/127.0.0.3:{port['tls2']}"
    texts = [
        plain_json5("router", tcp),
        router_json5(tls, pki, "station"),
        plain_json5("router", tcp_r),
        plain_json5("router", tcp_s, connect=(tcp_r,)),
        router_json5(tls_r, pki, "robot"),
        router_json5(tls_s, pki, "station", connect=(tls_r,)),
    ]
    (tmp / "routers.json").write_text(json.dumps(texts))
    ends = {"tcp": (tcp, tcp), "tls": (tls, tls), "tcp2": (tcp_r, tcp_s), "tls2": (tls_r, tls_s)}
    for kind, (robot_end, station_end) in ends.items():
        for role, end in (("robot", robot_end), ("station", station_end)):
            text = client_json5(end, pki, role) if kind.startswith("tls") else plain_json5("client", end)
            (tmp / f"{kind}-{role}.json5").write_text(text)


def pct(values: list[float], q: float) -> float:
    return float(np.percentile(np.array(values) * 1000.0, q)) if values else float("nan")


def run_once(tmp: Path, n: int) -> dict[str, float]:
    lat: dict[str, list[float]] = {kind: [] for kind in KINDS}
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
    for q in ("p50", "p99"):
        out[f"{q} x"] = out[f"tls {q}"] / max(out[f"tcp {q}"], 1e-9)
        out[f"{q} hosts"] = out[f"tcp2 {q}"] / max(out[f"tcp {q}"], 1e-9)
        out[f"{q} hosts tls"] = out[f"tls2 {q}"] / max(out[f"tls {q}"], 1e-9)
    return out


def verdict(ok: bool) -> str:
    return "PASS" if ok else "MISS"


LABELS = {
    "tcp": "one router, plain TCP:",
    "tls": "one router, TLS + mTLS + ACL:",
    "tcp2": "two routers, plain TCP:",
    "tls2": "two routers, TLS + mTLS + ACL:",
}


def report(r: dict[str, float], n: int, label: str = "") -> None:
    lines = [f"{label}scan 2.9 KB @100 Hz, robot-side client to station-side client, tcx on both ends:"]
    for kind in KINDS:
        lines.append(
            f"  {LABELS[kind]:32} received {r[kind + ' n']:.0f}/{n}, p50 {r[kind + ' p50']:.3f} ms, "
            f"p99 {r[kind + ' p99']:.3f} ms"
        )
    for what, key, target in (
        ("TLS / TCP", "x", TARGET),
        ("two routers / one (plain)", "hosts", TARGET_HOSTS),
        ("two routers / one (secure)", "hosts tls", TARGET_HOSTS),
    ):
        p50, p99 = r[f"p50 {key}"], r[f"p99 {key}"]
        lines.append(
            f"  {what}: p50 {p50:.2f}x (target ≤ {target}) {verdict(p50 <= target)}, "
            f"p99 {p99:.2f}x (target ≤ {target}) {verdict(p99 <= target)}"
        )
    print("\n".join(lines))


def main() -> None:
    parser = argparse.ArgumentParser(description="the secure bus's latency against the plain one")
    parser.add_argument("--runs", type=int, default=1, help="side-by-side runs (medians over them)")
    parser.add_argument("--n", type=int, default=1000, help="scans through each router per run")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory(prefix="rhino-bus-tls-") as name:
        tmp = Path(name)
        pki = tmp / "certs"
        certs.init_certs(pki, roles=("robot", "station"))
        deployment(tmp, pki)
        hosts = subprocess.Popen(
            [sys.executable, __file__, "--routers", str(tmp)], stdout=subprocess.PIPE, text=True
        )
        try:
            assert hosts.stdout is not None and hosts.stdout.readline().strip() == "ready"
            runs = []
            for run in range(args.runs):
                runs.append(run_once(tmp, args.n))
                report(runs[-1], args.n, f"-- run {run + 1}/{args.runs}: " if args.runs > 1 else "")
            if args.runs > 1:
                med = {k: float(np.median([r[k] for r in runs])) for k in runs[0]}
                report(med, args.n, f"medians over {args.runs} runs: ")
        finally:
            hosts.terminate()
            try:
                hosts.wait(5)
            except subprocess.TimeoutExpired:
                hosts.kill()
                hosts.wait()


if __name__ == "__main__":
    if sys.argv[1:2] == ["--routers"]:
        routers(sys.argv[2])
    elif sys.argv[1:2] == ["--publisher"]:
        publisher(sys.argv[2], int(sys.argv[3]))
    else:
        main()
