"""The office-delivery sublanguage, sentence by sentence: what each mail body means (its term
in the book's Fig. 3.4 representation) and what it refers to in the A-wing's map."""

from __future__ import annotations

import pytest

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
