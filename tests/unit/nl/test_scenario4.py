"""The language side of the book's §6.4.1 dialogue (scenario 4): the ambiguous library-book
request, the robot's question, the answer, and the librarian's absence."""

from __future__ import annotations

from modules.nl_server.terms import Term
from tests.unit.nl.helpers import BOOK_DATE, INTERP, mail

REQUEST = "Could you bring the book on the desk in room A-120 to the library"


def test_the_request_is_ambiguous_with_both_desks_of_a120():
    result = INTERP.interpret(mail("librarian", REQUEST, BOOK_DATE))
    res = result.resolution
    assert result.speech_act.performative == "REQUEST"
    assert res.status == "ambiguous"
    assert sorted(r.refs["source"] for r in res.readings) == ["dieter-desk", "michael-desk"]
    assert {r.refs["destination"] for r in res.readings} == {"A-110"}
    assert [r.text for r in res.readings] == [
        "Deliver the book on Michael's desk in room A-120 to the library.",
        "Deliver the book on Dieter's desk in room A-120 to the library.",
    ]


def test_the_question_and_its_answers_over_mail():
    readings = [r.term for r in INTERP.interpret(mail("librarian", REQUEST, BOOK_DATE)).resolution.readings]
    question = INTERP.generate(Term("OR", tuple(readings)), speaker="rhino", addressee="librarian")
    assert question == (
        "Do you mean 'deliver the book on Michael's desk in room A-120 to the library' or "
        "'deliver the book on Dieter's desk in room A-120 to the library'?"
    )
    assert INTERP.remember_sent("<q1@a-wing.local>", "librarian@a-wing.local", question)
    for answer in ("Michael's desk", "the first one", "michael's"):
        res = INTERP.interpret(
            mail("librarian", answer, BOOK_DATE, in_reply_to="<q1@a-wing.local>")
        ).resolution
        assert res.status == "resolved" and res.readings[0].refs["source"] == "michael-desk", answer


def test_an_answer_quoting_the_question_resolves_without_the_robots_memory():
    readings = [r.term for r in INTERP.interpret(mail("librarian", REQUEST, BOOK_DATE)).resolution.readings]
    question = INTERP.generate(Term("OR", tuple(readings)), speaker="rhino", addressee="librarian")
    body = f"Michael's desk.\n\nOn Fri, 24 Oct 1997 12:04:35, Rhino wrote:\n> {question}\n"
    res = INTERP.interpret(
        mail("librarian", body, BOOK_DATE, in_reply_to="<unknown@a-wing.local>")
    ).resolution
    assert res.status == "resolved" and res.readings[0].refs["source"] == "michael-desk"


def test_the_librarian_will_be_out_of_the_library_for_45_minutes():
    result = INTERP.interpret(
        mail("librarian", "I will be out of the library for 45 minutes", "Fri, 24 Oct 1997 12:00:00")
    )
    assert result.speech_act.performative == "INFORM"
    assert result.parse.term == Term.read(
        "(HOLDS (OUT-OF (THE PERSON (NAME LIBRARIAN)) "
        "(THE ROOM (FUNCTION LIBRARY))) (FOR (DURATION 45 MINUTES)))"
    )
    (reading,) = result.resolution.readings
    assert reading.refs == {"person": "librarian", "place": "A-110"}
    assert reading.times["start"] == "1997-10-24T12:00:00" and reading.times["end"] == "1997-10-24T12:45:00"
    assert reading.times["end_clock"] == "12:45" and reading.times["duration_s"] == 45 * 60
    ack = Term.read("(AND (OK) (HOLDS (BACK (THE PERSON (NAME LIBRARIAN))) (AT-TIME (TIME 12:45))))")
    assert INTERP.generate(ack, speaker="rhino", addressee="librarian") == "OK. You will be back at 12:45."


def test_the_robots_failure_report_reads_back():
    report = Term.read(
        "(FAILED (ACHIEVE (LOC (THE BOOK (COLOR YELLOW) (ON (THE DESK (OWNER (THE PERSON (NAME MICHAEL))) "
        "(IN (THE ROOM (NUMBER A-120)))))) (THE LOC (ON (THE DESK (IN (THE ROOM (FUNCTION LIBRARY))))))) "
        "(BEFORE (TIME 12:30))) (HOLDS (CLOSED (THE ROOM (FUNCTION LIBRARY)))) "
        "(HOLDS (AWAY (THE PERSON (NAME LIBRARIAN))) (UNTIL (TIME 12:50))))"
    )
    text = INTERP.generate(report, speaker="rhino", addressee="wolfram")
    assert text == (
        "I can't deliver the yellow book on Michael's desk in room A-120 to the desk in the library "
        "before 12:30 because the library is closed and the librarian will be away until 12:50."
    )
    parsed = INTERP.interpret(mail("rhino", text)).parse.term
    assert parsed == report
