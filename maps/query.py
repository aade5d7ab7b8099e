"""The SATD map's symbolic query language.

    select d where d.category = desk and d.room = A-120
    select x where x.owner = michael
    select p where p.category = person and p.room != A-110

A query names one variable, then conjunctions of `var.attribute (= | !=) value`. Values are
bare words or quoted strings; comparison is case-insensitive. The result is every map object
(see `SatdMap.objects`) satisfying all conditions.
"""

from __future__ import annotations

import re
from collections.abc import Iterable
from dataclasses import dataclass
from typing import Any

_TOKEN = re.compile(r"""\s*(?:(?P<str>"[^"]*"|'[^']*')|(?P<op>!=|=)|(?P<dot>\.)|(?P<word>[A-Za-z0-9_\-]+))""")


class QueryError(ValueError):
    """A query that does not follow the grammar, with the position it failed at."""


@dataclass(frozen=True)
class Condition:
    attribute: str
    op: str
    value: str

    def holds(self, obj: dict[str, Any]) -> bool:
        actual = obj.get(self.attribute)
        values = actual if isinstance(actual, list) else [actual]
        equal = any(v is not None and str(v).lower() == self.value.lower() for v in values)
        return equal if self.op == "=" else not equal


def _tokens(text: str) -> list[tuple[str, str, int]]:
    out, pos = [], 0
    text = text.rstrip()
    while pos < len(text):
        m = _TOKEN.match(text, pos)
        if not m or m.end() == pos:
            raise QueryError(f"unexpected character at {pos}: {text[pos : pos + 10]!r}")
        kind = m.lastgroup or ""
        value = m.group(kind)
        out.append((kind, value.strip("\"'") if kind == "str" else value, m.start(kind)))
        pos = m.end()
    return out


def parse(text: str) -> list[Condition]:
    toks = _tokens(text)

    def expect(i: int, kind: str, value: str | None = None) -> str:
        if i >= len(toks):
            raise QueryError(f"query ends early: expected {value or kind}")
        k, v, at = toks[i]
        if k != kind or (value is not None and v.lower() != value):
            raise QueryError(f"expected {value or kind} at {at}, found {v!r}")
        return v

    expect(0, "word", "select")
    var = expect(1, "word")
    if var.lower() in ("select", "where", "and"):
        raise QueryError(f"expected a variable name after select, found the keyword {var!r}")
    if len(toks) == 2:
        return []
    expect(2, "word", "where")
    conds, i = [], 3
    while True:
        if expect(i, "word") != var:
            raise QueryError(f"unknown variable {toks[i][1]!r} (the query selects {var!r})")
        expect(i + 1, "dot")
        attr = expect(i + 2, "word")
        op = expect(i + 3, "op")
        if i + 4 >= len(toks) or toks[i + 4][0] not in ("word", "str"):
            raise QueryError(f"expected a value after {attr} {op}")
        conds.append(Condition(attr, op, toks[i + 4][1]))
        i += 5
        if i == len(toks):
            return conds
        expect(i, "word", "and")
        i += 1


def select(objects: Iterable[dict[str, Any]], text: str) -> list[dict[str, Any]]:
    conds = parse(text)
    return [o for o in objects if all(c.holds(o) for c in conds)]
