"""Expensive services run on worker threads behind bounded queues (hostile-input review, defect 2).

Four parallel planner queries with 20 via-points each kept the planner's loop busy for more than
3 s, so the HLI, which kills a module whose heartbeat is 3 s late, killed it as hung.
"""

from __future__ import annotations

import random
import threading
import time
from typing import Any

import pytest

from maps.satd import SatdMap
from modules.planner.navfn import NavGrid, PlannerParams
from tcx import keys
from tcx.bus import Deferred
from tcx.messages import DoorState, Replan, Status
from tests.support import BusThread, spawn, terminate, wait_until

WALL = {"RHINO_CLOCK": "wall"}
SLOW = "rhino/admission_test/srv/slow"


def _spin(seconds: float) -> None:
    """Compute (holding the GIL as Python code does) rather than sleep."""
    end = time.perf_counter() + seconds
    while time.perf_counter() < end:
        pass


def _max_gap(stamps: list[float], t0: float, t1: float) -> float:
    inside = [t0, *(t for t in stamps if t0 < t < t1), t1]
    return max(b - a for a, b in zip(inside, inside[1:]))


def test_a_full_worker_answers_busy_at_once_while_the_loop_goes_on(router, test_bus):
    server = BusThread("admission")
    try:
        bus = server.bus
        ticks: list[float] = []
        bus.loop.call_every(0.1, lambda: ticks.append(time.monotonic()))
        state = {"n": 0}

        def slow(args: dict[str, Any]) -> Any:
            _spin(0.8)
            return bus.on_loop(lambda: state["n"] + args["n"])  # loop-owned state, read on the loop

        def later(args: dict[str, Any]) -> Deferred:
            pending = Deferred()
            bus.on_loop(lambda: bus.loop.call_later(0.1, lambda: pending.resolve(args["n"] * 2)))
            return pending

        bus.serve(SLOW, slow, worker="slow", queue=1)
        bus.serve("rhino/admission_test/srv/later", later, worker="slow")
        assert test_bus.wait_routable(SLOW, 5.0)
        replies: dict[int, Any] = {}
        answered: dict[int, float] = {}

        def ask(n: int) -> None:
            replies[n] = test_bus.call(SLOW, {"n": n}, timeout=10.0)
            answered[n] = time.monotonic()

        t0 = time.monotonic()
        first = threading.Thread(target=ask, args=(0,))
        first.start()
        time.sleep(0.3)  # the worker has taken the first request: the queue holds one more
        others = [threading.Thread(target=ask, args=(n,)) for n in (1, 2, 3)]
        for t in others:
            t.start()
        for t in (first, *others):
            t.join(10.0)
        t1 = time.monotonic()
        ok = sorted(n for n, r in replies.items() if r.ok)
        busy = sorted(n for n, r in replies.items() if not r.ok)
        assert 0 in ok and len(ok) == 2 and len(busy) == 2, replies
        for n in busy:
            assert replies[n].error.startswith("busy: ") and "limit 1" in replies[n].error
            assert answered[n] - t0 < 0.3 + 0.5  # at once, not after the queue
        assert all(replies[n].data == n for n in ok)
        assert bus.busy[SLOW] == 2
        assert _max_gap(ticks, t0, t1) < 0.5  # the loop ran its timer throughout
        deferred = test_bus.call("rhino/admission_test/srv/later", {"n": 21}, timeout=5.0)
        assert deferred.ok and deferred.data == 42
    finally:
        server.close()


def _via_points(seed: int, n: int = 20) -> list[list[float]]:
    grid = NavGrid(SatdMap.load("a-wing"), PlannerParams(resolution=0.1))
    rng = random.Random(seed)
    out: list[list[float]] = []
    while len(out) < n + 2:
        x, y = rng.uniform(1.0, 29.0), rng.uniform(1.0, 20.0)
        if grid.is_free(x, y):
            out.append([round(x, 2), round(y, 2)])
    return out


@pytest.fixture(scope="module")
def planner(router):
    proc = spawn("-m", "modules.planner", env=WALL)
    yield proc
    terminate(proc)


def test_the_planner_keeps_its_heartbeat_during_four_parallel_20_via_plans(planner, test_bus):
    wait_until(lambda: "planner" in test_bus.alive_modules(0.3), 15.0, "planner alive")
    beats: list[float] = []
    lags: list[float] = []  # how late the planner's loop ran each heartbeat timer (its own measure)

    def on_status(msg: Status, _key: str) -> None:
        beats.append(time.monotonic())
        lags.append(msg.lag)

    test_bus.subscribe(keys.status("planner"), Status, on_status)
    wait_until(lambda: len(beats) >= 2, 5.0, "planner heartbeats")
    queries = [_via_points(seed) for seed in range(4)]
    replies: list[Any] = []

    def ask(points: list[list[float]]) -> None:
        args = {"start": points[0], "goal": points[1], "via": points[2:]}
        replies.append(test_bus.call(keys.srv("planner", "plan"), args, timeout=60.0))

    threads = [threading.Thread(target=ask, args=(q,)) for q in queries]
    t0 = time.monotonic()
    for t in threads:
        t.start()
    for t in threads:
        t.join(60.0)
    t1 = time.monotonic()
    assert len(replies) == 4 and all(r.ok for r in replies), [r.error for r in replies]
    gap = _max_gap(beats, t0, t1)
    gaps = [round(b - a, 2) for a, b in zip(beats, beats[1:])]
    assert gap <= 1.5, f"heartbeat gap {gap:.2f} s during {t1 - t0:.1f} s of planning: {gaps}, lags {lags}"
    print(f"\nplanner: 4 parallel 20-via plans in {t1 - t0:.1f} s, heartbeat gap at most {gap:.2f} s")
    cost = test_bus.call(keys.srv("planner", "cost"), {"from": queries[0][0], "to": queries[0][1:3]})
    assert cost.ok and len(cost.data["costs"]) == 2


def test_the_planner_workers_plan_with_the_door_beliefs_of_the_loop(planner, test_bus):
    """The beliefs change on the loop; the plan and cost workers pick them up at their next request."""
    wait_until(lambda: "planner" in test_bus.alive_modules(0.3), 15.0, "planner alive")
    satd = SatdMap.load("a-wing")
    inside = list(satd.resolve_pose("michael-desk")[:2])  # in A-120
    outside = list(satd.resolve_pose("meeting-table")[:2])  # in A-111, across the hallway
    replans: list[Replan] = []
    test_bus.subscribe(keys.data("planner", "replan"), Replan, lambda m, _k: replans.append(m))
    plan = keys.srv("planner", "plan")
    cost = keys.srv("planner", "cost")
    door = keys.data("door_estimator", "door/A-120")
    # the planner answers a call only after the replan subscription has reached it
    assert test_bus.wait_routable(plan, 5.0) and test_bus.wait_routable(door, 5.0)
    assert test_bus.call(plan, {"start": inside, "goal": outside}).data["reachable"]
    assert test_bus.call(cost, {"from": inside, "to": [outside]}).data["costs"][0] is not None
    test_bus.publish(door, DoorState(1.0, "A-120", 0.0, "closed", 0.99, True))
    wait_until(lambda: replans, 3.0, "a replan")
    closed = test_bus.call(plan, {"start": inside, "goal": outside}).data
    assert not closed["reachable"] and closed["doors"] == {"A-120": "closed"}
    assert test_bus.call(cost, {"from": inside, "to": [outside]}).data["costs"] == [None]
    test_bus.publish(door, DoorState(2.0, "A-120", 1.57, "open", 0.99, True))
    wait_until(lambda: len(replans) >= 2, 3.0, "a second replan")
    assert test_bus.call(plan, {"start": inside, "goal": outside}).data["reachable"]
