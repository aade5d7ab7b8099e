"""The language server process on the bus: interpretation resolved through the map server,
the dialogue memory fed by the email server's `sent`, generation, bad input."""

from __future__ import annotations

import time

import pytest

from modules.nl_server.terms import Term
from tcx import keys, topics
from tcx.messages import MailSent
from tests.mail.conftest import wait_alive
from tests.support import spawn, terminate, wait_until

WALL = {"RHINO_CLOCK": "wall"}
INTERPRET, GENERATE = keys.srv("nl_server", "interpret"), keys.srv("nl_server", "generate")
DATE = "Fri, 24 Oct 1997 12:03:57"
REQUEST = {
    "from": "librarian@a-wing.local",
    "subject": "Library book",
    "date": DATE,
    "body": "Could you bring the book on the desk in room A-120 to the library",
}


@pytest.fixture(scope="module")
def servers(router, bus):
    procs = {"nl_server": spawn("-m", "modules.nl_server", env=WALL)}
    wait_alive(bus, ["nl_server"])

    def with_map() -> None:
        if "map_server" not in procs:
            procs["map_server"] = spawn("-m", "modules.map_server", env=WALL)
            wait_alive(bus, ["map_server"])

    yield procs, with_map
    for p in procs.values():
        terminate(p)


def test_without_the_map_server_it_says_why_and_recovers_when_it_comes(servers, bus):
    procs, with_map = servers
    t0 = time.monotonic()
    reply = bus.call(INTERPRET, REQUEST, timeout=8.0)
    assert not reply.ok and "map server is unavailable" in reply.error and time.monotonic() - t0 < 6.0
    assert bus.call(GENERATE, {"term": "(CHOOSE 2)"}).data == {"text": "The second one."}  # needs no map
    with_map()
    reply = wait_until(
        lambda: (r := bus.call(INTERPRET, REQUEST, timeout=5.0)).ok and r, 15.0, "an interpretation"
    )
    assert reply.data["resolution"]["status"] == "ambiguous"


def test_scenario_4_over_the_bus(servers, bus):
    _, with_map = servers
    with_map()
    data = bus.call(INTERPRET, REQUEST, timeout=5.0).data
    assert data["speech_act"]["performative"] == "REQUEST" and data["speech_act"]["sender"] == "librarian"
    assert Term.from_data(data["parse"]["data"]) == Term.read(data["parse"]["text"])
    readings = data["resolution"]["readings"]
    assert sorted(r["refs"]["source"] for r in readings) == ["dieter-desk", "michael-desk"]
    question = bus.call(
        GENERATE,
        {"term": ["OR", *(r["data"] for r in readings)], "speaker": "rhino", "addressee": "librarian"},
    ).data["text"]
    assert question.startswith(
        "Do you mean 'deliver the book on Michael's desk in room A-120 to the library' or"
    )
    bus.publish(
        topics.MAIL_SENT.key,
        MailSent(1.0, "librarian@a-wing.local", "Your request", question, "<q7@a-wing.local>"),
    )  # as the email server does
    answer = {
        "from": "librarian@a-wing.local",
        "body": "Michael's desk",
        "date": DATE,
        "in_reply_to": "<q7@a-wing.local>",
    }

    # until the sent question has reached the server, the answer is a bare description
    def against_the_question():
        r = bus.call(INTERPRET, answer)
        readings = r.data["resolution"]["readings"]
        return r if readings and "source" in readings[0]["refs"] else None

    reply = wait_until(against_the_question, 5.0, "the answer to resolve against the question")
    assert reply.data["speech_act"]["performative"] == "REPLY"
    assert reply.data["resolution"]["readings"][0]["refs"]["source"] == "michael-desk"
    by_context = bus.call(
        INTERPRET,
        {**answer, "body": "the second one", "in_reply_to": "", "context": [r["term"] for r in readings]},
    )
    assert by_context.data["resolution"]["readings"][0]["refs"]["source"] == readings[1]["refs"]["source"]
    absence = bus.call(
        INTERPRET,
        {
            "from": "librarian@a-wing.local",
            "body": "I will be out of the library for 45 minutes",
            "date": DATE,
        },
    ).data
    (r,) = absence["resolution"]["readings"]
    assert (
        r["refs"] == {"person": "librarian", "place": "A-110"} and r["times"]["end"] == "1997-10-24T12:48:57"
    )


def test_bad_input_gets_a_reason_and_kills_nothing(servers, bus):
    procs, with_map = servers
    with_map()
    garbage = bus.call(
        INTERPRET, {"from": "wolfram@a-wing.local", "body": "\x00\x01 colourless green ideas sleep furiously"}
    )
    assert (
        garbage.ok
        and garbage.data["resolution"]["status"] == "unparsable"
        and garbage.data["resolution"]["reason"]
    )
    for bad, error in (
        ({"body": "x"}, "from"),
        ({"from": "a@b", "body": 7}, "body"),
        ({"from": "a@b", "context": "x"}, "context"),
        ({"from": "a@b", "context": ["(A"]}, "context"),
    ):
        reply = bus.call(INTERPRET, bad)
        assert not reply.ok and error in reply.error
    for bad in ({"term": "(FROB 1)"}, {"term": "(("}, {"term": 5}, {}, {"term": "(CHOOSE 1)", "speaker": 3}):
        assert not bus.call(GENERATE, bad).ok
    bus.session.get(INTERPRET, payload=b"\xc1garbage", timeout=0.5)
    assert bus.call(keys.srv("nl_server", "examples"), {}).data["examples"]
    assert all(p.poll() is None for p in procs.values())


def test_sigterm_ends_the_language_server_within_2_s(servers):
    procs, _ = servers
    assert terminate(procs.pop("nl_server")) < 2.0
