"""msgpack encoding of schema messages, with validation on decode.

Decoding never raises anything but `DecodeError`, whatever the bytes: callers count and drop.
"""

from __future__ import annotations

from typing import Any, TypeVar

import msgpack

from tcx.schema import Message, SchemaError, from_dict, is_message, to_dict

M = TypeVar("M", bound=Message)
_Packer, _unpackb = msgpack.Packer, msgpack.unpackb
# The packer's first buffer: `packb`'s 256 KiB is an mmap and a munmap per message, which a sensor
# sample (a 2.9 KB scan) pays for in latency (bench/bus.py); bigger messages grow the buffer.
PACK_BUFFER = 8 * 1024


class DecodeError(ValueError):
    """Bytes that are not a valid message of the expected kind and version."""


def _nested(obj: Any) -> Any:
    """msgpack's hook for what it cannot pack: a message inside a message goes as its map."""
    if is_message(obj):
        return to_dict(obj)
    raise TypeError(f"cannot encode {type(obj).__name__}")


def encode(msg: Message) -> bytes:
    packed: bytes = _Packer(use_bin_type=True, buf_size=PACK_BUFFER, default=_nested).pack(to_dict(msg))
    return packed


def decode(data: bytes, cls: type[M]) -> M:
    try:
        raw = _unpackb(data, raw=False, strict_map_key=True)
    except Exception as exc:  # msgpack raises many kinds: all mean "not msgpack"
        raise DecodeError(f"not msgpack: {exc}") from None
    if type(raw) is not dict:
        raise DecodeError(f"expected a map, got {type(raw).__name__}")
    try:
        from_raw = getattr(cls, "_from_raw", None)  # the schema's compiled decoder (tcx.schema)
        return from_raw(raw) if from_raw is not None else from_dict(raw, cls)
    except SchemaError as exc:
        raise DecodeError(str(exc)) from None


def decode_any(data: bytes) -> dict[str, Any]:
    """Decode to plain data without a schema (introspection tools)."""
    try:
        raw = msgpack.unpackb(data, raw=False)
    except Exception as exc:
        raise DecodeError(f"not msgpack: {exc}") from None
    return raw if isinstance(raw, dict) else {"value": raw}
