"""Every topic is declared once, with its schema; sending the wrong message type is refused."""

from __future__ import annotations

import pathlib
import re

import pytest

from tcx import topics
from tcx.bus import Bus
from tcx.codec import decode, encode
from tcx.messages import DoorState, ModuleState, ModuleStates, PoseEstimate, Velocity
from tcx.schema import plain

ROOT = pathlib.Path(__file__).resolve().parents[3]
PRODUCT = ("tcx", "modules", "world", "src_agent", "rhino_cli", "maps", "maildrop")


def test_each_key_is_declared_once():
    keys = [t.key for t in topics.ALL]
    assert len(keys) == len(set(keys)) and len(keys) >= 35


def test_no_bus_key_is_spelled_out_outside_keys_and_topics():
    literal = re.compile(r"""["']rhino/""")
    found = [
        f"{path.relative_to(ROOT)}:{n}"
        for package in PRODUCT
        for path in (ROOT / package).rglob("*.py")
        if path.name not in ("keys.py", "topics.py", "fluent_table.py")  # the table's docstring example
        for n, line in enumerate(path.read_text().splitlines(), 1)
        if literal.search(line)
    ]
    assert not found, found


def test_families_are_made_concrete_and_named_back():
    door = topics.DOOR.of("A-120")
    assert door.key == "rhino/door_estimator/door/A-120" and door.schema is topics.DOOR.schema
    assert topics.DOOR.name_of(door.key) == "A-120"
    with pytest.raises(ValueError):
        topics.POSE.of("x")


class Recorder:
    """Stands in for the bus under `Bus.send`: what would be published or latched."""

    def __init__(self) -> None:
        self.sent: list[tuple[str, str]] = []

    def latch(self, key: str, msg: object) -> None:
        self.sent.append(("latch", key))

    def publish(self, key: str, msg: object) -> None:
        self.sent.append(("publish", key))


def test_send_refuses_a_message_of_another_schema_and_latches_latched_topics():
    rec = Recorder()
    pose = PoseEstimate(1.0, 1.0, 2.0, 0.0, [0.0] * 9, 0.1, 1, 100, [], True)
    Bus.send(rec, topics.POSE, pose)
    Bus.send(rec, topics.CMD_VEL, Velocity(0.1, 0.0))
    assert rec.sent == [("latch", topics.POSE.key), ("publish", topics.CMD_VEL.key)]
    with pytest.raises(TypeError):
        Bus.send(rec, topics.POSE, Velocity(0.1, 0.0))
    door = DoorState(1.0, "A-120", 0.0, "closed", 0.99, True)
    with pytest.raises(ValueError):  # a family: one of its topics is meant
        Bus.send(rec, topics.DOOR, door)


def test_nested_schemas_travel_and_are_checked():
    states = ModuleStates({"colli": ModuleState("up", True, 1, 0.5)})
    back = decode(encode(states), ModuleStates)
    assert back == states and plain(back)["modules"]["colli"]["state"] == "up"
