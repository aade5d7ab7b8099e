"""Garbage on every key a module listens to never kills it, and is counted.

Each test checks, itself, that the modules it sent garbage to are still there afterwards
(liveliness token, a service answered, a fresh heartbeat), so each means something run alone.
"""

from __future__ import annotations

import json
import threading
import time

import msgpack
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tcx import keys
from tcx.bus import Bus
from tcx.messages import Status
from tcx.schema import REGISTRY
from tests.support import BusThread, rhino, wait_until

TOPICS = [
    keys.CLOCK,
    keys.HW_BASE_CMD,
    keys.HW_PANTILT_CMD,
    keys.HW_BUTTON_LIGHT,
    keys.HW_SPEECH,
    keys.data("base_server", "cmd_vel"),
    keys.HW_ODOMETRY,
    keys.HW_BUMPERS,
    keys.HW_BATTERY,
    f"{keys.HW_LASER}/front",
    f"{keys.HW_LASER}/rear",
    keys.HW_SONAR,
    keys.HW_BUTTON_PRESS,
    keys.HW_PANTILT_STATE,
    # what the navigation skills listen to
    keys.data("laser_server", "scan"),
    keys.data("sonar_server", "scan"),
    keys.data("base_server", "odometry"),
    keys.data("base_server", "bumpers"),
    keys.data("localization", "pose"),
    keys.data("planner", "replan"),
    keys.data("door_estimator", "door/A-120"),
    keys.act("colli", "goto", "feedback"),
    keys.act("colli", "goto", "result"),
]
MODULES = [
    "world",
    "map_server",
    "base_server",
    "laser_server",
    "sonar_server",
    "camera_server",
    "pantilt_server",
    "buttons_server",
    "speech_server",
    "localization",
    "door_estimator",
    "planner",
    "colli",
    "active_localization",
]
SERVICES = [
    keys.HW_CAMERA_GRAB,
    keys.srv("world", "door"),
    keys.srv("map_server", "query"),
    keys.srv("map_server", "grid"),
    keys.srv("map_server", "pose"),
    keys.srv("camera_server", "grab"),
    keys.srv("camera_server", "image"),
    keys.srv("pantilt_server", "point"),
    keys.srv("buttons_server", "light"),
    keys.srv("speech_server", "say"),
    keys.act("buttons_server", "wait_press", "goal"),
    keys.srv("base_server", "params"),
    keys.srv("localization", "set_pose"),
    keys.srv("localization", "global"),
    keys.srv("localization", "restore"),
    keys.srv("door_estimator", "register"),
    keys.srv("door_estimator", "unregister"),
    keys.srv("door_estimator", "restore"),
    keys.srv("planner", "plan"),
    keys.srv("planner", "cost"),
    keys.srv("colli", "set_travel_mode"),
    keys.srv("colli", "stop"),
    keys.srv("colli", "restore"),
    keys.act("colli", "goto", "goal"),
    keys.act("colli", "goto", "cancel"),
    keys.act("active_localization", "localize", "goal"),
    keys.act("active_localization", "localize", "cancel"),
]

plain = (
    st.none()
    | st.booleans()
    | st.integers(-(2**63), 2**63 - 1)
    | st.floats()
    | st.text(max_size=12)
    | st.binary(max_size=16)
)
values = st.recursive(
    plain,
    lambda c: st.lists(c, max_size=3) | st.dictionaries(st.text(max_size=6), c, max_size=3),
    max_leaves=10,
)
schema_shaped = st.builds(
    lambda kind, fields: msgpack.packb({"_k": kind, "_v": 1, **fields}, use_bin_type=True),
    st.sampled_from(sorted(REGISTRY)),
    st.dictionaries(
        st.sampled_from(["t", "v", "w", "x", "ranges", "args", "colour", "text", "odom", "data"]),
        values,
        max_size=6,
    ),
)
call_shaped = st.builds(
    lambda args: msgpack.packb({"_k": "call", "_v": 1, "args": args}, use_bin_type=True),
    st.dictionaries(
        st.sampled_from(
            [
                "query",
                "text",
                "act",
                "width",
                "height",
                "id",
                "room",
                "state",
                "pan",
                "colour",
                "set",
                "name",
                "x",
                "y",
                "theta",
                "start",
                "goal",
                "via",
                "from",
                "to",
                "doors",
                "client",
                "mode",
                "config",
            ]
        ),
        values,
        max_size=4,
    ),
)
garbage = (
    st.binary(max_size=200)
    | st.builds(lambda v: msgpack.packb(v, use_bin_type=True), values)
    | schema_shaped
    | call_shaped
)


@pytest.fixture(scope="module")
def system_bus():
    res = rhino("up", "--speed", "10", "--timeout", "30")
    if res.returncode != 0:
        rhino("down")
        pytest.fail(res.stderr)
    tb = BusThread("garbage")
    yield tb.bus
    tb.close()
    rhino("down")


class Heartbeats:
    """The last heartbeat of every module and when it came (wall monotonic s)."""

    def __init__(self, bus: Bus) -> None:
        self.lock = threading.Lock()
        self.last: dict[str, tuple[float, Status]] = {}
        bus.subscribe(keys.STATUS_ALL, Status, self.on_status)

    def on_status(self, msg: Status, _key: str) -> None:
        with self.lock:
            self.last[msg.name] = (time.monotonic(), msg)

    def malformed(self, names: list[str]) -> dict[str, int]:
        with self.lock:
            return {n: self.last[n][1].malformed if n in self.last else 0 for n in names}

    def running_since(self, names: list[str], since: float) -> bool:
        with self.lock:
            return all(
                n in self.last and self.last[n][0] > since and self.last[n][1].state == "running"
                for n in names
            )


@pytest.fixture(scope="module")
def heartbeats(system_bus) -> Heartbeats:
    return Heartbeats(system_bus)


def assert_alive_and_answering(bus: Bus, beats: Heartbeats, names: list[str], since: float) -> None:
    """Each of `names` still has its liveliness token, answers a service call (through its
    loop) and has sent a heartbeat in state running since `since`."""
    seen: list[set[str]] = [set()]

    def all_alive() -> bool:  # the bus may still be draining the flood it just sent: ask again
        seen.append(set(bus.alive_modules(1.0)))
        return set(names) <= seen[-1]

    try:
        wait_until(all_alive, 10.0, "every liveliness token")
    except AssertionError:
        raise AssertionError(f"no liveliness token: {sorted(set(names) - seen[-1])}") from None
    for name in names:
        reply = bus.call(keys.srv(name, "params"), {}, timeout=5.0)
        assert reply.ok, (name, reply.error)
    wait_until(lambda: beats.running_since(names, since), 5.0, f"a heartbeat of each of {names}")


def test_garbage_on_topics_and_services(system_bus, heartbeats):
    fuzzed: set[str] = set()

    @settings(max_examples=150, deadline=None)
    @given(payload=garbage, topic=st.sampled_from(TOPICS), service=st.sampled_from(SERVICES))
    def send(payload, topic, service):
        system_bus.publish_raw(topic, payload)
        list(system_bus.session.get(service, payload=payload, timeout=0.3))
        fuzzed.add(service)

    send()
    # every module listens to one of TOPICS (the clock at least) or serves one of SERVICES
    assert fuzzed, "no garbage was sent"
    assert_alive_and_answering(system_bus, heartbeats, MODULES, time.monotonic())


def test_every_module_survived_and_counted(system_bus, heartbeats):
    since = time.monotonic()
    bad = [b"\xc1", msgpack.packb({"_k": "velocity", "_v": 1, "v": "fast"}), msgpack.packb([1, 2])]

    def dose() -> bool:  # garbage of its own on every topic (again while the counts are not in)
        for topic in TOPICS:
            system_bus.wait_routable(topic, 5.0)
            for payload in bad:
                system_bus.publish_raw(topic, payload)
        return False

    listeners = [
        "world",
        "base_server",
        "laser_server",
        "sonar_server",
        "buttons_server",
        "pantilt_server",
        "localization",
        "door_estimator",
        "planner",
        "colli",
        "active_localization",
    ]
    dose()
    try:
        wait_until(
            lambda: all(heartbeats.malformed(listeners).values()) or dose(), 15.0, "the counts", step=0.5
        )
    except AssertionError:
        raise AssertionError(f"garbage not counted: {heartbeats.malformed(listeners)}") from None
    status = {m["name"]: m for m in json.loads(rhino("status", "--json").stdout)["modules"]}
    for name in MODULES:
        m = status[name]
        assert m["alive"] and m["process"] == "RUNNING" and m["state"] == "running", m
    assert_alive_and_answering(system_bus, heartbeats, MODULES, since)
    # still working: the map server answers, the world's clock advances
    reply = system_bus.call(
        keys.srv("map_server", "query"), {"query": "select d where d.category = desk and d.room = A-120"}
    )
    assert reply.ok and len(reply.data) == 2
    t1 = json.loads(rhino("bus", "echo", keys.CLOCK, "--count", "1", "--timeout", "5").stdout)["msg"]["t"]
    wait_until(
        lambda: (
            json.loads(rhino("bus", "echo", keys.CLOCK, "--count", "1", "--timeout", "5").stdout)["msg"]["t"]
            > t1
        ),
        15,
        "sim time to advance",
    )
