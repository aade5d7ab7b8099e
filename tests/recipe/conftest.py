"""Fixtures for Recipe's process tests: a camera stand-in and a running capture server."""

from __future__ import annotations

import subprocess
from collections.abc import Iterator
from typing import Any

import pytest

from tcx import keys
from tcx.bus import Bus
from tcx.messages import Reply
from tests.recipe.camera import CameraStandIn
from tests.support import BusThread, spawn, terminate, wait_until

WALL = {"RHINO_CLOCK": "wall"}


def call(bus: Bus, service: str, args: dict[str, Any] | None = None, timeout: float = 10.0) -> Reply:
    return bus.call(keys.srv("recipe", service), args or {}, timeout=timeout)


def ok(bus: Bus, service: str, args: dict[str, Any] | None = None, timeout: float = 10.0) -> Any:
    reply = call(bus, service, args, timeout)
    assert reply.ok, f"{service} {args}: {reply.error}"
    return reply.data


def server_info(bus: Bus, server: str) -> dict[str, Any]:
    return ok(bus, "config")["servers"][server]


def start_capture(bus: Bus, *sets: str) -> subprocess.Popen:
    """A capture server process (it starts its processing servers); returns once all are ready."""
    args = ["-m", "modules.recipe.capture"]
    for s in sets:
        args += ["--set", s]
    proc = spawn(*args, env=WALL)
    wait_until(lambda: "recipe" in bus.alive_modules(0.3), 15.0, "the capture server to come up")
    wait_until(
        lambda: all(s["dispatch"]["state"] == "ready" for s in ok(bus, "config")["servers"].values()),
        15.0,
        "the processing servers to be ready",
    )
    return proc


@pytest.fixture(scope="module")
def camera(router, recipe_bus) -> CameraStandIn:
    return CameraStandIn(recipe_bus)


@pytest.fixture(scope="module")
def recipe_bus(router) -> Iterator[Bus]:
    """The test's side of the bus for a whole test module (the camera stand-in serves on it)."""
    tb = BusThread("recipe-test")
    yield tb.bus
    tb.close()


@pytest.fixture(scope="module")
def recipe(camera, recipe_bus) -> Iterator[subprocess.Popen]:
    proc = start_capture(recipe_bus, "servers=[ip1, ip2]", "hang_timeout=2.5")
    yield proc
    terminate(proc)
