"""`rhino bus list | echo KEY | hz KEY | call KEY JSON`: bus introspection, like `ros2 topic`."""

from __future__ import annotations

import json
import sys
import threading
import time
from collections import defaultdict
from typing import Any

import zenoh

from rhino_cli.client import BusClient
from tcx import keys
from tcx.codec import DecodeError, decode_any


def printable(value: Any, limit: int = 64) -> Any:
    """Plain data for JSON output: long byte strings shown by their length."""
    if isinstance(value, bytes):
        return f"<{len(value)} bytes>" if len(value) > limit else value.hex()
    if isinstance(value, dict):
        return {str(k): printable(v, limit) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [printable(v, limit) for v in value]
    return value


def _raw_subscribe(client: BusClient, key: str, fn: Any) -> None:
    client.bus._declared.append(client.bus.session.declare_subscriber(key, fn))


def list_keys(duration: float) -> int:
    with BusClient("rhino-bus") as client:
        alive = client.bus.alive_modules(0.5)
        seen: dict[str, int] = defaultdict(int)
        lock = threading.Lock()

        def on_sample(s: zenoh.Sample) -> None:
            with lock:
                seen[str(s.key_expr)] += 1

        _raw_subscribe(client, f"{keys.ROOT}/**", on_sample)
        time.sleep(duration)
        services = sorted(
            {
                str(r.ok.key_expr)
                for r in client.bus.session.liveliness().get(keys.ALIVE_ALL, timeout=0.1)
                if r.ok
            }
        )
    print(
        json.dumps(
            {"alive": alive, "topics": {k: seen[k] for k in sorted(seen)}, "tokens": services}, indent=2
        )
    )
    return 0


def echo(key: str, count: int | None, timeout: float | None) -> int:
    done = threading.Event()
    n = [0]
    lock = threading.Lock()
    with BusClient("rhino-bus") as client:

        def on_sample(s: zenoh.Sample) -> None:
            try:
                body = printable(decode_any(s.payload.to_bytes()))
            except DecodeError as exc:
                body = {"undecodable": str(exc)}
            with lock:
                if done.is_set():
                    return
                print(json.dumps({"key": str(s.key_expr), "msg": body}), flush=True)
                n[0] += 1
                if count is not None and n[0] >= count:
                    done.set()

        _raw_subscribe(client, key, on_sample)
        try:
            done.wait(timeout)
        except KeyboardInterrupt:
            pass
    return 0 if n[0] or count is None else 1


def hz(key: str, duration: float) -> int:
    stamps: list[float] = []
    with BusClient("rhino-bus") as client:
        _raw_subscribe(client, key, lambda _s: stamps.append(time.monotonic()))
        time.sleep(duration)
    if len(stamps) < 2:
        print(json.dumps({"key": key, "messages": len(stamps), "hz": 0.0}))
        return 1
    gaps = [b - a for a, b in zip(stamps, stamps[1:])]
    print(
        json.dumps(
            {
                "key": key,
                "messages": len(stamps),
                "hz": round((len(stamps) - 1) / (stamps[-1] - stamps[0]), 2),
                "max_gap_ms": round(max(gaps) * 1000, 2),
            }
        )
    )
    return 0


def call(key: str, args_json: str, timeout: float) -> int:
    try:
        args = json.loads(args_json) if args_json else {}
    except json.JSONDecodeError as exc:
        print(f"rhino bus call: ARGS is not JSON: {exc}", file=sys.stderr)
        return 2
    if not isinstance(args, dict):
        print(
            "rhino bus call: ARGS must be a JSON object, "
            'e.g. \'{"query": "select d where d.category = desk"}\'',
            file=sys.stderr,
        )
        return 2
    from tcx.bus import Unavailable

    with BusClient("rhino-bus") as client:
        try:
            reply = client.bus.call(key, args, timeout=timeout)
        except Unavailable as exc:
            print(f"rhino bus call: {exc}", file=sys.stderr)
            return 1
    print(json.dumps({"ok": reply.ok, "error": reply.error, "data": printable(reply.data)}, indent=2))
    return 0 if reply.ok else 1
