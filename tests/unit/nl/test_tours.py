"""Tour requests in the museum's mail (book §6.2): "Please give a tour about steam engines, 10
minutes" is (TOUR (TOPIC STEAM-ENGINES) (FOR (DURATION 10 MINUTES))), resolved against the
topics of the museum map's exhibits; its reading's job is what the tour guide takes."""

from __future__ import annotations

import pytest

from maps.satd import SatdMap
from modules.nl_server.generator import Generator
from modules.nl_server.interpreter import Interpreter, Mail
from tests.unit.nl.helpers import INTERP, MORNING, T

MUSEUM = Interpreter(SatdMap.load("museum").objects(), "minerva")


def tour_mail(body: str, interp: Interpreter = MUSEUM):
    return interp.interpret(Mail("ann@museum.local", "A tour", body, MORNING))


# (body, term or None, status, the job's topic and budget or the reason)
CASES = [
    (
        "Please give a tour about steam engines, 10 minutes",
        "(TOUR (TOPIC STEAM-ENGINES) (FOR (DURATION 10 MINUTES)))",
        "resolved",
        ("steam-engines", 600),
    ),
    (
        "Could you give us a tour on electricity?",
        "(TOUR (TOPIC ELECTRICITY))",
        "resolved",
        ("electricity", None),
    ),
    ("Show me the steam engines.", "(TOUR (TOPIC STEAM-ENGINES))", "resolved", ("steam-engines", None)),
    ("show us the computing exhibits please", "(TOUR (TOPIC COMPUTING))", "resolved", ("computing", None)),
    (
        "I would like a tour of the communication exhibits for 15 minutes",
        "(TOUR (TOPIC COMMUNICATION) (FOR (DURATION 15 MINUTES)))",
        "resolved",
        ("communication", 900),
    ),
    (
        "Give me a ten-minute tour about transport.",
        "(TOUR (TOPIC TRANSPORT) (FOR (DURATION 10 MINUTES)))",
        "resolved",
        ("transport", 600),
    ),
    ("We want a guided tour", "(TOUR)", "resolved", (None, None)),
    (
        "Can you take us on a tour through computing lasting 8 minutes?",
        "(TOUR (TOPIC COMPUTING) (FOR (DURATION 8 MINUTES)))",
        "resolved",
        ("computing", 480),
    ),
    (
        "a tour about the steam engine please",
        "(TOUR (TOPIC STEAM-ENGINE))",
        "resolved",
        ("steam-engines", None),
    ),
    (
        "give me a tour about communications",
        "(TOUR (TOPIC COMMUNICATIONS))",
        "resolved",
        ("communication", None),
    ),
    (
        "Hello Minerva, could you show us around for 20 minutes? Thanks, Ann",
        "(TOUR (FOR (DURATION 20 MINUTES)))",
        "resolved",
        (None, 1200),
    ),
    (
        "Give us a tour about dinosaurs",
        "(TOUR (TOPIC DINOSAURS))",
        "impossible",
        "my tours are about steam engines",
    ),
    ("give me a tour of 90 minutes", "(TOUR (FOR (DURATION 90 MINUTES)))", "impossible", "an hour at most"),
    ("Please give us a tour about electricity and computing", None, "unparsable", "one topic at a time"),
]


@pytest.mark.parametrize("body,expected,status,want", CASES, ids=[c[0][:48] for c in CASES])
def test_tour_sentence(body, expected, status, want):
    result = tour_mail(body)
    if expected is not None:
        assert result.parse.term == T(expected), str(result.parse.term)
        assert result.speech_act.performative == "REQUEST"
    res = result.resolution
    assert res.status == status, res.reason
    if status == "resolved":
        job = res.readings[0].job
        assert job is not None and (job["kind"], job["topic"], job["budget_s"]) == ("tour", *want)
    else:
        assert want in res.reason


def test_the_tour_corpus_is_large_and_varied():
    assert len(CASES) >= 10 and {c[2] for c in CASES} == {"resolved", "impossible", "unparsable"}


@pytest.mark.parametrize("body", [c[0] for c in CASES if c[1] and c[2] == "resolved"][:6])
def test_what_the_robot_writes_of_a_tour_reads_back_as_the_same_term(body):
    term = tour_mail(body).parse.term
    again = tour_mail(Generator().text(term)).parse.term
    assert again == term
    assert Generator().text(T(f"(COMMIT {term})")).startswith("I will give a tour")


def test_the_office_courier_gives_no_tours():
    res = INTERP.interpret(
        Mail("wolfram@a-wing.local", "Tour", "Give me a tour about steam engines", MORNING)
    )
    assert res.parse.term == T("(TOUR (TOPIC STEAM-ENGINES))")
    assert res.resolution.status == "impossible" and "no exhibits" in res.resolution.reason
