"""JSON views of the bus messages people look at, with a JSON Schema for each.

A recording keeps every sample's exact msgpack bytes (for replay); for the topics a person
inspects in the Foxglove app or a report reads (poses, scans, the map, door beliefs, plan events,
requests, module states, ground truth), it also keeps a JSON copy on a channel of its own whose
schema is derived from the message's declaration in `tcx.messages` — one declaration, so the
view cannot drift from the wire format. Byte fields that hold float32 arrays (range readings)
become lists of numbers; other bytes are base64 text.
"""

from __future__ import annotations

import base64
import json
import math
import types
import typing
from typing import Any, Union

import msgpack
import numpy as np

from tcx import keys, topics
from tcx.messages import ActionResult
from tcx.schema import Message
from tcx.topics import Topic

MAX_KEYS = 10_000
VIEW_PREFIX = "json/"  # a view channel's topic is the bus key with this prefix
ALIVE_CHANNEL = keys.ALIVE_CHANNEL  # liveliness tokens appearing and vanishing ({module, alive})

# Byte fields that carry little-endian float32 arrays, by message kind.
FLOAT32_FIELDS: dict[str, frozenset[str]] = {
    "laser-scan": frozenset({"ranges"}),
    "sonar-scan": frozenset({"ranges"}),
}

VIEWED: tuple[Topic[Any], ...] = (
    topics.POSE,
    topics.SCAN,
    topics.SONAR,
    topics.ODOMETRY,
    topics.BATTERY,
    topics.BUMPERS,
    topics.MAP,
    topics.DOOR,
    topics.REPLAN,
    topics.SRC_TRACE,
    topics.SRC_REQUESTS,
    topics.SRC_PLAN,
    topics.MODULES,
    topics.WORLD_TRUTH,
    topics.WORLD_EVENTS,
    topics.UTTERANCE,
    topics.MAIL,
    topics.MAIL_SENT,
    topics.VISUAL_EVENT,
    Topic(keys.act("*", "*", "result"), ActionResult, doc="every action's results"),
)


_TOPIC_OF: dict[str, Topic[Any] | None] = {}  # key -> its viewed topic, learnt at first sight


def view_topic(key: str) -> Topic[Any] | None:
    """The viewed topic `key` belongs to, or None (a key recorded raw only)."""
    try:
        return _TOPIC_OF[key]
    except KeyError:
        pass
    found = next((t for t in VIEWED if keys.matches(t.key, key)), None)
    if len(_TOPIC_OF) < MAX_KEYS:  # a flood of made-up keys cannot grow the table for ever
        _TOPIC_OF[key] = found
    return found


def json_view(raw: dict[str, Any]) -> dict[str, Any]:
    """A message's wire map (as msgpack decoded it) as JSON-ready data: its kind under `_kind`,
    float32 byte fields as numbers; other bytes stay bytes (`encode_view` writes them base64)."""
    kind = raw.get("_k", "")
    out: dict[str, Any] = {"_kind": kind}
    float32 = FLOAT32_FIELDS.get(kind, frozenset())
    for name, value in raw.items():
        if name in ("_k", "_v"):
            continue
        out[name] = _floats(value) if name in float32 and isinstance(value, bytes) else value
    return out


def encode_view(data: bytes, topic: Topic[Any]) -> bytes | None:
    """The JSON view of a raw sample, or None when the sample is not a map of its topic's kind
    (it is still recorded raw: the recording keeps what was on the bus). The view is a view,
    not a validation: the fields are written as they came."""
    try:
        raw = msgpack.unpackb(data, raw=False, strict_map_key=False)
    except Exception:  # msgpack raises many kinds: all mean "not msgpack"
        return None
    if type(raw) is not dict or raw.get("_k") != topic.schema.KIND:
        return None
    try:
        return _ENCODER.encode(json_view(raw)).encode()
    except (TypeError, ValueError):  # NaN, a map with non-string keys...: no view of this one
        return None


def _floats(data: bytes) -> list[float | None]:
    arr = np.frombuffer(data[: len(data) // 4 * 4], dtype="<f4").astype(float)
    return [v if math.isfinite(v) else None for v in arr.tolist()]


def _bytes_as_base64(value: Any) -> str:
    if isinstance(value, bytes):
        return base64.b64encode(value).decode("ascii")
    raise TypeError(f"{type(value).__name__} is not JSON")


_ENCODER = json.JSONEncoder(separators=(",", ":"), allow_nan=False, default=_bytes_as_base64)


# ---------------------------------------------------------------- JSON Schema
def json_schema(cls: type[Message]) -> dict[str, Any]:
    """A JSON Schema (draft 2020-12) of `json_view`'s output for message class `cls`."""
    hints = typing.get_type_hints(cls)
    float32 = FLOAT32_FIELDS.get(cls.KIND, frozenset())
    props: dict[str, Any] = {"_kind": {"const": cls.KIND}}
    for name in cls._checkers:
        if name in float32:
            props[name] = {"type": "array", "items": {"type": ["number", "null"]}, "description": "float32"}
        else:
            props[name] = _schema_of(hints[name])
    return {
        "$schema": "https://json-schema.org/draft/2020-12/schema",
        "title": cls.KIND,
        "description": (cls.__doc__ or "").strip().split("\n")[0],
        "type": "object",
        "properties": props,
        "required": sorted(cls._required),
    }


def _schema_of(tp: Any) -> dict[str, Any]:
    if tp is Any:
        return {}
    if isinstance(tp, type) and issubclass(tp, Message):
        nested = json_schema(tp)
        nested.pop("$schema")
        return nested
    origin, args = typing.get_origin(tp), typing.get_args(tp)
    if origin in (Union, types.UnionType):
        return {"anyOf": [_schema_of(a) for a in args]}
    if origin is list:
        return {"type": "array", "items": _schema_of(args[0]) if args else {}}
    if origin is dict:
        return {"type": "object", "additionalProperties": _schema_of(args[1]) if args else {}}
    return dict(_SIMPLE.get(tp, {}))


_SIMPLE: dict[Any, dict[str, Any]] = {
    float: {"type": "number"},
    int: {"type": "integer"},
    str: {"type": "string"},
    bool: {"type": "boolean"},
    bytes: {"type": "string", "contentEncoding": "base64"},
    type(None): {"type": "null"},
}


ALIVE_SCHEMA: dict[str, Any] = {
    "$schema": "https://json-schema.org/draft/2020-12/schema",
    "title": "liveliness",
    "description": "a module's liveliness token appeared (alive) or vanished",
    "type": "object",
    "properties": {"module": {"type": "string"}, "alive": {"type": "boolean"}},
    "required": ["module", "alive"],
}
