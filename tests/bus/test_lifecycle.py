"""Crashes and shutdown of single module processes (each test owns its process)."""

from __future__ import annotations

import threading
import time

import pytest

from tcx.actions import ActionClient
from tests.support import spawn, terminate, wait_until

WALL = {"RHINO_CLOCK": "wall"}


def test_action_client_learns_when_the_server_dies(router, test_bus):
    proc = spawn("-m", "modules.buttons_server", env=WALL)
    try:
        wait_until(lambda: "buttons_server" in test_bus.alive_modules(0.3), 15.0, "buttons_server alive")
        client = ActionClient(test_bus, "buttons_server", "wait_press")
        got = threading.Event()
        res: list = []
        time.sleep(0.3)
        client.send_goal({"colours": ["red"], "timeout": 60}, lambda r: (res.append(r), got.set()))
        time.sleep(0.3)
        proc.kill()
        assert got.wait(5.0)
        assert res[0].status == "failed" and res[0].reason == "server-lost"
    finally:
        terminate(proc)


@pytest.mark.parametrize(
    "name",
    [
        "world",
        "speech_server",
        "buttons_server",
        "map_server",
        "base_server",
        "laser_server",
        "sonar_server",
        "camera_server",
        "pantilt_server",
    ],
)
def test_sigterm_ends_a_module_within_two_seconds(router, test_bus, name):
    proc = spawn("-m", name if name == "world" else f"modules.{name}", env=WALL)
    wait_until(lambda: name in test_bus.alive_modules(0.3), 15.0, f"{name} alive")
    took = terminate(proc)
    assert proc.returncode == 0, proc.stderr.read()
    assert took < 2.0
