"""The term representation: Lisp text, data for the bus, canonical designators."""

from __future__ import annotations

import pytest
from hypothesis import given
from hypothesis import strategies as st

from modules.nl_server.terms import IT, Term, TermError, Text, designator, name_of, person, replace_at, robot

FIG_3_4 = """(ACHIEVE
 (LOC (THE BOOK (COLOR YELLOW)
       (ON (THE DESK (OWNER (THE PERSON (NAME MICHAEL)))
                     (IN (THE ROOM (NUMBER A-120))))))
      (THE LOC (IN (THE ROOM (FUNCTION LIBRARY))))))"""


def test_the_books_figure_reads_prints_and_converts():
    t = Term.read(FIG_3_4)
    assert t.head == "ACHIEVE"
    assert str(t) == " ".join(FIG_3_4.split())
    assert Term.read(str(t)) == t == Term.read(t.pretty()) == Term.from_data(t.to_data())
    book = t.args[0].args[0]
    assert book.value("COLOR") == "YELLOW" and book.get("ON") is not None and book.get("IN") is None


def test_atoms_numbers_and_quoted_text():
    t = Term("X", ("A-120", 45, -1, Text('a "quoted" subject'), IT))
    assert Term.read(str(t)) == t
    assert isinstance(Term.read(str(t)).args[3], Text)
    assert t.to_data() == ["X", "A-120", 45, -1, {"text": 'a "quoted" subject'}, ["IT"]]


@pytest.mark.parametrize("text", ["", "(", ")", "(A (B)", "(A) (B)", "ATOM", "(12 A)", '("x" A)'])
def test_bad_text_is_a_term_error(text):
    with pytest.raises(TermError):
        Term.read(text)


@pytest.mark.parametrize(
    "data", [[], "X", [1], [["A"]], ["A", 1.5], ["A", True], ["A", {"x": 1}], ["A", "has space"], None]
)
def test_bad_data_is_a_term_error(data):
    with pytest.raises(TermError):
        Term.from_data(data)


@given(
    st.recursive(
        st.sampled_from(["A", "B-1", "12:30", ":KEY"]) | st.integers(-5, 100) | st.text(max_size=5).map(Text),
        lambda kids: st.builds(
            lambda h, a: Term(h, tuple(a)), st.sampled_from(["F", "THE", "LOC"]), st.lists(kids, max_size=3)
        ),
        max_leaves=12,
    ).filter(lambda x: isinstance(x, Term))
)
def test_text_and_data_round_trip(term):
    assert Term.read(str(term)) == term
    assert Term.read(term.pretty(width=20)) == term
    assert Term.from_data(term.to_data()) == term


def test_designator_properties_are_canonical_whatever_the_order():
    owner = Term("OWNER", (person("michael"),))
    room = Term("IN", (designator("ROOM", Term("NUMBER", ("A-120",))),))
    assert designator("DESK", room, owner, Term("COLOR", ("GREY",))) == designator(
        "DESK", Term("COLOR", ("GREY",)), owner, room
    )
    assert str(designator("DESK", room, owner)).startswith("(THE DESK (OWNER")


def test_helpers():
    assert name_of(person("Michael")) == "michael" and name_of(robot()) == "rhino" and name_of(IT) is None
    t = Term.read("(A (B (C)) (D))")
    assert replace_at(t, (0, 0), Term("X")) == Term.read("(A (B (X)) (D))")
