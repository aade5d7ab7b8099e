"""Scenario events fire once, at their time or when their condition first holds."""

from __future__ import annotations

import math

import pytest

from tests.unit.world.driving import drive_to, hold_command, settle
from world.scenario import KillAction, MailAction, RequestAction

SCENARIO = """
name: events
clock: "11:59"
robot: {pose: [10.6, 10.6, 90]}
items:
  - {id: red-letter, kind: letter, color: red, at: meeting-table}
events:
  - at: 0
    mail: {from: wolfram@a-wing.local, subject: Delivery, body: "Bring the red letter"}
  - {at: "12:00", request: {item: red-letter, to: michael-desk, before: "12:30", from: wolfram}}
  - {when: {robot_in: A-111}, door: A-120, state: closed}
  - {when: {robot_near: meeting-table}, battery: 0.5}
  - {when: {event: pickup}, move_item: {id: red-letter, to: jan-desk}}
  - {at: 120, kill: colli}
"""


def test_timed_and_conditional_events(make_world):
    w = make_world(SCENARIO)
    first = w.drain_external_events()
    assert [type(e.action) for e in first] == [MailAction]  # at 0 fires on construction
    assert first[0].action.body == "Bring the red letter" and first[0].action.to == "rhino@a-wing.local"
    settle(w, 59.0)
    assert w.drain_external_events() == []
    settle(w, 1.05)
    (req,) = w.drain_external_events()
    assert isinstance(req.action, RequestAction) and req.action.deadline == pytest.approx(31 * 60)
    assert req.as_dict()["kind"] == "request" and req.as_dict()["before"] == "12:30:00"
    assert w.door_angles()["A-120"] == pytest.approx(math.pi / 2)
    assert drive_to(w, 10.6, 14.5, timeout=20.0)  # into A-111
    settle(w, 2.5)
    assert w.door_angles()["A-120"] == 0.0
    assert w.battery()[0] > 0.9
    assert drive_to(w, 10.4, 16.6, timeout=20.0)  # to the meeting table
    assert w.battery()[0] == pytest.approx(0.5, abs=1e-3)
    w.notify_event("pickup")
    w.step(0.05)
    assert w.items()["red-letter"] == "jan-desk"
    settle(w, 120 - w.t + 0.1)
    (kill,) = w.drain_external_events()
    assert kill.action == KillAction("colli") and kill.external
    assert w.events.pending == 0
    kinds = {e["kind"] for e in w.drain_world_events()}
    assert {"door-moved", "item-moved"} <= kinds


def test_clock_of_day_follows_the_scenario_clock(make_world):
    w = make_world('name: t\nclock: "23:59:30"\n')
    assert w.clock_of_day() == "23:59:30"
    settle(w, 45.0)
    assert w.clock_of_day() == "00:00:15"
    assert w.clock_of_day(0.0) == "23:59:30"
    assert w.truth()["clock"] == "00:00:15"


def test_truth_snapshot(make_world):
    w = make_world(
        "name: t\nrobot: {pose: [20.0, 10.6, 90]}\n"
        "items:\n  - {id: a, kind: book, color: blue, at: jan-desk}\n"
    )
    hold_command(w, 0.5, 0.0, 2.0)
    snap = w.truth()
    assert snap["t"] == pytest.approx(2.0)
    assert snap["pose"][2] == pytest.approx(90.0)
    assert snap["velocity"][0] == pytest.approx(0.5)
    assert snap["items"] == {"a": "jan-desk"} and snap["collisions"] == 0
    assert snap["distance"] == pytest.approx(0.5 * 2.0 - 0.5 * 0.5 / 0.6 * 0.5, abs=0.02)
    assert snap["doors"]["A-113"] == 90.0 and snap["room"] == "hallway"
    assert set(snap["battery"]) == {"level", "charging"}
