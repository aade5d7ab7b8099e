"""The office-delivery sublanguage, sentence by sentence: what each mail body means (its term
in the book's Fig. 3.4 representation) and what it refers to in the A-wing's map."""

from __future__ import annotations

import pytest

from src_agent.dialogue.jobs import Calendar, request_args
from src_agent.knowledge import MapKnowledge
from tests.unit.nl.helpers import FN, INTERP, LIBRARY, MORNING, ROBOT, ROOM, P, T, mail

DESK_A120 = f"(THE DESK (IN {ROOM('A-120')}))"
YELLOW_BOOK_REQUEST = (
    f"(ACHIEVE (LOC (THE BOOK (COLOR YELLOW) (ON {DESK_A120})) "
    f"(THE LOC (IN {LIBRARY}))) (BEFORE (TIME 12:30)))"
)

# (sender, body, expected term or None, status, expectations: refs of each reading / reason / performative)
CASES = [
    # ---------------------------------------------------------------- requests
    (
        "wolfram",
        "Could you please bring the yellow book on the desk in room a-120 to the library before 12:30",
        YELLOW_BOOK_REQUEST,
        "ambiguous",
        {
            "refs": [
                {"source": "michael-desk", "destination": "A-110"},
                {"source": "dieter-desk", "destination": "A-110"},
            ],
            "act": "REQUEST",
            "times": {"deadline": "1997-10-24T12:30:00"},
        },
    ),
    (
        "wolfram",
        "Put the red letter on the meeting table in room A-111 on Michael's desk in room A-120.",
        f"(ACHIEVE (LOC (THE LETTER (COLOR RED) (ON (THE TABLE (FUNCTION MEETING) (IN {ROOM('A-111')}))))"
        f" (THE LOC (ON (THE DESK (OWNER {P('michael')}) (IN {ROOM('A-120')}))))))",
        "resolved",
        {"refs": [{"source": "meeting-table", "destination": "michael-desk"}]},
    ),
    (
        "wolfram",
        "deliver the green book from the librarian's desk in room A-110 to the desk in A-113",
        "(ACHIEVE (LOC (THE BOOK (COLOR GREEN) "
        f"(ON (THE DESK (OWNER {P('librarian')}) (IN {ROOM('A-110')}))))"
        f" (THE LOC (ON (THE DESK (IN {ROOM('A-113')}))))))",
        "resolved",
        {"refs": [{"source": "librarian-desk", "destination": "jan-desk"}]},
    ),
    (
        "michael",
        "Bring me the blue folder from Hanno's office.",
        "(ACHIEVE (LOC (THE FOLDER (COLOR BLUE) "
        f"(IN (THE ROOM (OWNER {P('hanno')})))) (THE LOC (AT {P('michael')}))))",
        "resolved",
        {"refs": [{"source": "A-112", "destination": "michael"}]},
    ),
    (
        "jan",
        "Take the parcel on nobody's desk to my desk",
        f"(ACHIEVE (LOC (THE PARCEL (ON (THE DESK (OWNER {P('nobody')})))) "
        f"(THE LOC (ON (THE DESK (OWNER {P('jan')}))))))",
        "resolved",
        {"refs": [{"source": "nobody-desk", "destination": "jan-desk"}]},
    ),
    (
        "wolfram",
        "get the letter from the library",
        f"(ACHIEVE (LOC (THE LETTER (IN {LIBRARY})) (THE LOC (AT {P('wolfram')}))))",
        "resolved",
        {"refs": [{"source": "A-110", "destination": "wolfram"}]},
    ),
    (
        "dieter",
        "Please deliver the book on the shelf in the library to Oleg",
        f"(ACHIEVE (LOC (THE BOOK (ON (THE SHELF (IN {LIBRARY})))) (THE LOC (AT {P('oleg')}))))",
        "ambiguous",
        {
            "refs": [
                {"source": "library-shelf-1", "destination": "oleg"},
                {"source": "library-shelf-2", "destination": "oleg"},
            ]
        },
    ),
    (
        "wolfram",
        "Hi Rhino,\ncould you take the report on my desk to "
        "the meeting room within ten minutes?\nThanks,\nWolfram",
        f"(ACHIEVE (LOC (THE REPORT (ON (THE DESK (OWNER {P('wolfram')})))) "
        f"(THE LOC (IN {FN('MEETING-ROOM')}))) (WITHIN (DURATION 10 MINUTES)))",
        "resolved",
        {
            "refs": [{"source": "wolfram-desk", "destination": "A-111"}],
            "times": {"deadline": "1997-10-24T10:13:57"},
        },
    ),
    (
        "librarian",
        "bring the small green book to my desk by 11",
        "(ACHIEVE (LOC (THE BOOK (SIZE SMALL) (COLOR GREEN)) "
        f"(THE LOC (ON (THE DESK (OWNER {P('librarian')}))))) (BEFORE (TIME 11:00)))",
        "resolved",
        {"refs": [{"destination": "librarian-desk"}]},
    ),
    (
        "michael",
        "Put the envelope into the wastebasket in room A-120",
        f"(ACHIEVE (LOC (THE ENVELOPE) (THE LOC (IN (THE WASTEBASKET (IN {ROOM('A-120')}))))))",
        "resolved",
        {"refs": [{"destination": "wastebasket-A-120"}]},
    ),
    (
        "wolfram",
        "carry the box from room A-119 to room A-113",
        f"(ACHIEVE (LOC (THE BOX (IN {ROOM('A-119')})) (THE LOC (IN {ROOM('A-113')}))))",
        "resolved",
        {"refs": [{"source": "A-119", "destination": "A-113"}]},
    ),
    (
        "wolfram",
        "Could you bring the yellow book on the big desk in room A-120 to the library",
        "(ACHIEVE (LOC (THE BOOK (COLOR YELLOW) (ON (THE DESK (SIZE BIG) "
        f"(IN {ROOM('A-120')})))) (THE LOC (IN {LIBRARY}))))",
        "resolved",
        {"refs": [{"source": "michael-desk", "destination": "A-110"}]},
    ),
    (
        "wolfram",
        "bring the letter on the brown desk to Jan",
        f"(ACHIEVE (LOC (THE LETTER (ON (THE DESK (COLOR BROWN)))) (THE LOC (AT {P('jan')}))))",
        "resolved",
        {"refs": [{"source": "dieter-desk", "destination": "jan"}]},
    ),
    (
        "wolfram",
        "Deliver the book on the desk to the library",
        f"(ACHIEVE (LOC (THE BOOK (ON (THE DESK))) (THE LOC (IN {LIBRARY}))))",
        "ambiguous",
        {"readings": 8},
    ),
    (
        "wolfram",
        "Would you bring the letter on dieter's desk to the desk of michael",
        f"(ACHIEVE (LOC (THE LETTER (ON (THE DESK (OWNER {P('dieter')})))) "
        f"(THE LOC (ON (THE DESK (OWNER {P('michael')}))))))",
        "resolved",
        {"refs": [{"source": "dieter-desk", "destination": "michael-desk"}]},
    ),
    (
        "michael",
        "I would like you to take the documents from my office to Dieter",
        f"(ACHIEVE (LOC (THE DOCUMENT (IN (THE ROOM (OWNER {P('michael')})))) (THE LOC (AT {P('dieter')}))))",
        "resolved",
        {"refs": [{"source": "A-120", "destination": "dieter"}]},
    ),
    (
        "wolfram",
        "take the mug from Hanno to Jan's office",
        f"(ACHIEVE (LOC (THE MUG (WITH {P('hanno')})) (THE LOC (IN (THE ROOM (OWNER {P('jan')}))))))",
        "resolved",
        {"refs": [{"source": "hanno", "destination": "A-113"}]},
    ),
    (
        "wolfram",
        "Rhino, put a letter on the table in the meeting room",
        f"(ACHIEVE (LOC (A LETTER) (THE LOC (ON (THE TABLE (IN {FN('MEETING-ROOM')}))))))",
        "resolved",
        {"refs": [{"destination": "meeting-table"}]},
    ),
    (
        "wolfram",
        "take the book on Wolfram's shelf to the classroom before 3 pm",
        f"(ACHIEVE (LOC (THE BOOK (ON (THE SHELF (OWNER {P('wolfram')})))) "
        f"(THE LOC (IN {FN('CLASSROOM')}))) (BEFORE (TIME 15:00)))",
        "resolved",
        {"refs": [{"source": "wolfram-shelf", "destination": "A-116"}]},
    ),
    (
        "wolfram",
        "deliver the thesis to the office",
        f"(ACHIEVE (LOC (THE THESIS) (THE LOC (IN {FN('OFFICE')}))))",
        "ambiguous",
        {"readings": 10},
    ),
    (
        "wolfram",
        "bring the letters on the desk in room A-120 to michael's desk",
        f"(ACHIEVE (LOC (THE LETTER (ON {DESK_A120})) (THE LOC (ON (THE DESK (OWNER {P('michael')}))))))",
        "resolved",
        {"refs": [{"source": "dieter-desk", "destination": "michael-desk"}]},
    ),  # not from where it is to go
    # ---------------------------------------------------------------- impossible
    (
        "wolfram",
        "deliver the red letter to the desk in room A-121",
        f"(ACHIEVE (LOC (THE LETTER (COLOR RED)) (THE LOC (ON (THE DESK (IN {ROOM('A-121')}))))))",
        "impossible",
        {"reason": "there is no desk in room A-121"},
    ),
    (
        "wolfram",
        "take the red letter to Bob",
        f"(ACHIEVE (LOC (THE LETTER (COLOR RED)) (THE LOC (AT {P('bob')}))))",
        "impossible",
        {"reason": "I know no person called Bob"},
    ),
    (
        "wolfram",
        "bring the letter on Oleg's desk in room A-120 to my desk",
        None,
        "impossible",
        {"reason": "Oleg's desk is in room A-119, not in room A-120"},
    ),
    (
        "wolfram",
        "take the book to room A-130",
        f"(ACHIEVE (LOC (THE BOOK) (THE LOC (IN {ROOM('A-130')}))))",
        "impossible",
        {"reason": "there is no room A-130"},
    ),
    (
        "wolfram",
        "bring the letter on Michael's desk in room A-120 to Michael's desk",
        None,
        "impossible",
        {"reason": "would already be where it should go (michael-desk)"},
    ),
    (
        "wolfram",
        "deliver the green book to the shelf in the library before 9",
        None,
        "impossible",
        {"reason": "deadline 9:00 had passed"},
    ),
    (
        "wolfram",
        "bring the book on Wolfram's wastebasket to jan",
        None,
        "impossible",
        {"reason": "no Wolfram's wastebasket in my map"},
    ),
    # ---------------------------------------------------------------- cancellations
    (
        "wolfram",
        "Forget the green book.",
        "(CANCEL (THE BOOK (COLOR GREEN)))",
        "resolved",
        {"act": "REQUEST"},
    ),
    (
        "wolfram",
        "Never mind the red letter on the meeting table",
        "(CANCEL (THE LETTER (COLOR RED) (ON (THE TABLE (FUNCTION MEETING)))))",
        "resolved",
        {"refs": [{"source": "meeting-table"}]},
    ),
    ("wolfram", "cancel my request", "(CANCEL (IT))", "resolved", {}),
    ("wolfram", "Please don't bring the yellow book", "(CANCEL (THE BOOK (COLOR YELLOW)))", "resolved", {}),
    ("wolfram", "forget it", "(CANCEL (IT))", "resolved", {}),
    ("michael", "I don't need the blue folder anymore", "(CANCEL (THE FOLDER (COLOR BLUE)))", "resolved", {}),
    ("wolfram", "cancel the delivery of the parcel", "(CANCEL (THE PARCEL))", "resolved", {}),
    # ---------------------------------------------------------------- revisions
    (
        "wolfram",
        "Deliver it before 11 instead.",
        "(REVISE (IT) (BEFORE (TIME 11:00)))",
        "resolved",
        {"act": "REQUEST"},
    ),
    (
        "wolfram",
        "Actually, bring the green book to Jan's desk instead",
        f"(REVISE (THE BOOK (COLOR GREEN)) (DESTINATION (THE LOC (ON (THE DESK (OWNER {P('jan')}))))))",
        "resolved",
        {"refs": [{"destination": "jan-desk"}]},
    ),
    (
        "wolfram",
        "instead, take it to the library before noon",
        f"(REVISE (IT) (DESTINATION (THE LOC (IN {LIBRARY}))) (BEFORE (TIME 12:00)))",
        "resolved",
        {},
    ),
    (
        "michael",
        "No, deliver it to my office instead",
        f"(REVISE (IT) (DESTINATION (THE LOC (IN (THE ROOM (OWNER {P('michael')}))))))",
        "resolved",
        {"refs": [{"destination": "A-120"}]},
    ),
    # ---------------------------------------------------------------- informs
    (
        "librarian",
        "I will be out of the library for 45 minutes",
        f"(HOLDS (OUT-OF {P('librarian')} {LIBRARY}) (FOR (DURATION 45 MINUTES)))",
        "resolved",
        {
            "refs": [{"person": "librarian", "place": "A-110"}],
            "act": "INFORM",
            "times": {"start": "1997-10-24T10:03:57", "end": "1997-10-24T10:48:57", "duration_s": 2700},
        },
    ),
    (
        "michael",
        "My door is closed until 3",
        f"(HOLDS (CLOSED (THE DOOR (OWNER {P('michael')}))) (UNTIL (TIME 15:00)))",
        "resolved",
        {"refs": [{"door": "door-A-120"}], "times": {"end": "1997-10-24T15:00:00"}},
    ),
    (
        "jan",
        "I'm away until 2:30 pm",
        f"(HOLDS (AWAY {P('jan')}) (UNTIL (TIME 14:30)))",
        "resolved",
        {"refs": [{"person": "jan"}]},
    ),
    (
        "librarian",
        "I will be back at 12:45",
        f"(HOLDS (BACK {P('librarian')}) (AT-TIME (TIME 12:45)))",
        "resolved",
        {"times": {"at": "1997-10-24T12:45:00"}},
    ),
    (
        "wolfram",
        "The library is closed",
        f"(HOLDS (CLOSED {LIBRARY}))",
        "resolved",
        {"refs": [{"place": "A-110"}]},
    ),
    (
        "hanno",
        "the door of room A-113 will be open for an hour",
        f"(HOLDS (OPEN (THE DOOR (OF {ROOM('A-113')}))) (FOR (DURATION 1 HOURS)))",
        "resolved",
        {"refs": [{"door": "door-A-113"}]},
    ),
    (
        "oleg",
        "I won't be back until 12:50",
        f"(HOLDS (AWAY {P('oleg')}) (UNTIL (TIME 12:50)))",
        "resolved",
        {},
    ),
    (
        "dieter",
        "I will not be in my office for half an hour",
        f"(HOLDS (OUT-OF {P('dieter')} (THE ROOM (OWNER {P('dieter')}))) (FOR (DURATION 30 MINUTES)))",
        "resolved",
        {"refs": [{"person": "dieter", "place": "A-120"}]},
    ),
    (
        "wolfram",
        "Michael will be away for 2 hours",
        f"(HOLDS (AWAY {P('michael')}) (FOR (DURATION 2 HOURS)))",
        "resolved",
        {"times": {"end": "1997-10-24T12:03:57"}},
    ),
    (
        "jan",
        "the librarian's door is open",
        f"(HOLDS (OPEN (THE DOOR (OWNER {P('librarian')}))))",
        "resolved",
        {"refs": [{"door": "door-A-110"}]},
    ),
    # ---------------------------------------------------------------- queries
    ("wolfram", "Where is the green book?", "(WHERE (THE BOOK (COLOR GREEN)))", "resolved", {"act": "QUERY"}),
    ("wolfram", "Where are you?", f"(WHERE {ROBOT})", "resolved", {"refs": [{"person": "rhino"}]}),
    (
        "michael",
        "Is my door open?",
        f"(WHETHER (OPEN (THE DOOR (OWNER {P('michael')}))))",
        "resolved",
        {"refs": [{"door": "door-A-120"}]},
    ),
    ("wolfram", "What are you doing?", f"(STATUS {ROBOT})", "resolved", {"act": "QUERY"}),
    # ---------------------------------------------------------------- acknowledgements
    ("wolfram", "OK, thanks!", "(OK)", "resolved", {"act": "ACKNOWLEDGE"}),
    ("wolfram", "Thank you Rhino", "(OK)", "resolved", {"act": "ACKNOWLEDGE"}),
    # ---------------------------------------------------------------- several sentences, noise
    (
        "wolfram",
        "Hi Rhino. Please take the red letter to Jan. Also bring the green book to Hanno.",
        f"(AND (ACHIEVE (LOC (THE LETTER (COLOR RED)) (THE LOC (AT {P('jan')})))) "
        f"(ACHIEVE (LOC (THE BOOK (COLOR GREEN)) (THE LOC (AT {P('hanno')})))))",
        "resolved",
        {"refs": [{"1.destination": "jan", "2.destination": "hanno"}], "act": "REQUEST"},
    ),
    (
        "wolfram",
        "Could you bring the red letter to Michael's desk?\n\n-- \nWolfram Burgard\nUniversity of Bonn",
        f"(ACHIEVE (LOC (THE LETTER (COLOR RED)) (THE LOC (ON (THE DESK (OWNER {P('michael')}))))))",
        "resolved",
        {},
    ),
    (
        "wolfram",
        "Dear Rhino,\n\nbring the red letter to the library, please.\n\nBest regards,\nWolfram",
        f"(ACHIEVE (LOC (THE LETTER (COLOR RED)) (THE LOC (IN {LIBRARY}))))",
        "resolved",
        {},
    ),
    # ---------------------------------------------------------------- garbage
    ("wolfram", "", None, "unparsable", {"reason": "no text", "act": "UNKNOWN"}),
    ("wolfram", "asdf qwerty", None, "unparsable", {"reason": 'do not know the words "asdf", "qwerty"'}),
    ("wolfram", "Bring the stapler to Michael", None, "unparsable", {"reason": '"stapler"'}),
    ("wolfram", "bring the book to", None, "unparsable", {"reason": "stops before it is complete"}),
    ("wolfram", "Hello Rhino!", None, "unparsable", {"reason": "only greets"}),
    ("wolfram", "put the letter", None, "unparsable", {}),
    ("wolfram", "The weather is nice today.", None, "unparsable", {"reason": '"weather"'}),
    ("wolfram", "deliver the red letter on room A-120 to jan", None, "unparsable", {}),
    ("wolfram", "12345 67890", None, "unparsable", {}),
    ("wolfram", "bring " + "the red letter and " * 150, None, "unparsable", {"reason": "too long"}),
    (
        "wolfram",
        "take the desk to the library",
        None,
        "unparsable",
        {"reason": 'not what follows: "desk to the library"'},
    ),
    ("wolfram", "bring the book before 25:00 to jan", None, "unparsable", {"reason": "not a time of day"}),
]


@pytest.mark.parametrize("sender,body,expected,status,want", CASES, ids=[c[1][:48] or "empty" for c in CASES])
def test_sentence(sender, body, expected, status, want):
    result = INTERP.interpret(mail(sender, body))
    if expected is not None:
        assert result.parse.term == T(expected), f"{result.parse.term}\n!= {expected}"
    res = result.resolution
    assert res.status == status, res.reason
    if "refs" in want:
        assert [r.refs for r in res.readings] == want["refs"]
    if "readings" in want:
        assert len(res.readings) == want["readings"]
    if "reason" in want:
        assert want["reason"] in res.reason
    if "act" in want:
        assert result.speech_act.performative == want["act"]
    for key, value in want.get("times", {}).items():
        assert all(r.times[key] == value for r in res.readings), res.readings[0].times


def test_the_corpus_is_large_and_varied():
    assert len(CASES) >= 60
    assert {c[3] for c in CASES} == {"resolved", "ambiguous", "impossible", "unparsable"}


# ---------------------------------------------------------------- answers to the robot's question
QUESTION = INTERP.interpret(
    mail(
        "wolfram",
        "Could you please bring the yellow book on the desk in room a-120 to the library before 12:30",
    )
)
READINGS = [r.term for r in QUESTION.resolution.readings]

ANSWERS = [
    ("Michael's desk", "michael-desk"),
    ("the first one", "michael-desk"),
    ("The second one, please.", "dieter-desk"),
    ("michael's", "michael-desk"),
    ("Dieter's", "dieter-desk"),
    ("the grey one", "michael-desk"),
    ("the one on Dieter's desk", "dieter-desk"),
    ("Michael", "michael-desk"),
    ("the last one", "dieter-desk"),
    ("Deliver the yellow book on Michael's desk in room A-120 to the library before 12:30.", "michael-desk"),
]


@pytest.mark.parametrize("body,desk", ANSWERS)
def test_answers_pick_one_reading(body, desk):
    result = INTERP.interpret(mail("wolfram", body), context=READINGS)
    assert result.resolution.status == "resolved", result.resolution.reason
    assert result.resolution.readings[0].refs["source"] == desk
    assert result.speech_act.performative == "REPLY"
    assert "12:30" in result.resolution.readings[0].text


@pytest.mark.parametrize(
    "body,status,reason",
    [
        ("the third one", "impossible", "only 2 options"),
        ("yes", "ambiguous", "does not say which"),
        ("no", "impossible", "said no"),
        ("Jan's desk", "impossible", "none of the options fits"),
    ],
)
def test_answers_that_do_not_pick_one(body, status, reason):
    res = INTERP.interpret(mail("wolfram", body), context=READINGS).resolution
    assert res.status == status and reason in res.reason


def test_an_answer_without_a_question_is_impossible():
    res = INTERP.interpret(mail("wolfram", "the first one")).resolution
    assert res.status == "impossible" and "asked you none" in res.reason


def test_every_example_is_understood_and_possible():
    for sentence in INTERP.examples():
        res = INTERP.interpret(mail("wolfram", sentence, MORNING)).resolution
        assert res.status in ("resolved", "ambiguous"), (sentence, res.reason)


# ---------------------------------------------------------------- the language people actually write
# Mail as people type it — typos, lower case, missing articles, run-ons, "thx", signatures —
# each with the job it gives: a courier request (as the SRC makes it from the reading, with the
# deadline's clock), a search job (the reading's `job`), or the reason it cannot be done.
KM = MapKnowledge.from_map_file()


def deliver(item: str, at: str, to: str, by: str | None = None) -> dict:
    return {"deliver": {"item": item, "at": at, "to": to, "by": by}}


def find(item: str, *hints: tuple, deadline: str | None = None, deliver_to: str | None = None) -> dict:
    return {
        "find": {
            "kind": "find",
            "item": T(item).to_data(),
            "hints": [dict(zip(("room", "relation", "landmark", "p"), h)) for h in hints],
            "deadline": deadline and f"1997-10-24T{deadline}",
            "deliver_to": deliver_to,
        }
    }


def error(status: str, reason: str) -> dict:
    return {"error": (status, reason)}


MINE = f"(OWNER {P('wolfram')})"
RED_LETTER = f"(THE LETTER (COLOR RED) {MINE})"
MAIL_CASES = [
    # ---------------------------------------------------------------- chains, typos, missing articles
    (
        "Hi Rhino,\n\nget the blue letter from Hanno's desk and bring it to the library by 3\n\n"
        "Thanks,\nWolfram",
        deliver("blue-letter", "hanno-desk", "librarian-desk", "15:00"),
    ),
    (
        "pleas bring teh red letter from the meeting table to michael asap",
        deliver("red-letter", "meeting-table", "michael-desk"),
    ),
    (
        "bring red letter from meeting table to michael",
        deliver("red-letter", "meeting-table", "michael-desk"),
    ),
    ("Could u take the parcel from jan's desk to hanno? thx", deliver("parcel", "jan-desk", "hanno-desk")),
    (
        "rhino pls take the green book from the librarians desk and put it on jans desk",
        deliver("green-book", "librarian-desk", "jan-desk"),
    ),
    (
        "fetch the report from my desk and bring it to dieter in ten mins",
        deliver("report", "wolfram-desk", "dieter-desk", "10:13"),
    ),
    (
        "go to the library, get the green book and bring it to jan",
        deliver("green-book", "librarian-desk", "jan-desk"),
    ),
    ("go to hanno's office and get the blue folder", deliver("blue-folder", "hanno-desk", "wolfram-desk")),
    (
        "pick up the yellow book on michael's desk and drop it off at the library before half past two",
        deliver("yellow-book", "michael-desk", "librarian-desk", "14:30"),
    ),
    (
        "get the red letter from the meeting table, then put it on oleg's desk",
        deliver("red-letter", "meeting-table", "oleg-desk"),
    ),
    (
        "take the mug from the meeting table and put it in the wastebasket in A-111",
        deliver("mug", "meeting-table", "wastebasket-A-111"),
    ),
    (
        "grab the box from A-119 and bring it over to me by 11 am",
        deliver("box", "oleg-desk", "wolfram-desk", "11:00"),
    ),
    (
        "collect the letter from dieter and deliver it to michael within twenty minutes",
        deliver("letter", "dieter-desk", "michael-desk", "10:23"),
    ),
    (
        "get the green book from the librarain and bring it to me",
        deliver("green-book", "librarian-desk", "wolfram-desk"),
    ),
    (
        "bring the yelow book from the libary to hanno by 4",
        deliver("yellow-book", "librarian-desk", "hanno-desk", "16:00"),
    ),
    (
        "could you get the red letter from the meeting table and bring it to michael's desk by 11? "
        "cheers, wolfram",
        deliver("red-letter", "meeting-table", "michael-desk", "11:00"),
    ),
    (
        "the green book is on the librarian's desk; please take it to jan",
        deliver("green-book", "librarian-desk", "jan-desk"),
    ),
    (
        "bring the letter on the meeting table to hanno. I need it by 11.",
        deliver("letter", "meeting-table", "hanno-desk", "11:00"),
    ),
    (
        "The red letter is probably on the meeting table. Could you bring it to Michael by 11?",
        deliver("red-letter", "meeting-table", "michael-desk", "11:00"),
    ),
    (
        "hey rhino\nget the red letter from the meeting table and bring it to dieter\n-- \nWolfram Burgard",
        deliver("red-letter", "meeting-table", "dieter-desk"),
    ),
    (
        "bring teh green book from jan to the libary please thanks",
        deliver("green-book", "jan-desk", "librarian-desk"),
    ),
    (
        "take the box from my desk and bring it to oleg by quarter past eleven",
        deliver("box", "wolfram-desk", "oleg-desk", "11:15"),
    ),
    (
        "get the parcel from jan and bring it to me. thx!\nwolfram",
        deliver("parcel", "jan-desk", "wolfram-desk"),
    ),
    (
        "could you please take the thesis from dieter's desk and put it onto the meeting table before noon",
        deliver("thesis", "dieter-desk", "meeting-table", "12:00"),
    ),
    ("get the report from A-113 and bring it back to me", deliver("report", "jan-desk", "wolfram-desk")),
    # ---------------------------------------------------------------- search requests with hints
    (
        "Could you find my red letter? It is probably in A-120, next to Michael's desk, or in A-111. "
        "I need it in 10 minutes.",
        find(
            RED_LETTER,
            ("A-120", "next-to", "michael-desk", 0.6),
            ("A-111", "in", None, 0.32),
            deadline="10:13:57",
        ),
    ),
    (
        "where is my red letter? I think I left it on the meeting table",
        find(RED_LETTER, ("A-111", "on", "meeting-table", 0.6)),
    ),
    (
        "Where's my red letter? It's either in A-120 or in A-111.",
        find(RED_LETTER, ("A-120", "in", None, 0.4), ("A-111", "in", None, 0.4)),
    ),
    ("look for the blue book", find("(THE BOOK (COLOR BLUE))")),
    (
        "search for my green folder in the library",
        find(f"(THE FOLDER (COLOR GREEN) {MINE})", ("A-110", "in", None, 0.8)),
    ),
    ("search the library for the green book", find("(THE BOOK (COLOR GREEN))", ("A-110", "in", None, 0.8))),
    (
        "find my keys, maybe in the library or perhaps on jan's desk",
        find(f"(THE KEY {MINE})", ("A-110", "in", None, 0.3), ("A-113", "on", "jan-desk", 0.3)),
    ),
    (
        "find the red letter, 50% in A-120, 30% in A-111",
        find("(THE LETTER (COLOR RED))", ("A-120", "in", None, 0.5), ("A-111", "in", None, 0.3)),
    ),
    (
        "find my report and bring it to me by 11. I probably left it in A-120",
        find(f"(THE REPORT {MINE})", ("A-120", "in", None, 0.6), deadline="11:00:00", deliver_to="wolfram"),
    ),
    (
        "find teh red letter pls, it's definitely in A-120",
        find("(THE LETTER (COLOR RED))", ("A-120", "in", None, 0.9)),
    ),
    (
        "hi rhino can you find my mug it might be on the meeting table or on my desk thanks",
        find(
            f"(THE MUG {MINE})", ("A-111", "on", "meeting-table", 0.3), ("A-111", "on", "wolfram-desk", 0.56)
        ),
    ),
    (
        "look for the letter in front of the shelf in the library",
        find(
            "(THE LETTER)",
            ("A-110", "in-front-of", "library-shelf-1", 0.4),
            ("A-110", "in-front-of", "library-shelf-2", 0.4),
        ),
    ),
    (
        "i lost my keys. they are probably in the meeting room. could you find them in ten minutes?",
        find(f"(THE KEY {MINE})", ("A-111", "in", None, 0.6), deadline="10:13:57"),
    ),
    (
        "find the thesis. it is 60 percent on jan's desk and 40 percent in A-117",
        find("(THE THESIS)", ("A-113", "on", "jan-desk", 0.6), ("A-117", "in", None, 0.4)),
    ),
    (
        "find my red letter, it is probably next to michael's desk. i need it by half past ten",
        find(RED_LETTER, ("A-120", "next-to", "michael-desk", 0.6), deadline="10:30:00"),
    ),
    (
        "find the green book and take it to the library, it is probably in A-113",
        find("(THE BOOK (COLOR GREEN))", ("A-113", "in", None, 0.6), deliver_to="A-110"),
    ),
    (
        "I can't find my red letter, it might be on jan's desk",
        find(RED_LETTER, ("A-113", "on", "jan-desk", 0.3)),
    ),
    (
        "could you look for the blue folder? it should be in hanno's office, near hanno's desk",
        find("(THE FOLDER (COLOR BLUE))", ("A-112", "next-to", "hanno-desk", 0.6)),
    ),
    (
        "look for my red letter. It is usually on my desk, sometimes next to dieter's desk",
        find(RED_LETTER, ("A-111", "on", "wolfram-desk", 0.6), ("A-120", "next-to", "dieter-desk", 0.3)),
    ),
    (
        "find the red letter within the next 20 minutes it is probably on the meeting table",
        find("(THE LETTER (COLOR RED))", ("A-111", "on", "meeting-table", 0.6), deadline="10:23:57"),
    ),
    (
        "find the red letter. there's a 70% chance that it's on my desk",
        find("(THE LETTER (COLOR RED))", ("A-111", "on", "wolfram-desk", 0.7)),
    ),
    (
        "My red letter is probably on the meeting table. Find it and bring it to me.",
        find(RED_LETTER, ("A-111", "on", "meeting-table", 0.6), deliver_to="wolfram"),
    ),
    (
        "I lost my keys. Could you find them and bring them to me?",
        find(f"(THE KEY {MINE})", deliver_to="wolfram"),
    ),
    (
        "find my letter by 3 pm. It might be on Jan's desk.",
        find(f"(THE LETTER {MINE})", ("A-113", "on", "jan-desk", 0.3), deadline="15:00:00"),
    ),
    (
        "could you look for my keys, they might be in A-113 or in A-117, i need them in half an hour",
        find(
            f"(THE KEY {MINE})", ("A-113", "in", None, 0.3), ("A-117", "in", None, 0.56), deadline="10:33:57"
        ),
    ),
    # ---------------------------------------------------------------- what cannot be done, and why
    ("find my red letter. it is 80% in A-120 and 50% in A-111", error("impossible", "add up to 130 %")),
    ("find my red letter, 70 % in A-120, 70 % in A-111", error("impossible", "add up to 140 %")),
    ("Could you find my red letter? It might be in A-999", error("impossible", "I do not know a room A-999")),
    ("find the red letter next to bob's desk", error("impossible", "I know no person called Bob")),
    ("find my letter by 9 am", error("impossible", "deadline 9:00 had passed")),
    (
        "get the blue letter from hanno's desk and bring it to the library by 9",
        error("impossible", "deadline 9:00 had passed"),
    ),
    (
        "find the letter. it is in A-111 next to michael's desk",
        error("impossible", "Michael's desk is in room A-120, not in room A-111"),
    ),
    ("find it", error("impossible", "did not say what I should look for")),
    ("find the red letter on room A-120", error("unparsable", "cannot be on a room")),
    ("find the letter next to the piano", error("unparsable", 'do not know the word "piano"')),
    (
        "take the red letter from the meeting table and put it on the library",
        error("unparsable", "on a room"),
    ),
    (
        "find the red letter, it is 60% on my desk or 50% on jan's desk",
        error("impossible", "add up to 110 %"),
    ),
    ("find the red letter. it is probably next to A-120", error("unparsable", "cannot be next to a room")),
]


def job_of(body: str, date: str = MORNING) -> dict:
    """What the mail asks for, in the form the SRC takes it (or why it can't be done)."""
    res = INTERP.interpret(mail("wolfram", body, date)).resolution
    if res.status != "resolved":
        return {"error": (res.status, res.reason)}
    reading = res.readings[0].to_dict()
    if "job" in reading:
        return {"find": reading["job"]}
    args = request_args(reading, KM, Calendar(0))
    return {
        "deliver": {k: args[k] for k in ("item", "at", "to")} | {"by": reading["times"].get("deadline_clock")}
    }


@pytest.mark.parametrize("body,expected", MAIL_CASES, ids=[c[0][:48] for c in MAIL_CASES])
def test_mail_as_people_write_it(body, expected):
    got = job_of(body)
    if "error" in expected:
        status, reason = expected["error"]
        assert got.get("error", (None, ""))[0] == status and reason in got["error"][1], got
    else:
        assert got == expected


def test_the_new_corpus_is_large_and_varied():
    assert len(MAIL_CASES) >= 40
    kinds = [next(iter(e)) for _, e in MAIL_CASES]
    assert min(kinds.count(k) for k in ("deliver", "find", "error")) >= 10
