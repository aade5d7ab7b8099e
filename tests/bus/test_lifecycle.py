"""Crashes and shutdown of single module processes (each test owns its process)."""

from __future__ import annotations

import queue
import subprocess
import threading
import time

import pytest

from tcx import keys
from tcx.actions import ActionClient
from tcx.bus import Bus
from tcx.loop import EventLoop
from tcx.messages import Status
from tcx.module import Module
from tests.support import spawn, terminate, wait_until

WALL = {"RHINO_CLOCK": "wall"}


def test_action_client_learns_when_the_server_dies(router, test_bus):
    proc = spawn("-m", "modules.buttons_server", env=WALL)
    try:
        wait_until(lambda: "buttons_server" in test_bus.alive_modules(0.3), 15.0, "buttons_server alive")
        client = ActionClient(test_bus, "buttons_server", "wait_press")
        got = threading.Event()
        res: list = []
        assert client.wait_server(5.0)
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


def test_a_module_that_cannot_start_exits_at_once_with_an_error(router):
    """A failed setup (here: no map server to take the map from) once left the process hanging
    on its open zenoh session, restarted by the HLI every 30 s for ever and never marked failed."""
    proc = spawn("-m", "src_agent", "--set", "map_timeout=0.5", env=WALL)
    try:
        proc.wait(8.0)
    except subprocess.TimeoutExpired:
        pytest.fail("the module that could not start is still running")
    finally:
        terminate(proc)
    assert proc.returncode == 1 and "no map" in proc.stderr.read()


def test_a_module_dies_with_the_process_that_started_it(router, test_bus):
    """Modules stop when supervisord dies (parent-death signal) instead of running on as orphans."""
    parent = spawn(
        "-c",
        "import subprocess, sys, time; "
        "p = subprocess.Popen([sys.executable, '-m', 'modules.speech_server']); "
        "print(p.pid, flush=True); time.sleep(60)",
        env=WALL,
    )
    try:
        wait_until(lambda: "speech_server" in test_bus.alive_modules(0.3), 15.0, "speech_server alive")
        parent.kill()
        t0 = time.monotonic()
        wait_until(lambda: "speech_server" not in test_bus.alive_modules(0.3), 5.0, "speech_server gone")
        assert time.monotonic() - t0 < 3.0
    finally:
        terminate(parent)


class Worker(Module):
    """A module whose work runs on a thread of its own (like the SRC's plan interpreter)."""

    NAME = "worker_test"

    def setup(self) -> None:
        self.jobs: queue.Queue = queue.Queue()
        self.thread = threading.Thread(target=self._work, daemon=True)
        self.thread.start()

    def _work(self) -> None:
        while (job := self.jobs.get()) is not None:
            job()

    def heartbeat_via(self, beat) -> None:
        self.jobs.put(beat)


def test_the_heartbeat_comes_from_the_thread_that_does_the_work(router, test_bus):
    loop = EventLoop("worker_test")
    module = Worker(Bus("worker_test", loop))
    module.start()
    th = threading.Thread(target=loop.run, daemon=True)
    th.start()
    beats: list[Status] = []
    test_bus.subscribe(keys.status("worker_test"), Status, lambda m, _k: beats.append(m))
    try:
        wait_until(lambda: len(beats) >= 2, 5.0, "heartbeats")
        module.jobs.put(None)  # the worker dies; the event loop goes on
        time.sleep(0.5)
        n = len(beats)
        time.sleep(2.5)
        assert len(beats) == n and th.is_alive()  # no beat: the HLI sees the hang and restarts it
        module.fail("worker died")
        th.join(2.0)
        assert not th.is_alive() and module.exit_code == 1
    finally:
        loop.stop()
        module.close()
