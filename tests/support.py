"""Helpers for tests that run real processes on a real zenoh bus."""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import threading
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from tcx.bus import Bus
from tcx.loop import EventLoop

ROOT = Path(__file__).resolve().parent.parent


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def spawn(*args: str, env: dict[str, str] | None = None) -> subprocess.Popen:
    """Start `python -m ...` with the test environment (router address, run dir)."""
    return subprocess.Popen(
        [sys.executable, *args],
        cwd=ROOT,
        env={**os.environ, **(env or {})},
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
    )


def terminate(proc: subprocess.Popen, timeout: float = 3.0) -> float:
    """SIGTERM a process; returns how long it took to exit (kills it after `timeout`)."""
    t0 = time.monotonic()
    if proc.poll() is None:
        proc.send_signal(signal.SIGTERM)
        try:
            proc.wait(timeout)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
    return time.monotonic() - t0


class BusThread:
    """A Bus whose loop runs on a thread, for the test's side of the conversation."""

    def __init__(self, name: str = "test") -> None:
        self.bus = Bus(name, EventLoop(name))
        self.thread = threading.Thread(target=self.bus.loop.run, daemon=True)
        self.thread.start()

    def close(self) -> None:
        self.bus.loop.stop()
        self.thread.join(1.0)
        self.bus.close()


def wait_until(pred: Callable[[], Any], timeout: float, what: str, step: float = 0.02) -> Any:
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout:
        value = pred()
        if value:
            return value
        time.sleep(step)
    raise AssertionError(f"timed out after {timeout} s waiting for {what}")


def rhino(
    *args: str, env: dict[str, str] | None = None, timeout: float = 60.0
) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "rhino_cli.main", *args],
        cwd=ROOT,
        env={**os.environ, **(env or {})},
        capture_output=True,
        text=True,
        timeout=timeout,
    )


def hold_pid_file(run: Path, name: str) -> subprocess.Popen:
    """A process that records itself as program `name` of the system in `run` (as an orphan of an
    earlier run would be) and sleeps; it has written its pid file when this returns."""
    code = (
        "import sys, time; from pathlib import Path; from tcx.process import write_pid_file; "
        "write_pid_file(Path(sys.argv[1]), sys.argv[2]); print('ok', flush=True); time.sleep(60)"
    )
    proc = subprocess.Popen(
        [sys.executable, "-c", code, str(run), name],
        cwd=ROOT,
        env=dict(os.environ),
        stdout=subprocess.PIPE,
        text=True,
    )
    assert proc.stdout is not None and proc.stdout.readline().strip() == "ok"
    return proc
