"""The operator console without a terminal or a bus: its model fed by hand, the map drawn at
several sizes, the panes' text, a recording's timeline, the actions' command lines, and the
Textual screen itself run headless at 100×30 and 200×60."""

from __future__ import annotations

import asyncio
import re

import pytest
from rich.text import Text

from maps.satd import SatdMap
from modules.recorder.writer import McapRecorder
from modules.registry import HOSTED as MODULES
from rhino_cli.console import actions, panes
from rhino_cli.console.mapview import DOORS, ROUTE, UNSEEN_DOOR, MapView, Scale, arrow
from rhino_cli.console.model import EVENTS, MAP, ConsoleModel, Goal
from rhino_cli.console.replay import Cursor, Timeline
from tcx import topics
from tcx.codec import encode
from tcx.messages import (
    DoorState,
    MapDescription,
    ModuleState,
    ModuleStates,
    PlanText,
    PoseEstimate,
    RequestView,
    SrcEvent,
    SrcRequests,
    Status,
)
from tcx.schema import plain

TREE = """running    [0.00..] (TOP (WITH-POLICY ...))
  running    [0.00..] (NAMED ACTIVE-PRIMARIES (PLAN ...))
    succeeded  [0.00..12.50] (:TAG R1-PICKUP (ACHIEVE (LOADED RED-LETTER)))
    running    [12.50..] (:TAG R1-DELIVER (ACHIEVE (AT RED-LETTER MICHAEL-DESK)))
      running    [12.50..] (GO-TO (LOCATION MICHAEL-DESK))
  running    [0.00..] (CHECK-DOORS)
"""
ROOMS = [f"A-{n}" for n in range(110, 123)]


def pose(x: float, y: float, theta: float = 1.5708, t: float = 1.0) -> PoseEstimate:
    return PoseEstimate(t, x, y, theta, [], 0.1, 1, 1000, [], True)


def event(kind: str, t: float = 1.0, **data: object) -> SrcEvent:
    return SrcEvent(t, 1000.0 + t, kind, dict(data))


def requests(*views: RequestView, doors: dict | None = None) -> SrcRequests:
    return SrcRequests(list(views), False, doors)


LETTER = RequestView("r1", "red-letter", "michael-desk", "pending", at="meeting-table")
BOOK_DELIVERED = RequestView("r2", "green-book", "jan-desk", "delivered", at="librarian-desk")


@pytest.fixture()
def model() -> ConsoleModel:
    m = ConsoleModel()
    m.take(topics.MAP, MapDescription(**SatdMap.load().to_dict()))
    return m


def drawn(m: ConsoleModel, width: int, height: int) -> list[str]:
    with m.lock:
        return MapView().draw(m, width, height).lines()


# ------------------------------------------------------------------ scaling and the map
def test_the_scale_stretches_the_map_over_the_grid_and_clamps_at_its_edges():
    s = Scale.of([0.0, 0.0, 30.0, 21.0], 60, 21)
    assert (s.col(0.0), s.col(15.0), s.col(30.0), s.col(-3.0)) == (0, 30, 59, 0)
    assert (s.row(21.0), s.row(10.5), s.row(0.0)) == (0, 10, 20)  # y up: the top row is the north
    assert s.cols_per_m == 2.0


@pytest.mark.parametrize("width,height", [(38, 11), (58, 15), (122, 31), (250, 80)])
def test_the_map_fills_any_size_with_joined_walls_and_the_room_names(model, width, height):
    lines = drawn(model, width, height)
    assert len(lines) == height and all(len(line) == width for line in lines)
    assert lines[0][0] == "┌" and lines[-1][-1] == "┘" and "┬" in lines[0] and "┴" in lines[-1]
    text = "\n".join(lines)
    shown = [room for room in ROOMS if room in text or room.split("-")[1] in text]
    assert shown == ROOMS  # every room named: A-111, or 111 where A-111 does not fit
    if width >= 58:
        assert all(room in text for room in ROOMS)


def test_a_wider_terminal_draws_a_wider_map(model):
    assert len(drawn(model, 58, 15)[0]) < len(drawn(model, 122, 31)[0])


def test_the_robot_its_heading_goal_path_doors_and_items(model):
    model.take(topics.POSE, pose(3.0, 10.6, 0.0))
    model.take(topics.SRC_TRACE, event("nav-start", goal=[10.2, 16.5, 1.57], via=[[10.6, 11.0]]))
    for x, y in [(5.0, 10.6), (8.0, 10.6), (10.4, 11.5), (10.5, 13.5)]:
        model.take(topics.POSE, pose(x, y))
    model.take(topics.DOOR, DoorState(1.0, "A-120", 0.0, "closed", 0.9, True))
    model.take(topics.DOOR, DoorState(1.0, "A-111", 90.0, "open", 0.9, True))
    model.take(
        topics.SRC_REQUESTS,
        requests(LETTER, BOOK_DELIVERED, doors={"A-113": {"state": None, "p_open": 0.57}}),
    )
    goal = model.goal
    model.take_route(goal, [[5.0, 10.6, 0.0], [20.0, 10.6], [20.0, 16.0]])  # the planner's path
    model.take_route(Goal(0.0, 0.0, (), 0.0), [[1.0, 1.0], [2.0, 2.0]])  # a goal gone: ignored
    assert model.goal is goal and len(model.route) == 3
    lines = drawn(model, 122, 31)
    text = "\n".join(lines)
    assert text.count(ROUTE) >= 10  # the route, under the path so far
    assert arrow(1.5708) in text and text.count("↑") == 1  # the robot, heading north
    assert "◎" in text and "◦" in text and text.count("·") >= 5  # goal, via-point, the path so far
    assert DOORS["closed"][0] * 3 in text and DOORS["open"][0] * 3 in text and UNSEEN_DOOR[0] in text
    assert "57" in text  # the SRC's P(open) of A-113, written in its door
    assert "*red-lett" in text and "✓" in text  # the letter at the meeting table, the book delivered
    s = Scale.of(model.map["bounds"], 122, 31)
    r, c = s.cell(10.2, 17.6)  # the meeting table
    assert lines[r][c] == "*"


def test_without_a_map_it_says_what_it_waits_for():
    assert "waiting for map_server" in "".join(drawn(ConsoleModel(), 60, 15))


# ------------------------------------------------------------------ the model
def test_the_goal_is_the_last_nav_start_and_a_pre_empted_goal_ends_without_ending_it(model):
    model.take(topics.SRC_TRACE, event("nav-start", 1.0, goal=[10.2, 16.5, 1.57], via=[]))
    assert model.goal is not None and (model.goal.x, model.goal.y) == (10.2, 16.5)
    model.take(topics.SRC_TRACE, event("nav-start", 5.0, goal=[18.15, 17.0, 0.0], via=[]))
    model.take(topics.SRC_TRACE, event("nav-end", 5.0, status="cancelled", reason="cancelled"))
    assert model.goal is not None and model.goal.x == 18.15  # the cancel was the earlier goal's
    model.take_route(model.goal, [[1.0, 2.0], [3.0, 4.0]])
    model.take(topics.SRC_TRACE, event("nav-end", 9.0, status="succeeded", reason=""))
    assert model.goal is None and model.route == ()  # the route went with its goal


def test_a_latched_door_older_than_one_heard_is_ignored_and_the_src_belief_comes_first(model):
    model.take(topics.DOOR, DoorState(9.0, "A-120", 0.0, "closed", 0.9, True))
    model.take(topics.DOOR, DoorState(2.0, "A-120", 90.0, "open", 0.9, True))
    assert model.door_state("A-120") == "closed"
    model.take(topics.SRC_REQUESTS, requests(doors={"A-120": {"state": "open", "p_open": 0.8}}))
    assert model.door_state("A-120") == "open" and model.door_state("A-111") is None


def test_the_trace_so_far_goes_before_the_events_heard_and_gives_the_goal(model):
    model.take(topics.SRC_TRACE, event("pickup", 50.0, request="r1"))
    history = [
        {"t": 1.0, "wall": 1001.0, "kind": "nav-start", "goal": [5.5, 15.6, 0.0], "via": []},
        {"t": 50.0, "wall": 1050.0, "kind": "pickup", "request": "r1"},  # heard live already
    ]
    model.take_history(history)
    assert [(e.kind, e.t) for e in model.events] == [("nav-start", 1.0), ("pickup", 50.0)]
    assert model.goal is not None and model.goal.x == 5.5


def test_each_pane_has_a_version_that_moves_only_with_what_it_shows(model):
    before = dict(model.versions)
    model.take(topics.SRC_PLAN, PlanText("(plan a)"))
    model.take(topics.SRC_PLAN, PlanText("(plan a)"))
    model.take(topics.POSE, pose(3.0, 10.6))
    assert model.versions["plan"] == before.get("plan", 0) + 1  # the same text twice: drawn once
    assert model.versions[MAP] > before[MAP] and model.versions[EVENTS] == before.get(EVENTS, 0)
    model.clear()
    assert model.map is None and model.versions[MAP] > before[MAP] + 1  # still moving after a reset


# ------------------------------------------------------------------ the panes
def test_the_innermost_running_tasks_come_first():
    assert panes.running_tasks(TREE) == ["▶ (GO-TO (LOCATION MICHAEL-DESK))", "▶ (CHECK-DOORS)"]
    assert panes.running_tasks("") == []


def test_the_outline_nests_by_indentation_and_opens_the_way_to_the_jobs():
    roots = panes.outline(TREE)
    assert len(roots) == 1 and [c.label.split()[-1] for c in roots[0].children] == ["...))", "(CHECK-DOORS)"]
    assert len(roots[0].children[0].children) == 2
    opened = panes.opened_by_default(roots)
    assert {len(p) for p in opened} == {1, 2}  # the root and ACTIVE-PRIMARIES, not CHECK-DOORS
    assert all("CHECK-DOORS" not in p[-1] for p in opened)


def module_model() -> ConsoleModel:
    m = ConsoleModel()
    states = {name: ModuleState("up", True, 2, 0.0) for name in MODULES if name != "mail_stub"}
    states["colli"] = ModuleState("restarting", False, 3, 1.0)
    m.take(topics.MODULES, ModuleStates(states))
    m.take(topics.STATUS, Status("colli", 5, "running", 4242, 0.0123, 10.0))
    m.take(topics.STATUS, Status("world", 5, "running", 4000, 0.002, 10.0))  # not the HLI's
    return m


@pytest.mark.parametrize("width,height", [(36, 11), (76, 25)])
def test_the_module_list_fits_its_pane_with_state_restarts_lag_and_pid_as_room_allows(width, height):
    m = module_model()
    lines = panes.modules_text(m, width, height).plain.splitlines()
    assert len(lines) <= height and all(len(line) <= width for line in lines), lines
    text = "\n".join(lines)
    assert all(name[: panes.SHORT_NAME_W] in text for name in m.modules) and "world" in text
    assert "↻" in text and "●" in text
    if width >= 60:
        assert re.search(r"↻ colli +restarting +3 +12\.3ms +4242", text), text


def test_the_fluents_with_their_rates_and_the_door_beliefs():
    m = ConsoleModel()
    m.take(topics.POSE, pose(10.0, 24.0))
    m.take_fluents({"NR-OF-REMAINING-DESTS": 12, "IN-HALLWAY?": False, "LOST?": False})
    m.take(
        topics.SRC_REQUESTS,
        requests(
            doors={"A-111": {"state": None, "p_open": 0.57}, "A-113": {"state": "closed", "p_open": 0.19}}
        ),
    )
    for width in (36, 76):
        text = panes.fluents_text(m, width).plain
        assert all(re.search(re.escape(f) + r" \S+ +\d+Hz", text) for f in panes.FLUENTS), text
        assert all(len(line) <= width for line in text.splitlines())  # the door beliefs too
        assert "ROBOT-X 10.0" in text and "P(open) A-111 .57 A-113 .19" in text


def test_requests_and_the_event_filter():
    text = panes.requests_text([plain(LETTER), plain(BOOK_DELIVERED)]).plain
    assert "r1 to fetch red-letter → michael-desk from meeting-table" in text
    assert "r2 delivered green-book → jan-desk" in text
    m = ConsoleModel()
    m.take(topics.SRC_TRACE, event("failure", request="r1", reason="door-closed"))
    m.note("rhino kill colli: sent SIGKILL")
    failure, note = m.events
    assert panes.event_matches(failure, "DOOR-closed") and not panes.event_matches(note, "door")
    assert panes.event_matches(note, "") and "rhino kill colli" in panes.event_text(note).plain


# ------------------------------------------------------------------ a recording
def test_a_recording_is_replayed_forwards_and_backwards(tmp_path):
    rec = McapRecorder(tmp_path / "run.mcap")
    rec.write(topics.MAP.key, encode(MapDescription(**SatdMap.load().to_dict())), 0.0, 0.0)
    for i in range(20):
        rec.write(topics.POSE.key, encode(pose(2.0 + i, 10.6, 0.0, t=float(i))), float(i), float(i))
    rec.write(topics.SRC_TRACE.key, encode(event("pickup", 10.0, request="r1")), 10.0, 10.0)
    rec.write(
        topics.DOOR.of("A-120").key, encode(DoorState(5.0, "A-120", 0.0, "closed", 0.9, True)), 5.0, 5.0
    )
    rec.write("rhino/laser_server/scan", b"not for the console", 3.0, 3.0)
    rec.finish()
    timeline = Timeline.read(tmp_path / "run.mcap")
    assert (timeline.start, timeline.end, len(timeline.entries), timeline.notes) == (0.0, 19.0, 23, [])
    cursor = Cursor(timeline)
    cursor.seek(12.0)
    assert cursor.model.pose.x == 14.0 and [e.kind for e in cursor.model.events] == ["pickup"]
    assert cursor.model.door_state("A-120") == "closed"
    cursor.seek(4.0)
    assert cursor.model.pose.x == 6.0 and not cursor.model.events and cursor.model.door_state("A-120") is None
    cursor.seek(99.0)
    assert cursor.at == 19.0 and cursor.model.pose.x == 21.0


# ------------------------------------------------------------------ actions
def test_actions_are_the_command_lines_own_and_say_what_went_wrong():
    bad = actions.cli("world", "door", "A-120", "sideways")  # argparse refuses it, nothing is sent
    assert not bad.ok and "invalid choice" in bad.text
    down = actions.kill("colli")  # the session's run directory has no supervisord
    assert not down.ok and "supervisord is not running" in down.text
    assert actions.cli_with(["request"], 'red-letter "michael-desk').text.endswith("No closing quotation")
    assert (actions.toggled("open"), actions.toggled("closed"), actions.toggled(None)) == (
        "close",
        "open",
        "open",
    )


# ------------------------------------------------------------------ the screen, headless
@pytest.mark.parametrize("size", [(80, 24), (100, 30), (200, 60)])
def test_the_screen_lays_out_every_pane_and_scales_the_map_to_the_terminal(size):
    from rhino_cli.console.app import ConsoleApp, MapPane, TextPane

    m = module_model()
    m.take(topics.MAP, MapDescription(**SatdMap.load().to_dict()))
    m.take(topics.POSE, pose(10.0, 10.6))
    m.take(topics.SRC_PLAN, PlanText("(top\n  (named-subplan ACTIVE-PRIMARIES\n    (go michael-desk)))"))
    parked = RequestView("r1", "red-letter", "michael-desk", "pending", at="parking")  # in the hallway:
    m.take(topics.SRC_REQUESTS, requests(parked, doors={"A-113": {"state": None, "p_open": 0.57}}))
    m.take(topics.SRC_TRACE, event("nav-start", goal=[18.0, 10.6, 0.0], via=[]))  # no room's name hidden
    m.take_tasks(TREE)
    m.take_fluents({"NR-OF-REMAINING-DESTS": 1, "IN-HALLWAY?": True, "IN-DOORWAY?": False, "LOST?": False})

    async def look() -> tuple[int, list[str], dict[str, str], set[str]]:
        app = ConsoleApp(m)
        async with app.run_test(size=size) as pilot:
            await pilot.pause(1.0)
            pane = app.query_one(MapPane)
            rows = [strip.text for strip in pane._strips]
            texts = {p.id: p.content.plain for p in app.query(TextPane) if isinstance(p.content, Text)}
            footer = {b.action for _k, b, enabled, _t in app.active_bindings.values() if enabled}
            return pane.size.width, rows, texts, footer

    width, rows, texts, enabled = asyncio.run(look())
    drawn = "\n".join(rows)
    assert width >= size[0] * 0.55 and all(room in drawn or room[2:] in drawn for room in ROOMS)
    assert size[0] < 100 or all(room in drawn for room in ROOMS)  # A-111, not 111, from 100×30 on
    assert "↑" in "".join(rows) and "*" in "".join(rows) and "◎" in "".join(rows)  # robot, letter, goal
    assert all(name[: panes.SHORT_NAME_W] in texts["modules"] for name in m.modules)  # (the pane scrolls)
    assert "↻ colli" in texts["modules"] and "world" in texts["modules"]
    assert all(f in texts["fluents"] for f in panes.FLUENTS) and "P(open) A-113 .57" in texts["fluents"]
    assert texts["running"].startswith("▶ (GO-TO (LOCATION MICHAEL-DESK))")
    assert "r1 to fetch red-letter → michael-desk from parking" in texts["requests"]
    assert "kill" not in enabled and "seek(5)" not in enabled  # neither a live system nor a replay


def test_the_event_log_follows_the_newest_line_until_scrolled_back_and_filters():
    from rhino_cli.console.app import ConsoleApp, EventLog, LogView

    m = ConsoleModel()
    for i in range(60):
        m.take(topics.SRC_TRACE, event("door-detected" if i % 2 else "nav-start", float(i), n=i))

    async def look() -> list[tuple[int, str, str | None]]:
        app = ConsoleApp(m)
        seen = []
        async with app.run_test(size=(200, 60)) as pilot:
            await pilot.pause(1.5)
            log = app.query_one(LogView)

            def now() -> tuple[int, str, str | None]:
                top = len(log.lines) - log.size.height - log.back
                return log.back, log.lines[max(0, top)].plain, app.query_one(EventLog).border_subtitle

            seen.append(now())
            log.focus()
            await pilot.press("pageup")
            seen.append(now())
            m.take(topics.SRC_TRACE, event("pickup", 99.0, request="r1"))
            await pilot.pause(1.5)
            seen.append(now())  # a new line below: the lines shown stay
            await pilot.press("end", "slash", *"pick")
            await pilot.pause(0.5)
            seen.append((len(log.lines), log.lines[-1].plain, None))
        return seen

    following, back, still, filtered = asyncio.run(look())
    assert following[0] == 0 and following[2] is None
    assert back[0] > 0 and "newer below" in back[2] and back[1] != following[1]
    assert still[0] == back[0] + 1 and still[1] == back[1]
    assert filtered[0] == 1 and "pickup" in filtered[1]
