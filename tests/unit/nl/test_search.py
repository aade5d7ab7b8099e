"""Search requests with hints (book §6.4.3): the hedge table, the speech acts in the book's form,
the job the SRC takes, the reasons a search cannot be made, and how the dialogue of today's SRC
takes such mail (in process, as tests/unit/nl/test_dialogue.py runs it)."""

from __future__ import annotations

import pytest

from modules.nl_server.hints import hint, probabilities
from modules.nl_server.terms import Term
from src_agent.search.places import PlaceSearch
from tests.unit.nl.helpers import INTERP, MORNING, ROOM, T, mail
from tests.unit.nl.test_dialogue import KM, system
from tests.unit.nl.test_dialogue import mail as dialogue_mail

BOOK_MAIL = (
    "Could you find my red letter? It is probably in A-120, next to Michael's desk, or in A-111. "
    "I need it in 10 minutes."
)


def shares(*strengths):
    return probabilities([hint("IN", T(ROOM("A-120")), s) for s in strengths])


@pytest.mark.parametrize(
    "strengths,expected",
    [
        (("CERTAIN",), [0.9]),
        (("LIKELY",), [0.6]),
        (("POSSIBLE",), [0.3]),
        ((None,), [0.8]),  # "it is on my desk"
        ((None, None), [0.4, 0.4]),  # "in A-120 or A-111": the book's 0.4 and 0.4
        (("LIKELY", None), [0.6, 0.32]),  # "probably in A-120, or in A-111": 0.8 of what is left
        ((80, None), [0.8, 0.16]),
        ((50, 30), [0.5, 0.3]),
        (("LIKELY", "LIKELY"), [0.5, 0.5]),  # hedges are no numbers: scaled down to fit 100 %
        ((80, "LIKELY", "POSSIBLE"), [0.8, 0.133, 0.067]),
        ((100, None), [1.0, 0.0]),
    ],
)
def test_hedges_and_percentages_become_probabilities(strengths, expected):
    values, error = shares(*strengths)
    assert values == expected and error == ""


def test_percentages_over_100_contradict_each_other():
    assert shares(80, 50)[1] == "the probabilities you gave add up to 130 %"
    assert shares(150)[1] == "the probabilities you gave add up to 150 %"
    assert shares("CERTAIN", "CERTAIN")[1] == ""


def test_the_book_example_as_speech_acts():
    act = INTERP.interpret(mail("wolfram", BOOK_MAIL)).speech_act
    request = act.to_term()
    assert request.head == "REQUEST"
    fields = dict(zip(request.args[::2], request.args[1::2]))
    assert fields[":CONTENT"] == T("(FIND (THE LETTER (COLOR RED) (OWNER (THE PERSON (NAME WOLFRAM)))))")
    assert fields[":DEADLINE"] == T("(WITHIN (DURATION 10 MINUTES))")
    contents = [dict(zip(t.args[::2], t.args[1::2]))[":CONTENT"] for t in act.tells()]
    assert contents == [
        T(
            "(PROBABILITY (NEXT-TO (THE DESK (OWNER (THE PERSON (NAME MICHAEL))) "
            "(IN (THE ROOM (NUMBER A-120))))) 0.6)"
        ),
        T("(PROBABILITY (IN (THE ROOM (NUMBER A-111))) 0.32)"),
    ]
    assert all(t.head == "TELL" for t in act.tells()) and len(act.to_dict()["tells"]) == 2


def test_the_job_of_the_book_example():
    (reading,) = INTERP.interpret(mail("wolfram", BOOK_MAIL)).resolution.readings
    assert reading.to_dict()["job"] == {
        "kind": "find",
        "item": ["THE", "LETTER", ["COLOR", "RED"], ["OWNER", ["THE", "PERSON", ["NAME", "WOLFRAM"]]]],
        "hints": [
            {"room": "A-120", "relation": "next-to", "landmark": "michael-desk", "p": 0.6},
            {"room": "A-111", "relation": "in", "landmark": None, "p": 0.32},
        ],
        "deadline": "1997-10-24T10:13:57",
        "deliver_to": None,
    }
    assert reading.times["deadline"] == reading.job["deadline"]  # as a delivery's deadline
    assert reading.refs == {"owner": "wolfram", "hint1": "michael-desk", "hint2": "A-111"}


def test_a_place_several_objects_fit_is_searched_at_each():
    (reading,) = INTERP.interpret(
        mail("jan", "find my mug. it is next to the desk in A-120")
    ).resolution.readings
    assert [(h["landmark"], h["p"]) for h in reading.job["hints"]] == [
        ("michael-desk", 0.4),
        ("dieter-desk", 0.4),
    ]


def test_find_it_and_bring_it_to_me():
    (reading,) = INTERP.interpret(
        mail("michael", "Please find the green book and bring it to me, maybe it is in the library")
    ).resolution.readings
    assert reading.job["deliver_to"] == "michael" and reading.job["hints"][0]["p"] == 0.3


@pytest.mark.parametrize(
    "body,date,reply",
    [
        (
            "find my red letter. 80% in A-120, 50% in A-111",
            MORNING,
            "I cannot search for your red letter: the probabilities you gave add up to 130 %.",
        ),
        (
            "find my red letter. it might be in A-999",
            MORNING,
            "I cannot search for your red letter: I do not know a room A-999.",
        ),
        (
            "find the blue book by 9 am",
            "Fri, 24 Oct 1997 11:00:00",
            "I cannot search for the blue book: the deadline 9:00 had passed when the mail was sent (11:00).",
        ),
        (
            "look for the blue book next to Wolfram's wastebasket",
            MORNING,
            "I cannot search for the blue book: there is no Wolfram's wastebasket in my map.",
        ),
    ],
)
def test_a_search_that_cannot_be_made_is_answered_with_the_reason(body, date, reply):
    res = INTERP.interpret(mail("wolfram", body, date)).resolution
    assert res.status == "impossible" and res.reply == reply


def test_a_hint_alone_is_an_inform_and_where_with_a_hint_a_search():
    alone = INTERP.interpret(mail("wolfram", "It is probably on the meeting table."))
    assert alone.speech_act.performative == "INFORM" and alone.parse.term.head == "TELL"
    asked = INTERP.interpret(mail("wolfram", "Where is the green book?"))
    assert asked.parse.term == Term.read("(WHERE (THE BOOK (COLOR GREEN)))")  # no hint: still a question


def test_the_dialogue_turns_search_mail_into_a_search_and_refuses_bad_hints_with_the_reason():
    """The SRC's NEW-EMAIL adaptor in process: the book's mail becomes a search request whose
    places the hints order (Michael's desk first), answered with the hints and the deadline; an
    impossible search is refused with the reason; a chain of verb phrases is a delivery."""
    ip, courier, dialogue, channel, *_ = system()
    courier.searcher = PlaceSearch(KM)
    ip.post(dialogue.receive, dialogue_mail(1, "hanno", BOOK_MAIL))
    ip.post(dialogue.receive, dialogue_mail(2, "wolfram", "find my letter. 80% in A-120, 50% in A-111"))
    ip.post(
        dialogue.receive,
        dialogue_mail(3, "wolfram", "get the blue letter from Hanno's desk and bring it to the library by 3"),
    )
    ip.run_until(10.0)
    assert channel.acked == ["m1", "m2", "m3"] and set(dialogue.handled) == {"m1", "m2", "m3"}
    bodies = [m["body"] for m in channel.sent]
    assert bodies[0] == (
        "I will look for your red letter within 10 minutes, probably next to Michael's desk in room "
        "A-120, or in room A-111."
    )
    assert "the probabilities you gave add up to 130 %" in bodies[1]
    assert bodies[2] == "I will deliver the blue letter on Hanno's desk to the library before 15:00."
    search, delivery = [r for r in courier.requests.values() if r.status == "pending"]
    assert (search.item, search.at, search.to) == ("red-letter", None, "hanno-desk")
    assert search.search[0] == "michael-desk" and search.deadline == pytest.approx(600.0, abs=5.0)
    assert (delivery.item, delivery.at, delivery.to, delivery.deadline) == (
        "blue-letter",
        "hanno-desk",
        "librarian-desk",
        3 * 3600.0,
    )
