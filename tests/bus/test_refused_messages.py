"""A handler's ValueError is bad input, counted and logged once (hostile-input review, defect 3).

Every bad `rhino/hw/buttons/light` message (the world's `set_button_light` raises ValueError for
an unknown colour) logged a full traceback through the loop, and counted as a loop error.
"""

from __future__ import annotations

import logging
import time

import pytest

from tcx.messages import ButtonLight
from tests.support import BusThread, wait_until

KEY = "rhino/refused_test/light"
BUG = "rhino/refused_test/bug"
LIGHTS = ("red", "blue")
WILDCARDS = ("rhino/**", "rhino/refused_test/*", "rhino/refused_test/li$*")


def set_light(msg: ButtonLight, _key: str) -> None:
    """Like the world's button panel: a schema-valid message with values it does not know."""
    if msg.colour not in LIGHTS:
        raise ValueError(f"unknown button {msg.colour!r} (expected one of: {', '.join(LIGHTS)})")


def buggy(_msg: ButtonLight, _key: str) -> None:
    raise ZeroDivisionError("a bug in the handler")


@pytest.fixture()
def server(router):
    tb = BusThread("refused")
    yield tb.bus
    tb.close()


def test_bad_values_are_counted_and_logged_once_without_a_traceback(server, test_bus, caplog):
    caplog.set_level(logging.WARNING)
    server.subscribe(KEY, ButtonLight, set_light)
    server.subscribe(BUG, ButtonLight, buggy)
    assert test_bus.wait_routable(KEY, 5.0) and test_bus.wait_routable(BUG, 5.0)
    for i in range(20):
        test_bus.publish(KEY, ButtonLight(f"colour-{i}", "on"))
    test_bus.publish(KEY, ButtonLight("red", "on"))
    wait_until(lambda: server.malformed[KEY] >= 20, 5.0, "20 refused messages counted")
    time.sleep(0.2)
    assert server.malformed[KEY] == 20
    assert server.loop.errors == 0
    mine = [r for r in caplog.records if KEY in r.getMessage()]
    assert len(mine) == 1 and "unknown button" in mine[0].getMessage(), [r.getMessage() for r in mine]
    assert not any(r.exc_info for r in caplog.records), "a traceback was logged"
    # any other exception is a bug: it keeps its traceback and counts as a loop error
    test_bus.publish(BUG, ButtonLight("red", "on"))
    wait_until(lambda: server.loop.errors == 1, 5.0, "the bug counted as a loop error")
    assert any(r.exc_info and r.exc_info[0] is ZeroDivisionError for r in caplog.records)
    assert server.malformed[BUG] == 0


def test_a_put_on_a_wildcard_key_reaches_no_handler_and_is_counted(server, test_bus):
    """`put("rhino/**")` would reach every subscriber below it, past the router's access rules
    (they match the keys a rule includes); a module takes only samples of concrete keys."""
    heard: list[tuple[str, str]] = []
    server.subscribe(KEY, ButtonLight, lambda m, k: heard.append((m.colour, k)))
    server.subscribe(KEY, ButtonLight, lambda m, k: heard.append((m.colour, k)), latest=True)
    server.subscribe("rhino/refused_test/*", ButtonLight, lambda m, k: heard.append((m.colour, k)))
    assert test_bus.wait_routable(KEY, 5.0)
    for wildcard in WILDCARDS:
        test_bus.publish(wildcard, ButtonLight("red", "on"))
    test_bus.publish(KEY, ButtonLight("blue", "on"))
    wait_until(lambda: len(heard) >= 3, 5.0, "the concrete put heard by all three subscriptions")
    time.sleep(0.2)
    assert heard == [("blue", KEY)] * 3
    assert [server.malformed[w] for w in WILDCARDS] == [3, 3, 3]
