"""XFRMLEARN's analyze step: the main-axes skeleton, perceived narrowness and the D-1..D-5 diagnoses.

The synthetic map: two 3 m wide, 10 m long rooms (A south, B north) joined by a 0.9 m wide doorway
through a 1 m thick wall at x = 3.0; a 0.4 m box stands in the middle of room B.
"""

import math

import numpy as np
import pytest
from scipy import ndimage

from maps import b21
from maps.satd import SatdMap
from src_agent.learning.diagnosis import (
    AnalysisParams,
    behaviour_subtraces,
    diagnose,
    environment_subtraces,
    passage_points,
)
from src_agent.learning.skeleton import Skeleton
from src_agent.learning.trace import (
    LOW_T_VEL,
    NARROW_PASSAGE,
    TURNING_IN_PLACE,
    BehaviourTrace,
    TraceSample,
)

RES = 0.05
DIAMETER = 2 * b21.RADIUS
ROOM_A = (0.2, 0.2, 10.2, 3.2)  # x0, y0, x1, y1 of the interior
ROOM_B = (0.2, 4.2, 10.2, 7.2)
DOORWAY = (2.55, 3.2, 3.45, 4.2)
BOX = (7.0, 5.5, 7.4, 5.9)


def _two_rooms() -> np.ndarray:
    grid = np.zeros((round(7.4 / RES), round(10.4 / RES)), dtype=bool)

    def rect(x0: float, y0: float, x1: float, y1: float) -> None:
        grid[round(y0 / RES) : round(y1 / RES), round(x0 / RES) : round(x1 / RES)] = True

    rect(0, 0, 10.4, 0.2), rect(0, 7.2, 10.4, 7.4), rect(0, 0, 0.2, 7.4), rect(10.2, 0, 10.4, 7.4)
    rect(0, 3.2, DOORWAY[0], 4.2), rect(DOORWAY[2], 3.2, 10.4, 4.2)  # the wall with the doorway
    rect(*BOX)
    return grid


@pytest.fixture(scope="module")
def sk() -> Skeleton:
    return Skeleton(_two_rooms(), (0.0, 0.0), RES)


class Drive:
    """Hand-made behaviour traces at 10 Hz: straight legs at constant speed, stops, turns."""

    def __init__(self, x: float, y: float, mode: str = "office", dt: float = 0.1) -> None:
        self.x, self.y, self.t, self.mode, self.dt = x, y, 0.0, mode, dt
        self.samples: list[TraceSample] = []

    def go(self, x: float, y: float, v: float, mode: str | None = None) -> "Drive":
        self.mode = mode or self.mode
        dist = math.hypot(x - self.x, y - self.y)
        th = math.atan2(y - self.y, x - self.x)
        n = max(1, round(dist / (v * self.dt)))
        x0, y0 = self.x, self.y
        for i in range(n):
            self._sample(x0 + (x - x0) * i / n, y0 + (y - y0) * i / n, th, v, 0.0)
        self.x, self.y = x, y
        return self

    def stop(self, seconds: float) -> "Drive":
        for _ in range(round(seconds / self.dt)):
            self._sample(self.x, self.y, 0.0, 0.0, 0.0)
        return self

    def turn(self, seconds: float, w: float) -> "Drive":
        for _ in range(round(seconds / self.dt)):
            self._sample(self.x, self.y, 0.0, 0.0, w)
        return self

    def trace(self) -> BehaviourTrace:
        self._sample(self.x, self.y, 0.0, 0.0, 0.0)
        return BehaviourTrace("test", list(self.samples))

    def _sample(self, x: float, y: float, th: float, v: float, w: float) -> None:
        self.samples.append(TraceSample(round(self.t, 6), x, y, th, v, w, self.mode))
        self.t += self.dt


def _only(flaws, diagnosis):
    found = [f for f in flaws if f.diagnosis == diagnosis]
    assert len(found) == 1, [(f.diagnosis, f.severity) for f in flaws]
    return found[0]


# ---------------------------------------------------------------------- the skeleton
def test_the_skeleton_runs_through_the_doorway_along_its_axis(sk):
    pts = sk.points()
    x0, y0, x1, y1 = DOORWAY
    inside = pts[(pts[:, 0] > x0) & (pts[:, 0] < x1) & (pts[:, 1] > y0) & (pts[:, 1] < y1)]
    assert np.all(np.abs(inside[:, 0] - 3.0) < 0.1)  # on the passage's centre line
    bands = np.unique(np.floor((inside[:, 1] - y0) / 0.1))
    assert len(bands) == 10  # unbroken from room A to room B
    assert np.all(inside[:, 2] < DIAMETER) and np.all(inside[:, 2] > 0.4)


def test_narrowness_is_narrow_in_the_doorway_and_wide_in_the_room(sk):
    assert sk.narrowness(3.0, 3.7) < DIAMETER and sk.is_narrow(3.0, 3.7)
    # Off the doorway's axis the narrowness is still the passage's, not the robot's own clearance.
    assert sk.narrowness(2.8, 3.7) == pytest.approx(sk.narrowness(3.0, 3.7), abs=RES)
    assert sk.narrowness(5.0, 1.7) > 2 * DIAMETER and not sk.is_narrow(5.0, 1.7)
    assert sk.narrowness(9.5, 2.5) > 2 * DIAMETER  # nearest is the room's axis, not a corner branch
    assert not sk.is_narrow(3.0, 3.7, threshold=0.3)
    xs, ys = np.array([3.0, 5.0, 2.8]), np.array([3.7, 1.7, 3.7])
    assert np.allclose(sk.narrowness_many(xs, ys), [sk.narrowness(x, y) for x, y in zip(xs, ys)])
    sx, sy, c = sk.nearest(2.8, 3.7)
    assert abs(sx - 3.0) < 0.1 and abs(sy - 3.7) < 0.1 and c == pytest.approx(0.45, abs=RES)


def test_clearance_is_the_distance_to_the_nearest_obstacle_within_a_cell(sk):
    expected = {
        (1.0, 1.0): 0.8,  # 0.8 m from the south and west walls
        (5.0, 1.7): 1.5,  # room A's axis
        (3.0, 3.7): 0.45,  # doorway centre
        (2.7, 3.7): 0.15,
        (7.2, 6.3): 0.4,  # above the box
        (7.6, 6.1): math.hypot(0.2, 0.2),  # diagonally off the box's corner
    }
    for (x, y), c in expected.items():
        assert sk.clearance(x, y) == pytest.approx(c, abs=RES), (x, y)
    assert sk.clearance(7.2, 5.7) == 0.0 and sk.clearance(1.0, 3.7) == 0.0  # in the box, in the wall
    assert sk.clearance(-1.0, 1.0) == 0.0 and sk.clearance(1.0, 50.0) == 0.0  # off the map


def test_main_axes_drop_the_diagonal_corner_branches_and_tiny_fragments(sk):
    medial = np.column_stack(np.nonzero(sk.medial))[:, ::-1] * RES + RES / 2
    main = sk.points()[:, :2]
    for d in (0.4, 0.7, 1.0):  # along the bisector of room A's south-west and north-east corners
        for corner in ((ROOM_A[0] + d, ROOM_A[1] + d), (ROOM_A[2] - d, ROOM_A[3] - d)):
            assert np.min(np.hypot(*(medial - corner).T)) < 2 * RES  # the ordinary skeleton has it
            assert np.min(np.hypot(*(main - corner).T)) > 0.25  # the main axes do not
    # Room A's main axis survives from end to end of its straight part.
    axis = main[np.abs(main[:, 1] - 1.7) < 0.1]
    assert axis[:, 0].min() < 1.8 and axis[:, 0].max() > 8.6
    labels, n = ndimage.label(sk.main_axes, structure=np.ones((3, 3)))
    assert n > 0 and np.bincount(labels.ravel())[1:].min() * RES >= 0.3


def test_the_a_wing_has_a_narrow_doorway_and_a_free_hallway():
    satd = SatdMap.load("a-wing")
    sk = Skeleton.of_map(satd)
    door = satd.doors["A-120"].doorway
    pts = sk.points()
    in_door = pts[
        (pts[:, 0] > door.x0) & (pts[:, 0] < door.x1) & (pts[:, 1] > door.y0) & (pts[:, 1] < door.y1)
    ]
    assert len(in_door) > 0 and np.all(in_door[:, 2] < DIAMETER)
    assert sk.is_narrow(*door.centre)
    assert sk.narrowness(15.0, 10.6) > DIAMETER
    # Furniture the robot would hit counts, not only what the lasers see: michael's desk top.
    assert sk.clearance(9.2, 3.5) == 0.0


# ---------------------------------------------------------------------- the diagnoses
def test_d1_driving_slowly_through_the_doorway(sk):
    slow = (2.8, 4.6, 0.15)  # y from, y to, m/s
    trace = (
        Drive(3.0, 0.8).go(3.0, slow[0], 0.6).go(3.0, slow[1], slow[2], "doorway").go(3.0, 6.5, 0.6, "office")
    ).trace()
    flaws = diagnose(trace, sk)
    assert [f.diagnosis for f in flaws] == ["D-1"]
    f = flaws[0]
    length = slow[1] - slow[0]
    assert f.severity == pytest.approx(length / slow[2] - length / 0.6, rel=0.2)
    assert f.explainability > 0.5 and f.category == f"CausedBy({LOW_T_VEL}, {NARROW_PASSAGE})"
    (x1, y1), (x2, y2) = passage_points(trace, f, sk)
    assert abs(x1 - 3.0) < 0.1 and abs(x2 - 3.0) < 0.1
    assert y1 < DOORWAY[1] < DOORWAY[3] < y2  # either side of the doorway, on its axis


def test_d2_stopping_in_the_doorway(sk):
    trace = Drive(3.0, 0.8).go(3.0, 3.7, 0.6).stop(2.0).go(3.0, 6.5, 0.6).trace()
    flaws = diagnose(trace, sk)
    assert flaws and flaws[0].diagnosis == "D-2"
    assert flaws[0].severity == pytest.approx(2.0, rel=0.2)
    assert not any(f.diagnosis == "D-1" for f in flaws)  # a stop is not also slow driving


def test_d3_driving_slowly_past_the_box(sk):
    trace = Drive(4.5, 6.3).go(6.6, 6.3, 0.6).go(7.8, 6.3, 0.15).go(9.5, 6.3, 0.6).trace()
    flaws = diagnose(trace, sk)
    f = _only(flaws, "D-3")
    assert f.severity == pytest.approx(1.2 / 0.15 - 1.2 / 0.6, rel=0.2)
    assert not any(f.diagnosis in ("D-1", "D-2") for f in flaws)  # beside a box in a wide room: not narrow


def test_d4_stopping_beside_the_box(sk):
    trace = Drive(4.5, 6.3).go(7.2, 6.3, 0.6).stop(2.0).go(9.5, 6.3, 0.6).trace()
    f = _only(diagnose(trace, sk), "D-4")
    assert f.severity == pytest.approx(2.0, rel=0.2)


def test_d5_the_target_speed_holds_the_robot_back_in_free_space(sk):
    """D-5 (R-4's flaw): in free space the robot almost reaches its travel mode's target speed,
    a target below what free space allows (office mode's 0.45 m/s in the open room)."""
    trace = Drive(3.5, 1.7, "office").go(4.5, 1.7, 0.42).go(9.0, 1.7, 0.42).trace()
    f = _only(diagnose(trace, sk), "D-5")
    assert f.severity == pytest.approx(5.5 / 0.42 - 5.5 / 0.8, rel=0.2)
    # slower than its target (something else holds it back), or a target as fast as free space: no D-5
    assert not any(
        f.diagnosis == "D-5" for f in diagnose(Drive(3.5, 1.7, "office").go(9.0, 1.7, 0.3).trace(), sk)
    )
    assert diagnose(Drive(3.5, 1.7, "hallway").go(4.5, 1.7, 0.9).go(9.0, 1.7, 0.9).trace(), sk) == []


def test_a_slow_stretch_the_doorway_barely_touches_is_no_d1(sk):
    trace = Drive(3.0, 1.0).go(3.0, 3.1, 0.15).go(3.0, 6.5, 0.6).trace()
    slow = [b for b in behaviour_subtraces(trace, sk) if b.feature == LOW_T_VEL]
    narrow = [e for e in environment_subtraces(trace, sk) if e.feature == NARROW_PASSAGE]
    assert len(slow) == 1 and narrow
    degree = max(slow[0].overlap(e) for e in narrow)
    assert 0.0 < degree < 0.5  # the slow stretch reaches into the passage, but mostly lies in the room
    assert not any(f.diagnosis == "D-1" for f in diagnose(trace, sk))
    # With a lenient θ the same stretch counts as explained.
    assert any(f.diagnosis == "D-1" for f in diagnose(trace, sk, AnalysisParams(explainability=degree / 2)))


def test_short_stops_and_a_turn_in_place_are_told_apart(sk):
    # A 0.2 s halt (below min_stop), then 1.5 s turning on the spot in the doorway.
    trace = (
        Drive(3.0, 1.0).go(3.0, 3.5, 0.6).stop(0.2).go(3.0, 3.9, 0.6).turn(1.5, 0.8).go(3.0, 6.5, 0.6).trace()
    )
    behaviours = behaviour_subtraces(trace, sk)
    assert [b.feature for b in behaviours] == [TURNING_IN_PLACE]  # the halt is no stop, the turn no stop
    assert behaviours[0].severity == pytest.approx(1.5, rel=0.1)
    assert diagnose(trace, sk) == []  # no MayCause explains turning in place
