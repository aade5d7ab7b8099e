"""Reference resolution against the SATD map (book §3.1.2, step 3).

The reference objects of a job — the furniture, rooms, doors and people its descriptions
mention — must be objects of the map: exactly one object per description makes the job
`resolved`; several make it `ambiguous`, with one reading per combination, each reading's
term made specific ("the desk in room A-120" → "Michael's desk in room A-120") so that the
robot can ask which one is meant; none makes it `impossible`, with the reason. The items to
carry (the yellow book) are not map objects: they stay descriptions for the robot to find.

An answer to the robot's question ("the first one", "Michael's desk") is resolved against
the readings of that question (`context`). Times relative to the mail ("within ten minutes",
"for 45 minutes") become absolute ones from the mail's date.

The places of a search's hints are resolved too, but a description that fits several objects
("next to the desk in A-120") is no question to ask: the robot looks at each, the hint's
probability shared among them. A resolved search reading carries its job (`Reading.job`), the
plain data the SRC's search takes:

    {"kind": "find", "item": ["THE", "LETTER", ["COLOR", "RED"]],
     "hints": [{"room": "A-120", "relation": "next-to", "landmark": "michael-desk", "p": 0.6}, ...],
     "deadline": "1997-10-24T10:13:57" | None, "deliver_to": "wolfram" | None}

`item` is the item's designator in term data (as a delivery reading's `data` holds it), `deadline`
the ISO time a delivery reading has as `times["deadline"]`, `deliver_to` the map object a
delivery's destination resolves to (`refs["destination"]`). A search that cannot be made — a
place the map does not have, percentages over 100 %, a deadline past — is `impossible` with the
reason; the interpreter adds the reply sentence (`Resolution.reply`).

The resolver takes a plain list of map objects (as `SatdMap.objects()` or the map server's
`select` query give them), so tests and the CLI use it without a bus.
"""

from __future__ import annotations

import itertools
from collections import OrderedDict
from collections.abc import Iterable
from dataclasses import dataclass, field
from datetime import datetime, timedelta
from typing import Any

from modules.nl_server.generator import Generator, clock_text
from modules.nl_server.hints import Find, hint_parts, probabilities
from modules.nl_server.terms import (
    FURNITURE,
    IT,
    Term,
    designator,
    is_designator,
    kind_group,
    kind_of,
    name_of,
    props,
    replace_at,
)

CATEGORIES = {
    "DESK": "desk",
    "TABLE": "table",
    "SHELF": "shelf",
    "WASTEBASKET": "wastebasket",
    "ROOM": "room",
    "DOOR": "door",
    "PERSON": "person",
}
REFERENCE_KINDS = frozenset(CATEGORIES) | {"ROBOT", "ONE"}
MAX_READINGS = 24
MEMO = 512  # reference descriptions whose candidates are remembered (an LRU: every mail brings new ones)
_ROLES = {"PERSON": "person", "ROBOT": "person", "ROOM": "place", "DOOR": "door", "ONE": "answer"}
_ANSWERS = frozenset({"CHOOSE", "YES", "NO"})


@dataclass
class Reading:
    """One way to understand the mail: a specific term and the map objects it refers to."""

    term: Term
    refs: dict[str, str] = field(default_factory=dict)  # role (source, destination, person, ...) → map object
    text: str = ""
    times: dict[str, Any] = field(default_factory=dict)
    job: dict[str, Any] | None = None  # a search's job (see the module docstring)

    def to_dict(self) -> dict[str, Any]:
        out = {
            "term": str(self.term),
            "data": self.term.to_data(),
            "text": self.text,
            "refs": self.refs,
            "times": self.times,
        }
        return out if self.job is None else out | {"job": self.job}


@dataclass
class Resolution:
    status: str  # resolved | ambiguous | impossible | unparsable
    readings: list[Reading] = field(default_factory=list)
    reason: str = ""
    reply: str = ""  # of an impossible job: the robot's answer ("I cannot search for ...: ...")

    def to_dict(self) -> dict[str, Any]:
        return {
            "status": self.status,
            "readings": [r.to_dict() for r in self.readings],
            "reason": self.reason,
            "reply": self.reply,
        }


@dataclass(frozen=True)
class Ref:
    """A reference object's description inside a term: its role, where it is, what it says."""

    role: str
    path: tuple[int, ...]
    designator: Term


def references(term: Term) -> list[Ref]:
    """The outermost reference descriptions in `term` (those nested in them only constrain them)."""
    out: list[Ref] = []

    def visit(t: Term, path: tuple[int, ...], role: str | None) -> None:
        if is_designator(t):
            kind = kind_of(t)
            if kind == "LOC":
                role = "destination"
            elif kind in REFERENCE_KINDS:
                out.append(Ref(role or _ROLES.get(kind, "furniture"), path, t))
                return
            for i, p in enumerate(t.args):
                if isinstance(p, Term):
                    sub = role if kind == "LOC" else ("owner" if p.head == "OWNER" else "source")
                    for j, a in enumerate(p.args):
                        if isinstance(a, Term):
                            visit(a, path + (i, j), sub)
            return
        for i, a in enumerate(t.args):
            if isinstance(a, Term):
                visit(
                    a,
                    path + (i,),
                    "destination"
                    if t.head == "DESTINATION"
                    else "hint"
                    if t.head == "PROBABILITY"
                    else role
                    if t.head in ("LOC", "ACHIEVE") or role == "hint"
                    else None,
                )

    visit(term, (), None)
    seen: dict[str, int] = {}
    named = []
    for r in out:
        seen[r.role] = seen.get(r.role, 0) + 1
        named.append(r if seen[r.role] == 1 else Ref(f"{r.role}{seen[r.role]}", r.path, r.designator))
    return named


class Resolver:
    def __init__(self, objects: Iterable[dict[str, Any]], robot: str = "rhino") -> None:
        self.objects = [dict(o) for o in objects if isinstance(o, dict) and "name" in o and "category" in o]
        self.by_name = {str(o["name"]): o for o in self.objects}
        self.robot = {"name": robot, "category": "robot"}
        self.people = sorted(str(o["name"]) for o in self.objects if o["category"] == "person")
        # the museum's topics (book §6.2), in the order of their first exhibit: what tours are about
        self.topics = list(
            dict.fromkeys(
                str(o["topic"]) for o in self.objects if o["category"] == "exhibit" and o.get("topic")
            )
        )
        self._memo: OrderedDict[Term, list[dict[str, Any]]] = OrderedDict()

    # ------------------------------------------------------------------ entry point
    def resolve(
        self, content: Term | None, date: datetime | None = None, context: list[Term] | None = None
    ) -> Resolution:
        if content is None:
            return Resolution("unparsable", [], "nothing to resolve")
        date = date or datetime.now().astimezone()
        if content.head in _ANSWERS or (context and is_designator(content)):
            return self._answer(content, context or [], date)
        if content.head == "AND":
            return self._conjunction(content, date)
        if content.head == "TOUR":
            return self._tour(content)
        if content.head == "FIND" and content.args[:1] == (IT,):
            return Resolution("impossible", [], "you did not say what I should look for")
        hints = [a for a in content.args if isinstance(a, Term) and a.head == "PROBABILITY"]
        places: list[list[dict[str, Any]]] = []
        for h in hints:
            place = hint_parts(h)[1]
            found = self.candidates(place) if kind_group(place) in ("room", "furniture") else []
            if not found:
                return Resolution("impossible", [], self._unknown_place(place))
            places.append(found)
        shares, contradiction = probabilities(hints)
        if contradiction:
            return Resolution("impossible", [], contradiction)
        refs = [r for r in references(content) if not r.role.startswith("hint")]
        options: list[list[dict[str, Any]]] = []
        for r in refs:
            found = self.candidates(r.designator)
            if not found:
                return Resolution("impossible", [], self.explain(r.designator))
            options.append(found)
        times, late = self.times(content, date)
        if late:
            return Resolution("impossible", [], late)
        readings: list[Reading] = []
        same = ""
        for combo in itertools.islice(itertools.product(*options), MAX_READINGS * 4):
            bound = {r.role: str(o["name"]) for r, o in zip(refs, combo)}
            if bound.get("source") and bound.get("source") == bound.get("destination"):
                same = bound["source"]
                continue  # the item would be where it already is
            term = content
            for r, o, found in zip(refs, combo, options):
                if len(found) > 1:
                    term = replace_at(term, r.path, self.specialize(r.designator, o, found))
            searched = _looked_at(hints, places, shares)
            bound |= {f"hint{i}": h["landmark"] or h["room"] for i, h in enumerate(searched, 1)}
            job = _search_job(term, searched, times, bound) if term.head == "FIND" else None
            readings.append(Reading(term, bound, Generator().text(term), times, job))
            if len(readings) == MAX_READINGS:
                break
        if not readings:
            return Resolution("impossible", [], f"the item would already be where it should go ({same})")
        if len(readings) == 1:
            return Resolution("resolved", readings)
        vague = [
            f"{Generator().np(r.designator)} could be {' or '.join(str(o['name']) for o in found)}"
            for r, found in zip(refs, options)
            if len(found) > 1
        ]
        return Resolution("ambiguous", readings, "; ".join(vague))

    # ------------------------------------------------------------------ map objects
    def candidates(self, d: Term) -> list[dict[str, Any]]:
        """The map objects a reference description fits (memoized: the map does not change)."""
        if d in self._memo:
            self._memo.move_to_end(d)
            return self._memo[d]
        kind = kind_of(d)
        if kind == "ROBOT":
            pool = [self.robot] if name_of(d) == self.robot["name"] else []
        elif kind == "ONE":
            pool = list(self.objects)
        elif kind in CATEGORIES:
            pool = [o for o in self.objects if o["category"] == CATEGORIES[kind]]
        else:
            pool = []
        for p in props(d):
            pool = [o for o in pool if self._fits(o, p)]
        self._memo[d] = pool
        while len(self._memo) > MEMO:
            self._memo.popitem(last=False)
        return pool

    def _fits(self, o: dict[str, Any], p: Term) -> bool:
        value = p.args[0] if p.args else None
        text = str(value).lower() if not isinstance(value, Term) else ""
        name = str(o["name"]).lower()
        if p.head == "COLOR":
            return str(o.get("colour", "")).lower() == text
        if p.head == "SIZE":
            return str(o.get("size", "")).lower() == text
        if p.head in ("NUMBER", "NAME"):
            return name == text
        if p.head == "FUNCTION":
            room = self.by_name.get(str(o.get("room")), {})
            return (
                str(o.get("role", "")).lower() == text
                or text in name
                or str(room.get("role", "")).startswith(text)
            )
        if not isinstance(value, Term):
            return False
        if p.head == "OWNER":
            if name_of(value) == "nobody":
                return (
                    not o.get("owner")
                    and o["category"] not in ("person", "room", "door")
                    and "nobody" in name
                )
            owners = {str(c["name"]) for c in self.candidates(value)}
            if o["category"] in ("room", "door"):
                room = self.by_name.get(str(o.get("room")), o)
                return bool(set(room.get("occupants") or []) & owners)
            return o.get("owner") in owners
        if p.head in ("IN", "OF"):
            if o["category"] == "room":
                return False
            return o.get("room") in {str(c["name"]) for c in self.candidates(value)}
        return False  # furniture is not on anything, nor with anyone

    def specialize(self, d: Term, o: dict[str, Any], among: list[dict[str, Any]]) -> Term:
        """A description of `o` that none of the other candidates fits."""
        kind = kind_of(d)
        if kind == "ROOM":
            return designator("ROOM", Term("NUMBER", (str(o["name"]),)))
        if kind == "DOOR":
            return designator("DOOR", Term("OF", (designator("ROOM", Term("NUMBER", (str(o["room"]),))),)))
        if kind in ("PERSON", "ROBOT"):
            return d
        if kind == "ONE" and str(o["category"]).upper() in FURNITURE:
            d = designator(str(o["category"]).upper(), *props(d))
        others = [c for c in among if c is not o]
        have = {p.head for p in props(d)}
        options = [
            ("OWNER", o.get("owner"), lambda v: designator("PERSON", Term("NAME", (str(v).upper(),)))),
            ("COLOR", o.get("colour"), lambda v: str(v).upper()),
            ("SIZE", o.get("size"), lambda v: str(v).upper()),
            ("IN", o.get("room"), lambda v: designator("ROOM", Term("NUMBER", (str(v),)))),
        ]
        key = {"OWNER": "owner", "COLOR": "colour", "SIZE": "size", "IN": "room"}
        for head, value, make in options:
            if value and head not in have and all(c.get(key[head]) != value for c in others):
                return designator(kind_of(d), *props(d), Term(head, (make(value),)), det=d.head)
        return designator(kind_of(d), *props(d), Term("NAME", (str(o["name"]).upper(),)), det=d.head)

    def explain(self, d: Term) -> str:
        """Why no map object fits a description, in words."""
        for p in props(d):
            for a in p.args:
                if (
                    is_designator(a)
                    and not self.candidates(a)
                    and not (p.head == "OWNER" and name_of(a) == "nobody")
                ):
                    return self.explain(a)
        kind = kind_of(d)
        gen = Generator()
        if kind in ("PERSON", "ROBOT"):
            who = name_of(d) or "?"
            known = ", ".join(self.people)
            return f"I know no {kind.lower()} called {who.capitalize()} (the people I know: {known})"
        place = next((p for p in props(d) if p.head in ("IN", "OF")), None)
        loose = designator(kind, *(p for p in props(d) if p is not place))
        found = self.candidates(loose) if place is not None else []
        if found and len(props(loose)) == 0:
            return f"there is no {kind.lower()} in {gen.np(_term0(place))}"
        if found:
            rooms = sorted({str(o.get("room")) for o in found if o.get("room")})
            where = " and ".join(f"room {r}" for r in rooms)
            return (
                f"{gen.np(loose)} {'is' if len(found) == 1 else 'are'} in {where}, "
                f"not in {gen.np(_term0(place))}"
            )
        phrase = gen.np(d)
        return f"there is no {phrase[4:] if phrase.startswith('the ') else phrase} in my map"

    def _unknown_place(self, d: Term) -> str:
        """Why the robot cannot look at a hint's place."""
        if not is_designator(d) or kind_group(d) not in ("room", "furniture"):
            return "I can only look in rooms and on or next to furniture"
        number = d.value("NUMBER")
        if kind_of(d) == "ROOM" and number is not None:
            return f"I do not know a room {number}"
        return self.explain(d)

    # ------------------------------------------------------------------ tours (the museum, §6.2)
    @property
    def topic_words(self) -> list[str]:
        """The words of the topics: the parser keeps them as written (no typing-error repair)."""
        words = {w for t in self.topics for w in t.lower().split("-")}
        return sorted(words | {w[:-1] for w in words if w.endswith("s")} | {w + "s" for w in words})

    def _tour(self, content: Term) -> Resolution:
        """A tour request: its topic one of the map's exhibit topics (the answer to one that is
        not names them), its length at most an hour. A resolved reading's job is
        {"kind": "tour", "topic": "steam-engines" | None, "budget_s": 600 | None}."""
        if not self.topics:
            return Resolution("impossible", [], "there are no exhibits in my map, so I give no tours here")
        said = content.value("TOPIC")
        topic = None
        if said is not None:
            topic = _topic_of(str(said), self.topics)
            if topic is None:
                words = str(said).lower().replace("-", " ")
                known = ", ".join(t.replace("-", " ") for t in self.topics)
                return Resolution(
                    "impossible", [], f"I know no exhibits about {words}; my tours are about {known}"
                )
        length = content.get("FOR")
        seconds = int(_span(_term0(length)).total_seconds()) if length is not None else None
        if seconds is not None and not 0 < seconds <= 3600:
            return Resolution("impossible", [], "a tour takes an hour at most")
        job = {"kind": "tour", "topic": topic, "budget_s": seconds}
        refs = {"topic": topic} if topic else {}
        times = {"duration_s": seconds} if seconds is not None else {}
        return Resolution("resolved", [Reading(content, refs, Generator().text(content), times, job)])

    # ------------------------------------------------------------------ answers and conjunctions
    def _answer(self, content: Term, context: list[Term], date: datetime) -> Resolution:
        if not context:
            if content.head in _ANSWERS:
                return Resolution("impossible", [], "this answers a question, but I have asked you none")
            return self.resolve(content, date)
        options: list[Reading] = []
        for t in context:
            options += self.resolve(t, date).readings
        if not options:
            return Resolution("impossible", [], "none of the options of my question can be done any more")
        if content.head == "CHOOSE":
            n = int(content.args[0])  # type: ignore[arg-type]
            index = n - 1 if n > 0 else len(options) + n
            if not 0 <= index < len(options):
                return Resolution("impossible", [], f"there were only {len(options)} options")
            return Resolution("resolved", [options[index]])
        if content.head == "YES":
            if len(options) == 1:
                return Resolution("resolved", options)
            return Resolution("ambiguous", options, "'yes' does not say which of the options you mean")
        if content.head == "NO":
            return Resolution("impossible", [], "you said no to every option")
        fits = self._matching(content, options)
        if len(fits) == 1:
            return Resolution("resolved", fits)
        if fits:
            return Resolution("ambiguous", fits, f"{Generator().np(content)} fits {len(fits)} of the options")
        return Resolution("impossible", [], f"none of the options fits {Generator().np(content)}")

    def _matching(self, answer: Term, options: list[Reading]) -> list[Reading]:
        """The options whose distinguishing objects `answer` describes."""
        roles = {k for r in options for k in r.refs}
        varying = [k for k in roles if len({r.refs.get(k) for r in options}) > 1] or sorted(roles)
        described = [answer]
        if kind_group(answer) == "one":  # "the one on Dieter's desk": the desk tells the options apart
            described += [
                a for p in props(answer) if p.head in ("ON", "IN", "WITH") for a in p.args if is_designator(a)
            ]
        fitting = {str(o["name"]) for d in described if kind_group(d) != "item" for o in self.candidates(d)}
        out = []
        for r in options:
            for k in varying:
                o = self.by_name.get(r.refs.get(k, ""), {})
                if o and (
                    o["name"] in fitting
                    or o.get("owner") in fitting
                    or set(o.get("occupants") or []) & fitting
                ):
                    out.append(r)
                    break
        return out

    def _conjunction(self, content: Term, date: datetime) -> Resolution:
        parts = [self.resolve(t, date) for t in content.args if isinstance(t, Term)]
        for i, part in enumerate(parts):
            if part.status != "resolved" and part.status != "ambiguous":
                return Resolution(part.status, [], f"sentence {i + 1}: {part.reason}")
        readings = []
        for combo in itertools.islice(itertools.product(*(p.readings for p in parts)), MAX_READINGS):
            term = Term("AND", tuple(r.term for r in combo))
            refs = {f"{i + 1}.{k}": v for i, r in enumerate(combo) for k, v in r.refs.items()}
            times = {f"{i + 1}.{k}": v for i, r in enumerate(combo) for k, v in r.times.items()}
            readings.append(Reading(term, refs, Generator().text(term), times))
        reasons = "; ".join(p.reason for p in parts if p.reason)
        return Resolution("resolved" if len(readings) == 1 else "ambiguous", readings, reasons)

    # ------------------------------------------------------------------ time
    @staticmethod
    def times(content: Term, date: datetime) -> tuple[dict[str, Any], str]:
        """Absolute times of the term's time specifications, and why a deadline is late (or '')."""
        out: dict[str, Any] = {}
        late = ""
        for t in content.walk():
            if (
                t.head not in ("BEFORE", "WITHIN", "UNTIL", "FOR", "AT-TIME", "AFTER")
                or not t.args
                or not isinstance(t.args[0], Term)
            ):
                continue
            x = t.args[0]
            when = _on_day(date, x) if x.head == "TIME" else date + _span(x) if x.head == "DURATION" else None
            if when is None:
                continue
            key = {
                "BEFORE": "deadline",
                "WITHIN": "deadline",
                "UNTIL": "end",
                "FOR": "end",
                "AT-TIME": "at",
                "AFTER": "at",
            }[t.head]
            out[key] = when.isoformat(timespec="seconds")
            out[f"{key}_clock"] = when.strftime("%H:%M")
            if t.head == "FOR":
                out["start"] = date.isoformat(timespec="seconds")
                out["duration_s"] = int(_span(x).total_seconds())
            if key == "deadline" and when <= date:
                late = (
                    f"the deadline {clock_text(x) if x.head == 'TIME' else out[f'{key}_clock']} had "
                    f"passed when the mail was sent ({date:%H:%M})"
                )
        if out:
            out["mail_date"] = date.isoformat(timespec="seconds")
        return out, late


def _looked_at(
    hints: list[Term], places: list[list[dict[str, Any]]], shares: list[float]
) -> list[dict[str, Any]]:
    """The hints as places to search, each map object a description fits with its share."""
    out = []
    for h, found, p in zip(hints, places, shares):
        relation = hint_parts(h)[0].lower()
        for o in found:
            room = o["category"] == "room"
            out.append(
                {
                    "room": str(o["name"]) if room else o.get("room"),
                    "relation": relation,
                    "landmark": None if room else str(o["name"]),
                    "p": round(p / len(found), 3),
                }
            )
    return out


def _search_job(
    term: Term, hints: list[dict[str, Any]], times: dict[str, Any], refs: dict[str, str]
) -> dict[str, Any]:
    """The job of a search reading, plain data for the SRC (see the module docstring)."""
    return {
        "kind": "find",
        "item": Find.of(term).item.to_data(),
        "hints": hints,
        "deadline": times.get("deadline"),
        "deliver_to": refs.get("destination"),
    }


def _topic_of(said: str, topics: list[str]) -> str | None:
    """The map's topic that `said` (STEAM-ENGINES, STEAM-ENGINE, STEAM) names: the same words up
    to a plural s, or the only topic with all of them."""

    def words(t: str) -> list[str]:
        return [w[:-1] if w.endswith("s") and len(w) > 3 else w for w in t.lower().split("-") if w]

    given = words(said)
    exact = [t for t in topics if words(t) == given]
    if exact:
        return exact[0]
    fits = [t for t in topics if set(given) <= set(words(t))]
    return fits[0] if len(fits) == 1 else None


def _term0(p: Term | None) -> Term:
    assert p is not None and isinstance(p.args[0], Term)
    return p.args[0]


def _on_day(date: datetime, t: Term) -> datetime:
    hour, minute = (int(v) for v in str(t.args[0]).split(":"))
    return date.replace(hour=hour, minute=minute, second=0, microsecond=0)


def _span(d: Term) -> timedelta:
    amount = int(d.args[0])  # type: ignore[arg-type]
    return timedelta(hours=amount) if d.args[1] == "HOURS" else timedelta(minutes=amount)
