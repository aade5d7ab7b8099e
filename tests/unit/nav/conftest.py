"""Fixtures shared by the navigation tests: the A-wing map and its planner."""

from __future__ import annotations

import pytest

from maps.satd import SatdMap
from modules.planner.navfn import Planner


@pytest.fixture(scope="session")
def satd() -> SatdMap:
    return SatdMap.load("a-wing")


@pytest.fixture()
def planner(satd: SatdMap) -> Planner:
    return Planner(satd)
