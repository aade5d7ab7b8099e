"""The declarative bus-key → fluent table (the bus binding feeds it; it imports no zenoh).

Each :class:`FluentEntry` says: messages on ``key`` carry, in ``field``, the value of the fluent
``fluent`` (after the optional ``transform``). ``field`` is a dotted path into the message dict
(``"pose.x"``), ``None``/``"."`` for the whole message, or the name of a registered *extractor*
function ``f(message) -> value``. ``key`` may contain ``*`` (one segment, captured for ``{0}``,
``{1}`` ... in the fluent name) and a trailing ``**``, so one row can feed every door angle::

    FluentTable.from_rows([
        ("rhino/localization/pose", "x", "ROBOT-X"),
        ("rhino/localization/pose", "accuracy", "POS-ACCURACY"),
        ("rhino/door_estimator/door/*", "angle", "DOOR-{0}-ANGLE", "deg2rad"),
        ("rhino/email_server/inbox", None, "LAST-EMAIL"),
        FluentEntry("rhino/email_server/inbox", None, "NEW-EMAIL?", "true", pulse=True),
    ], fluents)

:meth:`FluentTable.apply` updates (or pulses) the fluents in a
:class:`~.fluents.FluentRegistry`; it must run on the interpreter thread, so the binding calls
``interpreter.post(table.apply, key, message)`` from its subscriber callback. A message that lacks
a field or fails a transform is counted in :attr:`FluentTable.dropped` and skipped – bad input
never raises into the bus layer.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from typing import Any

from .fluents import FluentRegistry

log = logging.getLogger("src_agent.rpl.fluent_table")

_MISSING: Any = object()

BUILTIN_TRANSFORMS: dict[str, Callable[[Any], Any]] = {
    "float": float,
    "int": int,
    "bool": bool,
    "str": str,
    "true": lambda _value: True,
    "not": lambda value: not value,
    "len": len,
    "deg2rad": math.radians,
    "rad2deg": math.degrees,
    "cm2m": lambda value: value / 100.0,
    "m2cm": lambda value: value * 100.0,
}


@dataclass(frozen=True)
class FluentEntry:
    key: str
    field: str | None
    fluent: str
    transform: str | None = None
    pulse: bool = False


def _match_key(pattern: list[str], key: list[str]) -> list[str] | None:
    captures: list[str] = []
    for i, part in enumerate(pattern):
        if part == "**":
            captures.append("/".join(key[i:]))
            return captures
        if i >= len(key):
            return None
        if part == "*":
            captures.append(key[i])
        elif part != key[i]:
            return None
    return captures if len(key) == len(pattern) else None


class FluentTable:
    """Bus key → fluent updates, declared as data."""

    def __init__(
        self,
        entries: Iterable[FluentEntry],
        fluents: FluentRegistry,
        *,
        transforms: dict[str, Callable[[Any], Any]] | None = None,
        extractors: dict[str, Callable[[Any], Any]] | None = None,
    ):
        self.entries = list(entries)
        self.fluents = fluents
        self.transforms = {**BUILTIN_TRANSFORMS, **(transforms or {})}
        self.extractors = dict(extractors or {})
        self.dropped: dict[str, int] = {}
        self._exact: dict[str, list[FluentEntry]] = {}
        self._patterns: list[tuple[list[str], FluentEntry]] = []
        for entry in self.entries:
            if entry.transform is not None and entry.transform not in self.transforms:
                raise ValueError(f"unknown transform {entry.transform!r} for {entry.fluent}")
            if "*" in entry.key:
                self._patterns.append((entry.key.split("/"), entry))
            else:
                self._exact.setdefault(entry.key, []).append(entry)

    @classmethod
    def from_rows(
        cls, rows: Iterable[FluentEntry | tuple[Any, ...]], fluents: FluentRegistry, **kwargs: Any
    ) -> FluentTable:
        """Rows are entries or tuples ``(key, field, fluent[, transform])``."""
        entries = [row if isinstance(row, FluentEntry) else FluentEntry(*row) for row in rows]
        return cls(entries, fluents, **kwargs)

    def keys(self) -> list[str]:
        """The key expressions to subscribe to (``*``/``**`` as in zenoh key expressions)."""
        return sorted({e.key for e in self.entries})

    def _field(self, entry: FluentEntry, message: Any) -> Any:
        name = entry.field
        if name is None or name == ".":
            return message
        extractor = self.extractors.get(name)
        if extractor is not None:
            return extractor(message)
        value = message
        for part in name.split("."):
            if not isinstance(value, dict) or part not in value:
                return _MISSING
            value = value[part]
        return value

    def _drop(self, entry: FluentEntry, why: str) -> None:
        kind = f"{entry.key}:{entry.field}:{why}"
        count = self.dropped.get(kind, 0)
        self.dropped[kind] = count + 1
        if count == 0:
            log.warning(
                "fluent table: %s for %s (field %s); further ones are only counted",
                why,
                entry.key,
                entry.field,
            )

    def apply(self, key: str, message: Any) -> int:
        """Update the fluents fed by ``key`` from ``message``; returns how many were updated."""
        matched: list[tuple[FluentEntry, list[str]]] = [(e, []) for e in self._exact.get(key, ())]
        if self._patterns:
            parts = key.split("/")
            for pattern, entry in self._patterns:
                captures = _match_key(pattern, parts)
                if captures is not None:
                    matched.append((entry, captures))
        updated = 0
        for entry, captures in matched:
            try:
                value = self._field(entry, message)
                if value is _MISSING:
                    self._drop(entry, "missing field")
                    continue
                if entry.transform is not None:
                    value = self.transforms[entry.transform](value)
            except Exception:
                self._drop(entry, "bad value")
                continue
            fluent = self.fluents.get_or_create(entry.fluent.format(*captures))
            if entry.pulse:
                fluent.pulse(value)
            else:
                fluent.set(value)
            updated += 1
        return updated
