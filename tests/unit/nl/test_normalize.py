"""From mail bodies to the grammar's tokens: noise, quotes and signatures out, words normalized."""

from __future__ import annotations

import pytest

from modules.nl_server.normalize import clean_body, sentences
from tests.unit.nl.helpers import INTERP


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
        ("80% in A-120, fifty percent", ["80 percent in a-120 50 percent"]),
        ("dont bring it, its in A-111, cant u?", ["do not bring it it 's in a-111 can not you"]),
        ("before half past two or quarter to three", ["before half past 2 or quarter to 3"]),
        ("in eighty-five minutes", ["in 85 minutes"]),
    ],
)
def test_sentences(text, expected):
    assert sentences(text) == expected


SPELLER = INTERP.parser.speller


@pytest.mark.parametrize(
    "text,expected",
    [
        ("pleas bring teh red lettr to the libary", "bring the red letter to the library"),
        ("put it on micheal's deks", "put it on michael 's desk"),
        ("take it to jans desk", "take it to jan 's desk"),
        ("brign the yelow book", "bring the yellow book"),
        ("thnaks", "thanks"),
    ],
)
def test_typing_errors_become_the_one_vocabulary_word_an_edit_away(text, expected):
    assert sentences(text, SPELLER) == [expected]


@pytest.mark.parametrize(
    "word",
    ["bob", "stapler", "weather", "gren", "asdf", "ten", "a-120", "12:30", "x" * 40],
)
def test_words_without_one_near_vocabulary_word_stay_as_written(word):
    """Unknown people stay unknown (the resolver says so), "gren" is green or grey, numbers
    and long words are not touched."""
    assert SPELLER.correct(word) == word


def test_clean_body_keeps_the_writers_text_and_sets_aside_what_they_quote():
    body = (
        "Hi Rhino,\n\nthe first one.\n\nThanks,\nWolfram\n\n"
        "On Fri, 24 Oct 1997, Rhino wrote:\n> Do you mean 'a' or\n"
        "> 'b'?\n-- \nWolfram Burgard\nUniversity of Bonn"
    )
    own, quoted = clean_body(body, "wolfram")
    assert own == "Hi Rhino, the first one."
    assert quoted == "Do you mean 'a' or 'b'?"


def test_signatures_people_type():
    assert clean_body("bring it to jan. cheers, wolfram")[0] == "bring it to jan."
    assert clean_body("bring it to jan\nthx\nwolfram", "wolfram")[0] == "bring it to jan"
    assert clean_body("bring it to jan\n- Wolfram B.", "wolfram")[0] == "bring it to jan"
    assert clean_body("OK, thanks!")[0] == "OK, thanks!"


def test_a_lone_name_or_thanks_is_the_message_not_a_signature():
    assert clean_body("Michael")[0] == "Michael"
    assert clean_body("Thanks")[0] == "Thanks"
    assert clean_body("bring it to jan\nCheers, Hanno")[0] == "bring it to jan"
    assert clean_body("bring it to jan\nMichael", "michael")[0] == "bring it to jan"
