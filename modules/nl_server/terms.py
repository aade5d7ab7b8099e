"""The robot's internal representation of what mail says (book Fig. 3.4): nested Lisp terms.

    (ACHIEVE (LOC (THE BOOK (COLOR YELLOW)
                    (ON (THE DESK (OWNER (THE PERSON (NAME MICHAEL)))
                                  (IN (THE ROOM (NUMBER A-120))))))
                  (THE LOC (IN (THE ROOM (FUNCTION LIBRARY)))))
             (BEFORE (TIME 12:30)))

A `Term` is a head symbol and a tuple of arguments, each a `Term`, a symbol (`str`), a
quoted string (`Text`) or an integer. It prints in this Lisp form (`str`, `pretty`), reads
back from it (`Term.read`), and converts to plain nested lists for the bus (`to_data`,
`Term.from_data`). Terms are immutable and compare by value, so a parse can be checked
against an expected term and a generated sentence against the term it came from.

Designators — `(THE <KIND> <property>...)` or `(A <KIND> ...)` — describe objects; their
properties are kept in one canonical order (`designator`) so that equal descriptions are
equal terms whatever the word order of the sentence.
"""

from __future__ import annotations

import json
import re
from collections.abc import Iterator
from dataclasses import dataclass
from typing import Any, Union

Arg = Union["Term", str, int]


class TermError(ValueError):
    """Text or data that is not a term."""


class Text(str):
    """A quoted string argument (e.g. a mail's subject): prints with double quotes."""


_SYMBOL = re.compile(r"^[^\s()\"]+$")
_TOKEN = re.compile(r'\s*(?:(\()|(\))|("(?:[^"\\]|\\.)*")|([^\s()"]+))')
_INT = re.compile(r"^-?\d+$")


@dataclass(frozen=True, slots=True)
class Term:
    head: str
    args: tuple[Arg, ...] = ()

    def __post_init__(self) -> None:
        if not isinstance(self.head, str) or not _SYMBOL.match(self.head) or isinstance(self.head, Text):
            raise TermError(f"a term's head must be a symbol, not {self.head!r}")
        for a in self.args:
            if isinstance(a, bool) or not isinstance(a, (Term, str, int)):
                raise TermError(f"bad argument {a!r} of {self.head}")
            if isinstance(a, str) and not isinstance(a, Text) and not _SYMBOL.match(a):
                raise TermError(f"symbol {a!r} of {self.head} has spaces, parentheses or quotes")

    # ------------------------------------------------------------------ printing
    def __str__(self) -> str:
        return "(" + " ".join([self.head, *(_show(a) for a in self.args)]) + ")"

    def __repr__(self) -> str:
        return f"Term({str(self)!r})"

    def pretty(self, width: int = 72, indent: int = 0) -> str:
        """Multi-line layout like the book's figures, for people to read."""
        flat = str(self)
        if len(flat) + indent <= width or not any(isinstance(a, Term) for a in self.args):
            return flat
        lead = 0  # atoms before the first sub-term stay on the head's line: (THE BOOK
        while lead < len(self.args) and not isinstance(self.args[lead], Term):
            lead += 1
        first = " ".join([f"({self.head}", *(_show(a) for a in self.args[:lead])])
        pad = " " * (indent + 1)
        rest: list[str] = []
        args = self.args[lead:]
        i = 0
        while i < len(args):
            a = args[i]
            if (
                isinstance(a, str) and a.startswith(":") and i + 1 < len(args)
            ):  # KQML keyword: value on its line
                value = args[i + 1]
                shown = value.pretty(width, indent + len(a) + 2) if isinstance(value, Term) else _show(value)
                rest.append(f"\n{pad}{a} {shown}")
                i += 2
                continue
            rest.append("\n" + pad + (a.pretty(width, indent + 1) if isinstance(a, Term) else _show(a)))
            i += 1
        return first + "".join(rest) + ")"

    # ------------------------------------------------------------------ access
    def get(self, head: str) -> Term | None:
        """The first argument that is a term with this head."""
        for a in self.args:
            if isinstance(a, Term) and a.head == head:
                return a
        return None

    def value(self, head: str) -> Arg | None:
        """The first argument of `get(head)`: `book.value("COLOR")` → 'YELLOW'."""
        sub = self.get(head)
        return sub.args[0] if sub is not None and sub.args else None

    def walk(self) -> Iterator[Term]:
        """This term and every term inside it, depth first."""
        yield self
        for a in self.args:
            if isinstance(a, Term):
                yield from a.walk()

    def size(self) -> int:
        return sum(1 for _ in self.walk())

    # ------------------------------------------------------------------ data form
    def to_data(self) -> list[Any]:
        """Plain nested lists: ['THE', 'BOOK', ['COLOR', 'YELLOW']]; quoted strings as {'text': s}."""
        return [
            self.head,
            *(
                a.to_data() if isinstance(a, Term) else {"text": str(a)} if isinstance(a, Text) else a
                for a in self.args
            ),
        ]

    @staticmethod
    def from_data(data: Any) -> Term:
        if not isinstance(data, list) or not data or not isinstance(data[0], str):
            raise TermError(f"a term is a list whose first element is its head symbol, not {str(data)[:60]}")
        args: list[Arg] = []
        for a in data[1:]:
            if isinstance(a, list):
                args.append(Term.from_data(a))
            elif isinstance(a, dict) and set(a) == {"text"} and isinstance(a["text"], str):
                args.append(Text(a["text"]))
            elif isinstance(a, (str, int)) and not isinstance(a, bool):
                args.append(a)
            else:
                raise TermError(f"bad term argument {str(a)[:60]}")
        return Term(data[0], tuple(args))

    @staticmethod
    def read(text: str) -> Term:
        """Read the Lisp form back: `Term.read(str(t)) == t`."""
        tokens = _tokens(text)
        if not tokens:
            raise TermError("empty term")
        term, pos = _read(tokens, 0)
        if pos != len(tokens):
            raise TermError(f"text after the term: {' '.join(t for _, t in tokens[pos : pos + 3])}")
        if not isinstance(term, Term):
            raise TermError(f"{text.strip()[:40]!r} is an atom, not a term")
        return term


def _show(a: Arg) -> str:
    if isinstance(a, Term):
        return str(a)
    if isinstance(a, Text):
        return json.dumps(str(a), ensure_ascii=False)
    return str(a)


def _tokens(text: str) -> list[tuple[str, str]]:
    out, pos, text = [], 0, text.strip()
    while pos < len(text):
        m = _TOKEN.match(text, pos)
        if not m or m.end() == pos:
            raise TermError(f"unreadable term text at {pos}: {text[pos : pos + 10]!r}")
        kind = "(" if m.group(1) else ")" if m.group(2) else "str" if m.group(3) else "sym"
        out.append((kind, m.group(m.lastindex or 0)))
        pos = m.end()
    return out


def _read(tokens: list[tuple[str, str]], pos: int) -> tuple[Arg, int]:
    kind, tok = tokens[pos]
    if kind == "sym":
        return (int(tok) if _INT.match(tok) else tok), pos + 1
    if kind == "str":
        return Text(json.loads(tok)), pos + 1
    if kind == ")":
        raise TermError("unbalanced ')'")
    pos += 1
    if pos >= len(tokens) or tokens[pos][0] != "sym" or _INT.match(tokens[pos][1]):
        raise TermError("a term must start with a head symbol")
    head, pos = tokens[pos][1], pos + 1
    args: list[Arg] = []
    while True:
        if pos >= len(tokens):
            raise TermError("missing ')'")
        if tokens[pos][0] == ")":
            return Term(head, tuple(args)), pos + 1
        arg, pos = _read(tokens, pos)
        args.append(arg)


# ---------------------------------------------------------------------- designators
DETERMINERS = ("THE", "A")
# Property order of a designator: what the generator says before the noun, then after it.
PROP_ORDER = ("SIZE", "COLOR", "FUNCTION", "OWNER", "NUMBER", "NAME", "ON", "IN", "WITH", "OF")
IT = Term("IT")
FURNITURE = frozenset({"DESK", "TABLE", "SHELF", "WASTEBASKET"})
PEOPLE = frozenset({"PERSON", "ROBOT"})


def designator(kind: str, *props: Term, det: str = "THE") -> Term:
    """`(THE KIND prop...)` with the properties in canonical order."""
    order = {h: i for i, h in enumerate(PROP_ORDER)}
    return Term(det, (kind, *sorted(props, key=lambda p: order.get(p.head, len(order)))))


def is_designator(t: Arg) -> bool:
    return (
        isinstance(t, Term)
        and t.head in DETERMINERS
        and bool(t.args)
        and isinstance(t.args[0], str)
        and not isinstance(t.args[0], Text)
    )


def kind_of(t: Term) -> str:
    return str(t.args[0])


def props(t: Term) -> tuple[Term, ...]:
    return tuple(a for a in t.args[1:] if isinstance(a, Term))


def kind_group(t: Term) -> str:
    """furniture | room | person | door | one | item | it: what kind of thing a designator names."""
    if t == IT:
        return "it"
    kind = kind_of(t)
    if kind in FURNITURE:
        return "furniture"
    if kind in PEOPLE:
        return "person"
    return {"ROOM": "room", "DOOR": "door", "ONE": "one"}.get(kind, "item")


def with_prop(d: Term, prop: Term) -> Term:
    return designator(kind_of(d), *props(d), prop, det=d.head)


def person(name: str) -> Term:
    return designator("PERSON", Term("NAME", (name.upper(),)))


def robot(name: str = "rhino") -> Term:
    return designator("ROBOT", Term("NAME", (name.upper(),)))


def party(name: str, robot_name: str = "rhino") -> Term:
    """The term for a mail's sender or receiver: the robot, or a person."""
    return robot(robot_name) if name.lower() == robot_name.lower() else person(name)


def name_of(t: Arg) -> str | None:
    """'michael' for (THE PERSON (NAME MICHAEL)) (and for the robot), else None."""
    if is_designator(t) and kind_of(t) in ("PERSON", "ROBOT"):  # type: ignore[arg-type]
        value = t.value("NAME")  # type: ignore[union-attr]
        return str(value).lower() if value is not None else None
    return None


def loc(relation: str, ref: Term) -> Term:
    """A location description: (THE LOC (ON (THE DESK ...)))."""
    return Term("THE", ("LOC", Term(relation, (ref,))))


def clock(hour: int, minute: int) -> Term:
    return Term("TIME", (f"{hour}:{minute:02d}",))


def duration(amount: int, unit: str) -> Term:
    return Term("DURATION", (amount, unit))


def replace_at(t: Term, path: tuple[int, ...], new: Term) -> Term:
    """A copy of `t` with the sub-term at `path` (argument indices) replaced by `new`."""
    if not path:
        return new
    i, rest = path[0], path[1:]
    child = t.args[i]
    if not isinstance(child, Term):
        raise TermError(f"no term at argument {i} of {t.head}")
    return Term(t.head, t.args[:i] + (replace_at(child, rest, new),) + t.args[i + 1 :])
