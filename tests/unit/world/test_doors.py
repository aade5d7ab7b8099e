"""Doors move at a human pace and are physical obstacles: closed blocks, open lets through."""

from __future__ import annotations

import math

import pytest

from maps import b21
from tests.unit.world.driving import drive_to, settle

FRONT_OF_A120 = "name: t\nrobot: {pose: [10.6, 9.4, -90]}\n"


def test_doors_start_open_or_as_the_scenario_says(make_world):
    w = make_world("name: t\ndoors: {A-113: closed, A-120: 45}\n")
    angles = w.door_angles()
    assert angles["A-113"] == 0.0
    assert angles["A-120"] == pytest.approx(math.radians(45))
    assert all(a == pytest.approx(math.pi / 2) for d, a in angles.items() if d not in ("A-113", "A-120"))


def test_a_person_closes_a_door_at_human_speed(make_world, satd):
    w = make_world()
    w.set_door("A-120", "close")
    settle(w, 1.0)
    assert satd.door_state(w.door_angles()["A-120"]) == "ajar"
    assert w.door_angles()["A-120"] == pytest.approx(math.radians(45), abs=math.radians(3))
    settle(w, 1.5)
    assert w.door_angles()["A-120"] == 0.0
    moved = [e for e in w.drain_world_events() if e["kind"] == "door-moved"]
    assert moved == [
        {
            "t": pytest.approx(2.0, abs=0.02),
            "kind": "door-moved",
            "door": "A-120",
            "from": 90.0,
            "angle": 0.0,
            "state": "closed",
            "started": 0.0,
        }
    ]
    w.set_door("A-120", 30)
    settle(w, 1.0)
    assert w.door_angles()["A-120"] == pytest.approx(math.radians(30))
    with pytest.raises(KeyError):
        w.set_door("A-999", "open")
    with pytest.raises(ValueError):
        w.set_door("A-120", "wide")


def test_a_closed_door_blocks_the_doorway(make_world, satd):
    w = make_world(FRONT_OF_A120)
    w.set_door("A-120", "close")
    settle(w, 2.5)
    assert not drive_to(w, 10.6, 6.0, speed=b21.MAX_SPEED, timeout=10.0)  # a stubborn controller
    x, y, _ = w.truth_pose()
    assert satd.room_of(x, y) == "hallway"
    assert y > satd.doors["A-120"].hinge[1] + b21.RADIUS  # never through the 5 cm leaf
    assert w.collisions and w.collisions[0]["kind"] == "door" and w.collisions[0]["object"] == "A-120"
    assert w.bumpers()[0]
    assert w.door_angles()["A-120"] == 0.0  # the robot cannot push it open


def test_an_open_door_lets_the_robot_through(make_world, satd):
    w = make_world("name: t\nrobot: {pose: [10.6, 9.4, -90]}\ndoors: {A-120: closed}\n")
    w.set_door("A-120", "open")
    settle(w, 2.5)
    assert drive_to(w, 10.6, 6.0, speed=b21.MAX_SPEED, timeout=15.0)
    x, y, _ = w.truth_pose()
    assert satd.room_of(x, y) == "A-120"
    assert not w.collisions


def test_a_door_waits_while_the_robot_stands_in_its_way(make_world):
    # The robot stands in the doorway (inside the leaf's sweep); the person pauses on contact.
    w = make_world("name: t\nrobot: {pose: [10.45, 7.6, -90]}\n")
    w.set_door("A-120", "close")
    settle(w, 4.0)
    x, y, _ = w.truth_pose()
    assert (x, y) == pytest.approx((10.45, 7.6), abs=0.03)  # not shoved away
    assert 0.1 < w.door_angles()["A-120"] < math.pi / 2
    drive_to(w, 10.6, 10.0, speed=0.5, timeout=10.0)
    settle(w, 3.0)
    assert w.door_angles()["A-120"] == 0.0  # once out of the way, the person finishes
