"""Services bound their arguments and their per-argument caches (hostile-input review, defect 1).

A camera grab of any size used to be rendered (4000x4000: 4 s on the world's loop) and its
per-size constants kept for ever (~15 MB per size); the map server kept every grid height it was
asked for (3000 heights: 191 -> 737 MiB).
"""

from __future__ import annotations

import time
from pathlib import Path

import pytest

from maps.satd import SatdMap
from tcx import keys
from tests.support import spawn, terminate, wait_until
from world.sim import World

WALL = {"RHINO_CLOCK": "wall"}


def rss_mib(pid: int) -> float:
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 1024
    raise AssertionError(f"no VmRSS for pid {pid}")


@pytest.fixture(scope="module")
def satd() -> SatdMap:
    return SatdMap.load("a-wing")


def test_the_camera_refuses_sizes_beyond_its_limits_and_keeps_few_sizes(satd):
    world = World(satd, seed=1)
    t0 = time.monotonic()
    for width, height in ((2000, 1500), (1281, 960), (320, 0), (8, 6)):
        with pytest.raises(ValueError, match=r"1280.*960"):
            world.grab_image(width, height)
    assert time.monotonic() - t0 < 0.5  # refused, not rendered
    for i in range(10):  # ten distinct sizes
        assert world.grab_image(160 + 8 * i, 120 + 6 * i, colour=False).shape == (120 + 6 * i, 160 + 8 * i)
    assert len(world._camera._geo) <= 4


@pytest.fixture(scope="module")
def servers(router):
    procs = {
        name: spawn("-m", name, env=WALL) for name in ("world", "modules.map_server", "modules.camera_server")
    }
    yield procs
    for p in procs.values():
        terminate(p)


def test_grabs_of_unsupported_sizes_are_refused_at_once_naming_the_limits(servers, test_bus):
    wait_until(
        lambda: {"world", "camera_server"} <= set(test_bus.alive_modules(0.3)), 20.0, "world, camera_server"
    )
    good = test_bus.call(keys.HW_CAMERA_GRAB, {"width": 320, "height": 240}, timeout=10.0)
    assert good.ok, good.error
    assert len(good.data["data"]) == 320 * 240 * 3 and good.data["hw_id"] >= 1
    t0 = time.monotonic()
    huge = test_bus.call(keys.HW_CAMERA_GRAB, {"width": 4000, "height": 4000}, timeout=2.0)
    assert not huge.ok and "width 16..1280, height 12..960" in huge.error, huge.error
    nan = test_bus.call(keys.HW_CAMERA_GRAB, {"width": float("nan"), "height": 240}, timeout=2.0)
    assert not nan.ok and "integers" in nan.error
    assert time.monotonic() - t0 < 1.0
    served = test_bus.call(keys.srv("camera_server", "grab"), {"width": 4000, "height": 4000}, timeout=2.0)
    assert not served.ok and "unsupported size 4000x4000" in served.error and "640x480" in served.error


def test_the_map_server_bounds_grid_heights_and_the_grids_it_keeps(servers, test_bus):
    wait_until(lambda: "map_server" in test_bus.alive_modules(0.3), 15.0, "map_server alive")
    grid = keys.srv("map_server", "grid")
    assert test_bus.call(grid, {"height": 0.3, "resolution": 0.02}).ok  # warm up
    pid = servers["modules.map_server"].pid
    before = rss_mib(pid)
    for i in range(400):  # ~200 kB each at 0.02 m: 80 MB if every one were kept
        reply = test_bus.call(grid, {"height": 0.1 + i * 0.005, "resolution": 0.02})
        assert reply.ok, reply.error
    grown = rss_mib(pid) - before
    assert grown < 30.0, f"map_server grew by {grown:.0f} MiB over 400 distinct heights"
    for bad in ({"height": 1e6}, {"height": -0.1}, {"height": float("nan")}, {"height": "1"}):
        reply = test_bus.call(grid, bad)
        assert not reply.ok and "height" in reply.error, (bad, reply.error)
    assert "between 0 and 3 m" in test_bus.call(grid, {"height": 50.0}).error
