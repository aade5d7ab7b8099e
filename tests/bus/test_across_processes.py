"""Publish/subscribe, request/reply, actions and latched state between real processes."""

from __future__ import annotations

import threading
import time

import pytest

from tcx import keys, topics
from tcx.actions import ActionClient
from tcx.bus import Unavailable
from tcx.messages import ButtonPress, Utterance
from tests.support import spawn, terminate, wait_until

WALL = {"RHINO_CLOCK": "wall"}


@pytest.fixture(scope="module")
def modules(router):
    procs = {
        name: spawn("-m", f"modules.{name}", env=WALL)
        for name in ("speech_server", "buttons_server", "map_server")
    }
    yield procs
    for p in procs.values():
        terminate(p)


def wait_alive(bus, names, timeout=15.0):
    wait_until(lambda: set(names) <= set(bus.alive_modules(0.3)), timeout, f"{names} alive")


def test_request_reply_and_publish_subscribe(modules, test_bus):
    wait_alive(test_bus, ["speech_server"])
    heard: list[Utterance] = []
    test_bus.subscribe(keys.data("speech_server", "utterance"), Utterance, lambda m, _k: heard.append(m))
    # the subscription reaches the speech server before the call that makes it speak
    assert test_bus.wait_routable(keys.srv("speech_server", "say"), 5.0)
    reply = test_bus.call(
        keys.srv("speech_server", "say"),
        {"text": "Please load the red letter", "act": {"act": "load", "item": "red-letter"}},
    )
    assert reply.ok and reply.data["seq"] >= 1
    wait_until(lambda: heard, 2.0, "the utterance to arrive")
    assert heard[0].text == "Please load the red letter" and heard[0].act == {
        "act": "load",
        "item": "red-letter",
    }


def test_bad_requests_get_a_reason_not_a_timeout(modules, test_bus):
    wait_alive(test_bus, ["speech_server"])
    t0 = time.monotonic()
    reply = test_bus.call(keys.srv("speech_server", "say"), {"text": ""})
    assert not reply.ok and "non-empty" in reply.error
    reply = test_bus.call(keys.srv("speech_server", "say"), {"nothing": 1})
    assert not reply.ok and "text" in reply.error
    assert time.monotonic() - t0 < 1.0


def test_a_service_nobody_serves_is_unavailable_at_once(modules, test_bus):
    t0 = time.monotonic()
    with pytest.raises(Unavailable):
        test_bus.call(keys.srv("nobody", "nothing"), {}, timeout=2.0)
    assert time.monotonic() - t0 < 1.5


def test_action_goal_accepted_then_succeeds_times_out_or_is_cancelled(modules, test_bus):
    wait_alive(test_bus, ["buttons_server"])
    client = ActionClient(test_bus, "buttons_server", "wait_press")
    results: dict[str, object] = {}
    done = threading.Event()

    def store(name):
        def on_result(res):
            results[name] = res
            if len(results) == 3:
                done.set()

        return on_result

    assert client.wait_server(5.0)
    client.send_goal({"colours": ["red"], "timeout": 30}, store("press"))
    client.send_goal({"colours": ["blue"], "timeout": 0.4}, store("timeout"))
    to_cancel = client.send_goal({"colours": ["green"], "timeout": 30}, store("cancel"))
    time.sleep(0.2)
    client.cancel(to_cancel)
    test_bus.publish(keys.HW_BUTTON_PRESS, ButtonPress(1.0, "yellow"))  # not what goal 1 waits for
    time.sleep(0.1)
    assert "press" not in results
    test_bus.publish(keys.HW_BUTTON_PRESS, ButtonPress(2.0, "red"))
    assert done.wait(5.0), results
    assert results["press"].status == "succeeded" and results["press"].data["colour"] == "red"
    assert results["timeout"].status == "failed" and results["timeout"].reason == "timeout"
    assert results["cancel"].status == "cancelled"


def test_a_press_made_since_the_asking_counts_for_a_controller_that_restarted(modules, test_bus):
    """The SRC died while somebody answered it: its new life asks with the time it first asked."""
    wait_alive(test_bus, ["buttons_server"])
    client = ActionClient(test_bus, "buttons_server", "wait_press")
    assert test_bus.wait_routable(keys.HW_BUTTON_PRESS, 5.0) and client.wait_server(5.0)
    test_bus.publish(keys.HW_BUTTON_PRESS, ButtonPress(50.0, "green"))
    time.sleep(0.3)
    results: list = []
    got = threading.Event()
    for since in (49.0, 51.0):
        client.send_goal(
            {"colours": [], "timeout": 0.5, "since": since}, lambda r: (results.append(r), got.set())
        )
        assert got.wait(5.0)
        got.clear()
    assert results[0].status == "succeeded" and results[0].data == {"colour": "green", "t": 50.0}
    assert (
        results[1].status == "failed" and results[1].reason == "timeout"
    )  # older than the asking: not an answer


def test_rejected_goal_reports_the_reason(modules, test_bus):
    wait_alive(test_bus, ["buttons_server"])
    client = ActionClient(test_bus, "buttons_server", "wait_press")
    got = threading.Event()
    res: list = []
    time.sleep(0.2)
    client.send_goal({"colours": ["purple"]}, lambda r: (res.append(r), got.set()))
    assert got.wait(3.0)
    assert res[0].status == "failed" and "purple" in res[0].reason


def test_a_late_joiner_obtains_latched_state(modules, test_bus):
    wait_alive(test_bus, ["map_server"])
    # the map was published long before this client asks
    assert test_bus.wait_routable(topics.MAP.key, 5.0, queryable=True)
    described = test_bus.last(topics.MAP)
    assert described.name == "a-wing" and len(described.walls) > 20


def test_map_query_selects_the_two_a120_desks(modules, test_bus):
    wait_alive(test_bus, ["map_server"])
    reply = test_bus.call(
        keys.srv("map_server", "query"), {"query": "select d where d.category = desk and d.room = A-120"}
    )
    assert reply.ok
    assert sorted(o["name"] for o in reply.data) == ["dieter-desk", "michael-desk"]
    bad = test_bus.call(keys.srv("map_server", "query"), {"query": "select where"})
    assert not bad.ok and "bad query" in bad.error
