"""The parser reads every sentence the generator writes back into the same term (book §3.1.2:
the robot's mail is quoted in people's answers). Terms are drawn at random from the map's
people, rooms and furniture and the grammar's colours, sizes and kinds of items; searches
with hints and hedges (§6.4.3) as well, and their acknowledgement ("I will look for ...")."""

from __future__ import annotations

from hypothesis import given, settings
from hypothesis import strategies as st

from modules.nl_server.generator import Generator
from modules.nl_server.hints import RELATIONS, Find, hint, probabilities, tell
from modules.nl_server.normalize import clean_body
from modules.nl_server.terms import IT, Term, clock, designator, duration, loc, person, robot
from tests.unit.nl.helpers import INTERP, OBJECTS, mail
from tests.unit.nl.test_corpus import CASES, MAIL_CASES

SPEAKER, ADDRESSEE = person("wolfram"), robot()
PEOPLE = sorted(o["name"] for o in OBJECTS if o["category"] == "person")
ROOMS = sorted(o["name"] for o in OBJECTS if o["category"] == "room")
FURNITURE_NAMES = sorted(
    o["name"] for o in OBJECTS if o["category"] in ("desk", "table", "shelf", "wastebasket")
)
COLOURS = ["RED", "YELLOW", "GREEN", "BLUE", "WHITE", "BLACK", "BROWN", "GREY", "ORANGE", "PURPLE", "PINK"]
SIZES = ["BIG", "SMALL", "TALL", "HEAVY", "THICK", "THIN"]
KINDS = [
    "LETTER",
    "BOOK",
    "PARCEL",
    "PACKAGE",
    "ENVELOPE",
    "DOCUMENT",
    "FOLDER",
    "FILE",
    "BOX",
    "MUG",
    "CUP",
    "KEY",
    "REPORT",
    "PAPER",
    "JOURNAL",
    "MAGAZINE",
    "NOTE",
    "FORM",
    "DISK",
    "CD",
    "PRINTOUT",
    "MANUSCRIPT",
    "THESIS",
    "ITEM",
]
FUNCTIONS = ["LIBRARY", "MEETING-ROOM", "CLASSROOM", "OFFICE", "LAB"]


def T(head, *args):
    return Term(head, tuple(args))


def maybe(strategy):
    return st.none() | strategy


people = st.sampled_from(PEOPLE).map(person)
rooms = st.one_of(
    st.sampled_from(ROOMS).map(lambda n: designator("ROOM", T("NUMBER", n))),
    st.sampled_from(FUNCTIONS).map(lambda f: designator("ROOM", T("FUNCTION", f))),
    people.map(lambda p: designator("ROOM", T("OWNER", p))),
)


@st.composite
def furniture(draw):
    kind = draw(st.sampled_from(["DESK", "TABLE", "SHELF", "WASTEBASKET"]))
    ps = [T("COLOR", c) for c in [draw(maybe(st.sampled_from(COLOURS)))] if c]
    ps += [T("SIZE", s) for s in [draw(maybe(st.sampled_from(SIZES)))] if s]
    if kind == "TABLE" and draw(st.booleans()):
        ps.append(T("FUNCTION", "MEETING"))
    if draw(st.booleans()):
        ps.append(T("OWNER", draw(people)))
    if draw(st.integers(0, 5)) == 0:
        ps.append(T("NAME", draw(st.sampled_from(FURNITURE_NAMES)).upper()))
    elif draw(st.booleans()):
        ps.append(T("IN", draw(rooms)))
    return designator(kind, *ps)


@st.composite
def items(draw, placed=True):
    ps = [T("COLOR", c) for c in [draw(maybe(st.sampled_from(COLOURS)))] if c]
    ps += [T("SIZE", s) for s in [draw(maybe(st.sampled_from(SIZES)))] if s]
    owned = draw(st.integers(0, 4)) == 0
    if owned:
        ps.append(T("OWNER", draw(people)))
    where = draw(st.sampled_from(["none", "on", "in-room", "in-furniture", "with"])) if placed else "none"
    if where == "on":
        ps.append(T("ON", draw(furniture())))
    elif where == "in-room":
        ps.append(T("IN", draw(rooms)))
    elif where == "in-furniture":
        ps.append(T("IN", draw(furniture())))
    elif where == "with":
        ps.append(T("WITH", draw(people)))
    det = "THE" if owned else draw(st.sampled_from(["THE", "A"]))
    return designator(draw(st.sampled_from(KINDS)), *ps, det=det)


clocks = st.builds(clock, st.integers(0, 23), st.integers(0, 59))
durations = st.one_of(
    st.builds(duration, st.integers(1, 300), st.just("MINUTES")),
    st.builds(duration, st.integers(1, 24), st.just("HOURS")),
)
deadlines = st.one_of(clocks.map(lambda c: T("BEFORE", c)), durations.map(lambda d: T("WITHIN", d)))
state_times = st.one_of(
    durations.map(lambda d: T("FOR", d)),
    clocks.map(lambda c: T("UNTIL", c)),
    clocks.map(lambda c: T("AT-TIME", c)),
    durations.map(lambda d: T("AFTER", d)),
    clocks.map(lambda c: T("BEFORE", c)),
    durations.map(lambda d: T("WITHIN", d)),
)
destinations = st.one_of(
    furniture().map(lambda f: loc("ON", f)),
    rooms.map(lambda r: loc("IN", r)),
    furniture().map(lambda f: loc("IN", f)),
    people.map(lambda p: loc("AT", p)),
)
doors = st.one_of(
    people.map(lambda p: designator("DOOR", T("OWNER", p))),
    rooms.map(lambda r: designator("DOOR", T("OF", r))),
)


@st.composite
def achieves(draw):
    deadline = draw(maybe(deadlines))
    return T("ACHIEVE", T("LOC", draw(items()), draw(destinations)), *([deadline] if deadline else []))


@st.composite
def holds(draw):
    who = draw(people)
    state = draw(
        st.one_of(
            rooms.map(lambda r: T("OUT-OF", who, r)),
            st.just(T("AWAY", who)),
            st.just(T("BACK", who)),
            st.builds(lambda x, s: T(s, x), doors | rooms, st.sampled_from(["OPEN", "CLOSED"])),
        )
    )
    when = draw(maybe(state_times))
    return T("HOLDS", state, *([when] if when else []))


@st.composite
def revisions(draw):
    changes = [T("DESTINATION", d) for d in [draw(maybe(destinations))] if d]
    deadline = draw(maybe(deadlines) if changes else deadlines)
    return T("REVISE", draw(st.just(IT) | items()), *changes, *([deadline] if deadline else []))


strengths = st.none() | st.sampled_from(["CERTAIN", "LIKELY", "POSSIBLE"]) | st.integers(0, 100)
hints = st.one_of(
    st.builds(lambda r, s: hint("IN", r, s), rooms, strengths),
    st.builds(hint, st.sampled_from(RELATIONS), furniture(), strengths),
)
searches = st.builds(
    lambda item, hs, deadline, dest: Find(item, dest, deadline, tuple(hs)).term(),
    st.just(IT) | items(placed=False),
    st.lists(hints, max_size=3),
    maybe(deadlines),
    maybe(destinations),
)
tells = st.builds(tell, st.just(IT) | items(placed=False), st.lists(hints, min_size=1, max_size=3))

ones = st.one_of(
    people.map(lambda p: designator("ONE", T("OWNER", p))),
    st.sampled_from(COLOURS).map(lambda c: designator("ONE", T("COLOR", c))),
    furniture().map(lambda f: designator("ONE", T("ON", f))),
    rooms.map(lambda r: designator("ONE", T("IN", r))),
)
contents = st.one_of(
    achieves(),
    holds(),
    revisions(),
    (st.just(IT) | items()).map(lambda x: T("CANCEL", x)),
    achieves().map(lambda a: T("COMMIT", a)),
    st.builds(lambda a, why: T("FAILED", a, *why), achieves(), st.lists(holds(), max_size=2)),
    st.lists(achieves(), min_size=1, max_size=2).map(lambda rs: T("OR", *rs)),
    (items() | people | furniture() | rooms).map(lambda x: T("WHERE", x)),
    st.builds(lambda x, s: T("WHETHER", T(s, x)), doors | rooms, st.sampled_from(["OPEN", "CLOSED"])),
    st.just(T("STATUS", ADDRESSEE)),
    st.sampled_from([1, 2, 3, 4, 5, -1]).map(lambda n: T("CHOOSE", n)),
    st.sampled_from([T("YES"), T("NO"), T("OK")]),
    furniture(),
    rooms,
    doors,
    ones,
    searches,
    searches.map(lambda f: T("COMMIT", f)),
    tells,
)


def parse(text: str) -> Term | None:
    return INTERP.parser.parse(clean_body(text)[0], SPEAKER, ADDRESSEE).term


@settings(max_examples=300, deadline=None)
@given(contents)
def test_every_generated_sentence_parses_back_to_its_term(term):
    text = Generator(SPEAKER, ADDRESSEE).text(term)
    assert parse(text) == term, text


def test_the_corpus_parses_round_trip():
    for sender, body, *_ in CASES + [("wolfram", body) for body, _ in MAIL_CASES]:
        speaker = person(sender)
        term = INTERP.parser.parse(clean_body(body)[0], speaker, ADDRESSEE).term
        if term is not None:
            text = Generator(speaker, ADDRESSEE).text(term)
            assert INTERP.parser.parse(clean_body(text)[0], speaker, ADDRESSEE).term == term, text


@settings(max_examples=100, deadline=None)
@given(searches)
def test_a_search_read_back_has_the_same_probabilities(term):
    """Same meaning: the hints' probabilities of the acknowledgement are those of the request."""
    back = parse(Generator(SPEAKER, ADDRESSEE).text(T("COMMIT", term)))
    assert back is not None and back.head == "COMMIT"
    assert probabilities(Find.of(back.args[0]).hints) == probabilities(Find.of(term).hints)


def test_the_book_examples_in_pseudo_english():
    gen = Generator()
    big_desk = Term.read(
        "(THE BOOK (COLOR YELLOW) (ON (THE DESK (SIZE BIG) (IN (THE ROOM (NUMBER A-120))))))"
    )
    assert gen.np(big_desk) == "the yellow book on the big desk in room A-120"
    ack = Term.read("(AND (OK) (HOLDS (BACK (THE PERSON (NAME LIBRARIAN))) (AT-TIME (TIME 12:45))))")
    assert Generator(robot(), person("librarian")).text(ack) == "OK. You will be back at 12:45."


def test_the_robot_acknowledges_a_search_with_its_hints_and_deadline():
    request = INTERP.interpret(
        mail(
            "wolfram",
            "Could you find my red letter? It is probably in A-120, next to Michael's desk, or in A-111. "
            "I need it in 10 minutes.",
        )
    )
    (reading,) = request.resolution.readings
    ack = INTERP.generate(T("COMMIT", reading.term), speaker="rhino", addressee="wolfram")
    assert ack == (
        "I will look for your red letter within 10 minutes, probably next to Michael's desk in room A-120, "
        "or in room A-111."
    )
    back = INTERP.parser.parse(ack, robot(), person("wolfram")).term
    assert back == T("COMMIT", reading.term)
