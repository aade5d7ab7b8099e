"""The SRC process against hostile time, damaged journals and a plan that keeps failing.

A real `src_agent` (and the map server it reads the map from) on a real zenoh bus, with the
test playing the world's clock. Each test reproduces a defect found under faults:
  * one forged `rhino/clock` reading with t = 1e12 killed the plan interpreter (its waits
    overflowed) while the heartbeat went on, so nothing restarted it;
  * a journal with a torn last line and a non-UTF-8 byte kept src_agent from starting, and
    the failed process hung on its open session instead of exiting;
  * with a wrong belief every navigation is refused as unreachable, PARK fails as soon as it
    starts, and the top-level plan failed and restarted as fast as the interpreter could go,
    ~60 times a second (here a stand-in colli refuses every goal);
  * `revise` / `cancel` without an id got no reply at all.
"""

from __future__ import annotations

import threading
import time
from pathlib import Path

import pytest

from tcx import keys
from tcx.actions import ActionServer
from tcx.bus import Unavailable
from tcx.messages import Clock, Status
from tests.support import BusThread, spawn, terminate, wait_until

SPEED = 20.0


class FakeClock:
    """The world's `rhino/clock` at 50 Hz, sim time at SPEED (and a way to forge a reading)."""

    def __init__(self, bus) -> None:
        self.bus, self.t, self.stop = bus, 0.0, threading.Event()
        self.thread = threading.Thread(target=self._run, daemon=True)
        self.thread.start()

    def _run(self) -> None:
        while not self.stop.wait(0.02):
            self.t += 0.02 * SPEED
            self.bus.publish(keys.CLOCK, Clock(self.t, SPEED, SPEED, time.time()))

    def forge(self, t: float) -> None:
        self.bus.publish(keys.CLOCK, Clock(t, SPEED, SPEED, time.time()))

    def close(self) -> None:
        self.stop.set()
        self.thread.join(1.0)


def legacy_journal(path: Path) -> None:
    """A journal of the JSON-lines format with an accepted request, a line with a non-UTF-8
    byte and a torn last line (a crash mid-write)."""
    request = (
        '{"type":"request","request":{"id":"r1","item":"red-letter","to":"michael-desk",'
        '"at":"meeting-table","status":"pending"}}'
    )
    path.write_bytes(request.encode() + b'\n{"type":"state","key":"r9","value":"\xff"}\n{"type":"req')


def start_src(run: Path):
    env = {"RHINO_RUN_DIR": str(run)}
    return [spawn("-m", "modules.map_server", env=env), spawn("-m", "src_agent", env=env)]


@pytest.fixture(scope="module")
def src(router, tmp_path_factory):
    run = tmp_path_factory.mktemp("src-run")
    procs = start_src(run)
    tb = BusThread("src-test")
    clock = FakeClock(tb.bus)
    colli = ActionServer(tb.bus, "colli", "goto", lambda goal: goal.fail("unreachable"), lambda goal: None)
    tb.bus.declare_alive("colli")
    yield tb.bus, clock, procs[1], run
    del colli
    clock.close()
    tb.close()
    for p in reversed(procs):
        terminate(p)


def state(bus) -> dict:
    """srv/state runs on the interpreter thread: an answer proves the interpreter runs."""
    reply = bus.call(keys.srv("src_agent", "state"), {}, timeout=2.0)
    assert reply.ok, reply.error
    return reply.data


def trace(bus) -> list[dict]:
    return bus.call(keys.srv("src_agent", "trace"), {}, timeout=3.0).data


def test_a_forged_clock_reading_is_ignored_and_the_interpreter_goes_on(src):
    bus, clock, proc, _run = src
    wait_until(lambda: up(bus), 30.0, "src_agent up")
    beats: list[Status] = []
    bus.subscribe(keys.status("src_agent"), Status, lambda m, _k: beats.append(m))
    clock.forge(1e12)
    clock.forge(1e12 + 1)
    time.sleep(1.5)
    t = state(bus)["t"]
    assert t < 1e6, t  # sim time was not taken from the forged reading
    time.sleep(1.0)
    assert state(bus)["t"] > t  # and plan time still flows with the real clock
    assert proc.poll() is None and len(beats) >= 2  # and the heartbeat (sent by the interpreter) goes on


def test_requests_without_an_id_are_answered_with_the_reason(src):
    bus, *_ = src
    wait_until(lambda: up(bus), 30.0, "src_agent up")
    t0 = time.monotonic()
    for name in ("revise", "cancel"):
        reply = bus.call(keys.srv("src_agent", name), {}, timeout=3.0)
        assert not reply.ok and "id" in reply.error
        reply = bus.call(keys.srv("src_agent", name), {"id": ["r1"]}, timeout=3.0)
        assert not reply.ok and "id" in reply.error
    assert time.monotonic() - t0 < 2.0


def test_a_top_level_plan_that_keeps_failing_backs_off_and_is_reported_once(src):
    bus, clock, proc, _run = src
    wait_until(lambda: up(bus), 30.0, "src_agent up")
    beats: list[Status] = []
    bus.subscribe(keys.status("src_agent"), Status, lambda m, _k: beats.append(m))
    t0 = clock.t
    time.sleep(4.0)  # 80 sim s: PARK fails as soon as it starts
    assert clock.t - t0 > 40
    failures = [e for e in trace(bus) if e["kind"] == "failure" and "top-level" in str(e.get("reason"))]
    assert 1 <= len(failures) <= 3, [e["t"] for e in failures]  # reported once per streak, not per restart
    restarts = beats[-1].info["top_level_restarts"]
    assert proc.poll() is None and 3 <= restarts <= 12, restarts  # backed off: 0.5, 1, 2, 4, ... sim s


def up(bus) -> dict | None:
    try:
        return state(bus)
    except (Unavailable, AssertionError):
        return None


def test_a_damaged_journal_is_reported_and_the_src_starts_with_what_it_could_read(src, tmp_path):
    bus, _clock, first, _run = src
    wait_until(lambda: up(bus), 30.0, "the first src_agent up")
    terminate(first)  # this test's SRC takes its place on the bus
    run = tmp_path / "run"
    run.mkdir()
    legacy_journal(run / "src_agent.journal")
    procs = start_src(run)
    try:
        wait_until(lambda: up(bus), 30.0, "src_agent to answer on its interpreter thread")
        _check_damage_reported(bus, procs[1], run)
    finally:
        for p in reversed(procs):
            terminate(p)


def _check_damage_reported(bus, proc, run: Path) -> None:
    assert proc.poll() is None
    damage = [e for e in trace(bus) if e["kind"] == "journal-damaged"]
    assert damage and damage[0]["records"] == 2 and damage[0]["quarantine"], damage
    assert (run / damage[0]["quarantine"]).exists()  # the unreadable part is kept beside the journal
    requests = bus.call(keys.srv("src_agent", "requests"), {}).data
    assert [r["id"] for r in requests] == ["r1"]  # the acknowledged request survived
    reply = bus.call(
        keys.srv("src_agent", "request"), {"item": "green-book", "to": "jan-desk", "at": "librarian-desk"}
    )
    assert reply.ok and reply.data["id"] == "r2", reply  # a fresh id, never r1 again
