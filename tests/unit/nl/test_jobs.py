"""Readings of mail → courier jobs: places for rooms and people, the item designator, mail times
in sim time."""

from __future__ import annotations

import pytest

from src_agent.dialogue.jobs import Calendar, JobError, place_of, place_text, request_args
from src_agent.knowledge import MapKnowledge
from tests.unit.nl.helpers import INTERP, mail

KM = MapKnowledge.from_map_file()
CAL = Calendar(12 * 3600)


def reading(body: str) -> dict:
    res = INTERP.interpret(mail("wolfram", body, "1997-10-24T12:00:00")).to_dict()["resolution"]
    assert res["status"] == "resolved", res
    return res["readings"][0]


def test_a_room_means_the_desk_of_who_works_there_a_person_their_desk():
    assert place_of("A-110", KM) == "librarian-desk"
    assert place_of("A-113", KM) == "jan-desk"
    assert place_of("hanno", KM) == "hanno-desk"
    assert place_of("meeting-table", KM) == "meeting-table"


def test_a_room_of_two_people_needs_saying_where():
    with pytest.raises(JobError, match="where in room A-120"):
        place_of("A-120", KM)


def test_request_from_a_reading():
    args = request_args(
        reading("Bring the yellow book on Michael's desk to the library before 12:30"), KM, CAL
    )
    assert {k: args[k] for k in ("item", "at", "to", "colour", "kind", "deadline")} == {
        "item": "yellow-book",
        "at": "michael-desk",
        "to": "librarian-desk",
        "colour": "yellow",
        "kind": "book",
        "deadline": 1800.0,
    }


def test_a_job_without_where_the_item_is_is_refused_with_the_reason():
    with pytest.raises(JobError, match="where the red letter is"):
        request_args(reading("bring the red letter to jan's desk"), KM, CAL)


def test_calendar_round_trip_and_place_words():
    assert CAL.iso(1800.0) == "1997-10-24T12:30:00" and CAL.sim_time("1997-10-24T12:47:00") == 2820.0
    assert CAL.clock(2820.0) == "12:47"
    assert [place_text(p, KM) for p in ("michael-desk", "librarian-desk", "meeting-table")] == [
        "Michael's desk",
        "the librarian's desk",
        "the meeting table",
    ]
