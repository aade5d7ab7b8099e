"""Message schemas: dataclasses with a kind and a version, validated field by field.

A schema is declared with `@message("kind", version)`. On the wire a message is a map with
`_k` (kind), `_v` (version) and its fields. Decoding checks kind, version and the type of
every declared field; unknown extra fields are ignored so that a newer sender can add
optional fields without breaking older receivers.

Decoding is on the path of every sample (bench/bus.py), so each schema compiles, once, a
decoder and an encoder of its own: straight-line code that takes a value as it is when its
type is exactly the declared one (a finite float, an int, a str, bytes, a list of finite
floats...) and hands anything else to the field's general checker, which coerces it (an int
where a float is declared) or raises `SchemaError` with the reason. A payload is therefore
accepted, coerced or refused exactly as by the general checkers alone, only faster; byte
arrays (sensor ranges, images) are never looked at element by element.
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


_EXACT = (str, bytes, bool, int)  # types a value of which needs no check beyond `type(v) is T`


def _fast_test(tp: Any, v: str) -> str | None:
    """A Python condition, true when the value named `v` is NOT plainly of type `tp` and must go
    to the general checker; None when there is no fast test for `tp` (always check)."""
    if tp is Any:
        return "False"
    if tp is float:
        return f"(type({v}) is not float or {v} - {v} != 0.0)"  # x - x is NaN for NaN and ±inf
    if tp in _EXACT:
        return f"type({v}) is not {tp.__name__}"
    origin, args = typing.get_origin(tp), typing.get_args(tp)
    if origin in (Union, types.UnionType) and len(args) == 2 and type(None) in args:
        inner = _fast_test(next(a for a in args if a is not type(None)), v)
        return None if inner is None else f"({v} is not None and {inner})"
    return None


def _check_lines(tp: Any, v: str, c: str, kw: str) -> list[str]:
    """Lines that pass the value `v` through its general checker `c` unless it is plainly of type
    `tp`; `kw` ("if" or "elif") continues the statement the caller started."""
    test = _fast_test(tp, v)
    if test == "False":
        return []
    if test is not None:
        return [f"{kw} {test}:", f"    {v} = {c}({v})"]
    args = typing.get_args(tp)
    item = _fast_test(args[0], "x") if typing.get_origin(tp) is list and args else None
    if item is not None and item != "False":
        # a list of plain items: look at each, copy nothing (msgpack made the list afresh)
        return [
            f"{kw} type({v}) is list:",
            f"    for x in {v}:",
            f"        if {item}:",
            f"            {v} = {c}({v})",
            "            break",
            "else:",
            f"    {v} = {c}({v})",
        ]
    return [f"{v} = {c}({v})"] if kw == "if" else ["else:", f"    {v} = {c}({v})"]


def _compile(dc: Any, kind: str, version: int, fields: tuple[dataclasses.Field, ...], hints: dict) -> None:
    """Give schema `dc` a compiled `_from_raw(raw)` and `_to_raw(msg)` (see the module docstring).

    The code is built from the dataclass's own field names (identifiers) and constants held in
    its namespace, never from data."""
    ns: dict[str, Any] = {"_cls": dc, "_slow": _from_dict_slow, "_M": dataclasses.MISSING}
    body: list[str] = []
    for i, f in enumerate(fields):
        v, c = f"f{i}", f"c{i}"
        ns[c] = dc._checkers[f.name]
        if f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING:
            body.append(f"{v} = raw[{f.name!r}]")
            kw = "if"
        else:
            factory = f.default is dataclasses.MISSING
            ns[f"d{i}"] = f.default_factory if factory else f.default
            call = "()" if factory else ""
            body += [f"{v} = raw.get({f.name!r}, _M)", f"if {v} is _M:", f"    {v} = d{i}{call}"]
            kw = "elif"
        body += _check_lines(hints[f.name], v, c, kw)
    values = "".join(f", {f.name!r}: m.{f.name}" for f in fields)
    src = "\n".join(
        [
            "def _from_raw(raw):",
            f"    if raw.get('_k') != {kind!r} or raw.get('_v') != {version!r}:",
            "        return _slow(raw, _cls)  # it raises, with the reason",
            "    try:",
            *("        " + line for line in body),
            "    except KeyError:  # a required field is missing: the slow path says which",
            "        return _slow(raw, _cls)",
            f"    return _cls({', '.join(f'f{i}' for i in range(len(fields)))})",
            "def _to_raw(m):",
            f"    return {{'_k': {kind!r}, '_v': {version!r}{values}}}",
            "",
        ]
    )
    exec(compile(src, f"<schema {kind}>", "exec"), ns)
    dc._from_raw = staticmethod(ns["_from_raw"])
    dc._to_raw = staticmethod(ns["_to_raw"])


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
        if all(f.init and not f.kw_only for f in fields):
            _compile(dc, kind, version, fields, hints)
        if kind in REGISTRY:
            raise TypeError(f"message kind {kind!r} declared twice")
        REGISTRY[kind] = dc  # type: ignore[assignment]
        return dc

    return wrap


def is_message(obj: Any) -> bool:
    """True for instances of `@message` schemas (they are plain dataclasses, not subclasses)."""
    return REGISTRY.get(getattr(type(obj), "KIND", None)) is type(obj)


def to_dict(msg: Message) -> dict[str, Any]:
    to_raw = getattr(msg, "_to_raw", None)
    if to_raw is not None:
        return to_raw(msg)
    out: dict[str, Any] = {"_k": msg.KIND, "_v": msg.VERSION}
    for name in msg._checkers:
        out[name] = getattr(msg, name)
    return out


def from_dict(raw: dict[str, Any], cls: type[T]) -> T:
    """Validate the map `raw` as a message of `cls` (raises `SchemaError`)."""
    from_raw = getattr(cls, "_from_raw", None)
    return from_raw(raw) if from_raw is not None else _from_dict_slow(raw, cls)


def _from_dict_slow(raw: dict[str, Any], cls: type[T]) -> T:
    """The general path, field by field through the checkers (and every error message)."""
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
