"""Module parameter schemas: what each parameter admits, checked before a value is applied.

A module's parameters are read in its control loops (`self.params["max_speed"]` on every
velocity command). A value of the wrong type set at run time (`srv/params {set: {max_speed:
"fast"}}`) used to be stored as given and then raised in every cycle, so every value is now
checked against its declaration before it is stored: at start (`--set key=value`) a bad value
ends the process with the reason, at run time the whole request is refused and nothing changes.

A module declares `PARAMS` as name → declaration, where a declaration is either a plain value
(a parameter of that value's type, with it as the default) or a `Param` that adds a range,
choices, a pattern, nullability and a one-line doc::

    PARAMS = {
        "max_speed": Param(0.95, min=0.0, max=b21.MAX_SPEED, doc="m/s ceiling of every command"),
        "travel_mode": Param("auto", choices=("auto", "office", "doorway", "hallway")),
        "initial_pose": Param(None, type=list, item=float, length=3, doc="[x, y, theta] or null"),
        "port": 0,
    }

`self.params` stays a plain dict name → value (`defaults` gives the start values). Types are
bool, int, float, str and lists of one of them (the element type is the default's first
element's, or `type=`). An int is accepted where a float is declared (and stored as a float);
a bool is never a number; NaN and infinity are refused; an integral float is accepted where an
int is declared. A default of None must say its type (`Param(None, type=str)`) and makes the
parameter nullable.

A parameter a whole system shares names the environment variable that carries it (`env=`):
when that variable is set and not empty, its text is the start value instead of the default
(checked like any other value; `--set` still wins). `MAP` is the one there is: every module
that reads the SATD map declares `"map": MAP`, and `rhino up` sets `RHINO_MAP` for every
program it starts, so the world and all modules run on the same map (`rhino up --map museum`,
or a scenario's `map:`) without a `--set` per program; the modules the in-process host starts
(which get no `--set`) follow it too. The map's mail domain and the robot's mailbox travel the
same way (`MAIL_DOMAIN`, `ROBOT_MAILBOX`).
"""

from __future__ import annotations

import builtins
import math
import os
import re
from collections.abc import Mapping
from typing import Any

SCALARS: tuple[type, ...] = (bool, int, float, str)
# Patterns declarations share (matched in full).
MODULE_NAME = r"[a-z][a-z0-9_]{0,63}"  # a module on the bus: rhino/<module>/...
HOSTNAME = r"[A-Za-z0-9]([A-Za-z0-9-]{0,61}[A-Za-z0-9])?(\.[A-Za-z0-9]([A-Za-z0-9-]{0,61}[A-Za-z0-9])?)*"
MAILBOX = r"[a-z0-9][a-z0-9._-]{0,63}"  # a person's Maildir name (the mail stub's maildir module)
PORT_MAX = 65535
MAP_NAME = r"[a-z0-9][a-z0-9_-]{0,63}"  # an SATD map: maps/<name>.yaml
MAP_ENV = "RHINO_MAP"  # the map of the running system (set by `rhino up` for every program)
DEFAULT_MAP = "a-wing"
_NOUN = {bool: "true or false", int: "an integer", float: "a number", str: "a string"}
_PLURAL = {bool: "booleans", int: "integers", float: "numbers", str: "strings"}
_TYPE_NAME = {bool: "boolean", int: "integer", float: "number", str: "string"}


def _fmt(x: float) -> str:
    """A bound as an operator reads it: 0, 1.5, 1.570796327 (not 1.5708, which may lie above it)."""
    return f"{x:.10g}"


def _shown(value: Any) -> str:
    """The offending value, short enough for a reply (a garbage payload can be large)."""
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


class Param:
    """One parameter's declaration: its default and the values it admits.

    `type` is bool, int, float, str or list, by default the default's type; a list's element
    type is `item`, by default its default's first element's (`Param(None, type=list,
    item=float, length=3)` is a nullable list of 3 numbers). `min`/`max` bound numbers (a
    list's numbers) inclusively; `choices` lists the admitted values (a list's elements);
    `pattern` is a regular expression a string (a list's strings) must match in full; `length`
    fixes a list's length. `nullable` admits None (always, when the default is None). The
    default must satisfy the declaration: a declaration that contradicts itself is a TypeError
    when the module's class is defined, not a surprise when a value is set.
    """

    __slots__ = (
        "default",
        "type",
        "item",
        "min",
        "max",
        "choices",
        "pattern",
        "length",
        "nullable",
        "doc",
        "env",
    )

    def __init__(
        self,
        default: Any,
        *,
        type: type | None = None,  # shadows the builtin here only: `type=` reads best in declarations
        item: type | None = None,
        min: float | None = None,
        max: float | None = None,
        choices: tuple[Any, ...] | list[Any] | None = None,
        pattern: str | None = None,
        length: int | None = None,
        nullable: bool = False,
        doc: str = "",
        env: str | None = None,
    ) -> None:
        kind = type
        if kind is None:
            if default is None:
                raise TypeError(
                    "a parameter whose default is None must declare its type: Param(None, type=...)"
                )
            kind = list if isinstance(default, (list, tuple)) else default.__class__
        if kind is list and item is None:
            if not default:
                raise TypeError("a list parameter with no default elements must declare its item type")
            item = default[0].__class__
        if kind not in (*SCALARS, list) or (kind is list and item not in SCALARS):
            raise TypeError(f"unsupported parameter type {kind!r} (bool, int, float, str or a list of one)")
        base = item if kind is list else kind
        if (min is not None or max is not None) and base not in (int, float):
            raise TypeError("min/max bound numbers only")
        if pattern is not None and base is not str:
            raise TypeError("a pattern applies to strings only")
        if (length is not None or item is not None) and kind is not list:
            raise TypeError("item and length apply to lists only")
        self.type: builtins.type[Any] = kind
        self.item: builtins.type[Any] | None = item if kind is list else None
        self.min = min
        self.max = max
        self.choices = tuple(choices) if choices is not None else None
        self.pattern = pattern
        self.length = length
        self.nullable = nullable or default is None
        self.doc = doc
        self.env = env
        if env is not None and kind is not str:
            raise TypeError("env applies to string parameters only (its text is the value)")
        try:
            self.default = self.check(default)  # as it is stored: 5 declared a float is 5.0
        except ValueError as exc:
            raise TypeError(f"the default does not satisfy its own declaration: {exc}") from None

    def __repr__(self) -> str:
        return f"Param({self.default!r}, {self.expected()})"

    # ------------------------------------------------------------------ checking
    def check(self, value: Any) -> Any:
        """The value as stored (ints become floats where a float is declared); ValueError if refused."""
        if value is None:
            if self.nullable:
                return None
            raise ValueError(f"expected {self.expected()}, got None")
        if self.type is not list:
            out = self._scalar(self.type, value)
        elif not isinstance(value, (list, tuple)) or self.length is not None and len(value) != self.length:
            out = None
        else:
            items = [self._scalar(self.item, v) for v in value]
            out = None if any(v is None for v in items) else items
        if out is None:
            raise ValueError(f"expected {self.expected()}, got {_shown(value)}")
        return out

    def start_value(self) -> Any:
        """The value a module starts with: the text of `env` when that variable is set and not
        empty (ValueError naming the variable if the declaration refuses it), else the default."""
        text = os.environ.get(self.env) if self.env is not None else None
        if not text:
            return list(self.default) if isinstance(self.default, list) else self.default
        try:
            return self.check(text)
        except ValueError as exc:
            raise ValueError(f"{self.env}: {exc}") from None

    def _scalar(self, kind: type | None, value: Any) -> Any:
        """The checked scalar, or None when it is refused (callers say why)."""
        if kind in (int, float):
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                return None
            if kind is float:
                try:
                    value = float(value)
                except OverflowError:  # an int beyond any float
                    return None
            elif isinstance(value, float):
                if not value.is_integer():  # also refuses NaN and infinity
                    return None
                value = int(value)
            if isinstance(value, float) and not math.isfinite(value):
                return None
            if self.min is not None and value < self.min or self.max is not None and value > self.max:
                return None
        elif kind is bool or kind is str:
            if not isinstance(value, kind):
                return None
            if self.pattern is not None and not (
                isinstance(value, str) and re.fullmatch(self.pattern, value)
            ):
                return None
        if self.choices is not None and value not in self.choices:
            return None
        return value

    def expected(self) -> str:
        """What the parameter admits, as the second half of "expected ..."."""
        if self.type is list:
            n = f"{self.length} " if self.length is not None else ""
            text = f"a list of {n}{_PLURAL[self.item or str]}{self._constraints(plural=True)}"
        elif self.choices is not None:
            text = f"one of {', '.join(map(repr, self.choices))}"
        else:
            text = f"{_NOUN[self.type]}{self._constraints(plural=False)}"
        return f"null or {text}" if self.nullable else text

    def _constraints(self, plural: bool) -> str:
        base = self.item if self.type is list else self.type
        if self.choices is not None:
            return f"{', each' if plural else ''} one of {', '.join(map(repr, self.choices))}"
        if self.pattern is not None:
            return f"{' each' if plural else ''} matching {self.pattern}"
        if base not in (int, float):
            return ""
        if self.min is not None and self.max is not None:
            return f" in [{_fmt(self.min)}, {_fmt(self.max)}]"
        if self.min is not None:
            return f" >= {_fmt(self.min)}"
        if self.max is not None:
            return f" <= {_fmt(self.max)}"
        return ""

    def describe(self) -> dict[str, Any]:
        """The declaration as plain data (msgpack/JSON), for `srv/params {describe: true}`."""
        kind = f"list of {_TYPE_NAME[self.item or str]}" if self.type is list else _TYPE_NAME[self.type]
        out: dict[str, Any] = {"type": kind, "expected": self.expected(), "nullable": self.nullable}
        for name in ("min", "max", "pattern", "length"):
            if getattr(self, name) is not None:
                out[name] = getattr(self, name)
        if self.choices is not None:
            out["choices"] = list(self.choices)
        out["doc"] = self.doc
        out["default"] = self.default
        if self.env is not None:
            out["env"] = self.env
        return out


Schema = dict[str, Param]


def spec_of(declared: Any) -> Param | None:
    """The `Param` a `PARAMS` entry declares, or None when it declares none (a bare None)."""
    if isinstance(declared, Param):
        return declared
    try:
        return Param(declared)
    except TypeError:
        return None


def schema_of(declared: Mapping[str, Any]) -> Schema:
    """A module's schema from its `PARAMS`: each plain value becomes a `Param` of its type.

    Raises TypeError for a declaration that cannot be checked (a bare None, a dict, a default
    outside its own range): a programming error, reported when the module is constructed.
    """
    schema: Schema = {}
    for name, value in declared.items():
        try:
            schema[name] = value if isinstance(value, Param) else Param(value)
        except TypeError as exc:
            raise TypeError(f"parameter {name}: {exc}") from None
    return schema


def defaults(declared: Mapping[str, Any]) -> dict[str, Any]:
    """name → start value of a `PARAMS` mapping (plain values and `Param`s alike: the default, or
    a shared parameter's environment variable, see `Param.start_value`); lists are copied, so a
    module that changes its list in place does not change its class's default. ValueError
    naming the parameter and the variable when the environment holds a value it refuses."""
    out: dict[str, Any] = {}
    for name, value in declared.items():
        if isinstance(value, Param):
            try:
                out[name] = value.start_value()
            except ValueError as exc:
                raise ValueError(f"{name}: {exc}") from None
        else:
            out[name] = list(value) if isinstance(value, list) else value
    return out


def system_map() -> str:
    """The map of the running system, for code that is no module (`MAP` is the modules' way):
    `RHINO_MAP` when set and not empty, else the A-wing."""
    return os.environ.get(MAP_ENV) or DEFAULT_MAP


# The SATD map a module reads (`"map": MAP`): the system's (RHINO_MAP), else the A-wing.
MAP = Param(
    DEFAULT_MAP,
    pattern=MAP_NAME,
    env=MAP_ENV,
    doc="SATD map maps/<name>.yaml (at start; default: the system's, RHINO_MAP, else a-wing)",
)


# The mail the robot gets (`"domain": MAIL_DOMAIN`, `"robot": ROBOT_MAILBOX` in the mail stub and the
# email server): the system map's `mail_domain` and the local part of its `robot_mail`, which
# `rhino up` sets for every program; else the A-wing's.
MAIL_DOMAIN_ENV, ROBOT_MAILBOX_ENV = "RHINO_MAIL_DOMAIN", "RHINO_ROBOT_MAILBOX"
MAIL_DOMAIN = Param(
    "a-wing.local", pattern=HOSTNAME, env=MAIL_DOMAIN_ENV, doc="the mail domain (default: the map's)"
)
ROBOT_MAILBOX = Param(
    "rhino", pattern=MAILBOX, env=ROBOT_MAILBOX_ENV, doc="the robot's mailbox, its address's local part"
)


def validate(schema: Schema, updates: Mapping[Any, Any]) -> dict[str, Any]:
    """Check a mapping of updates against a schema: all of them, or none.

    Returns name → value as it is to be stored. Raises ValueError naming every unknown
    parameter or every refused value, the value and what is expected, e.g.
    `max_speed: expected a number in [0, 0.95], got 'fast'`; the caller applies nothing then.
    """
    unknown = [name for name in updates if not isinstance(name, str) or name not in schema]
    if unknown:
        shown = sorted(map(repr, unknown))
        more = f" and {len(shown) - 10} more" if len(shown) > 10 else ""
        raise ValueError(f"unknown parameters [{', '.join(shown[:10])}]{more} (known: {sorted(schema)})")
    out: dict[str, Any] = {}
    problems: list[str] = []
    for name, value in updates.items():
        try:
            out[name] = schema[name].check(value)
        except ValueError as exc:
            problems.append(f"{name}: {exc}")
    if problems:
        raise ValueError("; ".join(problems))
    return out


def describe(schema: Schema, values: Mapping[str, Any]) -> dict[str, dict[str, Any]]:
    """name → declaration and current value: what an operator can set, and to what."""
    return {name: {**param.describe(), "value": values.get(name)} for name, param in schema.items()}
