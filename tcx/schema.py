"""Message schemas: dataclasses with a kind and a version, validated field by field.

A schema is declared with `@message("kind", version)`. On the wire a message is a map with
`_k` (kind), `_v` (version) and its fields. Decoding checks kind, version and the type of
every declared field; unknown extra fields are ignored so that a newer sender can add
optional fields without breaking older receivers.
"""

from __future__ import annotations

import dataclasses
import math
import types
import typing
from collections.abc import Callable
from typing import Any, ClassVar, TypeVar, Union

T = TypeVar("T")


class SchemaError(ValueError):
    """A payload that does not satisfy its schema."""


class Message:
    """Base of all schema messages (for typing); see `message`."""

    KIND: ClassVar[str] = ""
    VERSION: ClassVar[int] = 1
    _checkers: ClassVar[dict[str, Callable[[Any], Any]]] = {}
    _required: ClassVar[frozenset[str]] = frozenset()


REGISTRY: dict[str, type[Message]] = {}


def _checker(tp: Any, where: str) -> Callable[[Any], Any]:
    """Build a function that validates (and lightly coerces) a value of type `tp`."""
    if tp is Any:
        return lambda v: v
    origin = typing.get_origin(tp)
    args = typing.get_args(tp)
    if origin in (Union, types.UnionType):
        inner = [_checker(a, where) for a in args if a is not type(None)]
        nullable = type(None) in args

        def check_union(v: Any) -> Any:
            if v is None and nullable:
                return None
            for c in inner:
                try:
                    return c(v)
                except SchemaError:
                    continue
            raise SchemaError(f"{where}: {v!r:.60} does not match {tp}")

        return check_union
    if origin is list:
        (item,) = args or (Any,)
        ci = _checker(item, where + "[]")

        def check_list(v: Any) -> list:
            if not isinstance(v, (list, tuple)):
                raise SchemaError(f"{where}: expected a list, got {type(v).__name__}")
            return [ci(x) for x in v]

        return check_list
    if origin is dict:
        kt, vt = args or (str, Any)
        ck, cv = _checker(kt, where + "{key}"), _checker(vt, where + "{}")

        def check_dict(v: Any) -> dict:
            if not isinstance(v, dict):
                raise SchemaError(f"{where}: expected a map, got {type(v).__name__}")
            return {ck(k): cv(x) for k, x in v.items()}

        return check_dict
    if tp is float:

        def check_float(v: Any) -> float:
            if isinstance(v, bool) or not isinstance(v, (int, float)):
                raise SchemaError(f"{where}: expected a number, got {type(v).__name__}")
            f = float(v)
            if not math.isfinite(f):  # no message of ours carries NaN or infinity
                raise SchemaError(f"{where}: expected a finite number, got {f}")
            return f

        return check_float
    if tp is int:

        def check_int(v: Any) -> int:
            if isinstance(v, bool) or not isinstance(v, int):
                raise SchemaError(f"{where}: expected an integer, got {type(v).__name__}")
            return v

        return check_int
    if tp in (str, bool, bytes):

        def check_plain(v: Any) -> Any:
            if not isinstance(v, tp) or (tp is not bool and isinstance(v, bool)):
                raise SchemaError(f"{where}: expected {tp.__name__}, got {type(v).__name__}")
            return v

        return check_plain
    raise TypeError(f"{where}: unsupported schema type {tp!r}")


def message(kind: str, version: int = 1) -> Callable[[type[T]], type[T]]:
    """Class decorator: make a dataclass schema with this wire kind and version."""

    def wrap(cls: type[T]) -> type[T]:
        dc = dataclasses.dataclass(cls)
        hints = typing.get_type_hints(dc)
        fields = dataclasses.fields(dc)
        dc.KIND = kind  # type: ignore[attr-defined]
        dc.VERSION = version  # type: ignore[attr-defined]
        dc._checkers = {f.name: _checker(hints[f.name], f"{kind}.{f.name}") for f in fields}  # type: ignore[attr-defined]
        dc._required = frozenset(  # type: ignore[attr-defined]
            f.name
            for f in fields
            if f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING
        )
        if kind in REGISTRY:
            raise TypeError(f"message kind {kind!r} declared twice")
        REGISTRY[kind] = dc  # type: ignore[assignment]
        return dc

    return wrap


def is_message(obj: Any) -> bool:
    """True for instances of `@message` schemas (they are plain dataclasses, not subclasses)."""
    return REGISTRY.get(getattr(type(obj), "KIND", None)) is type(obj)


def to_dict(msg: Message) -> dict[str, Any]:
    out: dict[str, Any] = {"_k": msg.KIND, "_v": msg.VERSION}
    for name in msg._checkers:
        out[name] = getattr(msg, name)
    return out


def from_dict(raw: dict[str, Any], cls: type[T]) -> T:
    kind, version = raw.get("_k"), raw.get("_v")
    if kind != cls.KIND:  # type: ignore[attr-defined]
        raise SchemaError(f"expected kind {cls.KIND!r}, got {kind!r:.40}")  # type: ignore[attr-defined]
    if version != cls.VERSION:  # type: ignore[attr-defined]
        raise SchemaError(f"{kind}: unsupported version {version!r:.20} (expected {cls.VERSION})")  # type: ignore[attr-defined]
    missing = cls._required - raw.keys()  # type: ignore[attr-defined]
    if missing:
        raise SchemaError(f"{kind}: missing fields {sorted(missing)}")
    values = {name: check(raw[name]) for name, check in cls._checkers.items() if name in raw}  # type: ignore[attr-defined]
    return cls(**values)


def from_json_args(cls: type[T], args: dict[str, Any]) -> T:
    """Build a message from plain (JSON) arguments, validating them like a decode."""
    return from_dict({"_k": cls.KIND, "_v": cls.VERSION, **args}, cls)  # type: ignore[attr-defined]
