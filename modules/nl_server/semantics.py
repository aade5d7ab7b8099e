"""Parse trees of grammar.lark → terms of the internal representation (terms.py).

One method per grammar rule, bottom up. Pronouns become the mail's parties: "I", "me", "my"
the sender, "you", "your" the receiver, so "bring it to my desk" from Michael says
(THE DESK (OWNER (THE PERSON (NAME MICHAEL)))). A tree that makes no sense as a request
("put it on room A-120", two destinations) raises `SemanticError`; the parser then prefers
another reading of the sentence, or reports the reason.

A chain ("get X from Y and bring it to Z", "go to Y, get X and ...") is one delivery, its
pronoun the item the first verb named. A search request keeps the hints on where to look apart
from the item (hints.py), each with the hedge that was said for it; a sentence's hedge ("I
think", "it might be") is said for its first place. A request followed in the same sentence by
a hint or a deadline ("find my letter it is probably in A-120") is an AND of the two, which
discourse.py joins like sentences of one mail.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Any

from lark import Token, Transformer
from lark.visitors import Discard

from modules.nl_server.hints import TIME_LIMITS, Find, hint, tell
from modules.nl_server.terms import (
    IT,
    PEOPLE,
    Arg,
    Term,
    clock,
    designator,
    duration,
    is_designator,
    kind_group,
    kind_of,
    loc,
    props,
    with_prop,
)

LOCATION_PROPS = ("ON", "IN", "WITH")

_COLOURS = {"GRAY": "GREY"}
_SIZES = {"LARGE": "BIG", "LITTLE": "SMALL"}
_FURNITURE = {
    "TABLES": "TABLE",
    "DESKS": "DESK",
    "SHELVES": "SHELF",
    "BOOKSHELF": "SHELF",
    "BOOKSHELVES": "SHELF",
    "BOOKCASE": "SHELF",
    "BOOKCASES": "SHELF",
    "BIN": "WASTEBASKET",
    "BINS": "WASTEBASKET",
    "BASKET": "WASTEBASKET",
    "BASKETS": "WASTEBASKET",
    "WASTEBASKETS": "WASTEBASKET",
}
_ROOM_FUNCTIONS = {"MEETING ROOM": "MEETING-ROOM", "CLASS ROOM": "CLASSROOM", "LABORATORY": "LAB"}
_ORDINALS = {
    "FIRST": 1,
    "SECOND": 2,
    "THIRD": 3,
    "FOURTH": 4,
    "FIFTH": 5,
    "LAST": -1,
    "FORMER": 1,
    "LATTER": -1,
}
_IRREGULAR = {"BOXES": "BOX", "THESIS": "THESIS"}


class SemanticError(ValueError):
    """A sentence the grammar accepts but that describes nothing the robot can do or know."""


@dataclass(frozen=True)
class _Verb:
    kind: str  # deliver | fetch | put


@dataclass(frozen=True)
class _Source:
    place: Term


@dataclass(frozen=True)
class _Dest:
    prep: str  # TO | IN | ON
    place: Term


@dataclass(frozen=True)
class _Recipient:
    person: Term


@dataclass(frozen=True)
class _Carry:
    """The second verb of a chain: how the item goes, and where ("and put it on Z")."""

    verb: str
    dest: _Dest | None


@dataclass(frozen=True)
class _Strength:
    value: Arg  # CERTAIN | LIKELY | POSSIBLE, or a percentage


@dataclass(frozen=True)
class _Hint:
    """A place to look, as said: its relation (None: "or A-111", the relation of the place
    before) and how sure the writer is (None until a hedge or percentage is found for it)."""

    relation: str | None
    place: Term
    strength: Arg | None = None


@dataclass(frozen=True)
class _Hints:
    hints: tuple[Term, ...]


@dataclass(frozen=True)
class _Topic:
    """What a tour is to be about, as said: its words ("steam engines")."""

    words: tuple[str, ...]


def _where(prep: str, place: Term, what: str) -> str:
    """The relation a preposition and the kind of place give (ON a desk, IN a room, AT a person)."""
    group = kind_group(place)
    if group == "furniture":
        return "IN" if prep == "IN" else "ON"
    if group == "room":
        if prep == "ON":
            raise SemanticError(f"{what} cannot be on a room; say 'to' or 'in'")
        return "IN"
    if prep != "TO":
        raise SemanticError(f"{what} cannot be {prep.lower()} a person; say 'to'")
    return "AT"


@dataclass(frozen=True)
class Achieve:
    """A delivery as the sentence states it, before it becomes ACHIEVE or REVISE."""

    verb: str
    obj: Term
    source: Term | None = None
    dest: _Dest | None = None
    recipient: Term | None = None
    deadline: Term | None = None

    def destination(self) -> Term | None:
        if self.recipient is not None:
            return loc("AT", self.recipient)
        if self.dest is None:
            return None
        return loc(_where(self.dest.prep, self.dest.place, "a delivery"), self.dest.place)

    def item(self) -> Term:
        """The object, with a 'from' place folded into its description (on/in/with)."""
        if self.source is None:
            return self.obj
        if self.obj == IT:
            raise SemanticError("say which item you mean instead of 'it' when you name where it is")
        if any(p.head in LOCATION_PROPS for p in props(self.obj)):
            raise SemanticError("the sentence gives two places for the item; name one")
        group = kind_group(self.source)
        relation = {"furniture": "ON", "room": "IN", "person": "WITH"}[group]
        return designator(
            kind_of(self.obj), *props(self.obj), Term(relation, (self.source,)), det=self.obj.head
        )

    def goal(self, sender: Term) -> Term:
        """Where the item goes: the destination said, or for "bring"/"get" without one the sender."""
        dest = self.destination()
        if dest is None:
            if self.verb != "fetch":
                raise SemanticError(
                    "the sentence does not say where the item should go (say e.g. 'to the library')"
                )
            dest = loc("AT", sender)
        return dest

    def request(self, sender: Term) -> Term:
        args: tuple[Any, ...] = (Term("LOC", (self.item(), self.goal(sender))),)
        return Term("ACHIEVE", args + ((self.deadline,) if self.deadline is not None else ()))

    def revise(self) -> Term:
        changes: list[Term] = []
        dest = self.destination()
        if dest is not None:
            changes.append(Term("DESTINATION", (dest,)))
        if self.deadline is not None:
            changes.append(self.deadline)
        if not changes:
            raise SemanticError("'instead' of what? say the new destination or time")
        return Term("REVISE", (self.item(), *changes))


@dataclass(frozen=True)
class Look:
    """A search request as the sentence states it: the object, where to look, what then, by when."""

    obj: Term
    hints: tuple[Term, ...] = ()
    carry: _Carry | None = None
    deadline: Term | None = None

    def term(self, sender: Term) -> Term:
        dest = None
        if self.carry is not None:
            dest = Achieve(self.carry.verb, self.obj, dest=self.carry.dest).goal(sender)
        return Find(self.obj, dest, self.deadline, self.hints).term()


def _one_deadline(c: list[Any]) -> Term | None:
    found = [x for x in c if isinstance(x, Term) and x.head in TIME_LIMITS]
    if len(found) > 1:
        raise SemanticError("the sentence gives two deadlines; name one")
    return found[0] if found else None


def _carried(obj: Term) -> Term:
    """The object of a delivery or search: an item or 'it', never furniture or people."""
    if obj != IT and kind_group(obj) != "item":
        raise SemanticError("the robot carries items such as letters and books, not furniture or people")
    return obj


def _with_clauses(main: Term, c: list[Any]) -> Term:
    """A request and the hints or deadlines said after it in the same sentence (`c`'s terms)."""
    asides = _terms(c)
    return Term("AND", (main, *asides)) if asides else main


class _Word(str):
    """A normalized word of a word class (kind, room function, am/pm, door state)."""


class _Det(str):
    """THE or A."""


def _word(children: list[Any]) -> _Word:
    return next(c for c in children if isinstance(c, _Word))


def _tspec(head: str) -> Any:
    """The transformer method of a time specification: (BEFORE (TIME 12:30)), (FOR (DURATION 45 MINUTES))."""

    def method(self: Semantics, c: list[Any]) -> Term:
        return Term(head, tuple(_terms(c)))

    return method


def _constant(value: Any) -> Any:
    """The transformer method of a rule whose words all mean one thing: the verbs of a class
    ("bring", "get", "fetch": FETCH), the relations and hedges of hints, the pronouns."""

    def method(self: Semantics, _c: list[Any]) -> Any:
        return value

    return method


def _terms(children: list[Any]) -> list[Term]:
    return [c for c in children if isinstance(c, Term)]


def _token(children: list[Any]) -> str:
    return next(str(c) for c in children if isinstance(c, Token))


class Semantics(Transformer):  # type: ignore[type-arg]
    """Builds the term of one parse tree; `speaker`/`addressee` are the mail's sender/receiver."""

    def __init__(self, speaker: Term, addressee: Term) -> None:
        super().__init__()
        self.speaker, self.addressee = speaker, addressee

    # ------------------------------------------------------------------ sentence
    def _sentence(self, children: list[Any]) -> Term:
        (content,) = _terms(children)
        return content

    start = request_s = chain_s = find_s = state_s = query_s = answer_s = tour_s = _sentence

    def noise(self, _c: list[Any]) -> Term:
        return Term("NOISE")

    def prefix(self, _c: list[Any]) -> Any:
        return Discard

    suffix = modal = forget = be = away_w = and_then = find_v = left_v = hint_sep = prefix
    tour_give = tour_for = prefix

    # ------------------------------------------------------------------ requests
    def request(self, c: list[Any]) -> Term:
        achieve = next(x for x in c if isinstance(x, Achieve))
        return _with_clauses(achieve.request(self.speaker), c)

    def revise(self, c: list[Any]) -> Term:
        return c[-1].revise()

    def commit(self, c: list[Any]) -> Term:
        what = c[0]
        job = what.term(self.speaker) if isinstance(what, Look) else what.request(self.speaker)
        return Term("COMMIT", (job,))

    def failed(self, c: list[Any]) -> Term:
        return Term("FAILED", (c[0].request(self.speaker), *_terms(c[1:])))

    def cancel(self, c: list[Any]) -> Term:
        return Term("CANCEL", (_terms(c)[-1],))

    it = _constant(IT)
    deliver_v = _constant(_Verb("deliver"))
    fetch_v = _constant(_Verb("fetch"))
    put_v = _constant(_Verb("put"))

    def recipient(self, c: list[Any]) -> _Recipient:
        return _Recipient(c[0])

    def achieve(self, c: list[Any]) -> Achieve:
        verb = c[0].kind
        recipient = next((x.person for x in c if isinstance(x, _Recipient)), None)
        obj = next(x for x in c[1:] if isinstance(x, Term))
        args = c[-1]
        source = next((a.place for a in args if isinstance(a, _Source)), None)
        dest = next((a for a in args if isinstance(a, _Dest)), None)
        deadline = next((a for a in args if isinstance(a, Term)), None)
        if recipient is not None and dest is not None:
            raise SemanticError("the sentence names two receivers; name one")
        return Achieve(verb, _carried(obj), source, dest, recipient, deadline)

    def chain(self, c: list[Any]) -> Achieve:
        carry = next(x for x in c if isinstance(x, _Carry))
        source = next((x.place for x in c if isinstance(x, _Source)), None)
        return Achieve(carry.verb, _carried(c[1]), source, carry.dest, None, _one_deadline(c))

    def via(self, c: list[Any]) -> Achieve:
        went, then = c[0], c[-1]
        if then.source is not None:
            raise SemanticError("the sentence gives two places for the item; name one")
        return replace(then, source=went.place)

    take_v = _constant(_Verb("get"))
    drop_v = _constant(_Verb("put"))

    def carry(self, c: list[Any]) -> _Carry:
        verb = next(x for x in c if isinstance(x, _Verb))
        return _Carry(verb.kind, next((x for x in c if isinstance(x, _Dest)), None))

    def carry_dest(self, c: list[Any]) -> _Dest:
        return c[0]

    def go_to(self, c: list[Any]) -> _Source:
        return _Source(c[0])

    # ------------------------------------------------------------------ search requests
    def find(self, c: list[Any]) -> Term:
        look = next(x for x in c if isinstance(x, Look))
        return _with_clauses(look.term(self.speaker), c)

    def look(self, c: list[Any]) -> Look:
        obj = _carried(next(x for x in c if isinstance(x, Term)))
        if obj != IT and any(p.head in LOCATION_PROPS for p in props(obj)):
            raise SemanticError("say where I should look as a room or a piece of furniture")
        hints = next((x.hints for x in c if isinstance(x, _Hints)), ())
        carry = next((x for x in c if isinstance(x, _Carry)), None)
        return Look(obj, hints, carry, _one_deadline(c))

    def search_in(self, c: list[Any]) -> Look:
        return replace(self.look(c[1:]), hints=(self._hint("IN", c[0], None),))

    def lost(self, c: list[Any]) -> Term:
        return _with_clauses(self.look(c[:1]).term(self.speaker), c[1:])

    def need(self, c: list[Any]) -> Term:
        obj, deadline = _terms(c)
        return Term("REVISE", (_carried(obj), deadline))

    # ------------------------------------------------------------------ hints
    def tell(self, c: list[Any]) -> Term:
        """A TELL: the subject, and the hints with the sentence's hedge said for the first place."""
        subject = next((x for x in c if isinstance(x, Term)), IT)
        if subject != IT and kind_group(subject) != "item":
            raise SemanticError("I can only look for things such as letters and books")
        hints = next(x.hints for x in c if isinstance(x, _Hints))
        said = [x.value for x in c if isinstance(x, _Strength)]
        first = hints[0]
        if said and len(first.args) == 1:
            hints = (Term(first.head, (*first.args, said[-1])), *hints[1:])
        return tell(subject, hints)

    tell_hedged = tell_left = tell_bare = tell

    def hsubj(self, c: list[Any]) -> Term:
        return c[0]

    def hbe(self, c: list[Any]) -> Any:
        return next((x for x in c if isinstance(x, _Strength)), Discard)

    def hints(self, c: list[Any]) -> _Hints:
        """Each place with its strength; a place after "or" without a relation takes the one before."""
        out: list[Term] = []
        before = ("IN", "room")
        for h in c:
            if not isinstance(h, _Hint):
                continue
            group = kind_group(h.place)
            rel = h.relation
            if rel is None:
                rel = before[0] if before[1] == group else "IN" if group == "room" else "ON"
            out.append(self._hint(rel, h.place, h.strength))
            before = (rel, group)
        return _Hints(tuple(out))

    @staticmethod
    def _hint(relation: str, place: Term, strength: Arg | None) -> Term:
        if kind_group(place) == "room" and relation != "IN":
            raise SemanticError(f"a thing cannot be {relation.lower().replace('-', ' ')} a room; say 'in'")
        return hint(relation, place, strength)

    def hint_alt(self, c: list[Any]) -> _Hint:
        strengths = [x.value for x in c if isinstance(x, _Strength)]
        if len(strengths) > 1:
            raise SemanticError("say how sure you are once for each place")
        where = next(x for x in c if isinstance(x, _Hint))
        return replace(where, strength=strengths[0] if strengths else None)

    def hint_bare(self, c: list[Any]) -> _Hint:
        place = next(x for x in c if isinstance(x, Term))
        return self.hint_alt([_Hint(None, place), *(x for x in c if isinstance(x, _Strength))])

    def hplace(self, c: list[Any]) -> _Hint:
        return _Hint(c[0], c[1])

    def hplace_in_room(self, c: list[Any]) -> _Hint:
        room, relation, furniture = c
        if furniture.get("IN") is not None:
            raise SemanticError("the sentence gives two rooms for one place; name one")
        return _Hint(relation, with_prop(furniture, Term("IN", (room,))))

    h_in = _constant("IN")
    h_on = _constant("ON")
    h_next_to = _constant("NEXT-TO")
    h_in_front_of = _constant("IN-FRONT-OF")
    h_certain = _constant(_Strength("CERTAIN"))
    h_likely = _constant(_Strength("LIKELY"))
    h_possible = _constant(_Strength("POSSIBLE"))

    def hedge(self, c: list[Any]) -> _Strength:
        return c[0]

    pct_after = hedge

    def pct(self, c: list[Any]) -> _Strength:
        return _Strength(int(_token(c)))

    def dargs(self, c: list[Any]) -> list[Any]:
        return c

    pargs = dargs

    def source(self, c: list[Any]) -> _Source:
        return _Source(c[0])

    def dest_to(self, c: list[Any]) -> _Dest:
        return _Dest("TO", c[0])

    def dest_in(self, c: list[Any]) -> _Dest:
        return _Dest("IN", c[0])

    def dest_on(self, c: list[Any]) -> _Dest:
        return _Dest("ON", c[0])

    # ------------------------------------------------------------------ tours (the museum, §6.2)
    def tour(self, c: list[Any]) -> Term:
        """(TOUR (TOPIC STEAM-ENGINES) (FOR (DURATION 10 MINUTES))): both parts optional."""
        topics = [x for x in c if isinstance(x, _Topic)]
        lengths = [x for x in c if isinstance(x, Term) and x.head == "FOR"]
        if len(topics) > 1:
            raise SemanticError("the sentence asks for a tour about two topics; name one")
        if len(lengths) > 1:
            raise SemanticError("the sentence gives two lengths for the tour; name one")
        args: list[Term] = []
        if topics:
            args.append(Term("TOPIC", ("-".join(topics[0].words).upper(),)))
        return Term("TOUR", (*args, *lengths))

    tour_show = tour

    def tour_np(self, c: list[Any]) -> Any:
        return next((x for x in c if isinstance(x, Term)), Discard)

    def tour_minutes(self, c: list[Any]) -> Term:
        return Term("FOR", (self.duration(c),))

    def tour_arg(self, c: list[Any]) -> Any:
        return c[0]

    def tour_topic_of(self, c: list[Any]) -> _Topic:
        topics = [x for x in c if isinstance(x, _Topic)]
        if len(topics) > 1:
            raise SemanticError("I give a tour about one topic at a time; name one")
        return topics[0]

    def tour_topic(self, c: list[Any]) -> _Topic:
        return _Topic(tuple(str(x) for x in c if isinstance(x, str) and not isinstance(x, Token)))

    def topic_word(self, c: list[Any]) -> str:
        # a NAME, or the one literal alternative ("transport", a verb of deliveries), which the
        # parse tree keeps no token of
        return str(c[0]) if c else "transport"

    def tour_length(self, c: list[Any]) -> Term:
        return Term("FOR", tuple(_terms(c)))

    # ------------------------------------------------------------------ noun phrases
    def item(self, c: list[Any]) -> Term:
        det, owner, rest = self._det(c)
        return designator(_word(c), *owner, *_terms(rest), det=det)

    @staticmethod
    def _det(c: list[Any]) -> tuple[str, list[Term], list[Any]]:
        """(determiner, [owner], the other children) of a noun phrase; without one (people
        write "bring red letter to Michael") it is THE."""
        first = c[0] if c else None
        if isinstance(first, _Det):
            return first, [], c[1:]
        if isinstance(first, Term) and first.head == "OWNER":  # a possessive
            return "THE", [first], c[1:]
        return "THE", [], c

    def det_the(self, _c: list[Any]) -> _Det:
        return _Det("THE")

    def det_a(self, _c: list[Any]) -> _Det:
        return _Det("A")

    def poss(self, c: list[Any]) -> Term:
        return Term("OWNER", (c[0],))

    def my(self, _c: list[Any]) -> Term:
        return self.speaker

    def your(self, _c: list[Any]) -> Term:
        return self.addressee

    def colour(self, c: list[Any]) -> Term:
        value = _token(c).upper()
        return Term("COLOR", (_COLOURS.get(value, value),))

    def size(self, c: list[Any]) -> Term:
        value = _token(c).upper()
        return Term("SIZE", (_SIZES.get(value, value),))

    def kind(self, c: list[Any]) -> _Word:
        word = _token(c).upper()
        if word in _IRREGULAR:
            return _Word(_IRREGULAR[word])
        return _Word(word[:-1] if word.endswith("S") else word)

    def furn(self, c: list[Any]) -> tuple[str, tuple[Term, ...]]:
        word = " ".join(_token(c).upper().split())
        if word.startswith("MEETING "):
            return "TABLE", (Term("FUNCTION", ("MEETING",)),)
        return _FURNITURE.get(word, word), ()

    def room_fn(self, c: list[Any]) -> _Word:
        word = " ".join(_token(c).upper().split())
        return _Word(_ROOM_FUNCTIONS.get(word, word))

    def rel_on(self, c: list[Any]) -> Term:
        return Term("ON", (c[0],))

    def rel_in(self, c: list[Any]) -> Term:
        return Term("IN", (c[0],))

    def rel_with(self, c: list[Any]) -> Term:
        return Term("WITH", (c[0],))

    def rel_of(self, c: list[Any]) -> Term:
        return Term("OWNER", (c[0],))

    def furniture(self, c: list[Any]) -> Term:
        det, owner, rest = self._det(c)
        kind, implied = next(x for x in c if isinstance(x, tuple))
        extra = _terms(rest)
        if owner and any(p.head == "OWNER" for p in extra):
            raise SemanticError("the sentence names two owners of one piece of furniture")
        return designator(kind, *implied, *owner, *extra, det=det)

    def named_furniture(self, c: list[Any]) -> Term:
        return with_prop(self.furniture(c), Term("NAME", (_token(c).upper(),)))

    def room_number(self, c: list[Any]) -> Term:
        raw = _token(c).upper().replace("-", "")
        number = f"A-{raw}" if raw.isdigit() else f"{raw[0]}-{raw[1:]}"
        return designator("ROOM", Term("NUMBER", (number,)))

    def room_function(self, c: list[Any]) -> Term:
        return designator("ROOM", Term("FUNCTION", (c[0],)))

    def room_owner(self, c: list[Any]) -> Term:
        owner = next(x for x in c if isinstance(x, Term))
        if owner.head != "OWNER":
            owner = Term("OWNER", (owner,))
        function = next((x for x in c if isinstance(x, _Word)), "OFFICE")
        return designator("ROOM", owner, *(() if function == "OFFICE" else (Term("FUNCTION", (function,)),)))

    def door_owner(self, c: list[Any]) -> Term:
        return designator("DOOR", c[0])

    def door_of(self, c: list[Any]) -> Term:
        room = c[0] if isinstance(c[0], Term) else designator("ROOM", Term("FUNCTION", (c[0],)))
        return designator("DOOR", Term("OF", (room,)))

    def pname(self, c: list[Any]) -> Term:
        return designator("PERSON", Term("NAME", (_token(c).upper(),)))

    def robot(self, _c: list[Any]) -> Term:
        return designator("ROBOT", Term("NAME", ("RHINO",)))

    def me(self, _c: list[Any]) -> Term:
        return self.speaker

    def you(self, _c: list[Any]) -> Term:
        return self.addressee

    # ------------------------------------------------------------------ time
    def clock(self, c: list[Any], past: int = 0) -> Term:
        """A time of day; an hour without am/pm is one of the office day (7:00 to 18:59): "by 3"
        is 15:00, "by 9" 9:00. `past`: minutes after (or, negative, before) the hour said."""
        text = _token(c)
        ampm = next((x for x in c if isinstance(x, _Word)), None)
        hour_s, _, minute_s = text.partition(":")
        hour, minute = int(hour_s), int(minute_s or 0)
        if hour > 23 or minute > 59 or (ampm and not 1 <= hour <= 12) or (past and (minute or hour > 12)):
            raise SemanticError(f"{text}{' ' + ampm.lower() if ampm else ''} is not a time of day")
        if ampm == "PM" and hour < 12:
            hour += 12
        elif ampm == "AM" and hour == 12:
            hour = 0
        elif ampm is None and 1 <= hour <= 6:
            hour += 12
        minutes = (hour * 60 + minute + past) % (24 * 60)
        return clock(minutes // 60, minutes % 60)

    def half_past(self, c: list[Any]) -> Term:
        return self.clock(c, 30)

    def quarter_past(self, c: list[Any]) -> Term:
        return self.clock(c, 15)

    def quarter_to(self, c: list[Any]) -> Term:
        return self.clock(c, -15)

    def noon(self, _c: list[Any]) -> Term:
        return clock(12, 0)

    def ampm(self, c: list[Any]) -> _Word:
        return _Word(_token(c).upper())

    def unit(self, c: list[Any]) -> str:
        return "HOURS" if _token(c).startswith("h") else "MINUTES"

    def duration(self, c: list[Any]) -> Term:
        amount = int(_token(c))
        if not 0 < amount <= 24 * 60:
            raise SemanticError(f"{amount} is not a duration the robot plans with")
        return duration(amount, c[-1])

    def one_unit(self, c: list[Any]) -> Term:
        return duration(1, c[-1])

    def half_hour(self, _c: list[Any]) -> Term:
        return duration(30, "MINUTES")

    def quarter_hour(self, _c: list[Any]) -> Term:
        return duration(15, "MINUTES")

    before = _tspec("BEFORE")
    within = _tspec("WITHIN")
    during = _tspec("FOR")
    until = _tspec("UNTIL")
    at_time = _tspec("AT-TIME")
    after = _tspec("AFTER")

    # ------------------------------------------------------------------ informs
    @staticmethod
    def _holds(state: Term, rest: list[Term]) -> Term:
        return Term("HOLDS", (state, *rest))

    def out_of(self, c: list[Any]) -> Term:
        who, room, *rest = _terms(c)
        return self._holds(Term("OUT-OF", (self._person(who), room)), rest)

    def away(self, c: list[Any]) -> Term:
        who, *rest = _terms(c)
        return self._holds(Term("AWAY", (self._person(who),)), rest)

    def away_until(self, c: list[Any]) -> Term:
        who, when = _terms(c)
        return self._holds(Term("AWAY", (self._person(who),)), [Term("UNTIL", (when,))])

    def back(self, c: list[Any]) -> Term:
        who, *rest = _terms(c)
        return self._holds(Term("BACK", (self._person(who),)), rest)

    def thing_state(self, c: list[Any]) -> Term:
        thing = _terms(c)[0]
        state = _word(c)
        return self._holds(Term(state, (thing,)), _terms(c)[1:])

    def door_state(self, c: list[Any]) -> _Word:
        return _Word("OPEN" if _token(c) == "open" else "CLOSED")

    @staticmethod
    def _person(t: Term) -> Term:
        if not is_designator(t) or kind_of(t) not in PEOPLE:
            raise SemanticError("only people can be away or back")
        return t

    # ------------------------------------------------------------------ queries, answers
    def where(self, c: list[Any]) -> Term:
        return Term("WHERE", (_terms(c)[0],))

    def whether(self, c: list[Any]) -> Term:
        thing = _terms(c)[0]
        state = _word(c)
        return Term("WHETHER", (Term(state, (thing,)),))

    def status(self, _c: list[Any]) -> Term:
        return Term("STATUS", (self.addressee,))

    def or_query(self, c: list[Any]) -> Term:
        return Term("OR", tuple(a.request(self.addressee) for a in c))

    def choose(self, c: list[Any]) -> Term:
        n = next((x for x in c if isinstance(x, int) and not isinstance(x, bool)), None)
        if n is None:
            n = int(_token(c))
        if n == 0:
            raise SemanticError("options are counted from 1")
        return Term("CHOOSE", (n,))

    def ordinal(self, c: list[Any]) -> int:
        return _ORDINALS[_token(c).upper()]

    def yes(self, _c: list[Any]) -> Term:
        return Term("YES")

    def no(self, _c: list[Any]) -> Term:
        return Term("NO")

    def one_owner(self, c: list[Any]) -> Term:
        return designator("ONE", c[0])

    def one_adj(self, c: list[Any]) -> Term:
        return designator("ONE", *_terms(c))

    def one_rel(self, c: list[Any]) -> Term:
        return designator("ONE", *_terms(c))

    def ack(self, _c: list[Any]) -> Term:
        return Term("OK")
