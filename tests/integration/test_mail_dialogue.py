"""Scenario 4 of SCENARIOS.md (book §6.4.1) by mail on the whole system: `rhino run
scenarios/chapter-6-4-1.yaml --json` mails the ambiguous request through the SMTP stub, answers
the robot's QUERY by mail, and has the librarian announce her absence."""

from __future__ import annotations

import json
import re

import pytest

from tests.support import rhino


@pytest.fixture(scope="module")
def result() -> dict:
    res = rhino("run", "scenarios/chapter-6-4-1.yaml", "--json", timeout=300)
    assert res.returncode == 0, res.stderr[-3000:]
    return json.loads(res.stdout)


def mails_to(result: dict, person: str) -> list[str]:
    return [m["body"] for m in result["mail_out"] if m["to"] == f"{person}@a-wing.local"]


def test_the_query_lists_both_desks_of_a120_and_the_reply_selects_michaels(result):
    assert result["ok"] and result["end"] == "idle", result.get("harness_errors")
    query, ack, *_ = mails_to(result, "wolfram")
    assert query.startswith(
        "Do you mean 'deliver the yellow book on Michael's desk in room A-120 to the desk in the library "
        "before 12:30' or 'deliver the yellow book on Dieter's desk in room A-120"
    )
    assert (
        ack == "I will deliver the yellow book on Michael's desk in room A-120 to the desk in the library "
        "before 12:30."
    )
    (r,) = result["requests"]
    assert (r["source"], r["from"], r["item"], r["at"], r["to"]) == (
        "mail",
        "wolfram@a-wing.local",
        "yellow-book",
        "michael-desk",
        "librarian-desk",
    )
    kinds = [e["kind"] for e in result["events"]]
    assert kinds.index("query") < kinds.index("request-received") < kinds.index("pickup")


def test_the_librarians_absence_makes_the_job_fail_with_the_time_she_is_back(result):
    (ok,) = mails_to(result, "librarian")
    back = re.fullmatch(r"OK\. You will be back at (\d\d:\d\d)\.", ok)
    assert back, ok
    failure = mails_to(result, "wolfram")[-1]
    assert failure.startswith(
        "I can't deliver the yellow book on Michael's desk in room A-120 to the desk in the library "
        "before 12:30 because"
    )
    assert f"the librarian will be away until {back.group(1)}" in failure
    assert back.group(1) > "12:30"
    (r,) = result["requests"]
    assert r["status"] == "failed" and "librarian" in r["reason"]
    assert result["items"]["yellow-book"] == "robot"  # picked up, never handed to the absent librarian


@pytest.mark.slow  # ~2-3 min: two deliveries, a door closing and opening
def test_fig_1_3_b_by_mail_both_jobs_acknowledged_done_and_reported():
    res = rhino("run", "scenarios/fig-1-3-b-mail.yaml", "--json", timeout=600)
    assert res.returncode == 0, res.stderr[-3000:]
    r = json.loads(res.stdout)
    assert r["ok"] and r["end"] == "idle"
    assert [(q["source"], q["item"], q["at"], q["to"], q["status"]) for q in r["requests"]] == [
        ("mail", "red-letter", "meeting-table", "michael-desk", "delivered"),
        ("mail", "green-book", "librarian-desk", "jan-desk", "delivered"),
    ]
    bodies = mails_to(r, "wolfram")
    assert bodies[:2] == [
        "I will deliver the red letter on the meeting table in room A-111 to Michael's desk in room A-120.",
        "I will deliver the green book on the librarian's desk to Jan's desk.",
    ]
    assert sorted(b.split(" at ")[0] for b in bodies[2:]) == [
        "I have delivered the green book to Jan's desk",
        "I have delivered the red letter to Michael's desk",
    ]
    assert r["items"] == {"red-letter": "michael-desk", "green-book": "jan-desk"}
