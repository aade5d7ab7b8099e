"""The recorder on a real system (`rhino up --record`): exact bytes, a SIGKILL, replay.

One functional layer (in-process modules, speed 10) is recorded while the test listens on the
same bus; the recorder is killed with SIGKILL halfway and the HLI starts it again. What the
test heard must be in the recording byte for byte and in order; the killed part must read back
up to its last finished chunk; the part the restarted recorder wrote must be complete; and the
recording replayed onto a bus of its own must publish the recorded poses again, in order.
"""

from __future__ import annotations

import os
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from modules.recorder.recording import Recording
from modules.recorder.writer import part_path
from rhino_cli.replay import listening
from tcx import topics
from tcx.supervisor import Supervisor
from tests.support import BusThread, free_port, rhino, wait_until

ODOMETRY = topics.ODOMETRY.key


class Heard:
    """What the test's own subscriber got on a key, as raw bytes, in arrival order."""

    def __init__(self, bus, key: str) -> None:
        self.lock = threading.Lock()
        self.payloads: list[bytes] = []
        self.on = False
        bus.tap_raw(key, self._on)

    def _on(self, data: bytes, _key: str, _wall: float) -> None:
        if self.on:
            with self.lock:
                self.payloads.append(data)

    def take(self) -> list[bytes]:
        with self.lock:
            got, self.payloads = self.payloads, []
        return got


def recorder_pid() -> int:
    return Supervisor(Path(os.environ["RHINO_RUN_DIR"])).process("recorder")["pid"]


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    """Record, kill the recorder, record on; the test's own copy of what was on the bus."""
    path = tmp_path_factory.mktemp("rec") / "run.mcap"
    res = rhino("up", "--inproc", "--speed", "10", "--record", str(path), "--timeout", "40")
    if res.returncode != 0:
        rhino("down")
        pytest.fail(res.stderr)
    tb = BusThread("recording-test")
    out = {"path": path}
    try:
        heard = Heard(tb.bus, ODOMETRY)
        time.sleep(1.0)  # the recorder's subscription and ours both routed
        heard.on = True
        time.sleep(3.0)
        heard.on = False
        out["before_kill"] = heard.take()
        time.sleep(2.5)  # past the recorder's chunk flush: what we heard is on disk
        live = rhino("replay", str(path))  # onto the live system: refused
        out["onto_live"] = (live.returncode, live.stderr)
        old = recorder_pid()
        assert rhino("kill", "recorder").returncode == 0
        wait_until(lambda: recorder_pid() not in (0, old), 20, "the HLI to start the recorder again")
        wait_until(lambda: part_path(path, 1).exists(), 10, "the restarted recorder's new part")
        time.sleep(1.0)
        heard.on = True
        time.sleep(2.0)
        heard.on = False
        out["after_restart"] = heard.take()
    finally:
        tb.close()
        out["down"] = rhino("down")
    return out


def test_what_was_on_the_bus_is_in_the_recording_byte_for_byte(recorded):
    assert recorded["down"].returncode == 0
    path = recorded["path"]
    assert path.exists() and part_path(path, 1).exists() and not part_path(path, 2).exists()
    first = Recording(path)
    raw = [e.data for e in first.entries(ODOMETRY)]
    heard = recorded["before_kill"]
    assert len(heard) > 20
    i = raw.index(heard[0])
    assert raw[i : i + len(heard)] == heard  # none missing, none changed, none reordered
    second = Recording(part_path(path, 1))
    raw = [e.data for e in second.entries(ODOMETRY)]
    i = raw.index(recorded["after_restart"][0])
    assert raw[i : i + len(recorded["after_restart"])] == recorded["after_restart"]


def test_a_recorder_killed_with_sigkill_leaves_a_part_that_reads_back(recorded):
    killed = Recording(recorded["path"])  # reads the parts from the first on
    info = killed.info()
    assert len(info.files) == 2
    # The killed part has no footer: it is reported as cut off, its finished chunks read back.
    assert len(info.truncated) == 1 and "run.mcap: ends early" in info.truncated[0]
    alone = Recording(recorded["path"]).info()
    assert alone.counts[ODOMETRY] > 40 and alone.duration > 40  # sim s at speed 10
    # Every key of the bus has its channel: sensors, the clock, heartbeats, liveliness, views.
    for topic in (
        ODOMETRY,
        topics.CLOCK.key,
        topics.SCAN.key,
        topics.POSE.key,
        topics.MAP.key,
        "rhino/alive",
    ):
        assert info.counts[topic] > 0, topic
    # The pose's JSON view beside every raw pose: exactly so in the part `rhino down` closed; the
    # SIGKILLed part may end between the two (the raw pose in its last finished chunk, the view
    # in the chunk the kill cut off).
    pose, view = topics.POSE.key, "json/" + topics.POSE.key
    closed = Recording(part_path(recorded["path"], 1)).info()
    assert closed.counts[view] == closed.counts[pose] > 0
    assert abs(info.counts[view] - info.counts[pose]) <= 1
    assert info.counts[topics.STATUS.of("colli").key] > 0 and info.counts[topics.WORLD_TRUTH.key] > 0


def test_replay_refuses_a_live_system_and_bad_input_and_republishes_the_poses_in_order(recorded, tmp_path):
    code, err = recorded["onto_live"]
    assert code == 1 and "a live system is on" in err and "--onto-live" in err
    path = recorded["path"]
    missing = rhino("replay", str(tmp_path / "nope.mcap"))
    assert (
        missing.returncode == 2
        and missing.stderr.strip() == f"rhino replay: {tmp_path / 'nope.mcap'}: no such file"
    )
    junk = tmp_path / "junk.mcap"
    junk.write_text("not a recording")
    bad = rhino("replay", str(junk))
    assert bad.returncode == 2 and "not an MCAP file" in bad.stderr and str(junk) in bad.stderr
    none = rhino("replay", str(path), "--keys", "rhino/nothing/**")
    assert none.returncode == 1 and "no recorded key matches 'rhino/nothing/**'" in none.stderr

    # A bus of its own: a router nobody else uses; the replay starts it, we listen on it.
    router = f"tcp/127.0.0.1:{free_port()}"
    recorded_poses = [e.data for e in Recording(path).entries(topics.POSE.key)]
    assert len(recorded_poses) > 30
    cmd = [
        sys.executable,
        "-m",
        "rhino_cli.main",
        "replay",
        str(path),
        "--speed",
        "40",
        "--keys",
        topics.POSE.key,
    ]
    proc = subprocess.Popen(
        cmd, env={**os.environ, "RHINO_ROUTER": router}, stderr=subprocess.PIPE, text=True
    )
    try:
        wait_until(lambda: listening(router), 15, "the replay's router")
        with pytest.MonkeyPatch.context() as mp:
            mp.setenv("RHINO_ROUTER", router)
            tb = BusThread("replay-test")
        heard = Heard(tb.bus, topics.POSE.key)
        heard.on = True
        proc.wait(timeout=120)
        tb.close()
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 0, proc.stderr.read()
    got = heard.take()
    assert len(got) > 10
    i = recorded_poses.index(got[0])
    assert (
        recorded_poses[i : i + len(got)] == got
    )  # the recorded sequence (sim times inside), from where we joined
