"""Action results a client missed are asked for (`act/<name>/get_result`), never lost."""

from __future__ import annotations

import threading
import time
from collections.abc import Iterator
from typing import Any

import pytest

from tcx import actions, keys
from tcx.actions import KEPT_RESULTS, ActionClient, ActionServer, GoalHandle
from tcx.bus import Bus
from tcx.messages import ActionResult
from tests.support import BusThread

MODULE, ACTION = "results_test", "work"


class Server:
    """An action server on its own session: `instant` goals end within their acceptance, the
    others `delay` s later (on the server's loop)."""

    def __init__(self) -> None:
        self.tb = BusThread("results-server")
        self.bus = self.tb.bus
        self.action = ActionServer(self.bus, MODULE, ACTION, self.on_goal, lambda h: h.cancelled())
        self.bus.declare_alive(MODULE)

    def on_goal(self, handle: GoalHandle) -> None:
        if handle.args.get("instant"):
            handle.succeed(n=handle.args["n"])
        else:
            self.bus.loop.call_later(handle.args["delay"], lambda: handle.succeed(n=handle.args["n"]))


@pytest.fixture()
def server(router) -> Iterator[Server]:
    s = Server()
    yield s
    s.tb.close()


def deaf_client(bus: Bus) -> ActionClient:
    """A client whose result subscription never got routed (as if subscribed too late): it only
    learns results by asking."""
    real = bus.subscribe

    def subscribe(key: str, *args: Any, **kw: Any) -> None:
        if key != keys.act(MODULE, ACTION, "result"):
            real(key, *args, **kw)

    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(bus, "subscribe", subscribe)
        return ActionClient(bus, MODULE, ACTION)


def send(client: ActionClient, args: dict[str, Any]) -> tuple[threading.Event, list[ActionResult]]:
    done, out = threading.Event(), []
    client.send_goal(args, lambda r: (out.append(r), done.set()))
    return done, out


def test_a_goal_that_ends_within_its_acceptance_reaches_a_client_not_yet_routed(server, test_bus):
    client = deaf_client(test_bus)
    assert client.wait_server(5.0)
    t0 = time.monotonic()
    done, out = send(client, {"instant": True, "n": 7})
    assert done.wait(3.0), "the result was lost"
    assert time.monotonic() - t0 < 1.0  # asked right after the acceptance, not at the next poll
    assert out[0].status == "succeeded" and out[0].data == {"n": 7}
    time.sleep(0.3)
    assert len(out) == 1 and not client.goals  # delivered once


def test_a_result_published_while_the_client_was_not_routed_is_asked_for(server, test_bus, monkeypatch):
    monkeypatch.setattr(actions, "POLL", 0.5)
    other = BusThread("results-other")  # a subscriber of results exists: "routed" says true
    try:
        ActionClient(other.bus, MODULE, ACTION)
        client = deaf_client(test_bus)
        client._subscribed -= actions.SETTLE  # subscriptions old enough to be taken as routed
        assert client.wait_server(5.0)
        assert server.bus.wait_routable(keys.act(MODULE, ACTION, "result"), 5.0)  # the other client's
        done, out = send(client, {"delay": 0.3, "n": 3})
        assert done.wait(5.0), "the result was lost"
        assert out[0].status == "succeeded" and out[0].data == {"n": 3}
        assert not client.goals
    finally:
        other.close()


def test_a_routed_client_gets_each_result_once(server, test_bus, monkeypatch):
    monkeypatch.setattr(actions, "POLL", 0.2)  # polls race the publication: still one result
    client = ActionClient(test_bus, MODULE, ACTION)
    assert client.wait_server(5.0)
    results: list[ActionResult] = []
    for i in range(5):
        client.send_goal({"delay": 0.05 * i, "n": i}, results.append)
        client.send_goal({"instant": True, "n": 10 + i}, results.append)
    deadline = time.monotonic() + 5.0
    while len(results) < 10 and time.monotonic() < deadline:
        time.sleep(0.05)
    time.sleep(0.5)
    assert sorted(r.data["n"] for r in results) == [0, 1, 2, 3, 4, 10, 11, 12, 13, 14]
    assert not client.goals


def test_get_result_answers_running_unknown_or_the_result_of_the_last_goals(server, test_bus):
    key = keys.act(MODULE, ACTION, "get_result")
    client = ActionClient(test_bus, MODULE, ACTION)
    done, out = send(client, {"delay": 0.5, "n": 1})
    time.sleep(0.2)
    (goal_id,) = server.action.goals
    assert test_bus.call(key, {"goal_id": goal_id}).data == {"goal_id": goal_id, "status": "running"}
    assert done.wait(3.0)
    reply = test_bus.call(key, {"goal_id": goal_id}).data
    assert reply == {"goal_id": goal_id, "status": "succeeded", "reason": "", "data": {"n": 1}}
    assert test_bus.call(key, {"goal_id": "nobody-1"}).data["status"] == "unknown"
    bad = test_bus.call(key, {"goal_id": 3})
    assert not bad.ok and "goal_id" in bad.error
    finished = threading.Event()

    def finish_many() -> None:  # on the server's loop, where its goals end
        for i in range(KEPT_RESULTS + 5):
            GoalHandle(f"g{i}", {}, server.action).fail("x")
        finished.set()

    server.bus.loop.post(finish_many)
    assert finished.wait(2.0)
    assert len(server.action.results) == KEPT_RESULTS  # only the last KEPT_RESULTS are kept
    assert test_bus.call(key, {"goal_id": goal_id}).data["status"] == "unknown"
    assert test_bus.call(key, {"goal_id": f"g{KEPT_RESULTS + 4}"}).data["status"] == "failed"
