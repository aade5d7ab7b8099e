"""Fixtures for the world tests: the A-wing and museum maps (loaded once), worlds from scenario text."""

from __future__ import annotations

from collections.abc import Callable

import pytest

from maps.satd import SatdMap
from world.scenario import parse_scenario
from world.sim import World


@pytest.fixture(scope="session")
def satd() -> SatdMap:
    return SatdMap.load("a-wing")


@pytest.fixture(scope="session")
def museum() -> SatdMap:
    return SatdMap.load("museum")


@pytest.fixture()
def make_world(satd: SatdMap) -> Callable[..., World]:
    """make_world(yaml_text=None, seed=0): a World for a scenario given as text."""

    def make(text: str | None = None, seed: int = 0) -> World:
        scenario = parse_scenario(text, "<test>", satd) if text else None
        return World(satd, scenario, seed=seed)

    return make
