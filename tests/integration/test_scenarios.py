"""The book's courier scenarios on the whole distributed system (`rhino run --json`)."""

from __future__ import annotations

import json

import pytest

from maps.satd import SatdMap
from modules.recorder.recording import Recording
from tcx import keys, topics
from tcx.codec import DecodeError, decode
from tcx.messages import SrcEvent
from tests.support import ROOT, rhino


def run(name: str, *flags: str) -> dict:
    res = rhino("run", f"scenarios/{name}.yaml", "--json", *flags, timeout=600)
    assert res.returncode == 0, res.stderr[-3000:]
    return json.loads(res.stdout)


def key_events(result: dict) -> list[tuple[str, str | None]]:
    keep = ("pickup", "deliver", "opportunity", "opportunity-taken")
    out = []
    for e in result["events"]:
        if (
            e["kind"] in keep
            or (e["kind"] == "failure" and e.get("request"))
            or (e["kind"] == "door-detected" and e.get("door") == "A-120" and e["t"] > 40)
        ):
            out.append((e["kind"], e.get("request") or e.get("state")))
    return out


def test_fig_1_3_b_the_failed_delivery_is_completed_as_an_opportunity(tmp_path):
    """Also: a plan library of learned navigation plans that cannot be read is reported with its
    path, and the default plans run; and the run is recorded and reported (`--record`,
    `--report`): see `check_recording`."""
    corrupt = tmp_path / "nav-plans.json"
    corrupt.write_text('{"plans": {"nobody-desk->michael-desk": {"start": 3')
    rec, report = tmp_path / "run.mcap", tmp_path / "report.png"
    r = run("fig-1-3-b", "--plans", str(corrupt), "--record", str(rec), "--report", str(report))
    assert r["ok"] and r["end"] == "idle"
    (damaged,) = [e for e in r["events"] if e["kind"] == "plan-library-damaged"]
    assert damaged["path"] == str(corrupt) and str(corrupt) in damaged["error"]
    ev = key_events(r)
    order = [e for e in ev if e[0] != "door-detected" or e[1] in ("closed", "open")]
    i = order.index
    assert (
        i(("pickup", "r1"))
        < i(("door-detected", "closed"))
        < i(("failure", "r1"))
        < i(("opportunity", "r1"))
        < i(("pickup", "r2"))
        < i(("door-detected", "open"))
        <= i(("opportunity-taken", "r1"))
        < i(("deliver", "r1"))
        < i(("deliver", "r2"))
    ), order
    assert {q["id"]: q["status"] for q in r["requests"]} == {"r1": "delivered", "r2": "delivered"}
    assert r["items"] == {"red-letter": "michael-desk", "green-book": "jan-desk"}  # ground truth agrees
    assert r["robot"]["collisions"] == 0, [e for e in r["world_log"] if e["kind"] == "collision"]
    assert r["same_colour_letters_on_board"] == 0
    check_recording(rec, report, r)


def check_recording(rec, report, r: dict) -> None:
    """The recording of the run holds its bus — every raw sample of a declared topic decodes as
    its schema, the SRC's trace is the result's, the map and ground truth are there — and the
    report was written from it (one PNG with every panel, an HTML page embedding it)."""
    info = Recording(rec).info()
    assert not info.truncated and info.duration == pytest.approx(r["sim_time"], abs=15.0)
    for key in (topics.MAP.key, topics.POSE.key, topics.SCAN.key, topics.WORLD_TRUTH.key, topics.CLOCK.key):
        assert info.counts[key] > 0 and info.encodings[key] == "msgpack", key
    undecodable = []
    trace: list[SrcEvent] = []
    for e in Recording(rec).entries(raw_only=True):
        topic = next((t for t in topics.ALL if keys.matches(t.key, e.topic)), None)
        if topic is None:
            continue
        try:
            msg = decode(e.data, topic.schema)
        except DecodeError as exc:
            undecodable.append((e.topic, str(exc)))
            continue
        if topic is topics.SRC_TRACE:
            trace.append(msg)
    assert not undecodable, undecodable[:5]
    recorded = [(ev.kind, ev.data.get("request")) for ev in trace if ev.kind in ("pickup", "deliver")]
    in_result = [(ev["kind"], ev.get("request")) for ev in r["events"] if ev["kind"] in ("pickup", "deliver")]
    assert recorded == in_result == [("pickup", "r1"), ("pickup", "r2"), ("deliver", "r1"), ("deliver", "r2")]
    html = report.with_suffix(".html").read_text()
    assert report.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and "data:image/png;base64," in html
    assert "2 delivered" in html


@pytest.mark.slow
def test_fig_1_3_c_the_red_letter_fails_after_the_green_book_and_the_robot_parks():
    r = run("fig-1-3-c")
    status = {q["id"]: q for q in r["requests"]}
    assert (
        status["r2"]["status"] == "delivered"
        and status["r1"]["status"] == "failed"
        and "A-120" in status["r1"]["reason"]
    )
    assert r["items"]["green-book"] == "jan-desk" and r["items"]["red-letter"] == "robot"
    assert [e["kind"] for e in r["events"]][-1] == "parked"
    assert r["robot"]["collisions"] == 0, [e for e in r["world_log"] if e["kind"] == "collision"]


def carrying(result: dict) -> dict[str, tuple[float, float]]:
    """Request id → (pick-up, delivery) sim times from the trace."""
    out: dict[str, list[float]] = {}
    for e in result["events"]:
        if e["kind"] in ("pickup", "deliver"):
            out.setdefault(e["request"], [None, None])[e["kind"] == "deliver"] = e["t"]
    return {k: (v[0], v[1]) for k, v in out.items()}


@pytest.mark.slow  # ~1 min; Fig. 1.3 (b) below keeps a door opportunity in the default run
def test_chapter_6_1_4_three_requests_and_the_a113_opportunity_taken_when_passing():
    r = run("chapter-6-1-4")
    assert r["ok"] and r["end"] == "idle"
    assert {q["id"]: q["status"] for q in r["requests"]} == {
        "r1": "delivered",
        "r2": "delivered",
        "r3": "delivered",
    }
    assert r["items"] == {
        "blue-book": "jan-desk",
        "yellow-letter": "librarian-desk",
        "red-letter": "michael-desk",
    }
    ev = r["events"]
    assert any(
        e["kind"] == "opportunity" and e["request"] == "r1" and e["trigger"] == "open(A-113)" for e in ev
    )
    taken = next(e for e in ev if e["kind"] == "opportunity-taken")
    seen_open = [e["t"] for e in ev if e["kind"] == "door-detected" and e["door"] == "A-113" and e["open"]]
    assert taken["request"] == "r1" and any(
        0 <= taken["t"] - t < 2.0 for t in seen_open
    )  # taken when it saw the door open
    assert next(e["t"] for e in ev if e["kind"] == "request-received" and e["request"] == "r3") < taken["t"]
    assert r["robot"]["collisions"] == 0, [e for e in r["world_log"] if e["kind"] == "collision"]
    assert r["same_colour_letters_on_board"] == 0


@pytest.mark.slow
def test_chapter_6_1_5_schedule_debugging_keeps_two_yellow_letters_apart():
    r = run("chapter-6-1-5")
    assert r["ok"] and r["end"] == "idle"
    assert {q["id"]: q["status"] for q in r["requests"]} == {"r1": "delivered", "r2": "delivered"}
    assert r["items"] == {"yellow-letter": "nobody-desk", "letter-a113": "michael-desk"}
    ppsd = [e for e in r["events"] if e["kind"] == "plan-adaptation" and e["adaptor"] == "PPSD"]
    assert ppsd and ppsd[0]["rule"] == "SEPARATE-LETTERS" and sorted(ppsd[0]["exclusive"]) == ["r1", "r2"]
    (a0, a1), (b0, b1) = carrying(r)["r1"], carrying(r)["r2"]
    assert a1 <= b0 or b1 <= a0  # never both on board
    assert r["same_colour_letters_on_board"] == 0  # ground truth over the whole run
    assert r["robot"]["collisions"] == 0, [e for e in r["world_log"] if e["kind"] == "collision"]


@pytest.mark.slow
def test_chapter_6_1_5_without_strategic_adaptation_the_robot_carries_two_yellow_letters():
    """`--no-strategic`: situation-based scheduling alone takes the opportunity at A-113 while
    the yellow letter is on board — the flaw PPSD predicts and removes."""
    r = run("chapter-6-1-5", "--no-strategic")
    assert not [e for e in r["events"] if e["kind"] == "plan-adaptation" and e["adaptor"] == "PPSD"]
    assert r["same_colour_letters_on_board"] > 0  # ground truth: both letters in the container
    assert any(e["kind"] == "failure" and "identical" in (e.get("reason") or "") for e in r["events"])


@pytest.mark.slow
def test_chapter_6_4_4_turned_by_70_degrees_the_robot_relocalizes_and_completes_its_navigation():
    r = run("chapter-6-4-4")
    assert r["ok"] and r["end"] == "idle"
    ev = r["events"]
    (kidnap,) = [e for e in r["world_log"] if e["kind"] == "kidnap"]
    assert kidnap["move"] == [-3.0, 1.5]  # carried, not only turned (see the scenario file)
    start = next(e["t"] for e in ev if e["kind"] == "relocalize-start")
    end = next(e["t"] for e in ev if e["kind"] == "relocalize-end")
    assert kidnap["t"] <= start < end
    assert [q["status"] for q in r["requests"]] == ["delivered"] and r["items"] == {
        "blue-letter": "hanno-desk"
    }
    assert next(e["t"] for e in ev if e["kind"] == "deliver") > end
    assert r["robot"]["collisions"] == 0, [e for e in r["world_log"] if e["kind"] == "collision"]


@pytest.mark.slow  # ~32 s; bench/search.py and tests/unit/src_agent keep the search in the default run
def test_chapter_6_4_3_the_robot_searches_elsewhere_when_the_likely_room_is_closed_and_delivers():
    """Book §6.4.3: Hanno's mail with hints and a deadline; A-120 (the likeliest room) is closed.
    The robot sets off for Michael's desk, meets the closed door, plans the search anew without
    A-120, sees the letter on Wolfram's desk with the camera (it is never told where it lies),
    brings it to Hanno and mails him."""
    r = run("chapter-6-4-3")
    assert r["ok"] and r["end"] == "idle"
    ev = {e["kind"]: e for e in r["events"]}  # (the last of each kind)
    assert ev["request-received"]["search"][0] == "michael-desk"
    assert (
        ev["search-replanned"]["without"] == "A-120" and "michael-desk" not in ev["search-replanned"]["order"]
    )
    looks = [e["place"] for e in r["events"] if e["kind"] == "search-look"]
    assert looks[-1] == "wolfram-desk" and not {"michael-desk", "dieter-desk"} & set(looks)  # A-120's
    assert ev["found"]["place"] == "wolfram-desk"
    (req,) = r["requests"]
    assert (req["status"], req["at"], r["items"]["red-letter"]) == ("delivered", "wolfram-desk", "hanno-desk")
    assert req["delivered_at"] < req["deadline"]
    bodies = [m["body"] for m in r["mail_out"]]
    assert bodies[0].startswith("I will look for your red letter within 10 minutes")
    assert bodies[-1].startswith("I have delivered the red letter to Hanno's desk")


def test_museum_tour_the_guide_presents_a_topic_within_its_budget_learns_and_returns(tmp_path):
    """Book §6.2: a visitor mails the tour guide (the SRC's role on the museum map) for a tour about
    steam engines; the guide answers, composes the tour from its travel times, presents each
    exhibit once, revises the rest of the tour after every presentation (TOUR-COMPOSITION),
    records the trips between exhibits in its travel-time table and ends the tour at the
    central area. (Four minutes instead of the file's six keep the suite short.)"""
    text = (ROOT / "scenarios" / "museum-tour.yaml").read_text().replace("6 minutes.", "4 minutes.")
    scenario = tmp_path / "museum-tour.yaml"
    scenario.write_text(text)
    data = tmp_path / "data"
    res = rhino("run", str(scenario), "--json", timeout=600, env={"RHINO_DATA_DIR": str(data)})
    assert res.returncode == 0, res.stderr[-3000:]
    r = json.loads(res.stdout)
    assert r["ok"] and r["end"] == "idle", r.get("harness_errors")
    (tour,) = r["tours"]
    assert (tour["ended"], tour["topic"], tour["budget"]) == ("completed", "steam-engines", 240.0)
    assert (tour["source"], tour["requester"]) == ("mail", "ada@museum.local")
    assert r["mail_out"][0]["to"] == "ada@museum.local"
    assert r["mail_out"][0]["body"].startswith(
        "I will give you a tour about steam engines of about 4 minutes"
    )
    steam = {n for n, e in SatdMap.load("museum").exhibits.items() if e.topic == "steam-engines"}
    assert len(tour["exhibits"]) >= 2 and set(tour["exhibits"]) <= steam
    assert len(set(tour["exhibits"])) == len(tour["exhibits"])  # each presented once
    assert tour["duration"] <= 240.0 * 1.15
    presented = [e["exhibit"] for e in r["events"] if e["kind"] == "presentation-start"]
    assert presented[0] == tour["exhibits"][0] and set(presented) == set(
        tour["exhibits"]
    )  # a cut talk restarts
    adaptations = [e for e in r["events"] if e.get("adaptor") == "TOUR-COMPOSITION"]
    assert len(adaptations) >= len(tour["exhibits"]) - 1
    trips = [(e["from"], e["to"]) for e in r["events"] if e["kind"] == "travel-time"]
    legs = ["central-area", *tour["exhibits"], "central-area"]  # the legs from and back there count
    steps = set(zip(legs, legs[1:]))
    assert trips and set(trips) <= steps  # a trip cut by a relocalization is not learned
    stats = rhino("tours", "stats", "--db", str(data / "travel-times.sqlite"), "--json")
    assert json.loads(stats.stdout)["examples"] == len(trips)  # the table outlives the run
    assert r["robot"]["collisions"] == 0
