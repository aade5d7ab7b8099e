"""From mail bodies to the grammar's tokens: noise, quotes and signatures out, words normalized."""

from __future__ import annotations

import pytest

from modules.nl_server.normalize import clean_body, sentences


@pytest.mark.parametrize(
    "text,expected",
    [
        (
            "Could you please bring the book to A-120 before 12.30?",
            ["could you bring the book to a-120 before 12:30"],
        ),
        ("I'll be out for forty-five minutes. Thanks!", ["i will be out for 45 minutes", "thanks"]),
        ("I can't; the library's closed", ["i can not", "the library 's closed"]),
        ("by eleven o'clock, within twenty five minutes", ["by 11 oclock within 25 minutes"]),
        ("the first one", ["the first one"]),
        ("the 2nd one", ["the second one"]),
        ("at 3pm", ["at 3 pm"]),
        ("Do you mean 'deliver it' or \u2018deliver that\u2019?", ["do you mean deliver it or deliver that"]),
        ("mail wolfram@a-wing.local or see http://x.org/a.b", ["mail or see"]),
        ("  \n  ", []),
    ],
)
def test_sentences(text, expected):
    assert sentences(text) == expected


def test_clean_body_keeps_the_writers_text_and_sets_aside_what_they_quote():
    body = (
        "Hi Rhino,\n\nthe first one.\n\nThanks,\nWolfram\n\n"
        "On Fri, 24 Oct 1997, Rhino wrote:\n> Do you mean 'a' or\n"
        "> 'b'?\n-- \nWolfram Burgard\nUniversity of Bonn"
    )
    own, quoted = clean_body(body, "wolfram")
    assert own == "Hi Rhino, the first one."
    assert quoted == "Do you mean 'a' or 'b'?"


def test_a_lone_name_or_thanks_is_the_message_not_a_signature():
    assert clean_body("Michael")[0] == "Michael"
    assert clean_body("Thanks")[0] == "Thanks"
    assert clean_body("bring it to jan\nCheers, Hanno")[0] == "bring it to jan"
    assert clean_body("bring it to jan\nMichael", "michael")[0] == "bring it to jan"
