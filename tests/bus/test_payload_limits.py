"""Samples and requests over their size limit are dropped before they are copied (defect 4).

Publishing 10 MB payloads on subscribed keys took a module from 1.5 to 3.8 GiB, never returned:
every sample was copied out of zenoh and queued for the loop.
"""

from __future__ import annotations

import time
from pathlib import Path

import msgpack
import pytest

from tcx import keys
from tcx.messages import ButtonPress, Status
from tests.support import spawn, terminate, wait_until

WALL = {"RHINO_CLOCK": "wall"}
BIG = 10_000_000


def rss_mib(pid: int) -> float:
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 1024
    raise AssertionError(f"no VmRSS for pid {pid}")


@pytest.fixture()
def buttons(router):
    proc = spawn("-m", "modules.buttons_server", env=WALL)
    yield proc
    terminate(proc)


def test_a_flood_of_10_mb_samples_is_dropped_and_counted(buttons, test_bus):
    wait_until(lambda: "buttons_server" in test_bus.alive_modules(0.3), 15.0, "buttons_server alive")
    status: list[Status] = []
    test_bus.subscribe(keys.status("buttons_server"), Status, lambda m, _k: status.append(m))
    presses: list[ButtonPress] = []
    test_bus.subscribe(keys.data("buttons_server", "press"), ButtonPress, lambda m, _k: presses.append(m))
    time.sleep(1.0)
    before = rss_mib(buttons.pid)
    # a schema-valid press whose colour is 10 MB long: only its size gives it away
    payload = msgpack.packb({"_k": "button-press", "_v": 1, "t": 1.0, "colour": "x" * BIG})
    assert len(payload) > 4 * 1024 * 1024  # tcx.bus.MAX_PAYLOAD, the default limit
    peak = before
    for i in range(200):
        test_bus.publish_raw(keys.HW_BUTTON_PRESS, payload)
        if i % 20 == 0:
            peak = max(peak, rss_mib(buttons.pid))
    for _ in range(10):
        time.sleep(0.2)
        peak = max(peak, rss_mib(buttons.pid))
    assert peak - before < 100.0, f"RSS {before:.0f} -> peak {peak:.0f} MiB"
    wait_until(lambda: status and status[-1].malformed > 0, 5.0, "the dropped samples counted")
    test_bus.publish(keys.HW_BUTTON_PRESS, ButtonPress(2.0, "red"))  # still listening
    wait_until(lambda: presses, 3.0, "an ordinary press republished")


def test_a_request_over_the_limit_is_refused_at_once(buttons, test_bus):
    wait_until(lambda: "buttons_server" in test_bus.alive_modules(0.3), 15.0, "buttons_server alive")
    t0 = time.monotonic()
    reply = test_bus.call(keys.srv("buttons_server", "light"), {"colour": "x" * BIG, "mode": "on"})
    assert not reply.ok and reply.error.startswith("request too large"), reply.error[:80]
    assert time.monotonic() - t0 < 1.0
    assert test_bus.call(keys.srv("buttons_server", "light"), {"colour": "red", "mode": "on"}).ok
