"""Schemas and the codec: round trips, validation, and garbage that never escapes as a crash."""

import msgpack
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tcx.codec import DecodeError, decode, encode
from tcx.messages import ActionGoal, LaserScan, Odometry, Status, Velocity, floats, pack_floats
from tcx.schema import REGISTRY


def test_round_trip_keeps_every_field():
    msg = LaserScan(1.5, -3.14, 0.017, 8.19, pack_floats([1.0, 2.5]), [1.0, 2.0, 0.5])
    back = decode(encode(msg), LaserScan)
    assert back == msg
    assert list(floats(back.ranges)) == [1.0, 2.5]


def test_wrong_kind_version_missing_and_ill_typed_fields_are_rejected():
    with pytest.raises(DecodeError, match="expected kind"):
        decode(encode(Velocity(1.0, 0.0)), Odometry)
    with pytest.raises(DecodeError, match="version"):
        decode(msgpack.packb({"_k": "velocity", "_v": 99, "v": 1.0, "w": 0.0}), Velocity)
    with pytest.raises(DecodeError, match="missing"):
        decode(msgpack.packb({"_k": "velocity", "_v": 1, "v": 1.0}), Velocity)
    with pytest.raises(DecodeError, match="expected a number"):
        decode(msgpack.packb({"_k": "velocity", "_v": 1, "v": "fast", "w": 0.0}), Velocity)
    with pytest.raises(DecodeError, match="expected a number"):
        decode(msgpack.packb({"_k": "velocity", "_v": 1, "v": True, "w": 0.0}), Velocity)


def test_ints_are_accepted_where_floats_are_declared_and_extra_fields_ignored():
    msg = decode(msgpack.packb({"_k": "velocity", "_v": 1, "v": 1, "w": 0, "future": "x"}), Velocity)
    assert msg == Velocity(1.0, 0.0) and isinstance(msg.v, float)


def test_optional_and_nested_fields():
    st_ = Status("colli", 3, "running", 42, 0.001, 10.0, 0, None)
    assert decode(encode(st_), Status) == st_
    goal = ActionGoal("g1", {"to": [1.0, 2.0], "tolerance": 0.2})
    assert decode(encode(goal), ActionGoal) == goal


json_like = st.recursive(
    st.none()
    | st.booleans()
    | st.integers(-(2**63), 2**63 - 1)
    | st.floats()
    | st.text(max_size=20)
    | st.binary(max_size=20),
    lambda children: (
        st.lists(children, max_size=4) | st.dictionaries(st.text(max_size=8), children, max_size=4)
    ),
    max_leaves=20,
)


@settings(max_examples=300, deadline=None)
@given(data=st.binary(max_size=300))
def test_random_bytes_only_ever_raise_decode_error(data):
    for cls in REGISTRY.values():
        try:
            decode(data, cls)
        except DecodeError:
            pass


@settings(max_examples=300, deadline=None)
@given(value=json_like, kind=st.sampled_from(sorted(REGISTRY)))
def test_wellformed_msgpack_of_the_wrong_shape_only_raises_decode_error(value, kind):
    payload = {"_k": kind, "_v": 1, **(value if isinstance(value, dict) else {"x": value})}
    for cls in REGISTRY.values():
        try:
            decode(msgpack.packb(payload, use_bin_type=True), cls)
        except DecodeError:
            pass


def test_non_finite_numbers_are_rejected():
    for bad in (float("nan"), float("inf"), -float("inf")):
        with pytest.raises(DecodeError, match="finite"):
            decode(msgpack.packb({"_k": "velocity", "_v": 1, "v": bad, "w": 0.0}), Velocity)
