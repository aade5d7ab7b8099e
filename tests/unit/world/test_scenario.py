"""Scenario files: the documented format parses; every mistake names its key and line."""

from __future__ import annotations

import math
import re
from pathlib import Path

import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from maps import b21
from world.geometry import obstacle_at
from world.scenario import (
    AtTime,
    DoorAction,
    EndCondition,
    KidnapAction,
    OnEvent,
    RobotIn,
    RobotNear,
    ScenarioError,
    TourAction,
    load_scenario,
    parse_scenario,
)

ROOT = Path(__file__).resolve().parents[3]
SPEC = ROOT.parent / "shared" / "SCENARIOS.md"

# The format example of shared/SCENARIOS.md, verbatim (the spec may not ship with the repository).
FORMAT_EXAMPLE = """
name: fig-1-3                   # required
map: a-wing                     # maps/<map>.yaml (default a-wing)
speed: 20                       # sim seconds per wall second (default 10)
clock: "12:00"                  # time of day at sim t = 0 (default "12:00")
seed: 7                         # seeds world noise and sampled exogenous events (default 0)
robot:
  at: A-117                     # room, furniture or place name ... (default: parking position)
  pose: [24.0, 6.0, 90]         # ... or x m, y m, heading deg
  battery: 1.0                  # 0..1 (default 1.0)
doors:                          # initial states; others: open
  A-113: closed                 # open | closed | angle in degrees
people:                         # overrides for people of the map
  - name: librarian
    present: true               # default true; absent people never press buttons
    response: 5                 # seconds until a button press when asked (default 5)
    away: [["12:10", "12:55"]]  # absent in these clock intervals
items:
  - {id: red-letter, kind: letter, color: red, at: meeting-table}
  - {id: green-book, kind: book, color: green, at: librarian-desk}
events:                         # each fires once; `at` (sim s or "HH:MM") or `when`
  - at: 0
    mail: {from: wolfram@a-wing.local, subject: Delivery,
           body: "Could you please put the red letter on the meeting table in room A-111 on \
Michael's desk in room A-120"}
  - at: 0
    request: {item: green-book, to: jan-desk, before: "12:30", from: wolfram}   # internal form, no NL
  - when: {robot_in: A-111}     # robot_in ROOM | robot_near NAME | event KIND (SRC trace kind)
    door: A-120
    state: closed
  - when: {robot_in: A-110}
    door: A-120
    state: open
  - {at: 30, kidnap: {rotate: 70}}          # turn/move the robot behind odometry's back
  - {at: 45, move_item: {id: red-letter, to: jan-desk}}
  - {at: 300, kill: colli}                  # fault injection: SIGKILL the module
  - {at: 400, battery: 0.15}                # drain the battery
end:
  max_time: 1800                # sim seconds (default 3600)
  when: idle                    # idle (every request ended, robot parked) | time
"""


def spec_examples() -> list[str]:
    if not SPEC.exists():
        return []
    return re.findall(r"```yaml\n(.*?)```", SPEC.read_text(encoding="utf-8"), flags=re.S)


def test_the_format_example_parses(satd):
    sc = parse_scenario(FORMAT_EXAMPLE, "example.yaml", satd)
    assert (sc.name, sc.map, sc.speed, sc.clock, sc.seed) == ("fig-1-3", "a-wing", 20.0, "12:00:00", 7)
    assert sc.robot.pose == pytest.approx((24.0, 6.0, math.pi / 2)) and sc.robot.at == "A-117"
    assert sc.doors == {"A-113": 0.0}
    (lib,) = sc.people
    assert lib.away == ((12 * 3600 + 600, 12 * 3600 + 55 * 60),) and lib.response == 5.0
    assert not lib.present_at(12 * 3600 + 30 * 60) and lib.present_at(13 * 3600)
    assert [i.id for i in sc.items] == ["red-letter", "green-book"]
    kinds = [e.kind for e in sc.events]
    assert kinds == ["mail", "request", "door", "door", "kidnap", "move_item", "kill", "battery"]
    assert sc.events[1].action.deadline == 1800.0 and sc.events[1].action.sender == "wolfram"
    assert sc.events[2].trigger == RobotIn("A-111") and sc.events[2].action == DoorAction("A-120", 0.0)
    assert sc.events[4].action == KidnapAction(math.radians(70), (0.0, 0.0))
    assert sc.events[2].line == 27  # the first line of FORMAT_EXAMPLE is empty
    assert sc.end == EndCondition(1800.0, "idle")


@pytest.mark.parametrize("index", range(len(spec_examples())))
def test_every_yaml_example_of_the_spec_parses(satd, index):
    parse_scenario(spec_examples()[index], f"SCENARIOS.md#{index}", satd)


@pytest.mark.parametrize("path", sorted((ROOT / "scenarios").glob("*.yaml")), ids=lambda p: p.name)
def test_every_scenario_file_of_the_repository_loads(path):
    load_scenario(path)


def test_defaults(satd):
    sc = parse_scenario("name: minimal\n", "m.yaml", satd)
    assert (sc.map, sc.speed, sc.clock, sc.seed) == ("a-wing", 10.0, "12:00:00", 0)
    assert sc.robot.pose == satd.places["parking"].pose and sc.robot.battery == 1.0
    assert sc.doors == {} and sc.people == () and sc.items == () and sc.events == ()
    assert sc.end == EndCondition(3600.0, "idle")


def test_times_and_triggers(satd):
    text = """name: t
clock: 12:00
people:
  - {name: guest, desk: nobody-desk}
items:
  - {id: x, kind: letter, color: blue, at: robot}
events:
  - {at: "12:10", battery: 0.5}
  - {at: 12:20, battery: 0.4}
  - {at: 90.5, door: A-113, state: 45}
  - {when: {robot_near: guest}, kill: colli}
  - {when: {event: door-detected}, mail: {from: jan, body: hi}}
"""
    sc = parse_scenario(text, "t.yaml", satd)
    assert sc.clock == "12:00:00"  # unquoted 12:00 is a time, not YAML 1.1's sexagesimal 720
    assert [e.trigger for e in sc.events[:3]] == [AtTime(600.0), AtTime(1200.0), AtTime(90.5)]
    assert sc.events[2].action.angle == pytest.approx(math.radians(45))
    near = sc.events[3].trigger
    assert isinstance(near, RobotNear) and (near.x, near.y) == pytest.approx(
        satd.resolve_pose("nobody-desk")[:2]
    )
    assert (
        sc.events[4].trigger == OnEvent("door-detected") and sc.events[4].action.sender == "jan@a-wing.local"
    )
    assert sc.people[0].visitor and sc.items[0].at == "robot"


def test_a_room_start_avoids_the_furniture(satd):
    # The centre of A-111 lies under the meeting table: `at: A-111` picks a free spot nearby.
    x, y, _ = parse_scenario("name: t\nrobot: {at: A-111}\n", "t", satd).robot.pose
    assert satd.room_of(x, y) == "A-111"
    assert obstacle_at(satd, *satd.rooms["A-111"].region.centre, b21.RADIUS) == "meeting-table"
    assert obstacle_at(satd, x, y, b21.RADIUS) is None


BAD = [
    ("name: t\nspeeed: 3\n", 2, "speeed", "unknown key"),
    ("name: t\nrobot:\n  at: A-999\n", 3, "robot.at", "unknown place"),
    ("name: t\nrobot:\n  pose: [15.0, 8.07, 0]\n", 3, "robot.pose", "not free"),
    ("name: t\nrobot:\n  battery: 1.5\n", 3, "robot.battery", "<= 1"),
    ("name: t\ndoors:\n  A-113: shut\n", 3, "doors.A-113", "open, closed"),
    ("name: t\ndoors:\n  A-113: 120\n", 3, "doors.A-113", "<= 90"),
    ("name: t\ndoors:\n  B-1: open\n", 3, "doors.B-1", "unknown door"),
    ("name: t\npeople:\n  - name: bob\n", 3, "people[0].name", "unknown person"),
    (
        "name: t\npeople:\n  - name: jan\n    away: [['12:00', '25:00']]\n",
        4,
        "people[0].away[0][1]",
        "time of day",
    ),
    ("name: t\npeople:\n  - name: jan\n    response: -1\n", 4, "people[0].response", ">= 0"),
    ("name: t\nitems:\n  - {id: a, kind: parcel, color: red, at: jan-desk}\n", 3, "items[0].kind", "parcel"),
    (
        "name: t\nitems:\n  - {id: a, kind: letter, color: red, at: kitchen}\n",
        3,
        "items[0].at",
        "unknown furniture",
    ),
    (
        "name: t\nitems:\n  - {id: a, kind: letter, at: jan-desk}\n",
        3,
        "items[0]",
        "missing required key 'color'",
    ),
    (
        "name: t\nevents:\n  - {at: 5, when: {robot_in: A-111}, battery: 0.2}\n",
        3,
        "events[0]",
        "exactly one of at",
    ),
    ("name: t\nevents:\n  - {at: 5}\n", 3, "events[0]", "exactly one action"),
    ("name: t\nevents:\n  - at: 5\n    door: A-120\n", 3, "events[0]", "state"),
    ("name: t\nevents:\n  - {at: soon, battery: 0.2}\n", 3, "events[0].at", "sim seconds"),
    (
        "name: t\nevents:\n  - {when: {robot_in: kitchen}, battery: 0.2}\n",
        3,
        "events[0].when.robot_in",
        "unknown room",
    ),
    (
        "name: t\nevents:\n  - {when: {robot_near: nowhere}, battery: 0.2}\n",
        3,
        "events[0].when.robot_near",
        "unknown place",
    ),
    (
        "name: t\nevents:\n  - {at: 1, move_item: {id: ghost, to: jan-desk}}\n",
        3,
        "events[0].move_item.id",
        "unknown item",
    ),
    (
        "name: t\nevents:\n  - {at: 1, request: {item: ghost, to: jan-desk}}\n",
        3,
        "events[0].request.item",
        "unknown item",
    ),
    (
        "name: t\nevents:\n  - {at: 1, mail: {from: nobody, body: hi}}\n",
        3,
        "events[0].mail.from",
        "mail address",
    ),
    ("name: t\nevents:\n\n  - at: 1\n    kidnap: {spin: 3}\n", 5, "events[0].kidnap.spin", "unknown key"),
    ("name: t\nend: {max_time: 0}\n", 2, "end.max_time", "> 0"),
    ("name: t\nend: {when: never}\n", 2, "end.when", "never"),
    ("name: t\nclock: noon\n", 2, "clock", "time of day"),
    ("name: t\nmap: atlantis\n", 2, "map", "world runs map 'a-wing'"),
    ("name: t\nmap: ../etc\n", 2, "map", "map name"),
    ('name: t\nvisitors: {schedule: [["10:00", 3]]}\n', 2, "visitors", "map a-wing has none"),
    ("name: t\nseed: -1\n", 2, "seed", "between"),
    ("speed: 3\n", 1, "(document)", "missing required key 'name'"),
    ("name: t\nname: u\n", 2, "name", "duplicate"),
    ("- a\n- b\n", 1, "(document)", "mapping"),
    ("name: t\nrobot: {at: [\n", 3, "(yaml)", "not valid YAML"),
    ("", 1, "(document)", "empty"),
]


@pytest.mark.parametrize("text, line, key, words", BAD, ids=[b[2] for b in BAD])
def test_errors_name_the_key_and_the_line(satd, text, line, key, words):
    with pytest.raises(ScenarioError) as info:
        parse_scenario(text, "bad.yaml", satd)
    err = info.value
    assert (err.line, err.key) == (line, key), str(err)
    assert words in str(err) and str(err).startswith(f"bad.yaml:{line}: {key}: ")


# the `visitors:` section, on the museum (the A-wing has no exhibits to visit)
V = "name: t\nmap: museum\nvisitors:\n"
BAD_VISITORS = [
    (V + "  crowd: 3\n", 4, "visitors.crowd", "unknown key"),
    (V + "  attracted: 0.5\n", 4, "visitors", "missing required key 'schedule'"),
    (V + "  schedule: []\n", 4, "visitors.schedule", "at least one"),
    (V + "  schedule: 12\n", 4, "visitors.schedule", "must be a list"),
    (V + '  schedule: [["10:00", -3]]\n', 4, "visitors.schedule[0][1]", "between 0 and 100"),
    (V + '  schedule: [["10:00", 2.5]]\n', 4, "visitors.schedule[0][1]", "whole number"),
    (V + '  schedule: [["10:00", 101]]\n', 4, "visitors.schedule[0][1]", "between 0 and 100"),
    (V + '  schedule: [["25:00", 3]]\n', 4, "visitors.schedule[0][0]", "time of day"),
    (V + '  schedule: [["10:00"]]\n', 4, "visitors.schedule[0]", "pair"),
    (
        V + '  schedule:\n    - ["12:00", 3]\n    - ["10:00", 5]\n',
        6,
        "visitors.schedule[1][0]",
        "must increase",
    ),
    (V + '  schedule: [["12:00", 3], ["12:00", 5]]\n', 4, "visitors.schedule[1][0]", "must increase"),
    (V + '  attracted: 1.5\n  schedule: [["10:00", 3]]\n', 4, "visitors.attracted", "<= 1"),
    (V + '  seed_offset: -1\n  schedule: [["10:00", 3]]\n', 4, "visitors.seed_offset", "between"),
    (V + '  entrance: back-door\n  schedule: [["10:00", 3]]\n', 4, "visitors.entrance", "no place"),
    ("name: t\nmap: museum\nvisitors: many\n", 3, "visitors", "mapping"),
]


def test_the_visitors_section(museum):
    sc = parse_scenario(
        V + '  attracted: 0.5\n  seed_offset: 3\n  schedule: [["10:00", 4], ["12:00", 15], ["15:00", 8]]\n',
        "v.yaml",
        museum,
    )
    v = sc.visitors
    assert v is not None and (v.attracted, v.seed_offset, v.entrance) == (0.5, 3, "entrance")
    assert v.schedule == ((36000, 4), (43200, 15), (54000, 8))
    assert v.entrance_pose == museum.places["entrance"].pose[:2]
    assert parse_scenario("name: t\nmap: museum\n", "v.yaml", museum).visitors is None


T = "name: t\nmap: museum\nevents:\n  - at: 5\n    tour: "
BAD_TOURS = [
    (T + "{exhibits: [watt-engine, the-mona-lisa]}\n", 5, "events[0].tour.exhibits[1]", "exhibit"),
    (T + "{exhibits: []}\n", 5, "events[0].tour.exhibits", "at least one exhibit"),
    (T + "{exhibits: watt-engine}\n", 5, "events[0].tour.exhibits", "list"),
    (T + "{rehearsal: maybe}\n", 5, "events[0].tour.rehearsal", "true or false"),
    (T + "{topic: opera}\n", 5, "events[0].tour.topic", "one of"),
]


MUSEUM_BAD = BAD_VISITORS + BAD_TOURS


@pytest.mark.parametrize("text, line, key, words", MUSEUM_BAD, ids=[b[2] + ":" + b[3] for b in MUSEUM_BAD])
def test_visitor_and_tour_errors_name_the_key_and_the_line(museum, text, line, key, words):
    with pytest.raises(ScenarioError) as info:
        parse_scenario(text, "bad.yaml", museum)
    err = info.value
    assert (err.line, err.key) == (line, key), str(err)
    assert words in str(err) and str(err).startswith(f"bad.yaml:{line}: {key}: ")


def test_a_static_and_a_rehearsal_tour_action(museum):
    sc = parse_scenario(T + "{exhibits: [watt-engine, newcomen-engine], rehearsal: true}\n", "t.yaml", museum)
    (ev,) = sc.events
    assert ev.action == TourAction(None, None, ("watt-engine", "newcomen-engine"), True)
    assert ev.as_dict()["exhibits"] == ("watt-engine", "newcomen-engine") and ev.as_dict()["rehearsal"]


def test_an_unknown_map_is_named():
    with pytest.raises(ScenarioError, match=r"^s.yaml:2: map: map 'atlantis' not found"):
        parse_scenario("name: t\nmap: atlantis\n", "s.yaml")


def test_load_scenario_reads_files(tmp_path, satd):
    p = tmp_path / "s.yaml"
    p.write_text("name: from-file\nseed: 3\n")
    assert load_scenario(p).seed == 3 and load_scenario(p, satd).source == str(p)
    with pytest.raises(ScenarioError, match="cannot read"):
        load_scenario(tmp_path / "missing.yaml")


# ---------------------------------------------------------------- robustness against garbage
SCALARS = st.one_of(
    st.none(),
    st.booleans(),
    st.integers(-(10**20), 10**20),
    st.floats(allow_nan=True),
    st.text(max_size=12),
    st.sampled_from(
        ["A-111", "jan-desk", "open", "12:30", "robot", "red", "letter", "wolfram", "idle", "nobody-desk"]
    ),
)
KEYS = st.sampled_from(
    [
        "name",
        "robot",
        "at",
        "pose",
        "doors",
        "people",
        "items",
        "events",
        "end",
        "when",
        "robot_in",
        "door",
        "state",
        "kidnap",
        "move",
        "rotate",
        "id",
        "to",
        "mail",
        "from",
        "body",
        "battery",
        "request",
        "before",
        "kill",
        "away",
        "present",
        "desk",
        "color",
        "kind",
        "max_time",
        "clock",
        "speed",
        "seed",
        "A-113",
        "bogus",
        "visitors",
        "schedule",
        "attracted",
        "seed_offset",
        "entrance",
    ]
)
TREES = st.recursive(
    SCALARS, lambda kids: st.lists(kids, max_size=4) | st.dictionaries(KEYS, kids, max_size=5), max_leaves=25
)


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.text(max_size=200))
def test_garbage_text_only_raises_scenario_error(satd, text):
    try:
        parse_scenario(text, "fuzz.yaml", satd)
    except ScenarioError:
        pass


@settings(max_examples=400, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.dictionaries(KEYS, TREES, max_size=8))
def test_garbage_structures_only_raise_scenario_error(satd, tree):
    text = yaml.safe_dump({"name": "fuzz", **tree}, allow_unicode=True)
    try:
        parse_scenario(text, "fuzz.yaml", satd)
    except ScenarioError:
        pass


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.data())
def test_mutated_example_only_raises_scenario_error(satd, data):
    lines = FORMAT_EXAMPLE.splitlines()
    i = data.draw(st.integers(0, len(lines) - 1))
    junk = data.draw(
        st.sampled_from(
            [
                "",
                "  - ",
                ": x",
                "[",
                "{a: 1}",
                "A-999",
                "-3",
                "12:99",
                "&a",
                "*a",
                "!!binary zz",
                "? [a]",
                "\t",
                "yes",
                "1e999",
                ".nan",
            ]
        )
    )
    cut = data.draw(st.integers(0, len(lines[i])))
    lines[i] = lines[i][:cut] + junk + lines[i][cut:]
    try:
        parse_scenario("\n".join(lines), "fuzz.yaml", satd)
    except ScenarioError:
        pass


VISITOR_SCALARS = st.one_of(SCALARS, st.sampled_from(["10:00", "24:00", "entrance", "charger", "-1", "0.5"]))
VISITOR_TREES = st.recursive(
    VISITOR_SCALARS,
    lambda kids: (
        st.lists(kids, max_size=4)
        | st.dictionaries(
            st.sampled_from(["schedule", "attracted", "seed_offset", "entrance", "bogus"]), kids, max_size=4
        )
    ),
    max_leaves=20,
)


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(VISITOR_TREES)
def test_garbage_visitor_sections_only_raise_scenario_error(museum, tree):
    text = yaml.safe_dump({"name": "fuzz", "map": "museum", "visitors": tree}, allow_unicode=True)
    try:
        parse_scenario(text, "fuzz.yaml", museum)
    except ScenarioError:
        pass
