"""Maps for the search tests: the A-wing, and a small two-room map cheap enough to build viewpoints on."""

from __future__ import annotations

import functools

import pytest

from maps.satd import SatdMap
from src_agent.search.space import SearchSpace

# Two rooms south and north of a hallway, one doorway each at x = 4; a desk in S-1, a shelf in N-1.
TINY = {
    "name": "tiny",
    "bounds": [0.0, 0.0, 8.0, 10.0],
    "outer_wall": 0.2,
    "room_wall": 0.15,
    "doorway_width": 1.0,
    "door_open_deg": 60,
    "door_closed_deg": 10,
    "approach_distance": 0.6,
    "mail_domain": "tiny.local",
    "robot_mail": "rhino@tiny.local",
    "robot_start": {"room": "S-1", "pose": [6.0, 2.0, 90]},
    "hallway": {
        "name": "hallway",
        "interior_y": [4.2, 5.8],
        "south_wall_y": [4.0, 4.2],
        "north_wall_y": [5.8, 6.0],
    },
    "rooms": [
        {"name": "S-1", "side": "south", "x": [0.0, 8.0], "door_x": 4.0, "role": "office", "p_open": 0.9},
        {"name": "N-1", "side": "north", "x": [0.0, 8.0], "door_x": 4.0, "role": "office", "p_open": 0.9},
    ],
    "furniture": [
        {"name": "desk", "category": "desk", "room": "S-1", "pose": [2.0, 2.0, 0], "size": [1.4, 0.7, 0.75]},
        {
            "name": "shelf",
            "category": "shelf",
            "room": "N-1",
            "pose": [4.0, 9.55, -90],
            "size": [2.0, 0.4, 2.0],
        },
    ],
    "places": [],
    "people": [],
}


@functools.cache
def awing() -> SatdMap:
    return SatdMap.load("a-wing")


@functools.cache
def awing_space() -> SearchSpace:
    return SearchSpace.from_map(awing())


@functools.cache
def tiny() -> SatdMap:
    return SatdMap(TINY, source="tiny")


@pytest.fixture()
def satd() -> SatdMap:
    return awing()


@pytest.fixture()
def space() -> SearchSpace:
    return awing_space()
