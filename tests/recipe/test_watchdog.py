"""The capture server as watchdog: a processing server killed mid-request, a poison request, a hang.

Real processes: the capture server (`python -m modules.recipe.capture`) starts recipe_ip1 and
recipe_ip2 itself; the camera is a stand-in on the test bus rendering A-111 with
`world.camera.CameraRenderer`. Policy under test: a request whose server dies is retried once,
on the restarted and reconfigured server; a second death fails it with the reason.
"""

from __future__ import annotations

import os
import signal
import threading
import time

from tcx import keys
from tests.recipe.conftest import call, ok, server_info
from tests.support import wait_until


def test_killed_mid_request_is_restarted_reconfigured_and_the_request_retried(recipe, recipe_bus):
    bus = recipe_bus
    ok(bus, "load_module", {"server": "ip1", "module": "edges"})
    ok(bus, "load_module", {"server": "ip1", "module": "faults"})
    image = ok(bus, "grab", {"width": 320, "height": 240})["image"]
    before = server_info(bus, "ip1")
    replies: list = []
    t0 = time.monotonic()
    thread = threading.Thread(
        target=lambda: replies.append(
            call(
                bus,
                "process",
                {"server": "ip1", "image": image, "operator": "stall", "params": {"seconds": 1.0}},
                timeout=15,
            )
        )
    )
    thread.start()
    time.sleep(0.4)  # the stall is running on ip1 now
    os.kill(before["pid"], signal.SIGKILL)
    thread.join(15)
    reply = replies[0]
    after = server_info(bus, "ip1")
    assert reply.ok, reply.error
    assert reply.data["retried"] is True and reply.data["result"] == {"stalled": 1.0}
    assert after["pid"] != before["pid"] and after["restarts"] == before["restarts"] + 1
    assert "SIGKILL" in after["last_failure"] or "liveliness" in after["last_failure"]
    assert after["modules"] == ["edges", "faults"]
    took = time.monotonic() - t0
    print(
        f"\nSIGKILL mid-request: answered after {took:.2f} s = 0.4 s stalled "
        f"+ {took - 1.4:.2f} s restart and reload + 1.0 s retried stall"
    )
    # its operator modules were loaded again: a later request that needs them succeeds without a load
    canny = ok(bus, "process", {"server": "ip1", "image": image, "operator": "canny"})
    assert canny["retried"] is False and canny["result"]["edge_pixels"] > 500


def test_a_request_that_crashes_its_server_twice_fails_cleanly(recipe, recipe_bus):
    bus = recipe_bus
    ok(bus, "load_module", {"server": "ip2", "module": "faults"})
    ok(bus, "load_module", {"server": "ip2", "module": "edges"})
    image = ok(bus, "grab")["image"]
    before = server_info(bus, "ip2")
    reply = call(bus, "process", {"server": "ip2", "image": image, "operator": "crash"}, timeout=15)
    assert not reply.ok
    assert "exit code 70" in reply.error or "liveliness" in reply.error
    assert "not retried again" in reply.error
    wait_until(lambda: server_info(bus, "ip2")["dispatch"]["state"] == "ready", 10, "ip2 ready again")
    after = server_info(bus, "ip2")
    assert after["restarts"] == before["restarts"] + 2
    assert ok(bus, "process", {"server": "ip2", "image": image, "operator": "sobel"})["done"]
    # the other server was not disturbed
    assert server_info(bus, "ip1")["dispatch"]["state"] == "ready"


def test_a_hung_server_is_killed_and_restarted(recipe, recipe_bus):
    bus = recipe_bus
    ok(bus, "load_module", {"server": "ip2", "module": "faults"})
    image = ok(bus, "grab")["image"]
    before = server_info(bus, "ip2")
    t0 = time.monotonic()
    reply = call(
        bus,
        "process",
        {"server": "ip2", "image": image, "operator": "stall", "params": {"seconds": 60}, "timeout": 40},
        timeout=45,
    )
    took = time.monotonic() - t0
    assert not reply.ok and "hung" in reply.error and "not retried again" in reply.error, reply.error
    assert took < 20, f"two hangs of 2.5 s (+ one restart) should be caught within 20 s, took {took:.1f}"
    print(f"\nhung twice: failed cleanly after {took:.1f} s (hang timeout 2.5 s)")
    wait_until(lambda: server_info(bus, "ip2")["dispatch"]["state"] == "ready", 10, "ip2 ready again")
    assert server_info(bus, "ip2")["restarts"] == before["restarts"] + 2
    assert ok(bus, "process", {"server": "ip2", "image": image, "operator": "sobel"})["done"]


def test_requests_to_a_restarting_server_wait_for_it(recipe, recipe_bus):
    bus = recipe_bus
    ok(bus, "load_module", {"server": "ip1", "module": "edges"})
    image = ok(bus, "grab")["image"]
    os.kill(server_info(bus, "ip1")["pid"], signal.SIGKILL)
    time.sleep(0.05)
    reply = ok(
        bus, "process", {"server": "ip1", "image": image, "operator": "canny", "timeout": 20}, timeout=25
    )
    assert reply["result"]["edge_pixels"] > 500
    assert "edges" in server_info(bus, "ip1")["modules"]  # loaded again before the request ran


def test_the_configuration_is_published_and_restored(recipe, recipe_bus):
    """What the HLI keeps for a capture server it restarts: the operator modules per server."""
    from tcx import topics

    bus = recipe_bus
    ok(bus, "load_module", {"server": "ip2", "module": "blobs"})
    latched = bus.last(topics.CONFIG.of("recipe"))
    assert latched.module == "recipe" and "blobs" in latched.config["modules"]["ip2"]
    ok(bus, "unload_module", {"server": "ip2", "module": "blobs"})
    assert bus.call(keys.srv("recipe", "restore"), {"config": latched.config}).ok
    wait_until(lambda: "blobs" in server_info(bus, "ip2")["modules"], 5.0, "blobs loaded again on ip2")
    assert not bus.call(keys.srv("recipe", "restore"), {"config": {"modules": 3}}).ok
