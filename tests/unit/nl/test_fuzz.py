"""Bad input never gets anything from the parser but a clean `unparsable` (or a reading)."""

from __future__ import annotations

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from modules.nl_server.interpreter import Mail
from tests.unit.nl.helpers import INTERP

WORDS = (
    "bring the red letter book desk to from on in room a-120 library michael's my me it "
    "instead forget before 12:30 for 45 minutes i will be out of is closed open do you "
    "mean or the first one yes no ok please , . ? ' hi rhino put into with named desk-named "
    "get and then go pick up drop off at find look search where probably maybe certainly "
    "think left might be next near front 80% 150 % percent need by 3 pm half past quarter "
    "teh pleas libary thx jans it's they lost a-999 bob's either somewhere ; "
).split() + ["'s", "-", ":", "!!", "\u00e9t\u00e9", "\x00", "\ufffd", "%"]


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.one_of(st.text(max_size=200), st.lists(st.sampled_from(WORDS), max_size=25).map(" ".join)))
def test_random_text_gives_a_clean_result(body):
    result = INTERP.interpret(Mail("wolfram@a-wing.local", "fuzz", body, "Fri, 24 Oct 1997 10:03:57"))
    res = result.resolution
    assert res.status in ("resolved", "ambiguous", "impossible", "unparsable")
    if res.status == "unparsable":
        assert res.reason and result.parse.term is None and result.speech_act.performative == "UNKNOWN"
    else:
        assert result.parse.term is not None and res.readings or res.status == "impossible"
    if res.status == "impossible":
        assert res.reply.startswith("I cannot ") and res.reason in res.reply
    for reading in res.readings:
        job = reading.job
        if job is not None:  # a search job: plain data, probabilities in [0, 1]
            assert job["kind"] == "find" and all(0 <= h["p"] <= 1 for h in job["hints"])
            assert sum(h["p"] for h in job["hints"]) <= 1.0 + 1e-6
    result.to_dict()


@settings(max_examples=100, deadline=None)
@given(st.text(max_size=40), st.text(max_size=40), st.text(max_size=40))
def test_random_headers_give_a_clean_result(sender, date, in_reply_to):
    INTERP.interpret(Mail(sender or "x", "s", "the first one", date, "", in_reply_to)).to_dict()
