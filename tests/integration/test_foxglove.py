"""`rhino foxglove` on a running system: a real `rhino foxglove` process bridges the bus of
`rhino up` to a WebSocket client speaking Foxglove's protocol, as the Foxglove app does — the
map, the pose, its transform and the laser scan arrive and decode with the schemas the server
advertises, stamped with sim time; a client that subscribes late still gets the map (Foxglove's
protocol has no latching); SIGINT and SIGTERM stop the server within 2 s."""

from __future__ import annotations

import asyncio
import base64
import importlib.util
import json
import os
import select
import signal
import struct
import subprocess
import sys
import time
from typing import Any

import pytest

from tests.support import ROOT, free_port

pytestmark = pytest.mark.skipif(
    importlib.util.find_spec("foxglove") is None or importlib.util.find_spec("websockets") is None,
    reason="needs the foxglove extra and websockets (pip install 'rhino-src[foxglove]' websockets)",
)
SUBPROTOCOL = "foxglove.sdk.v1"  # the SDK's server refuses foxglove.websocket.v1 since 0.x (HTTP 400)
MESSAGE_DATA = 0x01  # binary opcode: subscription id (u32), log time (u64 ns), payload


def start_bridge(port: int) -> subprocess.Popen:
    """`rhino foxglove --port PORT`, returned once it says it serves."""
    proc = subprocess.Popen(
        [sys.executable, "-m", "rhino_cli.main", "foxglove", "--port", str(port)],
        cwd=ROOT,
        env=dict(os.environ),
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    assert proc.stdout is not None
    ready, _, _ = select.select([proc.stdout], [], [], 20.0)
    line = proc.stdout.readline() if ready else ""
    if line != f"serving the bus on ws://127.0.0.1:{port} for the Foxglove app\n":
        proc.kill()
        pytest.fail(f"rhino foxglove did not start: {line!r} {proc.communicate()[1]}")
    return proc


def stop(proc: subprocess.Popen, sig: int = signal.SIGTERM) -> float:
    """Signal the bridge; how long it took to exit (killed, and the test failed, after 5 s)."""
    t0 = time.monotonic()
    proc.send_signal(sig)
    try:
        proc.wait(5.0)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait()
        pytest.fail(f"rhino foxglove ignored signal {sig}")
    return time.monotonic() - t0


@pytest.fixture(scope="module")
def bridge(system):
    port = free_port()
    proc = start_bridge(port)
    yield port
    stop(proc)


async def _first_messages(port: int, wanted: tuple[str, ...]) -> dict[str, tuple[int, dict]]:
    from websockets.asyncio.client import connect
    from websockets.typing import Subprotocol

    from tests.unit.cli.test_foxglove_view import decode_message

    url = f"ws://127.0.0.1:{port}"
    async with connect(url, subprotocols=[Subprotocol(SUBPROTOCOL)], max_size=None) as ws:
        channels: dict[str, dict[str, Any]] = {}
        while not set(wanted) <= set(channels):
            msg = json.loads(await ws.recv())
            if msg["op"] == "advertise":
                channels |= {c["topic"]: c for c in msg["channels"]}
        subs = {i: channels[topic] for i, topic in enumerate(wanted, 1)}
        await ws.send(
            json.dumps(
                {
                    "op": "subscribe",
                    "subscriptions": [{"id": i, "channelId": c["id"]} for i, c in subs.items()],
                }
            )
        )
        got: dict[str, tuple[int, dict]] = {}
        while len(got) < len(subs):
            frame = await ws.recv()
            if isinstance(frame, bytes) and frame[0] == MESSAGE_DATA:
                sub, log_time = struct.unpack_from("<IQ", frame, 1)
                c = subs[sub]
                assert (c["encoding"], c["schemaEncoding"]) == ("protobuf", "protobuf")
                schema = base64.b64decode(c["schema"])
                got.setdefault(c["topic"], (log_time, decode_message(schema, c["schemaName"], frame[13:])))
        return got


def first_messages(port: int, *wanted: str, timeout: float = 20.0) -> dict[str, tuple[int, dict]]:
    """The first message on each channel of `wanted`: (log time in ns, decoded message)."""
    return asyncio.run(asyncio.wait_for(_first_messages(port, wanted), timeout))


def seconds(ts: dict) -> float:
    return ts.get("seconds", 0) + ts.get("nanos", 0) / 1e9


def test_the_map_the_pose_and_the_scan_arrive_and_decode(bridge):
    got = first_messages(bridge, "/map", "/pose", "/tf", "/scan")
    _, grid = got["/map"]
    assert grid["frame_id"] == "map" and grid["column_count"] == 600  # 30 m at 5 cm
    assert len(grid["data"]) == 600 * 420 * 4
    log_time, pose = got["/pose"]
    assert pose["frame_id"] == "map"
    x, y = pose["pose"]["position"].get("x", 0.0), pose["pose"]["position"].get("y", 0.0)
    assert 0 < x < 30 and 0 < y < 21  # on the A-wing
    t = seconds(pose["timestamp"])
    assert 0 < t < 600 and log_time == round(t * 1e9)  # sim time, not the wall clock
    _, tf = got["/tf"]
    assert (tf["parent_frame_id"], tf["child_frame_id"]) == ("map", "base_link")
    _, scan = got["/scan"]
    assert scan["frame_id"] == "base_link" and len(scan["ranges"]) == 360
    assert any(r < 8.0 for r in scan["ranges"])  # walls seen


def test_a_client_that_subscribes_late_still_gets_the_map(bridge):
    _, grid = first_messages(bridge, "/map", timeout=10.0)["/map"]
    assert grid["column_count"] == 600


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_a_signal_stops_the_server_within_2_s(system, sig):
    proc = start_bridge(free_port())
    assert stop(proc, sig) < 2.0 and proc.returncode == 0
