"""The book's courier scenarios on the whole distributed system (`rhino run --json`)."""

from __future__ import annotations

import json

import pytest

from tests.support import rhino


def run(name: str) -> dict:
    res = rhino("run", f"scenarios/{name}.yaml", "--json", timeout=600)
    assert res.returncode == 0, res.stderr[-3000:]
    return json.loads(res.stdout)


def key_events(result: dict) -> list[tuple[str, str | None]]:
    keep = ("pickup", "deliver", "opportunity", "opportunity-taken")
    out = []
    for e in result["events"]:
        if e["kind"] in keep or (e["kind"] == "failure" and e.get("request")) or (
                e["kind"] == "door-detected" and e.get("door") == "A-120" and e["t"] > 40):
            out.append((e["kind"], e.get("request") or e.get("state")))
    return out


@pytest.mark.slow  # ~2 min; and the open door is not always seen while passing (see the closing note)
def test_fig_1_3_b_the_failed_delivery_is_completed_as_an_opportunity():
    r = run("fig-1-3-b")
    assert r["ok"] and r["end"] == "idle"
    ev = key_events(r)
    order = [e for e in ev if e[0] != "door-detected" or e[1] in ("closed", "open")]
    i = lambda item: order.index(item)  # noqa: E731
    assert i(("pickup", "r1")) < i(("door-detected", "closed")) < i(("failure", "r1")) < i(("opportunity", "r1")) \
        < i(("pickup", "r2")) < i(("door-detected", "open")) <= i(("opportunity-taken", "r1")) < i(("deliver", "r1")) \
        < i(("deliver", "r2")), order
    assert {q["id"]: q["status"] for q in r["requests"]} == {"r1": "delivered", "r2": "delivered"}
    assert r["items"] == {"red-letter": "michael-desk", "green-book": "jan-desk"}  # ground truth agrees
    assert r["robot"]["collisions"] == 0
    assert r["same_colour_letters_on_board"] == 0


@pytest.mark.slow
def test_fig_1_3_c_the_red_letter_fails_after_the_green_book_and_the_robot_parks():
    r = run("fig-1-3-c")
    status = {q["id"]: q for q in r["requests"]}
    assert status["r2"]["status"] == "delivered" and status["r1"]["status"] == "failed" and "A-120" in status["r1"]["reason"]
    assert r["items"]["green-book"] == "jan-desk" and r["items"]["red-letter"] == "robot"
    assert [e["kind"] for e in r["events"]][-1] == "parked"
    assert r["robot"]["collisions"] == 0
