"""The museum map (book §6.2, MINERVA): 23 exhibits, 77 tour pairs, pillars and rope barriers the
lasers miss, every exhibit reachable; malformed exhibit sections are clear MapErrors."""

from __future__ import annotations

import copy
import math
from typing import Any

import numpy as np
import pytest
import yaml

from maps.raycast import Segments
from maps.satd import LASER_HEIGHT, MAP_DIR, SONAR_HEIGHT, MapError, SatdMap
from modules.colli.controller import hidden_obstacles
from src_agent.tours.validate import unreachable, unreachable_exhibits
from world.sensors import Laser, Sonar

M = SatdMap.load("museum")
RAW: dict[str, Any] = yaml.safe_load((MAP_DIR / "museum.yaml").read_text())


def variant(**changes: Any) -> dict[str, Any]:
    data = copy.deepcopy(RAW)
    data.update(changes)
    return data


def test_the_book_numbers_23_exhibits_and_77_pairs() -> None:
    assert len(M.exhibits) == 23 and len(M.tour_pairs) == 77
    assert all(len(p) == 2 and p <= set(M.exhibits) for p in M.tour_pairs)
    assert set().union(*M.tour_pairs) == set(M.exhibits)
    topics = {e.topic for e in M.exhibits.values()}
    assert topics == {"steam-engines", "electricity", "communication", "transport", "computing"}
    for a in M.exhibits.values():  # every pair of the same topic fits together
        for b in M.exhibits.values():
            if a.name < b.name and a.topic == b.topic:
                assert frozenset((a.name, b.name)) in M.tour_pairs
    assert all(30 <= e.talk_s <= 90 for e in M.exhibits.values())


def test_presentation_poses_face_their_exhibits_and_resolve_by_name() -> None:
    for e in M.exhibits.values():
        x, y, th = e.presentation
        assert math.cos(math.atan2(e.pose[1] - y, e.pose[0] - x) - th) > 0.99, e.name
        assert M.resolve_pose(e.name) == e.presentation
        assert M.region_at(*e.pose) is not None
    objects = {o["name"]: o for o in M.objects()}
    assert (
        objects["eniac-panel"]["category"] == "exhibit" and objects["eniac-panel"]["room"] == "east-gallery"
    )
    assert objects["watt-engine"]["topic"] == "steam-engines"


def test_the_museum_around_the_exhibits() -> None:
    x0, y0, x1, y1 = M.bounds
    assert (x1 - x0, y1 - y0) == (40.0, 25.0)
    assert M.hallway.name == "exhibition-hall" and M.hallway.y1 - M.hallway.y0 > 15
    assert len(M.rooms) == 2 and all(r.side == "north" and r.p_open >= 0.95 for r in M.rooms.values())
    assert M.doorway_width >= 1.5
    pillars = [f for f in M.furniture.values() if f.category == "pillar"]
    assert len(pillars) == 6 and all(f.room == "exhibition-hall" for f in pillars)
    assert {p.role for p in M.places.values()} >= {"charger", "central-area"}
    sx, sy, _ = M.robot_start
    cx, cy, _ = M.places["charger"].pose
    assert math.hypot(sx - cx, sy - cy) < 1.5
    assert M.people == {} and M.robot_mail == "minerva@museum.local"


def test_rope_barriers_are_seen_by_the_sonars_not_by_the_lasers() -> None:
    barriers = [b for b in M.boxes() if b.kind == "barrier"]
    assert len(barriers) >= 4
    for b in barriers:
        assert (b.z0, b.z1) == pytest.approx((0.8, 0.95))
        assert b.seen_at(SONAR_HEIGHT) and not b.seen_at(LASER_HEIGHT)
    pillar = next(b for b in M.boxes() if b.kind == "pillar")
    assert pillar.seen_at(LASER_HEIGHT) and pillar.seen_at(SONAR_HEIGHT)
    res = 0.05
    rope = M.furniture["rope-steam-engines"]
    r, c = int(rope.pose[1] / res), int(rope.pose[0] / res)
    assert M.occupancy_grid(SONAR_HEIGHT, res)[r, c] and not M.occupancy_grid(LASER_HEIGHT, res)[r, c]
    x0, y0, x1, y1 = rope.footprint()  # the collision avoidance adds them from the map (virtual sensor)
    pts = hidden_obstacles(M)
    assert ((pts[:, 0] >= x0) & (pts[:, 0] <= x1) & (pts[:, 1] >= y0) & (pts[:, 1] <= y1)).any()


def test_in_front_of_the_locomotive_the_laser_reads_the_engine_and_the_sonar_the_rope() -> None:
    pose = M.exhibits["john-bull-locomotive"].presentation  # facing south, the rope 0.83 m ahead
    laser = Laser(M, np.random.default_rng(0))
    ahead = laser.scan(pose, Segments.empty(), noise=False)[int(np.argmin(np.abs(laser.angles)))]
    sonar = Sonar(M, np.random.default_rng(0)).scan(pose, Segments.empty(), np.zeros(0, dtype=bool))
    assert ahead == pytest.approx(1.6, abs=0.01)  # under the rope to the plinth at y 2.2
    assert sonar[0] == pytest.approx(0.825, abs=0.02)  # the rope at y 2.975


def test_every_exhibit_the_central_area_and_the_charger_are_reachable_from_the_start() -> None:
    assert unreachable_exhibits(M) == []
    assert unreachable(M, ["central-area", "charger"]) == []


def test_a_walled_in_presentation_pose_is_reported_by_name() -> None:
    px, py, _ = M.exhibits["television"].presentation
    ring = [  # four 2 m high boards around the pose, 1.2 m inside: free space nobody can get to
        {"pose": [px, py - 0.65, 90], "size": [1.4, 0.1, 2.0]},
        {"pose": [px, py + 0.65, 90], "size": [1.4, 0.1, 2.0]},
        {"pose": [px - 0.65, py, 0], "size": [1.4, 0.1, 2.0]},
        {"pose": [px + 0.65, py, 0], "size": [1.4, 0.1, 2.0]},
    ]
    boards = [
        {"name": f"board-{k}", "category": "board", "room": "west-gallery", **b} for k, b in enumerate(ring)
    ]
    walled = SatdMap(variant(furniture=RAW["furniture"] + boards), source="walled")
    assert unreachable_exhibits(walled) == ["television"]


def _exhibit(template: str = "bicycle", **changes: Any) -> dict[str, Any]:
    """A copy of an exhibit entry; by default a new one ("ufo") on free floor in the hall."""
    e = copy.deepcopy(next(e for e in RAW["exhibits"] if e["name"] == template))
    if template == "bicycle":
        e.update(name="ufo", pose=[20.0, 8.0], presentation=[21.5, 8.0, 180])
    e.update(changes)
    return e


@pytest.mark.parametrize(
    ("change", "message"),
    [
        (lambda d: d["tour_pairs"].append(["watt-engine", "mona-lisa"]), "unknown exhibit 'mona-lisa'"),
        (lambda d: d["tour_pairs"].append(["watt-engine", "watt-engine"]), "itself"),
        (lambda d: d["tour_pairs"].append(["newcomen-engine", "watt-engine"]), "duplicate"),
        (lambda d: d["tour_pairs"].append(["watt-engine", "newcomen-engine"]), "duplicate"),
        (lambda d: d["exhibits"].append(_exhibit("model-t")), "model-t: duplicate exhibit name"),
        (lambda d: d["exhibits"].append(_exhibit(name="pillar-1")), "pillar-1: the name is already"),
        (lambda d: d["exhibits"].append(_exhibit(name="charger")), "charger: the name is already a place"),
        (lambda d: d["exhibits"].append(_exhibit(pose=[45.0, 3.0])), "ufo: its position.*outside the map"),
        (
            lambda d: d["exhibits"].append(_exhibit(presentation=[20.0, 26.0, -90])),
            "ufo: its presentation pose.*outside the map",
        ),
        (
            lambda d: d["exhibits"].append(_exhibit(presentation=[20.0, 16.9, -90])),
            "ufo: its presentation pose.*inside wall hallway-north",
        ),
        (
            lambda d: d["exhibits"].append(_exhibit(pose=[20.0, 5.5])),
            "ufo: its position.*inside pillar pillar-2",
        ),
        (
            lambda d: d["exhibits"].append(_exhibit(presentation=[20.0, 11.5, -90])),
            "ufo: its presentation pose.*inside pillar pillar-5",
        ),
        (
            lambda d: d["exhibits"].append(_exhibit(presentation=[4.7, 2.75, 90])),
            "ufo: its presentation pose.*inside barrier rope-steam-engines",
        ),
        (
            lambda d: d["exhibits"].append(_exhibit(pose=[38.2, 8.0])),
            "ufo: its position.*inside exhibit model-t",
        ),
        (lambda d: d["exhibits"].append(_exhibit(presentation=[21.5, 8.0, 0])), "ufo: .*does not face"),
        (lambda d: d["exhibits"].append(_exhibit(talk_s=-5)), "ufo: talk_s"),
        (lambda d: d["tour_pairs"].remove(["bicycle", "wright-engine"]), None),
    ],
)
def test_malformed_exhibit_sections_are_map_errors_naming_the_entry(change: Any, message: str | None) -> None:
    data = variant()
    change(data)
    if message is None:  # removing one pair of four leaves the bicycle paired: still a good map
        assert len(SatdMap(data).tour_pairs) == 76
        return
    with pytest.raises(MapError, match=message):
        SatdMap(data)


def test_an_exhibit_in_no_pair_is_named() -> None:
    data = variant()
    data["exhibits"].append(_exhibit())
    with pytest.raises(MapError, match="in no pair: ufo"):
        SatdMap(data)
    data.pop("tour_pairs")  # without the section nothing is required: no pairs at all
    assert SatdMap(data).tour_pairs == frozenset() and "ufo" in SatdMap(data).exhibits


def test_a_map_without_exhibits_has_none() -> None:
    a_wing = SatdMap.load("a-wing")
    assert a_wing.exhibits == {} and a_wing.tour_pairs == frozenset()
