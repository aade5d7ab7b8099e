"""Schemas and the codec: round trips, validation, and garbage that never escapes as a crash."""

import types
import typing

import msgpack
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tcx.codec import DecodeError, decode, encode
from tcx.messages import ActionGoal, LaserScan, Odometry, Reply, Status, Velocity, floats, pack_floats
from tcx.schema import REGISTRY, SchemaError, _from_dict_slow, to_dict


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


# ---------------------------------------------------------------- the compiled decoders
odd = st.sampled_from([float("nan"), float("inf"), -float("inf"), -0.0, 2**63 - 1, -(2**63), True, 0])


def of_type(tp):
    """Values of a schema field's declared type (NaN, infinity and ints among the floats)."""
    origin, args = typing.get_origin(tp), typing.get_args(tp)
    if tp is float:
        right = st.floats() | st.integers(-(2**63), 2**63 - 1)
    elif tp is int:
        right = st.integers(-(2**63), 2**63 - 1)
    elif tp in (str, bytes, bool):
        right = {str: st.text(max_size=8), bytes: st.binary(max_size=8), bool: st.booleans()}[tp]
    elif origin is list:
        right = st.lists(of_type(args[0]) if args else json_like, max_size=4)
    elif origin is dict:
        right = st.dictionaries(st.text(max_size=6), of_type(args[1]) if args else json_like, max_size=3)
    elif origin in (typing.Union, types.UnionType):
        right = st.one_of(*(st.none() if a is type(None) else of_type(a) for a in args))
    else:  # Any
        right = json_like
    return right


@settings(max_examples=600, deadline=None)
@given(kind=st.sampled_from(sorted(REGISTRY)), fill=st.data())
def test_compiled_decoders_accept_coerce_and_refuse_exactly_like_the_checkers(kind, fill):
    """Every field of a schema, mostly of its type: the compiled fast path and the general
    checkers agree on every payload (the same message, or both refuse), and only DecodeError
    escapes."""
    cls = REGISTRY[kind]
    hints = typing.get_type_hints(cls)
    raw = {"_k": cls.KIND, "_v": cls.VERSION}
    for name in cls._checkers:
        choice = fill.draw(st.integers(0, 29))
        if choice:  # now and then a field is missing, or odd, or anything at all
            raw[name] = fill.draw(odd if choice == 1 else json_like if choice == 2 else of_type(hints[name]))
    try:
        expected = _from_dict_slow(dict(raw), cls)
    except SchemaError:
        expected = None
    try:
        got = decode(msgpack.packb(raw, use_bin_type=True), cls)
    except DecodeError:
        got = None
    if expected is None:
        assert got is None, (raw, got)
    else:
        assert got is not None and _same(got, expected), (raw, got, expected)


def _same(a, b) -> bool:
    """Equal, with NaN equal to itself (`Any` fields carry what they were given) and types kept."""
    da, db = to_dict(a), to_dict(b)
    return repr(da) == repr(db) and all(type(da[k]) is type(db[k]) for k in da)


def test_floats_and_lists_of_floats_refuse_nan_and_infinity_and_coerce_ints():
    scan = LaserScan(1.0, 0.0, 0.01, 8.0, pack_floats([1.0]), [0.0, 0.0, 0.0])
    for field_name, bad in (
        ("t", float("nan")),
        ("range_max", float("inf")),
        ("odom", [0.0, -float("inf"), 0.0]),
    ):
        raw = {**to_dict(scan), field_name: bad}
        with pytest.raises(DecodeError, match="finite"):
            decode(msgpack.packb(raw, use_bin_type=True), LaserScan)
    back = decode(msgpack.packb({**to_dict(scan), "t": 3, "odom": [1, 2.5, 0]}, use_bin_type=True), LaserScan)
    assert back.t == 3.0 and type(back.t) is float and back.odom == [1.0, 2.5, 0.0]
    assert all(type(x) is float for x in back.odom)
    with pytest.raises(DecodeError, match="expected a list"):
        decode(msgpack.packb({**to_dict(scan), "odom": 1.0}, use_bin_type=True), LaserScan)
    with pytest.raises(DecodeError, match="expected bytes"):
        decode(msgpack.packb({**to_dict(scan), "ranges": [1.0]}, use_bin_type=True), LaserScan)


def test_optional_fields_take_their_defaults_and_are_checked_when_given():
    assert decode(msgpack.packb({"_k": "reply", "_v": 1, "ok": True}), Reply) == Reply(True)
    with pytest.raises(DecodeError, match="expected str"):
        decode(msgpack.packb({"_k": "reply", "_v": 1, "ok": True, "error": 3}), Reply)
    st_ = decode(msgpack.packb(to_dict(Status("a", 1, "running", 2, 0.0, 1.0))), Status)
    assert st_.malformed == 0 and st_.info is None
    with pytest.raises(DecodeError, match="missing fields \\['pid'\\]"):
        decode(msgpack.packb({k: v for k, v in to_dict(st_).items() if k != "pid"}), Status)
