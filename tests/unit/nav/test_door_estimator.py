"""Door angles by template matching: classification, accuracy under pose error, views, change events."""

from __future__ import annotations

import copy
import dataclasses
import math

import numpy as np
import pytest

from maps.satd import Box, SatdMap
from modules.door_estimator.templates import DoorEstimator

from . import synth

DOOR = "A-120"  # doorway x 10.1..11.1 in the south hallway wall, hinge at its west jamb
HALLWAY_POSES = [
    (10.6, 9.2),
    (10.6, 11.0),
    (11.8, 10.0),
    (12.3, 10.9),
    (10.0, 9.6),
]  # 1.1-3.3 m from the doorway
POSE_ERRORS = [
    (0.05, 0.0, 2.0),
    (-0.05, 0.0, -2.0),
    (0.0, 0.05, 2.0),
    (0.0, -0.05, -2.0),
    (0.035, -0.035, -2.0),
]


def world(satd: SatdMap, angle_deg: float) -> dict[str, float]:
    doors = {n: math.radians(90.0) for n in satd.doors}
    doors[DOOR] = math.radians(angle_deg)
    return doors


def looking_at(satd: SatdMap, x: float, y: float) -> tuple[float, float, float]:
    cx, cy = satd.doors[DOOR].centre
    return (x, y, math.atan2(cy - y, cx - x))


@pytest.mark.parametrize("angle_deg,state", [(0.0, "closed"), (35.0, "ajar"), (90.0, "open")])
def test_doors_are_classified_and_measured_from_the_hallway(
    satd: SatdMap, angle_deg: float, state: str
) -> None:
    rng = np.random.default_rng(int(angle_deg))
    segs = synth.segments(satd, world(satd, angle_deg))
    errors = []
    for x, y in HALLWAY_POSES:
        true = looking_at(satd, x, y)
        for dx, dy, dth in POSE_ERRORS:  # the estimator only knows the estimated pose
            estimated = (true[0] + dx, true[1] + dy, true[2] + math.radians(dth))
            est = DoorEstimator(satd)
            for k in range(3):
                updates = {u.door: u for u in est.update(estimated, *synth.scan(segs, true, rng), t=0.5 * k)}
            u = updates[DOOR]
            assert u.state == state, (
                f"{(x, y)} with pose error {(dx, dy, dth)}: {u.state} ({math.degrees(u.angle):.0f} deg)"
            )
            assert u.confidence >= 0.8
            errors.append(abs(math.degrees(u.angle) - angle_deg))
    print(
        f"{state} ({angle_deg:.0f} deg): angle error mean {np.mean(errors):.1f} deg, "
        f"max {np.max(errors):.1f} deg over {len(errors)} pose/error combinations"
    )
    assert max(errors) <= 10.0


def test_a_fully_open_leaf_hidden_behind_its_jamb_is_still_open(satd: SatdMap) -> None:
    """From the hinge side the open leaf lies behind the jamb: 65-90 deg look the same. The state
    is right; the angle is the middle of what is possible (the honest limit of a laser)."""
    rng = np.random.default_rng(0)
    segs = synth.segments(satd, world(satd, 90.0))
    est = DoorEstimator(satd)
    for k in range(3):
        updates = {
            u.door: u
            for u in est.update(
                looking_at(satd, 9.0, 10.0), *synth.scan(segs, looking_at(satd, 9.0, 10.0), rng), t=k
            )
        }
    assert updates[DOOR].state == "open"
    assert 65.0 <= math.degrees(updates[DOOR].angle) <= 90.0


def test_no_update_for_doors_out_of_view(satd: SatdMap) -> None:
    rng = np.random.default_rng(1)
    segs = synth.segments(satd, world(satd, 0.0))
    est = DoorEstimator(satd)
    far = (24.0, 10.6, math.pi)  # 13 m east in the hallway
    assert DOOR not in {u.door for u in est.update(far, *synth.scan(segs, far, rng), t=0.0)}
    behind_wall = (13.5, 6.0, math.pi)  # inside A-119, 3.4 m from the A-120 doorway, walls in between
    names = {u.door for u in est.update(behind_wall, *synth.scan(segs, behind_wall, rng), t=1.0)}
    assert DOOR not in names
    assert est.belief(DOOR).t is None  # never updated


def test_occluded_doorway_gives_no_confident_wrong_state(satd: SatdMap) -> None:
    rng = np.random.default_rng(2)
    person = Box(10.35, 8.45, 10.85, 8.8, 0.0, 1.8, "person", "visitor")  # stands in front of the open door
    segs = synth.segments(satd, world(satd, 90.0), extra=[person])
    est = DoorEstimator(satd)
    pose = looking_at(satd, 10.6, 10.2)
    for k in range(3):
        for u in est.update(pose, *synth.scan(segs, pose, rng), t=k):
            if u.door == DOOR and u.confidence >= 0.8:
                assert u.state == "open"


def test_change_event_when_a_person_closes_the_door(satd: SatdMap) -> None:
    rng = np.random.default_rng(3)
    est = DoorEstimator(satd)
    pose = looking_at(satd, 10.6, 10.0)
    events = []
    for t in range(20):
        segs = synth.segments(satd, world(satd, 90.0 if t < 10 else 0.0))
        for u in est.update(pose, *synth.scan(segs, pose, rng), t=float(t)):
            if u.door == DOOR and u.changed:
                events.append((t, u.previous, u.state))
    assert events[0] == (0, None, "open")  # first confident sighting
    assert events[1:] == [(10, "open", "closed")]
    assert est.state_probabilities(DOOR)["closed"] > 0.99
    known = est.known_angles()
    assert math.degrees(known[DOOR]) < 10.0 and "A-122" not in known  # a door never seen is not "ajar"


@pytest.mark.parametrize("before,after", [(0.0, 90.0), (90.0, 0.0)])
def test_a_door_that_changed_is_seen_while_passing_at_hallway_speed(
    satd: SatdMap, before: float, after: float
) -> None:
    """Driving east along the middle of the hallway at 0.9 m/s with a look every 0.4 s (the node's
    `min_period` while moving), a door seen in one state 10 s ago is reported in its new
    state before the robot is level with it — what a courier deciding on a delivery needs."""
    rng = np.random.default_rng(int(after))
    est = DoorEstimator(satd)
    pose = looking_at(satd, 10.6, 10.0)
    segs = synth.segments(satd, world(satd, before))
    for k in range(3):
        est.update(pose, *synth.scan(segs, pose, rng), t=0.5 * k)
    assert est.beliefs[DOOR].reported == ("open" if before > 60 else "closed")
    segs = synth.segments(satd, world(satd, after))
    want = "open" if after > 60 else "closed"
    seen_at = None
    t0 = 10.0
    for k in range(int(8.0 / 0.36)):  # from 4 m west of the doorway to 4 m east of it, 0.36 m per look
        x = satd.doors[DOOR].centre[0] - 4.0 + 0.36 * k
        pose = (x, 10.6, 0.0)
        for u in est.update(pose, *synth.scan(segs, pose, rng), t=t0 + 0.4 * k):
            if u.door == DOOR and u.changed and u.state == want and seen_at is None:
                seen_at = x
    print(f"{before:.0f} -> {after:.0f} deg: reported {want} at x = {seen_at}")
    assert seen_at is not None and seen_at <= satd.doors[DOOR].centre[0]


def test_visitors_standing_in_a_doorway_that_always_stands_open_never_close_it() -> None:
    """Three visitors across the museum's 2 m east-gallery doorway match the closed templates
    (an estimator that did not know better, P(open) 0.5, reads `closed` with certainty); the map
    says the doorway always stands open (P(open) 1), so the estimator keeps it open."""
    museum = SatdMap.load("museum")
    door = museum.doors["east-gallery"]
    cx, cy = door.centre
    crowd = [
        Box(x - 0.2, cy - 0.2, x + 0.2, cy + 0.2, 0.0, 1.8, f"v{i}", "visitor")
        for i, x in enumerate((29.3, 29.9, 30.5))
    ]
    segs = synth.segments(museum, {n: math.radians(90.0) for n in museum.doors}, extra=crowd)
    unsure = copy.copy(museum)
    unsure.doors = {**museum.doors, door.name: dataclasses.replace(door, p_open=0.5)}
    seen: dict[float, set[str]] = {}
    for satd in (museum, unsure):
        rng = np.random.default_rng(1)
        est = DoorEstimator(satd)
        for k, (x, y) in enumerate([(30.0, 14.5), (29.0, 14.0), (31.2, 14.8), (30.4, 13.6)]):
            pose = (x, y, math.atan2(cy - y, cx - x))
            updates = est.update(pose, *synth.scan(segs, pose, rng), t=0.5 * k)
            seen.setdefault(satd.doors[door.name].p_open, set()).update(
                u.state for u in updates if u.door == door.name and u.confidence >= 0.8
            )
    assert seen == {1.0: {"open"}, 0.5: {"closed"}}
