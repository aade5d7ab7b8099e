"""`rhino replay FILE`: a recording published again onto a bus, at its sim times.

The recording's raw channels are the bus keys with the exact bytes that were published; they go
out again in recorded order, paced so that sim time runs `speed` times faster than wall time
(by default as fast as it was recorded). Clock ticks are rewritten to say the replay's speed,
so listeners extrapolate sim time between ticks as they would on a live system, and latched
topics (the map, the pose, door beliefs) are latched again, so a console or Foxglove that joins
mid-replay gets them by query.

A replay runs on a bus of its own: `RHINO_ROUTER`'s endpoint, where it starts a router unless
one is listening. It refuses to publish onto a live system (a router whose modules show their
liveliness tokens) unless `--onto-live` is given — replayed commands would drive a real robot.
"""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import threading
import time

from modules.recorder.recording import Recording, RecordingError
from rhino_cli import paths
from rhino_cli.client import BusClient
from tcx import keys, topics
from tcx.codec import DecodeError, decode, encode
from tcx.config import router_endpoint
from tcx.messages import Clock

LATCHED = tuple(t.key for t in topics.ALL if t.latched)
PROGRESS_EVERY = 2.0  # wall s between progress lines
ROUTER_START = 10.0  # wall s a router of our own gets to listen


def _say(msg: str) -> None:
    print(msg, file=sys.stderr, flush=True)


def _host_port(endpoint: str) -> tuple[str, int]:
    """('127.0.0.1', 7447) of 'tcp/127.0.0.1:7447'."""
    address = endpoint.split("/", 1)[-1]
    host, _, port = address.rpartition(":")
    return host.strip("[]"), int(port)


def listening(endpoint: str) -> bool:
    """Whether something accepts TCP connections on a zenoh tcp endpoint."""
    try:
        with socket.create_connection(_host_port(endpoint), timeout=0.5):
            return True
    except OSError:
        return False


def _start_router(endpoint: str) -> subprocess.Popen[bytes] | None:
    """A router of the replay's own on `endpoint`; None if it did not come up."""
    path = os.pathsep.join(filter(None, [str(paths.ROOT), os.environ.get("PYTHONPATH")]))
    env = dict(os.environ, PYTHONPATH=path)
    env.pop("SUPERVISOR_ENABLED", None)
    router = subprocess.Popen(
        [sys.executable, "-m", "tcx.router"], env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL
    )
    deadline = time.monotonic() + ROUTER_START
    while time.monotonic() < deadline and router.poll() is None:
        if listening(endpoint):
            return router
        time.sleep(0.05)
    router.kill()
    return None


def _live_modules(client: BusClient, patience: float = 2.0) -> list[str]:
    """The modules showing liveliness tokens on the router we joined. A session that has just
    opened may not know the router's tokens yet: ask again until `patience` wall s passed."""
    deadline = time.monotonic() + patience
    while True:
        live = client.bus.alive_modules(0.3)
        if live or time.monotonic() > deadline:
            return live
        time.sleep(0.1)


def replay(
    path: str,
    speed: float | None,
    pattern: str,
    start: float | None,
    end: float | None,
    onto_live: bool,
) -> int:
    try:
        rec = Recording(path)
        info = rec.info()
    except RecordingError as exc:
        _say(f"rhino replay: {exc}")
        return 2
    for problem in info.truncated:
        _say(f"rhino replay: {problem}: replaying what is readable")
    chosen = {
        t: n for t, n in info.counts.items() if info.encodings[t] == "msgpack" and keys.matches(pattern, t)
    }
    if not chosen:
        _say(f"rhino replay: no recorded key matches {pattern!r} ({len(info.counts)} channels in {path})")
        return 1
    endpoint = router_endpoint()
    router = None
    if not listening(endpoint):
        router = _start_router(endpoint)
        if router is None:
            _say(f"rhino replay: could not start a router on {endpoint}")
            return 1
    try:
        with BusClient("rhino-replay") as client:
            if router is None:
                live = _live_modules(client)
                if live and not onto_live:
                    _say(
                        f"rhino replay: a live system is on {endpoint} ({', '.join(live[:6])}"
                        f"{', ...' if len(live) > 6 else ''}): replayed commands would reach it. "
                        "Set RHINO_ROUTER to another endpoint, or give --onto-live"
                    )
                    return 1
            return _publish(client, rec, speed, pattern, start, end, sum(chosen.values()), endpoint)
    finally:
        if router is not None:
            router.terminate()
            try:
                router.wait(timeout=2.0)
            except subprocess.TimeoutExpired:
                router.kill()


def _publish(
    client: BusClient,
    rec: Recording,
    speed: float | None,
    pattern: str,
    start: float | None,
    end: float | None,
    total: int,
    endpoint: str,
) -> int:
    bus = client.bus
    stop = threading.Event()
    previous = signal.signal(signal.SIGINT, lambda *_: stop.set())
    signal.signal(signal.SIGTERM, lambda *_: stop.set())
    time.sleep(0.3)  # let listeners that joined with us have their subscriptions routed
    _say(
        f"replaying {total} messages of {rec.base} onto {endpoint}"
        + (f" at speed {speed:g}" if speed else "")
    )
    sent, t0, wall0, said = 0, None, time.monotonic(), time.monotonic()
    recorded_speed = 1.0
    is_latched: dict[str, bool] = {}
    try:
        for entry in rec.entries(pattern, start, end, raw_only=True):
            if stop.is_set():
                _say("rhino replay: interrupted")
                break
            data, key = entry.data, entry.topic
            if key == keys.CLOCK:
                try:
                    tick = decode(data, Clock)
                except DecodeError:
                    tick = None
                if tick is not None:
                    recorded_speed = tick.speed or recorded_speed
                    pace = speed or recorded_speed
                    data = encode(Clock(tick.t, pace, pace, time.time(), tick.paused))
            if t0 is None:
                t0 = entry.log_time
            due = wall0 + (entry.log_time - t0) / (speed or recorded_speed)
            delay = due - time.monotonic()
            if delay > 0 and stop.wait(delay):
                _say("rhino replay: interrupted")
                break
            latched = is_latched.get(key)
            if latched is None:
                latched = is_latched[key] = any(keys.matches(p, key) for p in LATCHED)
            if latched:
                bus.latch_raw(key, data)
            else:
                bus.publish_raw(key, data)
            sent += 1
            if time.monotonic() - said > PROGRESS_EVERY:
                said = time.monotonic()
                _say(f"  {sent}/{total} messages, sim t = {entry.log_time:.1f} s")
    finally:
        signal.signal(signal.SIGINT, previous)
    for problem in rec.truncated:
        _say(f"rhino replay: {problem}")
    _say(f"replayed {sent} messages in {time.monotonic() - wall0:.1f} s")
    return 0
