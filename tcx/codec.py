"""msgpack encoding of schema messages, with validation on decode.

Decoding never raises anything but `DecodeError`, whatever the bytes: callers count and drop.
"""

from __future__ import annotations

from typing import Any, TypeVar

import msgpack

from tcx.schema import Message, SchemaError, from_dict, to_dict

M = TypeVar("M", bound=Message)


class DecodeError(ValueError):
    """Bytes that are not a valid message of the expected kind and version."""


def encode(msg: Message) -> bytes:
    return msgpack.packb(to_dict(msg), use_bin_type=True)


def decode(data: bytes, cls: type[M]) -> M:
    try:
        raw = msgpack.unpackb(data, raw=False, strict_map_key=True)
    except Exception as exc:  # msgpack raises many kinds: all mean "not msgpack"
        raise DecodeError(f"not msgpack: {exc}") from None
    if not isinstance(raw, dict):
        raise DecodeError(f"expected a map, got {type(raw).__name__}")
    try:
        return from_dict(raw, cls)
    except SchemaError as exc:
        raise DecodeError(str(exc)) from None


def decode_any(data: bytes) -> dict[str, Any]:
    """Decode to plain data without a schema (introspection tools)."""
    try:
        raw = msgpack.unpackb(data, raw=False)
    except Exception as exc:
        raise DecodeError(f"not msgpack: {exc}") from None
    return raw if isinstance(raw, dict) else {"value": raw}
