"""Fixtures for Recipe's unit tests: the A-wing map and a camera renderer."""

from __future__ import annotations

import math

import pytest

from maps.satd import SatdMap
from world.camera import CameraRenderer


@pytest.fixture(scope="session")
def satd() -> SatdMap:
    return SatdMap.load("a-wing")


@pytest.fixture(scope="module")
def renderer(satd: SatdMap) -> CameraRenderer:
    return CameraRenderer(satd, seed=7)


@pytest.fixture(scope="session")
def doors(satd: SatdMap) -> dict[str, float]:
    return {name: math.pi / 2 for name in satd.doors}
