"""No zenoh shared-memory pools: a big message goes over the link, not through a 16 MiB segment.

zenoh 1.x puts messages over 3 KB into a per-process shared-memory pool of 16 MiB, and a receiver
kept a restarted sender's segment mapped (colli's RSS grew 16 MiB each time the planner was
restarted over a museum day); tcx.config.SHARED_MEMORY turns the pools off for every session.
"""

from __future__ import annotations

import os
import time
from pathlib import Path

import msgpack

from tcx import keys
from tests.support import spawn, terminate, wait_until

POOL = 16 * 1024 * 1024  # zenoh's default pool size


def zenoh_segments(pid: int | str) -> list[int]:
    """Sizes of the zenoh shared-memory segments process `pid` has mapped."""
    sizes = []
    for line in Path(f"/proc/{pid}/maps").read_text().splitlines():
        parts = line.split()
        if len(parts) >= 6 and parts[5].startswith("/dev/shm/") and parts[5].endswith(".zenoh"):
            lo, hi = (int(a, 16) for a in parts[0].split("-"))
            sizes.append(hi - lo)
    return sizes


def test_a_module_sent_big_messages_maps_no_shared_memory_pool(router, test_bus):
    proc = spawn("-m", "modules.buttons_server", env={"RHINO_CLOCK": "wall"})
    try:
        wait_until(lambda: "buttons_server" in test_bus.alive_modules(0.3), 15.0, "buttons_server alive")
        big = msgpack.packb({"_k": "button-press", "_v": 1, "t": 1.0, "colour": "x" * 200_000})
        for _ in range(20):  # 200 kB each, far above zenoh's 3 KB shared-memory threshold
            test_bus.publish_raw(keys.HW_BUTTON_PRESS, big)
            time.sleep(0.05)
        time.sleep(0.5)
        assert not [s for s in zenoh_segments(os.getpid()) if s >= POOL]  # the sender made no pool
        assert not [s for s in zenoh_segments(proc.pid) if s >= POOL]  # nor did the receiver map one
    finally:
        terminate(proc)
