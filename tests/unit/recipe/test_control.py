"""The control path without processes: message parsing, the control scheduler, the capture
server's dispatcher (retry once) and the watchdog's decisions (fake processes, fake clock)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import pytest

from modules.recipe.dispatch import Dispatcher, Job
from modules.recipe.protocol import Load, Process, parse_control
from modules.recipe.scheduler import ControlScheduler
from modules.recipe.watchdog import Watchdog

FRAME = {"slot": 0, "height": 240, "width": 320, "channels": 3}


# ------------------------------------------------------------------ protocol and scheduler
def test_control_messages_are_parsed_or_refused_with_a_reason():
    assert parse_control({"op": "load", "module": "edges"}) == Load("edges")
    p = parse_control(
        {"op": "process", "operator": "canny", "frame": FRAME, "roi": [0, 0, 10, 10], "output": 3}
    )
    assert isinstance(p, Process) and p.roi == (0, 0, 10, 10) and p.output == 3
    for bad, words in (
        ({"op": "x"}, "unknown op"),
        ({"op": "load", "module": "a/b"}, "bad module"),
        ({"op": "process", "operator": "canny", "frame": {**FRAME, "channels": 2}}, "channels"),
        (
            {"op": "process", "operator": "canny", "frame": FRAME, "roi": [300, 0, 30, 10]},
            "does not lie inside",
        ),
        ({"op": "process", "operator": "canny", "frame": FRAME, "meta": {"pan": float("nan")}}, "finite"),
        ([], "a map"),
    ):
        with pytest.raises(ValueError, match=words):
            parse_control(bad)


def test_the_scheduler_runs_requests_in_order_one_per_loop_turn():
    posted: list = []
    ran: list = []
    results: list = []

    def execute(req: Any) -> Any:
        ran.append(req)
        if req == "bad":
            raise ValueError("no good")
        if req == "bug":
            raise RuntimeError("oops")
        return req * 2

    sched = ControlScheduler(posted.append, execute, limit=3)
    for r in ("a", "bad", "bug", "late"):
        sched.submit(r, results.append, lambda e: results.append(f"failed: {e}"))
    assert results == ["failed: busy: 3 requests waiting"] and len(posted) == 1
    while posted:
        posted.pop(0)()  # one request per turn of the loop
        assert len(ran) <= 3
    assert ran == ["a", "bad", "bug"]
    assert results[1:] == ["aa", "failed: no good", "failed: internal error: RuntimeError: oops"]
    assert (sched.done, sched.failed) == (1, 2)


# ------------------------------------------------------------------ dispatcher
@dataclass
class FakeReply:
    ok: bool
    data: Any = None
    error: str = ""


class Harness:
    def __init__(self) -> None:
        self.now = 0.0
        self.sent: list[tuple[dict, Any]] = []
        self.later: list[tuple[float, Any]] = []
        self.d = Dispatcher(
            "ip1",
            lambda req, timeout, cb: self.sent.append((req, cb)),
            lambda dt, fn: self.later.append((dt, fn)),
            clock=lambda: self.now,
        )
        self.outcome: list = []

    def job(self, name: str = "canny") -> Job:
        j = Job(
            {"op": "process", "operator": name},
            f"{name} on image 1",
            self.now + 10.0,
            lambda data, job: self.outcome.append(("done", data, job.retried)),
            lambda r: self.outcome.append(("failed", r)),
        )
        self.d.submit(j)
        return j


def test_jobs_wait_until_the_server_is_ready():
    h = Harness()
    h.job()
    assert h.sent == []
    h.d.set_ready(100)
    assert len(h.sent) == 1
    h.sent[0][1](FakeReply(True, {"result": 1}))
    assert h.outcome == [("done", {"result": 1}, False)]


def test_a_job_lost_with_its_server_is_retried_once_on_the_next():
    h = Harness()
    h.d.set_ready(100)
    h.job("stall")
    h.d.server_down(100, "exited (killed by SIGKILL)")
    late = h.sent[0][1]
    h.d.set_state("configuring")
    assert len(h.sent) == 1  # not resent before the new server is configured
    h.d.set_ready(101)
    assert len(h.sent) == 2
    late(None)  # the dead server's request ends unanswered: ignored
    h.sent[1][1](FakeReply(True, {"ok": 1}))
    assert h.outcome == [("done", {"ok": 1}, True)]


def test_a_job_that_kills_its_server_twice_fails_with_the_reason():
    h = Harness()
    h.d.set_ready(100)
    h.job("crash")
    h.d.server_down(100, "exited (exit code 70)")
    h.d.set_ready(101)
    h.d.server_down(101, "exited (exit code 70)")
    assert h.outcome == [
        (
            "failed",
            "ip1 exited (exit code 70) while running crash on image 1, "
            "and again after its restart; not retried again",
        )
    ]


def test_an_unanswered_request_is_held_then_resent_or_counted_against_a_death():
    h = Harness()
    h.d.set_ready(100)
    h.job()
    h.sent[0][1](None)  # nobody answered
    assert len(h.later) == 1 and len(h.sent) == 1
    h.later.pop()[1]()  # the server is still the same and ready: send again
    assert len(h.sent) == 2
    h.sent[1][1](None)
    h.d.server_down(100, "lost its liveliness token")  # the watchdog's verdict arrives while held
    h.later.pop()[1]()
    assert len(h.sent) == 2
    h.d.set_ready(101)
    h.sent[2][1](FakeReply(False, error="operator 'canny' is not loaded"))
    assert h.outcome == [("failed", "ip1: operator 'canny' is not loaded")]


def test_waiting_jobs_time_out_with_what_they_waited_for():
    h = Harness()
    h.d.server_down(0, "exited")
    h.job()
    h.now = 11.0
    h.d.expire()
    assert h.outcome == [("failed", "timed out waiting for ip1 (restarting)")]


# ------------------------------------------------------------------ watchdog
class FakeProc:
    pids = iter(range(1000, 2000))

    def __init__(self) -> None:
        self.pid = next(self.pids)
        self.returncode: int | None = None
        self.killed = False

    def poll(self) -> int | None:
        return self.returncode

    def kill(self) -> None:
        self.killed, self.returncode = True, -9

    def send_signal(self, _sig: int) -> None:
        self.returncode = 0

    def wait(self, timeout: float | None = None) -> int:
        return self.returncode or 0


class Dog:
    def __init__(self) -> None:
        self.now = 0.0
        self.events: list = []
        self.procs: list[FakeProc] = []
        self.w = Watchdog(
            ["ip1"],
            self.spawn,
            lambda c: self.events.append(("up", c.pid)),
            lambda c, r: self.events.append(("down", c.pid, r)),
            lambda c: self.events.append(("probe", c.pid)),
            hang_timeout=3.0,
            start_timeout=10.0,
            clock=lambda: self.now,
        )

    def spawn(self, _name: str) -> FakeProc:
        self.procs.append(FakeProc())
        return self.procs[-1]


def test_up_on_the_first_heartbeat_of_the_new_pid_only():
    dog = Dog()
    dog.w.start()
    pid = dog.procs[0].pid
    dog.w.liveliness("recipe_ip1", True)
    dog.w.heartbeat("recipe_ip1", pid + 500)  # somebody else's (an old incarnation's) beat
    assert dog.events == [("probe", pid)]
    dog.w.heartbeat("recipe_ip1", pid)
    assert dog.events[-1] == ("up", pid)


def test_crash_hang_and_slow_start_are_restarted_with_back_off():
    dog = Dog()
    dog.w.start()
    c = dog.w.children["ip1"]
    dog.w.heartbeat("recipe_ip1", c.pid)
    dog.procs[-1].returncode = -11  # crash
    dog.w.tick()
    assert dog.events[-1] == ("down", dog.procs[0].pid, "exited (killed by SIGSEGV)")
    assert len(dog.procs) == 2 and c.restarts == 1  # restarted at once the first time
    dog.w.heartbeat("recipe_ip1", c.pid)
    dog.now = 3.5  # no heartbeat for 3.5 s: hung
    dog.w.tick()
    assert dog.procs[1].killed and "hung" in dog.events[-1][2]
    assert len(dog.procs) == 2  # second failure in a row: back-off before the next start
    dog.now = 4.1
    dog.w.tick()
    assert len(dog.procs) == 3
    dog.now = 15.0  # never came up
    dog.w.tick()
    assert dog.procs[2].killed and "did not come up" in dog.events[-1][2]
    dog.w.stop_all(0.1)
    assert all(p.returncode is not None for p in dog.procs)


def test_a_lost_token_takes_a_running_server_down():
    dog = Dog()
    dog.w.start()
    pid = dog.procs[0].pid
    dog.w.liveliness("recipe_ip1", False)  # the previous incarnation's token going: ignored while starting
    assert not dog.procs[0].killed
    dog.w.heartbeat("recipe_ip1", pid)
    dog.w.liveliness("recipe_ip1", False)
    assert dog.procs[0].killed and dog.events[-1] == ("down", pid, "lost its liveliness token")
