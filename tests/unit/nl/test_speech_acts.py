"""Mail → KQML speech acts (Fig. 3.3) and the service-argument form of a mail."""

from __future__ import annotations

import pytest

from modules.nl_server.interpreter import Mail
from modules.nl_server.speech_acts import mail_date, performative, person_of_address
from modules.nl_server.terms import Term
from tests.unit.nl.helpers import BOOK_DATE, INTERP, mail


def test_the_books_mail_is_a_request_with_sender_receiver_and_time():
    act = INTERP.interpret(
        Mail(
            "Hanno Peters <hanno+tcx@a-wing.local>",
            "Library book",
            "Could you please bring the yellow book on the desk in room a-120 to the library before 12:30",
            BOOK_DATE,
            "<42@a-wing.local>",
        )
    ).speech_act
    assert (act.performative, act.sender, act.receiver, act.time) == (
        "REQUEST",
        "hanno",
        "rhino",
        "1997-10-24T12:03:57",
    )
    kqml = act.to_term()
    assert kqml.head == "REQUEST"
    assert str(kqml).startswith(
        "(REQUEST :SENDER (THE PERSON (NAME HANNO)) :RECEIVER (THE ROBOT (NAME RHINO)) "
        ':TIME (THE TIME-INSTANT (DATE "1997-10-24T12:03:57")) '
        ':SUBJECT "Library book" :REPLY-WITH "<42@a-wing.local>"'
    )
    assert kqml.args[-2] == ":CONTENT" and kqml.args[-1].head == "ACHIEVE"
    assert Term.read(str(kqml)) == kqml


@pytest.mark.parametrize(
    "content,replying,expected",
    [
        ("(ACHIEVE (LOC (IT) (THE LOC (AT (THE PERSON (NAME JAN))))))", False, "REQUEST"),
        ("(ACHIEVE (LOC (IT) (THE LOC (AT (THE PERSON (NAME JAN))))))", True, "REPLY"),
        ("(CANCEL (IT))", False, "REQUEST"),
        ("(WHERE (IT))", False, "QUERY"),
        ("(HOLDS (AWAY (THE PERSON (NAME JAN))))", False, "INFORM"),
        ("(CHOOSE 1)", False, "REPLY"),
        ("(THE DESK)", False, "REPLY"),
        ("(OK)", False, "ACKNOWLEDGE"),
        ("(AND (OK) (CANCEL (IT)))", False, "REQUEST"),
        ("(FROB)", False, "UNKNOWN"),
    ],
)
def test_performatives(content, replying, expected):
    assert performative(Term.read(content), replying) == expected
    assert performative(None) == "UNKNOWN"


def test_a_reply_names_the_mail_it_answers():
    act = INTERP.interpret(mail("wolfram", "the first one", in_reply_to="<q@a-wing.local>")).speech_act
    assert act.in_reply_to == "<q@a-wing.local>" and ":IN-REPLY-TO" in act.to_term().args


def test_addresses_and_dates():
    assert person_of_address("Rhino <RHINO+tcx@a-wing.local>") == "rhino"
    assert person_of_address("") == "anonymous"
    assert mail_date("Fri, 24 Oct 1997 12:03:57").hour == 12
    assert mail_date("1997-10-24T12:03:57").minute == 3
    assert mail_date("yesterday") is None and mail_date("") is None


@pytest.mark.parametrize(
    "args,error",
    [
        ({}, "from"),
        ({"from": 3}, "from"),
        ({"from": "a@b", "body": ["x"]}, "body"),
        ({"sender": "a@b", "date": 1}, "date"),
    ],
)
def test_mail_arguments_are_checked(args, error):
    with pytest.raises(ValueError, match=error):
        Mail.from_dict(args)


def test_mail_from_an_announced_email():
    m = Mail.from_dict(
        {
            "id": "1.M1P1Q1.x",
            "sender": "jan@a-wing.local",
            "subject": "s",
            "body": "b",
            "date": "",
            "notes": [],
            "t": 1.0,
        }
    )
    assert (m.sender, m.body) == ("jan@a-wing.local", "b")
