"""The HLI watchdog: killed and hung modules come back, reconfigured, and it reports states."""

from __future__ import annotations

import json
import threading
import time

import pytest

from tcx import keys, topics
from tcx.bus import Unavailable
from tcx.messages import ModuleConfig, Status
from tcx.schema import plain
from tests.support import BusThread, rhino, wait_until

WATCHED = [
    "map_server",
    "base_server",
    "laser_server",
    "sonar_server",
    "camera_server",
    "pantilt_server",
    "buttons_server",
    "speech_server",
]


@pytest.fixture(scope="module")
def system():
    res = rhino("up", "--speed", "10", "--timeout", "30")
    if res.returncode != 0:
        rhino("down")
        pytest.fail(res.stderr)
    tb = BusThread("hli-test")
    # the HLI has seen every module once before the first kill (start-up under load is slow)
    wait_until(lambda: _all_up(tb.bus), 30, "the HLI to report every module up")
    yield tb.bus
    tb.close()
    rhino("down")


def _all_up(bus) -> bool:
    try:
        states = modules(bus)
    except Exception:  # not latched yet
        return False
    return all(states.get(n, {}).get("state") == "up" for n in WATCHED)


def _sonar_enabled(bus) -> bool | None:
    """The restarted sonar's `enabled` parameter; None while its service is not reachable yet."""
    try:
        return bus.call(keys.srv("sonar_server", "params"), {}).data["enabled"]
    except Unavailable:
        return None


def modules(bus) -> dict:
    return plain(bus.last(topics.MODULES).modules)


def pids_of(names: list[str]) -> dict[str, int]:
    st = json.loads(rhino("status", "--json").stdout)
    return {m["name"]: m["pid"] for m in st["modules"] if m["name"] in names}


def pid_of(name: str) -> int:
    return pids_of([name])[name]


def test_every_watched_module_killed_at_once_is_back_in_a_new_process(system):
    """All eight servers SIGKILLed by one `rhino kill`: the HLI restarts each of them at once
    (the 2 s target is measured, as HLI's last_restart_latency, not asserted: timing depends on
    load), and each runs in a new process."""
    wait_until(lambda: _all_up(system), 10, "every module up")
    before = {n: modules(system)[n]["restarts"] for n in WATCHED}
    old = pids_of(WATCHED)
    t0 = time.monotonic()
    assert rhino("kill", *WATCHED).returncode == 0

    def back() -> list[str]:
        states = modules(system)
        return [n for n in WATCHED if not (states[n]["restarts"] > before[n] and states[n]["state"] == "up")]

    wait_until(lambda: not back(), 20, "every module restarted")
    print(f"{len(WATCHED)} modules killed at once: all up again after {time.monotonic() - t0:.2f} s")
    new = pids_of(WATCHED)
    assert all(new[n] != old[n] for n in WATCHED), (old, new)


def test_a_hung_module_is_detected_and_restarted_whatever_heartbeats_others_forge_for_it(system):
    """While speech_server is stopped, another process publishes heartbeats in its name (on its
    own key with another pid, and on another module's key): the HLI believes none of them."""
    wait_until(lambda: modules(system)["speech_server"]["state"] == "up", 10, "speech_server up")
    before = modules(system)["speech_server"]["restarts"]
    t0 = time.monotonic()
    assert rhino("kill", "speech_server", "--signal", "STOP").returncode == 0
    forging = threading.Event()

    def forge() -> None:
        seq = 10**6
        while not forging.wait(0.2):
            seq += 1
            fake = Status(name="speech_server", seq=seq, state="running", pid=1, lag=0.0, uptime=9.0)
            system.send(topics.STATUS.of("speech_server"), fake)
            system.send(topics.STATUS.of("pantilt_server"), fake)

    forger = threading.Thread(target=forge, daemon=True)
    forger.start()
    try:
        wait_until(
            lambda: (
                modules(system)["speech_server"]["restarts"] > before
                and modules(system)["speech_server"]["state"] == "up"
            ),
            10,
            "restart of the hung module",
        )
    finally:
        forging.set()
        forger.join(1.0)
    took = time.monotonic() - t0
    # never before the 3 s heartbeat timeout; the upper bound leaves room for a slow start under load
    assert 3.0 <= took < 10.0, f"hang handled after {took:.2f} s (heartbeat timeout 3 s)"
    reply = system.call(keys.srv("speech_server", "say"), {"text": "I am back"})
    assert reply.ok


def test_a_restarted_module_gets_its_own_configuration_back_not_a_forged_one(system):
    """Another process publishes a configuration in sonar_server's name (on its own key with
    another pid) after the module's own: the HLI restores the module's own."""
    wait_until(lambda: modules(system)["sonar_server"]["state"] == "up", 10, "sonar_server up")
    assert (
        system.call(keys.srv("sonar_server", "params"), {"set": {"enabled": False}}).data["enabled"] is False
    )
    time.sleep(0.3)  # the HLI caches the published configuration
    hli: list[Status] = []
    system.on(topics.STATUS.of("hli"), lambda msg, _key: hli.append(msg))
    forged = ModuleConfig(module="sonar_server", config={"enabled": True}, pid=1)
    system.send(topics.CONFIG.of("sonar_server"), forged)
    wait_until(
        lambda: hli and (hli[-1].info or {}).get("configs_refused", {}).get("sonar_server"),
        5,
        "the HLI to refuse the forged configuration",
    )
    before = modules(system)["sonar_server"]["restarts"]
    assert rhino("kill", "sonar_server").returncode == 0
    wait_until(
        lambda: (
            modules(system)["sonar_server"]["restarts"] > before
            and modules(system)["sonar_server"]["state"] == "up"
        ),
        10,
        "restart",
    )
    wait_until(lambda: _sonar_enabled(system) is False, 5, "the sonar to be switched off again")


def test_a_restarted_hli_still_reconnects_a_module_configured_before_its_restart(system):
    """The HLI itself SIGKILLed: supervisord starts it again, and the new HLI still restarts and
    reconfigures a module whose configuration was set before its own restart."""
    wait_until(lambda: _all_up(system), 20, "every module up")
    assert (
        system.call(keys.srv("sonar_server", "params"), {"set": {"enabled": False}}).data["enabled"] is False
    )
    old = pid_of("hli")
    assert rhino("kill", "hli").returncode == 0
    wait_until(lambda: "hli" in system.alive_modules(0.3) and pid_of("hli") != old, 10, "the HLI back")
    wait_until(lambda: _all_up(system), 20, "the new HLI to see every module up")
    time.sleep(1.0)  # it asks the modules that are up for their configurations
    before = modules(system)["sonar_server"]["restarts"]
    assert rhino("kill", "sonar_server").returncode == 0
    wait_until(
        lambda: (
            modules(system)["sonar_server"]["restarts"] > before
            and modules(system)["sonar_server"]["state"] == "up"
        ),
        10,
        "restart",
    )
    wait_until(lambda: _sonar_enabled(system) is False, 5, "the sonar to be switched off again")
