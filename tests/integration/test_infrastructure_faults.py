"""Faults below the modules: the zenoh router and supervisord killed, time forged, the journal torn.

The book's Fig. 1.3 (a) deliveries on the whole system under supervisord, while the test
  1. publishes one forged `rhino/clock` reading (t = 1e12): every module ignores it;
  2. SIGKILLs the zenoh router mid-delivery: supervisord starts it again, the sessions
     reconnect by themselves, and a module killed afterwards (colli) is restarted by the HLI
     and rejoins;
  3. SIGKILLs supervisord mid-delivery: its children stop with it (no orphan), the keeper
     starts it again, the world resumes from its checkpoint and the SRC from its journal;
  4. SIGKILLs the SRC, tears its journal's write-ahead log and appends garbage to it; the
     restarted SRC reports what it lost and takes a new request under a fresh id;
and every request is delivered exactly once; `rhino down` leaves no process. Times are printed.
"""

from __future__ import annotations

import os
import signal
import time
from pathlib import Path

import pytest

from tcx import keys
from tcx.config import run_dir
from tcx.messages import Clock
from tcx.process import live_pids, pid_alive
from tests.integration.faults_support import CourierRun
from tests.integration.test_faults import FIG_1_3_A, REQUESTS, assert_delivered_exactly_once
from tests.support import rhino, wait_until

SPEED = 20


def pid_of(name: str) -> int | None:
    return live_pids(run_dir()).get(name)


def kill(name: str) -> tuple[int, float]:
    pid = pid_of(name)
    assert pid is not None, f"no {name} running"
    os.kill(pid, signal.SIGKILL)
    return pid, time.monotonic()


def modules_up(run: CourierRun) -> bool:
    try:
        return all(m["state"] == "up" for m in run.modules().values())
    except Exception:  # not latched (yet, or again)
        return False


def tear(journal: Path) -> int:
    """What a crash in the middle of a write leaves: the start of a frame at the end of the
    write-ahead log (here a copy of the last frame, cut short), then garbage. The frames
    before it were committed with fsync; the torn one was not acknowledged to anybody."""
    wal = journal.with_name(journal.name + "-wal")
    data = wal.read_bytes()
    page = int.from_bytes(data[8:12], "big")
    last = data[-(page + 24) :]
    with open(wal, "ab") as fh:
        fh.write(last[: 24 + page // 3] + b"\xff\xfe garbage \x00" * 40)
    return len(data)


@pytest.mark.slow  # four infrastructure faults in one run: 51 s of the 12-minute CI budget
def test_router_supervisord_and_src_killed_time_forged_journal_torn_every_request_once():
    run = CourierRun(FIG_1_3_A, SPEED)
    try:
        run.bus.publish(keys.CLOCK, Clock(1e12, SPEED, SPEED, time.time()))  # 1. forged time
        wait_until(lambda: run.events("pickup"), 200, "the red letter picked up", step=0.2)

        old, t_kill = kill("router")  # 2. the router, mid-delivery
        wait_until(lambda: (pid_of("router") or old) != old, 15, "a new router", step=0.05)
        router_back = time.monotonic() - t_kill
        wait_until(lambda: modules_up(run), 30, "every module up again", step=0.1)
        _pid, t_colli = kill("colli")
        wait_until(lambda: not modules_up(run), 10, "the HLI to see colli down", step=0.05)
        wait_until(lambda: modules_up(run), 30, "colli restarted and rejoined", step=0.05)
        colli_back = time.monotonic() - t_colli
        print(f"ROUTER back after {router_back:.2f} s; colli killed then: rejoined after {colli_back:.2f} s")

        wait_until(lambda: run.delivered(), 200, "the red letter delivered", step=0.2)
        sup = int((run_dir() / "supervisord.pid").read_text())
        t_sup = time.monotonic()
        os.kill(sup, signal.SIGKILL)  # 3. supervisord, while the green book is under way
        wait_until(lambda: not pid_alive(sup), 5, "supervisord gone")
        wait_until(
            lambda: set(live_pids(run_dir())) <= {"keeper"}, 10, "its children gone with it", step=0.05
        )
        orphans_gone = time.monotonic() - t_sup
        wait_until(lambda: modules_up(run) and pid_of("world"), 90, "the next generation up", step=0.2)
        print(
            f"SUPERVISORD killed: children gone after {orphans_gone:.2f} s, all up again after "
            f"{time.monotonic() - t_sup:.1f} s"
        )
        run.wait_delivered(len(REQUESTS), wall=300)
        assert_delivered_exactly_once(run, REQUESTS)

        journal = run_dir() / "src_agent.journal"  # 4. the SRC, and its journal torn
        kill("src_agent")
        torn = tear(journal)
        wait_until(lambda: run.harness.src("state") is not None, 60, "the SRC back", step=0.2)
        damaged = [e for e in run.harness.src("trace", []) if e["kind"] == "journal-damaged"]
        reply = run.bus.call(
            keys.srv("src_agent", "request"), {"item": "blue-folder", "to": "jan-desk", "at": "meeting-table"}
        )
        print(f"JOURNAL torn at {torn} bytes: {damaged}; new request {reply.data}")
        assert damaged and reply.ok and reply.data["id"] == "r3"  # never an id handed out before
        final = {r["id"]: r["status"] for r in run.harness.src("requests", [])}
        assert final["r1"] == final["r2"] == "delivered"  # nothing acknowledged was lost
        assert run.delivered() == {rid: 1 for rid in REQUESTS}  # and nothing delivered twice
    finally:
        run.close()
    assert not live_pids(run_dir()), live_pids(run_dir())
    assert "not up" in rhino("down").stderr
