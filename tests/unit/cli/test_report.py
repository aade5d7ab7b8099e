"""`rhino report`: the figures of a small recording written here (real encoded messages), the
request phases replayed from the SRC's trace, a result JSON's report, and bad input."""

from __future__ import annotations

import base64
import re
from argparse import Namespace
from dataclasses import replace

import pytest

from modules.recorder.writer import McapRecorder
from rhino_cli import report, run_cmd
from rhino_cli.main import main
from tcx import keys, topics
from tcx.codec import encode
from tcx.messages import (
    MapDescription,
    ModuleState,
    ModuleStates,
    PoseEstimate,
    RequestView,
    SrcEvent,
    SrcRequests,
    Truth,
    WorldEvent,
)

PNG = b"\x89PNG\r\n\x1a\n"
MAP = MapDescription(
    "test",
    [0.0, 0.0, 12.0, 4.0],
    [[0.0, 0.0, 12.0, 0.1], [0.0, 3.9, 12.0, 4.0], [6.0, 0.0, 6.1, 1.5], [6.0, 2.5, 6.1, 4.0]],
    [
        {"name": "A-1", "kind": "room", "rect": [0.0, 0.1, 6.0, 3.9]},
        {"name": "hallway", "kind": "hallway", "rect": [6.1, 0.1, 12.0, 3.9]},
        {"name": "doorway-A-1", "kind": "doorway", "rect": [6.0, 1.5, 6.1, 2.5]},
    ],
    [{"name": "A-1", "hinge": [6.05, 1.5], "width": 1.0, "side": "west", "p_open": 0.9}],
    [
        {
            "name": "desk",
            "category": "desk",
            "room": "A-1",
            "pose": [1.0, 1.0, 0.0],
            "approach": [1.5, 1.0, 0.0],
        }
    ],
)
TRACE = [  # (t, kind, data): r1 picked up at 4 and delivered at 8; r2 rejected at once
    (0.1, "request-received", {"request": "r1", "item": "book", "to": "desk", "at": "shelf"}),
    (0.1, "schedule", {"order": ["PICKUP-r1", "PUTDOWN-r1"]}),
    (0.2, "nav-start", {"goal": [1.0, 1.0, 0.0]}),
    (1.0, "request-received", {"request": "r2", "item": "letter", "to": "nowhere"}),
    (1.0, "failure", {"request": "r2", "reason": "unknown place 'nowhere'"}),
    (3.0, "nav-end", {"status": "succeeded", "reason": ""}),
    (4.0, "pickup", {"request": "r1", "item": "book"}),
    (4.0, "nav-start", {"goal": [9.0, 1.0, 0.0]}),
    (7.0, "nav-end", {"status": "succeeded", "reason": ""}),
    (8.0, "deliver", {"request": "r1", "item": "book", "to": "desk"}),
]
REQUESTS = SrcRequests(
    [
        RequestView("r1", "book", "desk", "delivered", at="shelf", picked_up_at=4.0, delivered_at=8.0),
        RequestView("r2", "letter", "nowhere", "rejected", reason="unknown place 'nowhere'"),
    ],
    True,
)


def modules(colli: str, restarts: int) -> ModuleStates:
    return ModuleStates(
        {
            "colli": ModuleState(colli, colli == "up", restarts, 0.0),
            "planner": ModuleState("up", True, 0, 0.0),
        }
    )


def samples() -> list[tuple[str, object, float]]:
    """A robot driving along y = 1 at 1 m/s for 10 s (truth each second, two collisions); the
    estimate 0.3 m off for t < 5 and 0.1 m off after; colli down from 5 to 6 s, restarted once."""
    out: list[tuple[str, object, float]] = [(topics.MAP.key, MAP, 0.0)]
    for t in range(11):
        hits = 0 if t < 5 else 1 if t < 8 else 2
        truth = {"pose": [float(t), 1.0, 0.0], "collisions": hits, "distance": float(t), "doors": {}}
        out.append((keys.WORLD_TRUTH, Truth(float(t), truth), float(t)))
    for i in range(10):
        t = i + 0.5
        dy = 0.3 if t < 5 else 0.1
        out.append(
            (
                topics.POSE.key,
                PoseEstimate(t, t, 1.0 + dy, 0.0, [0.0] * 9, 0.2, 1 + (i == 3), 100, [], True),
                t + 0.1,
            )
        )
    out += [(topics.SRC_TRACE.key, SrcEvent(t, 1.7e9 + t, kind, data), t) for t, kind, data in TRACE]
    out.append((topics.SRC_REQUESTS.key, REQUESTS, 9.0))
    door = {"door": "A-1", "from": 90.0, "angle": 0.0, "state": "closed"}
    out.append((keys.WORLD_EVENTS, WorldEvent(6.0, "door-moved", door), 6.0))
    out += [
        (topics.MODULES.key, modules(state, n), t)
        for t, state, n in ((1.0, "up", 0), (5.0, "down", 0), (6.0, "up", 1))
    ]
    return out


@pytest.fixture(autouse=True)
def coarse(monkeypatch) -> None:
    """The figures at a low resolution: the tests read what is drawn, not how finely."""
    monkeypatch.setattr(report, "DPI", 30)


def record(path, *, views_on: bool = True, chunk_bytes: int = 256 * 1024):
    rec = McapRecorder(path, views_on=views_on, chunk_bytes=chunk_bytes)
    for key, msg, t in samples():
        rec.write(key, encode(msg), t, 1.7e9 + t)
    rec.finish()
    return path


def embedded_pngs(page: str) -> list[bytes]:
    return [base64.b64decode(b64) for b64 in re.findall(r'src="data:image/png;base64,([^"]+)"', page)]


def test_a_recording_gives_the_figures_and_a_self_contained_page(tmp_path) -> None:
    out, png = tmp_path / "report.html", tmp_path / "report.png"
    summary = report.build_report(record(tmp_path / "run.mcap"), out, png)
    assert (summary.requests, summary.delivered, summary.failed) == (2, 1, 1)
    assert summary.collisions == 2 and summary.distance == 10.0 and summary.duration == 10.0
    assert summary.loc_error_mean == pytest.approx(0.2) and summary.loc_error_max == pytest.approx(0.3)
    assert summary.restarts == 1 and not summary.truncated
    page = out.read_text()
    pictures = embedded_pngs(page)
    assert len(pictures) == 1 and pictures[0].startswith(PNG) and png.read_bytes() == pictures[0]
    assert "2 (1 delivered, 1 failed)" in page and "mean 0.20 m, max 0.30 m" in page
    assert 'src="http' not in page and "<link" not in page  # nothing to fetch from elsewhere


def test_the_raw_channels_give_the_same_run_when_no_views_were_recorded(tmp_path) -> None:
    viewed = report.load(record(tmp_path / "views.mcap")).summary()
    raw = report.load(record(tmp_path / "raw.mcap", views_on=False)).summary()
    assert raw == replace(viewed, source=str(tmp_path / "raw.mcap"), name="raw.mcap")


def test_the_request_phases_follow_the_schedule_and_the_navigation() -> None:
    events = [{**data, "t": t, "kind": kind} for t, kind, data in TRACE]
    rows = report.request_rows(
        events, [{"id": "r1", "status": "delivered"}, {"id": "r2", "status": "rejected"}], 10.0
    )
    r1, r2 = rows
    assert r1.phases == [
        (0.1, 0.2, "waiting"),
        (0.2, 3.0, "travelling"),
        (3.0, 4.0, "hand-over"),
        (4.0, 7.0, "travelling"),
        (7.0, 8.0, "hand-over"),
    ]
    assert r1.marks == [(8.0, "delivered", "")] and r1.label == "r1: book \u2192 desk"
    assert r2.phases == [] and r2.marks == [(1.0, "failure", "unknown place 'nowhere'")]


def test_an_opportunity_taken_while_carrying_another_request_is_travelled_for() -> None:
    """Fig. 1.3 (b): r1's delivery failed at a closed door; on the way to r2's desk the robot
    takes the opportunity — the new navigation starts before the old one's end is reported."""
    trace = [
        (0.0, "request-received", {"request": "r1"}),
        (0.0, "request-received", {"request": "r2"}),
        (0.0, "schedule", {"order": ["PICKUP-r1", "PUTDOWN-r1", "PICKUP-r2", "PUTDOWN-r2"]}),
        (1.0, "pickup", {"request": "r1"}),
        (1.0, "nav-start", {}),
        (2.0, "failure", {"request": "r1", "reason": "door-closed"}),
        (2.0, "schedule", {"order": ["PICKUP-r2", "PUTDOWN-r2"]}),
        (3.0, "pickup", {"request": "r2"}),
        (3.0, "nav-start", {}),
        (4.0, "opportunity-taken", {"request": "r1"}),
        (4.0, "nav-start", {}),
        (4.0, "nav-end", {"status": "cancelled"}),
        (5.0, "nav-end", {"status": "succeeded"}),
        (6.0, "deliver", {"request": "r1"}),
    ]
    events = [{**data, "t": t, "kind": kind} for t, kind, data in trace]
    r1, r2 = report.request_rows(events, [{"id": "r1", "status": "delivered"}, {"id": "r2"}], 7.0)
    assert [p for p in r1.phases if p[0] >= 2.0] == [
        (2.0, 4.0, "on board"),
        (4.0, 5.0, "travelling"),
        (5.0, 6.0, "hand-over"),
    ]
    assert r2.phases == [(0.0, 2.0, "waiting"), (2.0, 4.0, "travelling"), (4.0, 7.0, "on board")]


def test_run_report_from_the_result_json_says_what_a_recording_adds(tmp_path, capsys) -> None:
    """`rhino run --report` without `--record`: the report of the result the run produced."""
    result = {
        "scenario": "demo",
        "sim_time": 12.0,
        "requests": [{"id": "r1", "item": "book", "to": "desk", "status": "failed", "reason": "door-closed"}],
        "events": [{**data, "t": t, "kind": kind} for t, kind, data in TRACE[:3]]
        + [
            {"t": 5.0, "kind": "module-down", "module": "colli"},
            {"t": 6.0, "kind": "module-up", "module": "colli"},
            {"t": 9.0, "kind": "failure", "request": "r1", "reason": "door-closed"},
        ],
        "robot": {"distance": 7.5, "collisions": 1},
        "modules": {"restarts": {"colli": 1}},
    }
    out = tmp_path / "report.png"
    assert run_cmd._report(Namespace(report=str(out), record=None), result, 0) == 0
    err = capsys.readouterr().err
    figures = "1 requests, 0 delivered, 1 failed, 1 collisions, 1 restarts"
    assert err.strip() == f"report: {tmp_path / 'report.html'} and {out} ({figures})"
    page = (tmp_path / "report.html").read_text()
    assert "rhino run --record FILE" in page and embedded_pngs(page)[0] == out.read_bytes()


def test_a_truncated_recording_is_reported_as_far_as_it_reads_and_says_so(tmp_path, capsys) -> None:
    path = record(tmp_path / "run.mcap", chunk_bytes=512)
    path.write_bytes(path.read_bytes()[: path.stat().st_size * 2 // 3])
    out = tmp_path / "cut.html"
    assert main(["report", str(path), "-o", str(out)]) == 2
    captured = capsys.readouterr()
    assert re.fullmatch(
        rf"rhino report: {re.escape(str(path))}: .+: the report shows what was readable\n", captured.err
    )
    assert "the report shows what was readable" in out.read_text() and "run:" in captured.out


@pytest.mark.parametrize(
    ("content", "problem"),
    [
        (None, "no such file"),
        (b"", "empty file"),
        (b"PK\x03\x04 a zip archive", "neither an MCAP recording nor a run result (JSON)"),
        (b'{"scenario": "x", "requests": [', "not a run result (invalid JSON"),
        (b"[1, 2]", "neither an MCAP recording nor a run result (JSON)"),
        (b'{"requests": []}', "not a run result (no 'scenario' in it)"),
    ],
)
def test_bad_input_is_one_line_naming_the_file_and_exit_2(tmp_path, capsys, content, problem) -> None:
    source = tmp_path / "source.bin"
    if content is not None:
        source.write_bytes(content)
    out = tmp_path / "report.html"
    assert main(["report", str(source), "-o", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"rhino report: {source}: {problem}") and err.count("\n") == 1
    assert "Traceback" not in err and not out.exists()
