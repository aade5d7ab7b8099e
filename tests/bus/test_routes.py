"""Route readiness: zenoh's matching status instead of sleeps (Bus.wait_routable / when_routable)."""

from __future__ import annotations

import threading
import time

import pytest

import tcx.bus
from tcx import keys
from tcx.bus import ROUTE_WAIT, Bus, Unavailable, is_service_key
from tcx.loop import EventLoop
from tests.support import BusThread, spawn, terminate

SRV = "rhino/routes_test/srv/echo"
DATA = "rhino/routes_test/data"
# Another process that, after `delay` s, subscribes to DATA and serves SRV until killed.
PEER = f"""
import sys, time
from tcx.bus import Bus
from tcx.messages import Velocity
time.sleep(float(sys.argv[1]))
bus = Bus("routes_peer")
bus.serve({SRV!r}, lambda args: args)
bus.subscribe({DATA!r}, Velocity, lambda m, k: None)
bus.declare_alive("routes_peer")
bus.loop.run()
"""


@pytest.fixture()
def peer_later(router):
    proc = spawn("-c", PEER, "1.5")
    yield proc
    terminate(proc)


@pytest.fixture(scope="module")
def peer(router):
    proc = spawn("-c", PEER, "0")
    yield proc
    terminate(proc)


def test_service_and_data_keys_are_told_apart_by_the_conventions_of_keys():
    assert is_service_key(keys.srv("colli", "stop"))
    assert all(is_service_key(keys.act("colli", "goto", p)) for p in ("goal", "cancel", "get_result"))
    assert not is_service_key(keys.act("colli", "goto", "result"))
    assert not is_service_key(keys.data("base_server", "odometry")) and not is_service_key(keys.CLOCK)
    assert not hasattr(tcx.bus, "WARM_UP")  # no guessed warm-up any more


def test_nothing_is_routable_without_a_peer_and_the_wait_ends_at_its_timeout(router, test_bus):
    t0 = time.monotonic()
    assert not test_bus.wait_routable("rhino/routes_test/nobody", 0.3)
    assert not test_bus.wait_routable("rhino/routes_test/srv/nobody", 0.3)
    took = time.monotonic() - t0
    assert 0.55 <= took < 1.5, took
    assert not test_bus.routable("rhino/routes_test/nobody")


def test_wait_routable_returns_once_the_subscriber_and_queryable_of_another_process_appear(
    peer_later, test_bus
):
    assert not test_bus.routable(DATA) and not test_bus.routable(SRV)
    t0 = time.monotonic()
    assert test_bus.wait_routable(DATA, 20.0)  # a data key: a subscriber
    assert test_bus.wait_routable(SRV, 20.0)  # a service key: a queryable
    assert time.monotonic() - t0 >= 1.0  # it did wait: the peer declares after 1.5 s
    assert test_bus.call(SRV, {"x": 1}).data == {"x": 1}  # and the route is good
    fired: list[tuple[bool, str]] = []
    done = threading.Event()
    test_bus.when_routable(
        SRV, lambda ok: (fired.append((ok, threading.current_thread().name)), done.set()), 1.0
    )
    assert done.wait(2.0) and fired[0][0] is True
    assert fired[0][1] != threading.current_thread().name  # on the bus's loop


def test_when_routable_calls_back_on_the_loop_when_the_route_appears_or_with_false_on_timeout(
    peer_later, test_bus
):
    got: dict[str, bool] = {}
    done = threading.Event()

    def on(name: str):
        def fn(ok: bool) -> None:
            got[name] = ok
            if len(got) == 2:
                done.set()

        return fn

    t0 = time.monotonic()
    test_bus.when_routable(SRV, on("srv"), 20.0)
    test_bus.when_routable("rhino/routes_test/srv/nobody", on("nobody"), 0.5)
    assert done.wait(25.0), got
    assert got == {"srv": True, "nobody": False}
    assert time.monotonic() - t0 >= 1.0


def test_a_call_right_after_opening_a_session_reaches_a_service_that_exists(peer, test_bus):
    assert test_bus.wait_routable(SRV, 20.0)  # the peer is up
    for i in range(5):  # fresh sessions: each learns the routes after it opened
        loop = EventLoop(f"fresh{i}")
        bus = Bus(f"fresh{i}", loop)
        th = threading.Thread(target=loop.run, daemon=True)
        th.start()
        try:
            t0 = time.monotonic()
            assert bus.call(SRV, {"i": i}, timeout=2.0).data == {"i": i}
            assert time.monotonic() - t0 < ROUTE_WAIT
            replies: list = []
            got = threading.Event()
            bus.call_async(SRV, {"j": i}, lambda r, replies=replies, got=got: (replies.append(r), got.set()))
            assert got.wait(3.0) and replies[0] is not None and replies[0].data == {"j": i}
        finally:
            loop.stop()
            th.join(1.0)
            bus.close()


def test_a_service_nobody_serves_is_unavailable_after_the_route_wait_not_the_timeout(router):
    tb = BusThread("fresh-unavailable")  # a session that just opened
    try:
        t0 = time.monotonic()
        with pytest.raises(Unavailable, match="no route"):
            tb.bus.call("rhino/routes_test/srv/nobody", {}, timeout=10.0)
        assert time.monotonic() - t0 < ROUTE_WAIT + 0.5
        replies: list = []
        got = threading.Event()
        tb.bus.call_async("rhino/routes_test/srv/nobody", {}, lambda r: (replies.append(r), got.set()), 10.0)
        assert got.wait(ROUTE_WAIT + 1.0) and replies == [None]
    finally:
        tb.close()


def test_the_routes_followed_are_bounded_and_a_dropped_one_comes_back_when_asked(peer, test_bus, monkeypatch):
    monkeypatch.setattr(tcx.bus, "MAX_ROUTES", 4)
    assert test_bus.wait_routable(SRV, 20.0)
    for i in range(10):
        test_bus.routable(f"rhino/routes_test/srv/other{i}")
    assert len(test_bus._routes) <= 4
    assert (SRV, True) not in test_bus._routes  # the oldest went
    assert test_bus.wait_routable(SRV, 5.0) and test_bus.call(SRV, {"back": 1}).data == {"back": 1}
