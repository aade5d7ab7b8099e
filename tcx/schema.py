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
from typing import Any, ClassVar, TypeVar, Union, dataclass_transform

T = TypeVar("T")


class SchemaError(ValueError):
    """A payload that does not satisfy its schema."""


class Message:
    """Base of all schema messages; `@message(kind, version)` makes a subclass a dataclass schema."""

    KIND: ClassVar[str] = ""
    VERSION: ClassVar[int] = 1
    _checkers: ClassVar[dict[str, Callable[[Any], Any]]] = {}
    _required: ClassVar[frozenset[str]] = frozenset()
    _from_raw: ClassVar[Callable[[dict[str, Any]], Any] | None] = None  # compiled by `message`
    _to_raw: ClassVar[Callable[[Any], dict[str, Any]] | None] = None


M = TypeVar("M", bound=Message)
REGISTRY: dict[str, type[Message]] = {}


def _checker(tp: Any, where: str) -> Callable[[Any], Any]:
    """Build a function that validates (and lightly coerces) a value of type `tp`."""
    if tp is Any:
        return lambda v: v
    if isinstance(tp, type) and issubclass(tp, Message) and REGISTRY.get(tp.KIND) is tp:
        return _nested_checker(tp, where)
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

        def check_list(v: Any) -> list[Any]:
            if not isinstance(v, (list, tuple)):
                raise SchemaError(f"{where}: expected a list, got {type(v).__name__}")
            return [ci(x) for x in v]

        return check_list
    if origin is dict:
        kt, vt = args or (str, Any)
        ck, cv = _checker(kt, where + "{key}"), _checker(vt, where + "{}")

        def check_dict(v: Any) -> dict[Any, Any]:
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


def _nested_checker(tp: type[Message], where: str) -> Callable[[Any], Any]:
    """A message inside a message (a module's state in the HLI's table): on the wire the map of
    its own kind and version, decoded and checked like a message of its own."""

    def check_message(v: Any) -> Any:
        if type(v) is tp:
            return v
        if not isinstance(v, dict):
            raise SchemaError(f"{where}: expected a {tp.KIND} map, got {type(v).__name__}")
        return from_dict(v, tp)

    return check_message


def plain(value: Any) -> Any:
    """`value` with every message in it turned into a plain map of its fields (no kind, no
    version): what the fluent table, the console and the result JSON read."""
    if is_message(value):
        return {name: plain(getattr(value, name)) for name in value._checkers}
    if isinstance(value, dict):
        return {k: plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [plain(v) for v in value]
    return value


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


def _compile(
    dc: Any, kind: str, version: int, fields: tuple[dataclasses.Field[Any], ...], hints: dict[str, Any]
) -> None:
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


@dataclass_transform()
def message(kind: str, version: int = 1) -> Callable[[type[M]], type[M]]:
    """Class decorator: make a `Message` subclass a dataclass schema with this wire kind and version."""

    def wrap(cls: type[M]) -> type[M]:
        dc = dataclasses.dataclass(cls)
        hints = typing.get_type_hints(dc)
        fields = _fields(dc)
        dc.KIND = kind
        dc.VERSION = version
        dc._checkers = {f.name: _checker(hints[f.name], f"{kind}.{f.name}") for f in fields}
        dc._required = frozenset(
            f.name
            for f in fields
            if f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING
        )
        if all(f.init and not f.kw_only for f in fields):
            _compile(dc, kind, version, fields, hints)
        if kind in REGISTRY:
            raise TypeError(f"message kind {kind!r} declared twice")
        REGISTRY[kind] = dc
        return dc

    return wrap


def _fields(dc: Any) -> tuple[dataclasses.Field[Any], ...]:
    """The fields of a class `dataclasses.dataclass` has just made (typed as it is not known to be one)."""
    return dataclasses.fields(dc)


def is_message(obj: Any) -> bool:
    """True for instances of `@message` schemas (registered by kind)."""
    return REGISTRY.get(getattr(type(obj), "KIND", None) or "") is type(obj)


def to_dict(msg: Message) -> dict[str, Any]:
    to_raw = type(msg)._to_raw
    if to_raw is not None:
        return to_raw(msg)
    out: dict[str, Any] = {"_k": msg.KIND, "_v": msg.VERSION}
    for name in msg._checkers:
        out[name] = getattr(msg, name)
    return out


def from_dict(raw: dict[str, Any], cls: type[M]) -> M:
    """Validate the map `raw` as a message of `cls` (raises `SchemaError`)."""
    from_raw = cls._from_raw
    if from_raw is not None:
        msg: M = from_raw(raw)
        return msg
    return _from_dict_slow(raw, cls)


def _from_dict_slow(raw: dict[str, Any], cls: type[M]) -> M:
    """The general path, field by field through the checkers (and every error message)."""
    kind, version = raw.get("_k"), raw.get("_v")
    if kind != cls.KIND:
        raise SchemaError(f"expected kind {cls.KIND!r}, got {kind!r:.40}")
    if version != cls.VERSION:
        raise SchemaError(f"{kind}: unsupported version {version!r:.20} (expected {cls.VERSION})")
    missing = cls._required - raw.keys()
    if missing:
        raise SchemaError(f"{kind}: missing fields {sorted(missing)}")
    values = {name: check(raw[name]) for name, check in cls._checkers.items() if name in raw}
    return cls(**values)


def from_json_args(cls: type[M], args: dict[str, Any]) -> M:
    """Build a message from plain (JSON) arguments, validating them like a decode."""
    return from_dict({"_k": cls.KIND, "_v": cls.VERSION, **args}, cls)
