"""Every Recipe process ends within 2 s of SIGTERM; the capture server takes its children along,
and processing servers whose capture server died stop by themselves."""

from __future__ import annotations

import os
import signal
import time
from pathlib import Path

from tests.recipe.conftest import ok, server_info, start_capture
from tests.support import terminate, wait_until


def gone(pid: int) -> bool:
    """The process has exited (a zombie nobody has reaped yet counts as gone)."""
    try:
        return Path(f"/proc/{pid}/stat").read_text().split(")")[-1].split()[0] == "Z"
    except FileNotFoundError:
        return True


def test_sigterm_ends_the_capture_server_and_its_children_within_2s(camera, recipe_bus):
    bus = recipe_bus
    proc = start_capture(bus, "servers=[ip1, ip2]")
    cfg = ok(bus, "config")
    children = [s["pid"] for s in cfg["servers"].values()]
    segment = Path("/dev/shm") / cfg["store"]["segment"]
    assert segment.exists() and all(not gone(p) for p in children)
    took = terminate(proc)
    assert took < 2.0, f"capture server took {took:.2f} s"
    assert proc.returncode == 0
    wait_until(lambda: all(gone(p) for p in children), 0.5, "the processing servers to be gone with it")
    assert not segment.exists()


def test_a_processing_server_ends_within_2s_of_sigterm_and_is_restarted(camera, recipe_bus):
    bus = recipe_bus
    proc = start_capture(bus, "servers=[ip1]")
    try:
        pid = server_info(bus, "ip1")["pid"]
        t0 = time.monotonic()
        os.kill(pid, signal.SIGTERM)
        wait_until(lambda: gone(pid), 2.0, "recipe_ip1 to end after SIGTERM")
        print(f"\nrecipe_ip1 ended {time.monotonic() - t0:.2f} s after SIGTERM")
        wait_until(
            lambda: (
                server_info(bus, "ip1")["pid"] != pid
                and server_info(bus, "ip1")["dispatch"]["state"] == "ready"
            ),
            10.0,
            "a new recipe_ip1",
        )
        reason = server_info(bus, "ip1")["last_failure"]
        assert "exit code 0" in reason or "liveliness" in reason, reason
    finally:
        assert terminate(proc) < 2.0


def test_children_of_a_killed_capture_server_stop_and_its_store_is_reclaimed(camera, recipe_bus):
    bus = recipe_bus
    proc = start_capture(bus, "servers=[ip1]")
    cfg = ok(bus, "config")
    child = cfg["servers"]["ip1"]["pid"]
    segment = Path("/dev/shm") / cfg["store"]["segment"]
    proc.kill()
    proc.wait()
    wait_until(lambda: gone(child), 3.0, "the orphaned processing server to stop")
    assert segment.exists()  # nobody cleaned up after a SIGKILL ...
    again = start_capture(bus, "servers=[ip1]")
    try:
        assert not segment.exists()  # ... until the next capture server started
    finally:
        terminate(again)
