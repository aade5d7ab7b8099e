"""Terms → pseudo-English (book §3.1.2, after McDermott's Duck).

    (THE BOOK (COLOR YELLOW) (ON (THE DESK (SIZE BIG) (IN (THE ROOM (NUMBER A-120))))))
    → "the yellow book on the big desk in room A-120"

Each kind of term has a skeleton; descriptions and the logical structure (AND, OR) are built
recursively. The speaker of the mail is "I", its receiver "you". Every sentence generated
here is one the parser reads back into the same term (tests/unit/nl check this), because
the robot's mail is quoted in the answers people send it.
"""

from __future__ import annotations

from modules.nl_server.hints import Find, hint_parts
from modules.nl_server.terms import (
    IT,
    Arg,
    Term,
    TermError,
    is_designator,
    kind_group,
    kind_of,
    name_of,
    party,
    props,
)

ROLE_NAMES = frozenset(
    {"librarian", "secretary", "janitor", "porter"}
)  # people named by their job: "the librarian"
ROOM_FUNCTIONS = {
    "LIBRARY": "library",
    "MEETING-ROOM": "meeting room",
    "CLASSROOM": "classroom",
    "OFFICE": "office",
    "LAB": "lab",
}
ORDINALS = {1: "first", 2: "second", 3: "third", 4: "fourth", 5: "fifth", -1: "last"}
QUESTIONS = frozenset({"WHERE", "WHETHER", "STATUS", "OR"})
HEDGE_WORDS = {"CERTAIN": "certainly", "LIKELY": "probably", "POSSIBLE": "maybe"}
RELATION_WORDS = {"IN": "in", "ON": "on", "NEXT-TO": "next to", "IN-FRONT-OF": "in front of"}


class GenerationError(ValueError):
    """A term the generator has no skeleton for."""


class Generator:
    def __init__(self, speaker: Term | None = None, addressee: Term | None = None) -> None:
        self.speaker, self.addressee = speaker, addressee

    # ------------------------------------------------------------------ sentences
    def text(self, term: Term) -> str:
        """One or more sentences, capitalized and punctuated."""
        if term.head == "AND":
            return " ".join(self.text(t) for t in term.args if isinstance(t, Term))
        body = self.clause(term)
        return body[:1].upper() + body[1:] + ("?" if term.head in QUESTIONS else ".")

    def clause(self, t: Term) -> str:
        h = t.head
        if h == "ACHIEVE":
            return self.achieve(t)
        if h == "FIND":
            return self.find(t)
        if h == "TELL":
            return self.tell(t)
        if h == "COMMIT":
            what = _term(t, 0)
            if what.head == "TOUR":
                return "I will " + self.tour(what)
            return "I will " + (self.find(what) if what.head == "FIND" else self.achieve(what))
        if h == "TOUR":
            return self.tour(t)
        if h == "FAILED":
            reasons = [self.clause(s) for s in t.args[1:] if isinstance(s, Term)]
            return (
                "I can't "
                + self.achieve(_term(t, 0))
                + (" because " + " and ".join(reasons) if reasons else "")
            )
        if h == "CANCEL":
            return "forget " + self.np(_term(t, 0))
        if h == "REVISE":
            return self.revise(t)
        if h == "HOLDS":
            return self.holds(t)
        if h == "WHERE":
            x = _term(t, 0)
            verb = "am" if x == self.speaker else "are" if x == self.addressee else "is"
            return f"where {verb} {self.np(x, subject=True)}"
        if h == "WHETHER":
            state = _term(t, 0)
            return f"is {self.np(_term(state, 0))} {state.head.lower()}"
        if h == "STATUS":
            return "what are you doing"
        if h == "OR":
            neutral = Generator()  # quoted readings name everyone: they are the requester's words
            return "do you mean " + " or ".join(
                f"'{neutral.achieve(r)}'" for r in t.args if isinstance(r, Term)
            )
        if h == "CHOOSE":
            n = t.args[0]
            return f"the {ORDINALS[n]} one" if n in ORDINALS else f"option {n}"
        if h in ("YES", "NO"):
            return h.lower()
        if h == "OK":
            return "OK"
        if is_designator(t) or t == IT:
            return self.np(t)
        raise GenerationError(f"no English for {h} terms")

    def achieve(self, t: Term) -> str:
        if t.head != "ACHIEVE":
            raise GenerationError(f"expected an ACHIEVE term, not {t.head}")
        goal = _term(t, 0)
        obj, dest = _term(goal, 0), _term(goal, 1)
        words = ["deliver", self.np(obj), self.destination(dest)]
        words += [self.tspec(s) for s in t.args[1:] if isinstance(s, Term)]
        return " ".join(words)

    def tour(self, t: Term) -> str:
        """'give a tour about steam engines for 10 minutes' (the museum, §6.2)."""
        words = ["give a tour"]
        topic = t.value("TOPIC")
        if topic is not None:
            words.append("about " + str(topic).lower().replace("-", " "))
        length = t.get("FOR")
        if length is not None:
            words.append(self.tspec(length))
        return " ".join(words)

    def find(self, t: Term) -> str:
        """'look for the red letter within 10 minutes, probably in room A-120 or in room A-111,
        and bring it to me': the deadline before the hints, so that 'in' is never a duration."""
        if t.head != "FIND" or not t.args or not isinstance(t.args[0], Term):
            raise GenerationError(f"expected a FIND term, not {t}")
        f = Find.of(t)
        words = ["look for", self.np(f.item)]
        if f.deadline is not None:
            words.append(self.tspec(f.deadline))
        if f.hints:
            if len(f.hints[0].args) > 1:  # "..., probably in room A-120" (but "look for it in A-120")
                words[-1] += ","
            words.append(self.hints(f.hints))
        if f.destination is not None:
            words[-1] += ","
            words += ["and bring it", self.destination(f.destination)]
        return " ".join(words)

    def tell(self, t: Term) -> str:
        """'it is probably in room A-120 or in room A-111'."""
        subject = _term(t, 0)
        hints = [h for h in t.args[1:] if isinstance(h, Term)]
        if not hints:
            raise GenerationError("a TELL needs at least one hint")
        return f"{self.np(subject, subject=True)} is {self.hints(hints)}"

    def hints(self, hints: tuple[Term, ...] | list[Term]) -> str:
        alternatives = []
        for h in hints:
            try:
                relation, place, strength = hint_parts(h)
            except TermError as exc:
                raise GenerationError(str(exc)) from None
            if relation not in RELATION_WORDS:
                raise GenerationError(f"no English for the relation {relation}")
            said = f"{strength} %" if isinstance(strength, int) else HEDGE_WORDS.get(str(strength), "")
            alternatives.append(" ".join(w for w in (said, RELATION_WORDS[relation], self.np(place)) if w))
        return ", or ".join(alternatives)

    def refusal(self, term: Term | None, reason: str) -> str:
        """The reply to a job the robot cannot take: 'I cannot search for your red letter: ...'."""
        what = "do that"
        if term is not None and term.head == "FIND":
            what = "search for " + self.np(_term(term, 0))
        elif term is not None and term.head == "ACHIEVE":
            what = "deliver " + self.np(_term(_term(term, 0), 0))
        return f"I cannot {what}: {reason}."

    def revise(self, t: Term) -> str:
        words = ["deliver", self.np(_term(t, 0))]
        for change in t.args[1:]:
            if isinstance(change, Term):
                words.append(
                    self.destination(_term(change, 0)) if change.head == "DESTINATION" else self.tspec(change)
                )
        return " ".join(words + ["instead"])

    def destination(self, dest: Term) -> str:
        relation = _term(dest, 1) if dest.head == "THE" else dest
        place = _term(relation, 0)
        if relation.head == "IN" and kind_group(place) == "furniture":
            return "into " + self.np(place)
        return "to " + self.np(place)

    def holds(self, t: Term) -> str:
        state = _term(t, 0)
        times = " ".join(self.tspec(s) for s in t.args[1:] if isinstance(s, Term))
        who = _term(state, 0)
        if state.head in ("OPEN", "CLOSED"):
            text = f"{self.np(who, subject=True)} is {state.head.lower()}"
        else:
            text = (
                f"{self.np(who, subject=True)} will be "
                + {
                    "OUT-OF": lambda: "out of " + self.np(_term(state, 1)),
                    "AWAY": lambda: "away",
                    "BACK": lambda: "back",
                }[state.head]()
            )
        return f"{text} {times}" if times else text

    def tspec(self, t: Term) -> str:
        word = {
            "BEFORE": "before",
            "UNTIL": "until",
            "AT-TIME": "at",
            "WITHIN": "within",
            "FOR": "for",
            "AFTER": "in",
        }.get(t.head)
        if word is None:
            raise GenerationError(f"no English for the time specification {t.head}")
        x = _term(t, 0)
        return f"{word} {clock_text(x) if x.head == 'TIME' else duration_text(x)}"

    # ------------------------------------------------------------------ descriptions
    def np(self, t: Term, subject: bool = False) -> str:
        """A noun phrase for a designator: 'the yellow book on Michael's desk in room A-120'."""
        if t == IT:
            return "it"
        if t == self.speaker:
            return "I" if subject else "me"
        if t == self.addressee:
            return "you"
        if not is_designator(t):
            raise GenerationError(f"no noun phrase for {t.head} terms")
        kind = kind_of(t)
        if kind in ("PERSON", "ROBOT"):
            return person_text(name_of(t) or "someone")
        ps = {p.head: p for p in props(t)}
        owner = self.possessive(_term(ps["OWNER"], 0)) if "OWNER" in ps else None
        if kind == "ROOM":
            return self._room(ps, owner)
        if kind == "DOOR":
            return f"{owner} door" if owner else "the door of " + self.np(_term(ps["OF"], 0))
        det = owner or ("the" if t.head == "THE" else "a")
        words = [w for w in (_atom(ps, "SIZE"), _atom(ps, "COLOR")) if w]
        if kind == "ONE":
            if owner and len(ps) == 1:
                return owner
            words = ["the", *words, "one"]
        else:
            if ps.get("FUNCTION") is not None:
                words.append(_atom(ps, "FUNCTION"))
            words = [det, *words, kind.lower()]
            if det == "a" and words[1][:1] in "aeiou":
                words[0] = "an"
        if "NAME" in ps:
            words += ["named", _atom(ps, "NAME")]
        for rel in ("ON", "IN", "WITH"):
            if rel in ps:
                words += [rel.lower(), self.np(_term(ps[rel], 0))]
        return " ".join(words)

    def _room(self, ps: dict[str, Term], owner: str | None) -> str:
        if "NUMBER" in ps:
            return f"room {ps['NUMBER'].args[0]}"
        function = (
            ROOM_FUNCTIONS.get(str(ps["FUNCTION"].args[0]), str(ps["FUNCTION"].args[0]).lower())
            if "FUNCTION" in ps
            else "office"
        )
        return f"{owner} {function}" if owner else f"the {function}"

    def possessive(self, who: Term) -> str:
        if who == self.speaker:
            return "my"
        if who == self.addressee:
            return "your"
        return person_text(name_of(who) or "someone") + "'s"


def say(term: Term, speaker: str | None = None, addressee: str | None = None, robot: str = "rhino") -> str:
    """The text of `term` from `speaker` to `addressee`, named as people ('rhino': the robot)."""
    return Generator(
        party(speaker, robot) if speaker else None, party(addressee, robot) if addressee else None
    ).text(term)


def person_text(name: str) -> str:
    return f"the {name}" if name in ROLE_NAMES else name.capitalize()


def clock_text(t: Term) -> str:
    """'12:30'; hours before 7 get 'am' (without it the parser reads office hours: 3 → 15:00)."""
    hour, minute = (int(v) for v in str(t.args[0]).split(":"))
    if hour < 7:
        return f"{hour or 12}:{minute:02d} am"
    return f"{hour}:{minute:02d}"


def duration_text(t: Term) -> str:
    amount, unit = t.args[0], str(t.args[1])
    word = "hour" if unit == "HOURS" else "minute"
    return f"{amount} {word}{'' if amount == 1 else 's'}"


def _term(t: Term, i: int) -> Term:
    if i >= len(t.args) or not isinstance(t.args[i], Term):
        raise GenerationError(f"{t.head} needs a term as argument {i + 1}")
    return t.args[i]  # type: ignore[return-value]


def _atom(ps: dict[str, Term], head: str) -> str:
    p = ps.get(head)
    value: Arg | None = p.args[0] if p is not None and p.args else None
    return str(value).lower() if value is not None else ""
