"""Run-time parameters of a real module process are checked before they are applied.

`srv/params {set: {max_speed: "fast"}}` used to be stored as given and then broke every velocity
command of base_server (a TypeError per control cycle); `srv/restore` with a config that is not
a map answered an internal error or nothing useful. Both must be refused with the reason, and the
module must go on answering, beating and relaying commands.
"""

from __future__ import annotations

import threading

import pytest

from tcx import keys
from tcx.messages import Status, Velocity
from tests.support import spawn, terminate, wait_until

WALL = {"RHINO_CLOCK": "wall"}
PARAMS = keys.srv("base_server", "params")
CMD_VEL = keys.data("base_server", "cmd_vel")


@pytest.fixture()
def base_server(router, test_bus):
    proc = spawn("-m", "modules.base_server", env=WALL)
    wait_until(lambda: "base_server" in test_bus.alive_modules(0.3), 15.0, "base_server alive")
    yield proc
    terminate(proc)


def test_a_wrong_parameter_is_refused_and_base_server_goes_on(base_server, test_bus):
    beats: list[int] = []
    commands: list[Velocity] = []
    got_command = threading.Event()
    test_bus.subscribe(keys.status("base_server"), Status, lambda m, _k: beats.append(m.seq))
    test_bus.subscribe(keys.HW_BASE_CMD, Velocity, lambda m, _k: (commands.append(m), got_command.set()))
    wait_until(lambda: beats, 5.0, "a heartbeat of base_server")

    reply = test_bus.call(PARAMS, {"set": {"max_speed": "fast"}})
    assert not reply.ok, "a string max_speed was accepted"
    assert "max_speed" in reply.error and "'fast'" in reply.error and "number" in reply.error, reply.error

    # all or nothing: a valid value in the same call is not applied either
    reply = test_bus.call(PARAMS, {"set": {"max_turn_rate": 1.0, "max_speed": float("nan")}})
    assert not reply.ok and "max_speed" in reply.error, reply.error
    params = test_bus.call(PARAMS, {})
    assert params.ok and params.data["max_speed"] == 0.95 and params.data["max_turn_rate"] > 1.5

    # it still answers, relays (and clips) commands, and beats
    assert test_bus.call(PARAMS, {"set": {"max_speed": 0.5}}).data["max_speed"] == 0.5
    seen = len(beats)
    test_bus.publish(CMD_VEL, Velocity(2.0, 0.0))
    assert got_command.wait(5.0), "base_server relayed no command after the refused set"
    assert commands[0].v == pytest.approx(0.5)
    wait_until(lambda: len(beats) >= seen + 2, 5.0, "two more heartbeats of base_server")
    assert beats == sorted(beats)
    assert base_server.poll() is None


def test_the_schema_can_be_read(base_server, test_bus):
    reply = test_bus.call(PARAMS, {"describe": True})
    assert reply.ok, reply.error
    max_speed = reply.data["max_speed"]
    assert isinstance(max_speed, dict), f"describe answered the values, not the schema: {reply.data}"
    assert max_speed["type"] == "number" and max_speed["min"] == 0.0 and max_speed["max"] == 0.95
    assert max_speed["value"] == 0.95 and max_speed["doc"]


def test_a_restore_config_that_is_not_a_map_is_refused(base_server, test_bus):
    for config in ([1, 2], "travel_mode=office", 3):
        reply = test_bus.call(keys.srv("base_server", "restore"), {"config": config})
        assert not reply.ok, config
        assert "config must be a map" in reply.error, reply.error
    assert test_bus.call(keys.srv("base_server", "restore"), {"config": {}}).ok
    assert base_server.poll() is None
