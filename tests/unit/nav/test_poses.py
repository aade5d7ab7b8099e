"""Pose arithmetic of `maps.poses`: wrap_angle on floats and arrays, and carrying a pose estimate
forward by odometry (what colli does with the localization's late estimates)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from maps.poses import OdometryHistory, carry, compose, relative, wrap_angle

ANGLES = st.floats(min_value=-1e6, max_value=1e6, allow_nan=False, allow_infinity=False)


def _close(a, b, tol=1e-9) -> bool:
    return all(abs(x - y) <= tol for x, y in zip(a, b))


# ---------------------------------------------------------------------- wrap_angle
@pytest.mark.parametrize(
    ("a", "wrapped"),
    [
        (0.0, 0.0),
        (math.pi / 2, math.pi / 2),
        (math.pi, -math.pi),  # the interval is half open
        (-math.pi, -math.pi),
        (3 * math.pi / 2, -math.pi / 2),
        (-3 * math.pi / 2, math.pi / 2),
        (2 * math.pi, 0.0),
        (7.0, 7.0 - 2 * math.pi),
        (-7.0, -7.0 + 2 * math.pi),
    ],
)
def test_wrap_angle_of_floats(a: float, wrapped: float) -> None:
    r = wrap_angle(a)
    assert isinstance(r, float)
    assert r == pytest.approx(wrapped, abs=1e-12)


def test_wrap_angle_is_the_modules_formula_bit_for_bit() -> None:
    """The formula the call sites wrote out: the refactoring changes no result."""
    rng = np.random.default_rng(0)
    for a in rng.uniform(-50.0, 50.0, 1000):
        assert wrap_angle(float(a)) == (float(a) + math.pi) % (2 * math.pi) - math.pi


def test_wrap_angle_works_elementwise_on_arrays() -> None:
    a = np.linspace(-20.0, 20.0, 401)
    r = wrap_angle(a)
    assert isinstance(r, np.ndarray) and r.shape == a.shape
    assert np.array_equal(r, np.array([wrap_angle(float(x)) for x in a]))
    grid = a.reshape(1, -1) + np.zeros((3, 1))
    assert wrap_angle(grid).shape == (3, 401)


def test_the_float_just_below_minus_pi_rounds_to_plus_pi() -> None:
    """A floating-point edge of the formula, kept as it was (see wrap_angle)."""
    assert wrap_angle(math.nextafter(-math.pi, -math.inf)) == math.pi


@settings(max_examples=500, deadline=None)
@given(ANGLES)
def test_wrap_angle_lands_in_the_interval_and_keeps_the_direction(a: float) -> None:
    r = wrap_angle(a)
    # [-pi, pi); +pi only by the rounding of an angle within an ulp of an odd multiple of -pi
    assert -math.pi <= r < math.pi or (r == math.pi and abs(math.remainder(a + math.pi, 2 * math.pi)) < 1e-9)
    k = (a - r) / (2 * math.pi)
    assert abs(k - round(k)) * 2 * math.pi <= 1e-12 * max(1.0, abs(a)) * 8  # a multiple of 2 pi
    assert math.cos(r) == pytest.approx(math.cos(a), abs=1e-9 * max(1.0, abs(a)))
    assert math.sin(r) == pytest.approx(math.sin(a), abs=1e-9 * max(1.0, abs(a)))


@settings(max_examples=200, deadline=None)
@given(st.lists(ANGLES, min_size=1, max_size=50))
def test_wrap_angle_on_arrays_equals_wrap_angle_on_each_float(angles: list[float]) -> None:
    r = wrap_angle(np.asarray(angles))
    assert r.tolist() == [wrap_angle(a) for a in angles]
    assert np.all((r >= -math.pi) & (r <= math.pi))


# ---------------------------------------------------------------------- compose / relative / carry
@settings(max_examples=200, deadline=None)
@given(
    st.tuples(st.floats(-50, 50), st.floats(-50, 50), st.floats(-math.pi, math.pi)),
    st.tuples(st.floats(-50, 50), st.floats(-50, 50), st.floats(-math.pi, math.pi)),
)
def test_relative_undoes_compose(a, b) -> None:
    d = relative(a, b)
    back = compose(a, d)
    assert _close(back[:2], b[:2], 1e-6)
    assert abs(wrap_angle(back[2] - b[2])) < 1e-9


def test_carry_replays_the_odometry_motion_onto_the_estimate() -> None:
    # odometry's frame is turned by 90 deg and shifted against the map's
    odom_then, odom_now = (1.0, 1.0, math.pi / 2), (1.0, 2.0, math.pi / 2)  # 1 m straight ahead
    here = carry((10.0, 5.0, 0.0), odom_then, odom_now)
    assert _close(here, (11.0, 5.0, 0.0))
    turned = carry((10.0, 5.0, 3.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.5))  # turning in place wraps the heading
    assert _close(turned, (10.0, 5.0, wrap_angle(3.5)))


# ---------------------------------------------------------------------- OdometryHistory
def _history() -> OdometryHistory:
    """The robot drives +x at 1 m/s in odometry's frame, readings every 0.1 s from t = 1.0."""
    h = OdometryHistory(maxlen=100)
    for i in range(11):
        h.append(1.0 + 0.1 * i, (0.1 * i, 0.0, 0.0))
    return h


def test_the_reading_at_a_time_exact_nearest_or_none() -> None:
    h = _history()
    assert h.at(1.5) == pytest.approx((0.5, 0.0, 0.0))
    assert h.at(1.52) == pytest.approx((0.5, 0.0, 0.0))  # the nearest within the window
    assert h.at(2.1) == pytest.approx((1.0, 0.0, 0.0))
    assert h.at(2.2) is None  # 0.2 s from the newest: beyond the 0.15 s window
    assert h.at(0.5) is None


def test_the_history_keeps_only_the_last_readings() -> None:
    h = OdometryHistory(maxlen=3)
    for i in range(5):
        h.append(float(i), (float(i), 0.0, 0.0))
    assert len(h) == 3 and h.latest == (4.0, (4.0, 0.0, 0.0))
    assert h.at(1.0) is None and h.at(2.0) == (2.0, 0.0, 0.0)
    h.clear()
    assert len(h) == 0 and h.latest is None


def test_an_estimate_of_an_earlier_scan_is_carried_forward_to_a_later_reading() -> None:
    h = _history()
    estimate = (1.5, (20.0, 6.0, math.pi / 2))  # at t = 1.5 the robot stood at (20, 6) facing +y
    assert _close(h.pose_for(estimate, (1.0, 0.0, 0.0)), (20.0, 6.5, math.pi / 2))  # 0.5 m later
    assert h.pose_for(None, (1.0, 0.0, 0.0)) is None
    assert h.pose_for((5.0, (20.0, 6.0, 0.0)), (1.0, 0.0, 0.0)) is None  # no odometry of t = 5


def test_the_pose_now_uses_the_newest_odometry() -> None:
    h = _history()
    estimate = (1.5, (20.0, 6.0, math.pi / 2))
    # the odometry message is newer than the last scan's reading: carried to it
    assert _close(h.pose_now(estimate, (2.05, (1.05, 0.0, 0.0))), (20.0, 6.55, math.pi / 2))
    # an older odometry message: carried to the newest reading of the history instead
    assert _close(h.pose_now(estimate, (1.9, (0.9, 0.0, 0.0))), (20.0, 6.5, math.pi / 2))
    assert _close(h.pose_now(estimate), (20.0, 6.5, math.pi / 2))
    # no odometry at all: the estimate as it is
    empty = OdometryHistory()
    assert empty.pose_now(estimate) == (20.0, 6.0, math.pi / 2)
    assert empty.pose_now(None) is None
