"""SRNPs, their library, XFRMLEARN's transformation rules R-1..R-6 with their expected utility,
and the test step's statistics (book §3.3.2, §5.3, §5.4.2, §5.4.3, §5.5)."""

from __future__ import annotations

import json
import math
import random
import statistics as pystats
from collections import Counter
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from maps import b21
from src_agent.learning.rules import (
    RULES,
    Candidate,
    RuleContext,
    RuleStats,
    candidates,
    choose,
    faster_speed,
    interest,
    rule_named,
)
from src_agent.learning.srnp import PlanLibrary, PlanLibraryError, Srnp, Subplan, validate_parameters
from src_agent.learning.statistics import describe, faster, improvement, variance_dropped
from src_agent.learning.trace import (
    CLOSE_OBSTACLE,
    FREE_SPACE,
    LOW_T_VEL,
    NARROW_PASSAGE,
    SLOWER_THAN_POSSIBLE,
    STOPPING,
    BehaviourFlaw,
    BehaviourTrace,
    Region,
    Subtrace,
    TraceSample,
)

Point = tuple[float, float]


class CorridorSkeleton:
    """Test double for the map's skeleton (implements rules.Skeleton): a straight hallway
    y ∈ [0, 2] under a row of offices y ∈ [2.2, 6] split at x = 6, joined to the hallway by a
    left doorway x ∈ [2.55, 3.45] and a right one x ∈ [8.55, 9.45] in the 0.2 m wall, and a
    column x ∈ [6.8, 7.2], y ∈ [0, 0.5] in the hallway. Its main axes Voronoi skeleton is the
    hallway's centre line y = 1 and the doorways' axes x = 3 and x = 9 (y from 1 to 4)."""

    OBSTACLES = (
        (-1.0, -1.0, 13.0, 0.0),  # hallway's lower wall
        (-1.0, 2.0, 2.55, 2.2),  # office wall, left of the left door
        (3.45, 2.0, 8.55, 2.2),  # between the doors
        (9.45, 2.0, 13.0, 2.2),  # right of the right door
        (-1.0, 6.0, 13.0, 7.0),  # offices' upper wall
        (5.9, 2.2, 6.1, 6.0),  # between the offices
        (6.8, 0.0, 7.2, 0.5),  # the column
    )
    AXES = (((0.0, 1.0), (12.0, 1.0)), ((3.0, 1.0), (3.0, 4.0)), ((9.0, 1.0), (9.0, 4.0)))

    def clearance(self, x: float, y: float) -> float:
        return min(
            math.hypot(max(x0 - x, 0, x - x1), max(y0 - y, 0, y - y1)) for x0, y0, x1, y1 in self.OBSTACLES
        )

    def nearest(self, x: float, y: float) -> tuple[float, float, float]:
        def project(a: Point, b: Point) -> Point:
            dx, dy = b[0] - a[0], b[1] - a[1]
            t = max(0.0, min(1.0, ((x - a[0]) * dx + (y - a[1]) * dy) / (dx * dx + dy * dy)))
            return a[0] + t * dx, a[1] + t * dy

        px, py = min((project(a, b) for a, b in self.AXES), key=lambda p: math.hypot(p[0] - x, p[1] - y))
        return px, py, self.clearance(px, py)

    def narrowness(self, x: float, y: float) -> float:
        return max(0.0, 1.0 - self.clearance(x, y))


def drive(waypoints: list[Point], v: float = 0.5, dt: float = 0.1) -> BehaviourTrace:
    """A trace along the polyline at constant speed, heading along each leg (abrupt at corners)."""
    samples, t = [], 0.0
    for (ax, ay), (bx, by) in zip(waypoints, waypoints[1:]):
        n = max(1, round(math.hypot(bx - ax, by - ay) / (v * dt)))
        theta = math.atan2(by - ay, bx - ax)
        for k in range(n):
            f = k / n
            samples.append(TraceSample(t, ax + f * (bx - ax), ay + f * (by - ay), theta, v, 0.0))
            t += dt
    samples.append(TraceSample(t, *waypoints[-1], samples[-1].theta, 0.0, 0.0))
    return BehaviourTrace("left-office->hallway", samples)


def span(trace: BehaviourTrace, inside) -> tuple[int, int]:
    """[start, end) of the first run of samples for which inside(sample) holds."""
    idx = [i for i, s in enumerate(trace.samples) if inside(s)]
    start = idx[0]
    end = start
    while end < len(trace.samples) and inside(trace.samples[end]):
        end += 1
    return start, end


def flaw(diagnosis: str, behaviour: str, env: str, rng: tuple[int, int], severity=6.3, degree=1.0):
    return BehaviourFlaw(
        diagnosis, Subtrace(behaviour, *rng, severity), Subtrace(env, *rng), severity, degree
    )


SKELETON = CorridorSkeleton()
# Leave the left office 0.3 m off the doorway's axis, turn into the hallway, drive east.
DOOR_TRACE = drive([(3.3, 4.0), (3.3, 1.0), (8.0, 1.0)])
IN_DOOR = span(DOOR_TRACE, lambda s: s.x == pytest.approx(3.3) and 1.6 <= s.y <= 2.6)


def door_ctx() -> RuleContext:
    return RuleContext(DOOR_TRACE, SKELETON)


def doorway(x: float, rule: str = "R-1", inside_first: bool = True) -> Subplan:
    pts = ((x, 2.6), (x, 1.6)) if inside_first else ((x, 1.6), (x, 2.6))
    return Subplan("TRAVERSE-NARROW-PASSAGE", Region(x - 0.5, 1.3, x + 0.5, 2.9), pts, (), "D-1", rule)


# --- SRNPs -----------------------------------------------------------------------------------


def test_expansion_orders_path_constraints_along_the_way_and_reverses_for_the_inverse_task() -> None:
    # Given right door first, the left door's pair hallway-side first, and an obstacle in between.
    obstacle = Subplan("PASS-OBSTACLE", Region(6.5, 0.8, 7.5, 1.5), ((7.0, 1.2),), (), "D-3", "R-3")
    plan = Srnp("a-desk", "b-desk", (doorway(9.0), obstacle, doorway(3.0, inside_first=False)))
    left_desk, right_desk = (3.0, 4.5), (9.0, 4.5)
    there = plan.path_constraints(left_desk, right_desk)
    assert there == [(3.0, 2.6), (3.0, 1.6), (7.0, 1.2), (9.0, 1.6), (9.0, 2.6)]
    assert plan.path_constraints(right_desk, left_desk) == there[::-1]


def test_expansion_merges_a_point_two_subplans_share() -> None:
    both = Srnp("a", "b", (doorway(3.0), doorway(3.0, "R-6")))
    assert both.path_constraints((3.0, 4.5), (9.0, 4.5)) == [(3.0, 2.6), (3.0, 1.6)]


def test_parameters_at_inside_outside_and_where_regions_overlap() -> None:
    hallway = Subplan(
        "TRAVERSE-FREE-SPACE", Region(0, 0, 12, 2), (), (("travel-mode", "hallway"), ("max-speed", 0.9))
    )
    door = Subplan(
        "TRAVERSE-NARROW-PASSAGE", Region(2.5, 1.3, 3.5, 2.9), (), (("sonar", False), ("max-speed", 0.3))
    )
    default = {"travel-mode": "office", "max-speed": 0.6, "sonar": True}
    for order in ((hallway, door), (door, hallway)):  # the inner region wins, whichever came first
        plan = Srnp("a", "b", order)
        assert plan.parameters_at(3.0, 4.0, default) == default  # outside: reset to the default
        assert plan.parameters_at(6.0, 1.0, default) == {
            **default,
            "travel-mode": "hallway",
            "max-speed": 0.9,
        }
        assert plan.parameters_at(3.0, 1.5, default) == {
            "travel-mode": "hallway",
            "max-speed": 0.3,
            "sonar": False,
        }
        assert plan.parameters_at(3.0, 2.5, default) == {**default, "max-speed": 0.3, "sonar": False}
    assert default == {"travel-mode": "office", "max-speed": 0.6, "sonar": True}
    # Equal regions: the later subplan wins; path-only subplans are no part of the policy.
    again = Subplan("X", Region(2.5, 1.3, 3.5, 2.9), (), (("max-speed", 0.5),))
    plan = Srnp("a", "b", (door, again, doorway(9.0)))
    assert plan.parameters_at(3.0, 2.0, default)["max-speed"] == 0.5
    assert plan.policy() == [(door.region, dict(door.parameters)), (again.region, {"max-speed": 0.5})]


def book_plan() -> Srnp:
    sp = Subplan(
        "TRAVERSE-NARROW-PASSAGE",
        Region(10.1, 7.6, 11.0, 8.6),
        ((10.55, 7.7), (10.55, 8.5)),
        (("sonar", False), ("max-speed", 0.3)),
        "D-2 CausedBy(stopping, narrow-passage) severity 6.3 s",
        "R-6",
    )
    return Srnp("nobody-desk", "michael-desk").with_subplan(sp)


def test_rpl_prints_the_plan_in_the_books_structure() -> None:
    assert book_plan().rpl() == (
        "(NAVIGATE-TO michael-desk :FROM nobody-desk\n"
        "  (DEFAULT-PLAN (MDP-NAVIGATION))\n"
        "  (SUBPLANS\n"
        "    (TRAVERSE-NARROW-PASSAGE (REGION 10.1 7.6 11.0 8.6)\n"
        "      (PATH-CONSTRAINTS (10.55 7.70) (10.55 8.50))\n"
        "      (PARAMETERIZATIONS (sonar ← false) (max-speed ← 0.3))\n"
        '      (JUSTIFICATION "D-2 CausedBy(stopping, narrow-passage) severity 6.3 s")\n'
        "      (RULE R-6))))"
    )
    default = Srnp("nobody-desk", "michael-desk").rpl()
    assert default == "(NAVIGATE-TO michael-desk :FROM nobody-desk\n  (DEFAULT-PLAN (MDP-NAVIGATION)))"
    assert default.count("(") == default.count(")")


def test_with_subplan_makes_a_new_version_and_leaves_the_original() -> None:
    plan = book_plan()
    revised = plan.with_subplan(doorway(3.0))
    assert (plan.version, revised.version) == (1, 2)
    assert len(plan.subplans) == 1 and revised.subplans[:1] == plan.subplans


def test_json_round_trip() -> None:
    plan = book_plan().with_subplan(doorway(3.0))
    back = Srnp.from_json(json.loads(json.dumps(plan.to_json())))
    assert back == plan
    assert back.rpl() == plan.rpl()


@pytest.mark.parametrize(
    ("mangle", "named"),
    [
        (lambda d: d.pop("goal"), "goal"),
        (lambda d: d.update(version=-1), "version"),
        (lambda d: d.update(subplans={}), "subplans"),
        (lambda d: d["subplans"][0].update(region=[11.0, 7.6, 10.1, 8.6]), "region"),
        (lambda d: d["subplans"][0].update(region=None), "region"),
        (lambda d: d["subplans"][0].update(path_constraints=[[10.5]]), "path constraint"),
        (lambda d: d["subplans"][0].update(path_constraints=[[10.5, None]]), "subplan 0"),
        (lambda d: d["subplans"][0]["parameters"].update({"max-speed": 2.0}), "max-speed"),
        (lambda d: d["subplans"][0].update(name=""), "name"),
    ],
)
def test_malformed_json_is_refused_with_the_field_named(mangle, named: str) -> None:
    d = book_plan().to_json()
    mangle(d)
    with pytest.raises(ValueError, match=named):
        Srnp.from_json(d)


@pytest.mark.parametrize(
    ("params", "named", "allowed"),
    [
        ({"max-speed": 2.0}, "max-speed", "0.1 to 0.95"),
        ({"max-speed": 0.05}, "max-speed", "0.1 to 0.95"),
        ({"sonar": "maybe"}, "sonar", "true or false"),
        ({"travel-mode": "racing"}, "travel-mode", "'doorway'"),
        ({"security": -0.1}, "security", "0 to 0.3"),
        ({"turbo": True}, "turbo", "known: travel-mode"),
    ],
)
def test_out_of_range_parameters_are_refused_not_clipped(params, named: str, allowed: str) -> None:
    with pytest.raises(ValueError, match=named) as exc:
        validate_parameters(params)
    assert allowed in str(exc.value)
    with pytest.raises(ValueError, match=named):
        Subplan("X", Region(0, 0, 1, 1), (), tuple(params.items()))


def test_in_range_parameters_keep_their_values() -> None:
    ok = {"max-speed": b21.MAX_SPEED, "sonar": False, "travel-mode": "doorway", "security": 0}
    assert validate_parameters(ok) == {
        "max-speed": 0.95,
        "sonar": False,
        "travel-mode": "doorway",
        "security": 0.0,
    }


# --- the plan library ------------------------------------------------------------------------


def test_plan_library_keeps_plans_across_instances(tmp_path: Path) -> None:
    path = tmp_path / "plans" / "srnps.json"
    lib = PlanLibrary.load(path)  # no file yet: empty
    assert lib.tasks() == [] and lib.get("nobody-desk", "michael-desk") is None
    lib.put(book_plan())
    lib.put(Srnp("michael-desk", "nobody-desk"))
    lib.save()
    assert [p.name for p in path.parent.iterdir()] == ["srnps.json"]  # no temp file left behind
    again = PlanLibrary.load(path)
    assert again.tasks() == ["michael-desk->nobody-desk", "nobody-desk->michael-desk"]
    assert again.get("nobody-desk", "michael-desk") == book_plan()
    again.put(book_plan().with_subplan(doorway(3.0)))  # a revision replaces the task's plan
    again.save()
    assert PlanLibrary.load(path).get("nobody-desk", "michael-desk").version == 2


@pytest.mark.parametrize(
    ("text", "what"),
    [
        ("{not json", "not JSON"),
        ('["a list"]', "plans"),
        ('{"plans": {"a->b": {"start": "a"}}}', "a->b.*goal"),
        ('{"plans": {"a->b": {"start": "b", "goal": "a"}}}', "filed under a->b is for b->a"),
    ],
)
def test_a_corrupt_plan_library_names_its_path(tmp_path: Path, text: str, what: str) -> None:
    path = tmp_path / "srnps.json"
    path.write_text(text)
    with pytest.raises(PlanLibraryError, match=what) as exc:
        PlanLibrary.load(path)
    assert str(path) in str(exc.value)


# --- transformation rules --------------------------------------------------------------------


def test_rules_are_indexed_by_the_books_diagnoses() -> None:
    index = {r.name: set(r.indexed_by) for r in RULES}
    assert index == {
        "R-1": {"D-1"},
        "R-2": {"D-2"},
        "R-3": {"D-3", "D-4"},
        "R-4": {"D-5"},
        "R-5": {"D-2"},
        "R-6": {"D-1", "D-2"},
    }


def test_r1_traverses_the_doorway_orthogonally_with_maximal_clearance() -> None:
    f = flaw("D-1", LOW_T_VEL, NARROW_PASSAGE, IN_DOOR, severity=8.0)
    plan = rule_named("R-1").apply(Srnp("left-office", "hallway"), f, door_ctx())
    (sp,) = plan.subplans
    assert (sp.name, sp.rule, plan.version) == ("TRAVERSE-NARROW-PASSAGE", "R-1", 1)
    (x1, y1), (x2, y2) = sp.path_constraints
    assert x1 == x2 == 3.0  # on the doorway's axis: across the wall at right angles
    assert (y1, y2) == pytest.approx((2.6, 1.6), abs=0.05)  # entry, then exit
    robot_in_door = SKELETON.clearance(3.3, 2.1)
    assert SKELETON.clearance(3.0, 2.1) > robot_in_door
    assert sp.parameters == (("travel-mode", "doorway"),)
    assert sp.justification == "D-1 CausedBy(low-t-vel, narrow-passage) severity 8.0 s"
    # Active over the traversal grown by 0.3 m, and where the new path constraints lead it.
    expl = f.explanation.region(DOOR_TRACE, 0.3)
    assert sp.region == expl.union(Region.around(list(sp.path_constraints), 0.3))


def test_r1_uses_the_contexts_passage_finder() -> None:
    ctx = RuleContext(DOOR_TRACE, SKELETON, passage=lambda trace, fl: ((3.0, 2.5), (3.0, 1.7)))
    plan = rule_named("R-1").apply(Srnp("a", "b"), flaw("D-1", LOW_T_VEL, NARROW_PASSAGE, IN_DOOR), ctx)
    assert plan.subplans[0].path_constraints == ((3.0, 2.5), (3.0, 1.7))


def test_r2_switches_the_sonars_off_where_the_robot_stops() -> None:
    f = flaw("D-2", STOPPING, NARROW_PASSAGE, IN_DOOR)
    (sp,) = rule_named("R-2").apply(Srnp("a", "b"), f, door_ctx()).subplans
    assert (sp.name, sp.rule, sp.path_constraints, sp.parameters) == (
        "TRAVERSE-NARROW-PASSAGE",
        "R-2",
        (),
        (("sonar", False),),
    )
    assert "D-2 CausedBy(stopping, narrow-passage)" in sp.justification


def test_r6_combines_r1_and_r2_in_one_subplan() -> None:
    f = flaw("D-2", STOPPING, NARROW_PASSAGE, IN_DOOR)
    (sp,) = rule_named("R-6").apply(Srnp("a", "b"), f, door_ctx()).subplans
    (r1,) = (
        rule_named("R-1")
        .apply(Srnp("a", "b"), flaw("D-1", LOW_T_VEL, NARROW_PASSAGE, IN_DOOR), door_ctx())
        .subplans
    )
    assert sp.rule == "R-6" and sp.path_constraints == r1.path_constraints and sp.region == r1.region
    assert dict(sp.parameters) == {"sonar": False, "max-speed": 0.3}


def test_narrow_passage_rules_need_a_passage_with_distinct_entry_and_exit() -> None:
    start = IN_DOOR[0]
    short = flaw("D-1", LOW_T_VEL, NARROW_PASSAGE, (start, start + 2))  # 0.05 m of doorway
    wrong = flaw("D-3", LOW_T_VEL, NARROW_PASSAGE, IN_DOOR)  # not a diagnosis R-1 is indexed by
    r1 = rule_named("R-1")
    assert r1.applicable(short, door_ctx()) == 0.0
    assert r1.applicable(wrong, door_ctx()) == 0.0
    with pytest.raises(ValueError, match="R-1 is not applicable"):
        r1.apply(Srnp("a", "b"), short, door_ctx())


def test_a_place_is_revised_by_a_rule_only_once() -> None:
    d1 = flaw("D-1", LOW_T_VEL, NARROW_PASSAGE, IN_DOOR)
    d2 = flaw("D-2", STOPPING, NARROW_PASSAGE, IN_DOOR)
    r1, r2, r6 = rule_named("R-1"), rule_named("R-2"), rule_named("R-6")
    once = r1.apply(Srnp("a", "b"), d1, door_ctx())
    assert r1.applicable(d1, door_ctx(), once) == 0.0
    assert r2.applicable(d2, door_ctx(), once) == 1.0  # a different revision of the same door
    assert r6.applicable(d2, door_ctx(), once) == 0.0  # R-6 would repeat R-1 there
    elsewhere = Srnp("a", "b", (doorway(9.0, "R-1"),))
    assert r1.applicable(d1, door_ctx(), elsewhere) == 1.0  # the other door does not count


def test_r3_passes_the_close_obstacle_with_more_clearance() -> None:
    trace = drive([(5.0, 0.8), (9.0, 0.8)])  # 0.3 m above the column's top
    stretch = span(trace, lambda s: 6.5 <= s.x <= 7.5)
    f = flaw("D-3", LOW_T_VEL, CLOSE_OBSTACLE, stretch, severity=3.0, degree=0.9)
    ctx = RuleContext(trace, SKELETON)
    r3 = rule_named("R-3")
    assert r3.applicable(f, ctx) == 1.0
    (sp,) = r3.apply(Srnp("a", "b"), f, ctx).subplans
    ((x, y),) = sp.path_constraints
    mid = trace.samples[(stretch[0] + stretch[1]) // 2]
    assert x == pytest.approx(mid.x) and y > mid.y  # moved straight away from the column
    assert SKELETON.clearance(x, y) >= b21.RADIUS + 0.4
    assert math.hypot(x - mid.x, y - mid.y) <= 1.0 + 1e-9
    assert (sp.name, sp.rule, sp.parameters) == ("PASS-OBSTACLE", "R-3", ())
    assert sp.region.contains(x, y) and all(
        sp.region.contains(s.x, s.y) for s in trace.samples[slice(*stretch)]
    )
    assert r3.applicable(flaw("D-4", STOPPING, CLOSE_OBSTACLE, stretch), ctx) == 1.0


def test_r3_does_not_apply_where_the_robot_had_clearance_enough() -> None:
    trace = drive([(4.0, 1.0), (5.0, 1.0)])  # mid-hallway: 1 m from either wall
    ctx = RuleContext(trace, SKELETON)
    assert (
        rule_named("R-3").applicable(flaw("D-3", LOW_T_VEL, CLOSE_OBSTACLE, (0, len(trace.samples))), ctx)
        == 0.0
    )


def test_r4_raises_the_target_speed_in_free_space() -> None:
    trace = drive([(4.0, 1.0), (8.0, 1.0)], v=0.5)
    f = flaw("D-5", SLOWER_THAN_POSSIBLE, FREE_SPACE, (5, 30), severity=4.0)
    (sp,) = rule_named("R-4").apply(Srnp("a", "b"), f, RuleContext(trace, SKELETON)).subplans
    assert (sp.name, sp.rule) == ("TRAVERSE-FREE-SPACE", "R-4")
    assert dict(sp.parameters) == {"travel-mode": "hallway", "max-speed": 0.8}
    # the whole free-space stretch the slow driving lay in
    assert sp.region == f.behaviour.region(trace, 0.2).union(f.explanation.region(trace, 0.2))
    assert [faster_speed(v) for v in (0.2, 0.5, 0.62, 0.8)] == [0.8, 0.8, 0.8, 0.95]
    top = drive([(4.0, 1.0), (8.0, 1.0)], v=b21.MAX_SPEED)
    assert rule_named("R-4").applicable(f, RuleContext(top, SKELETON)) == 0.0  # no faster to go


def test_r5_smooths_an_abrupt_change_of_heading() -> None:
    around_corner = span(DOOR_TRACE, lambda s: s.y < 1.8 and s.x < 3.9)
    f = flaw("D-2", STOPPING, NARROW_PASSAGE, around_corner)
    r5 = rule_named("R-5")
    assert r5.applicable(f, door_ctx()) == pytest.approx(0.5)  # a 90-degree turn
    (sp,) = r5.apply(Srnp("a", "b"), f, door_ctx()).subplans
    assert (sp.name, sp.rule) == ("SMOOTH-HEADING", "R-5")
    ((x, y),) = sp.path_constraints
    assert (x, y) == pytest.approx((3.3, 1.0), abs=0.06)  # on the skeleton, where the robot turned
    gentle = drive([(3.3, 4.0), (3.3, 3.0), (3.8, 2.0)])  # 27 degrees
    g = flaw("D-2", STOPPING, NARROW_PASSAGE, (0, len(gentle.samples)))
    assert r5.applicable(g, RuleContext(gentle, SKELETON)) == 0.0


# --- expected utility ------------------------------------------------------------------------


def test_candidates_are_ranked_by_expected_utility() -> None:
    stats = RuleStats()
    for _ in range(3):
        stats.record("R-1", "D-1", True)  # h+ 4, h- 1: 0.8
    stats.record("R-6", "D-1", False)  # h+ 1, h- 2: 1/3
    d1 = flaw("D-1", LOW_T_VEL, NARROW_PASSAGE, IN_DOOR, severity=10.0, degree=0.8)
    d2 = flaw("D-2", STOPPING, NARROW_PASSAGE, IN_DOOR, severity=6.3)
    cands = candidates([d1, d2], Srnp("a", "b"), door_ctx(), stats)
    got = [(c.rule.name, c.flaw.diagnosis, round(c.eu, 3)) for c in cands]
    assert got == [
        ("R-1", "D-1", 6.4),  # 0.8 × 10 × 0.8 × 1
        ("R-2", "D-2", 3.15),  # 0.5 × 6.3 × 1 × 1
        ("R-6", "D-2", 3.15),
        ("R-6", "D-1", 2.667),  # 1/3 × 10 × 0.8
    ]
    assert interest(cands) == pytest.approx(3.15)
    assert interest(cands[:1]) == 0.0
    # Once R-1 is in the plan, neither it nor R-6 is proposed at that door again.
    revised = cands[0].apply(Srnp("a", "b"), door_ctx())
    assert [c.rule.name for c in candidates([d1, d2], revised, door_ctx(), stats)] == ["R-2"]


def test_choose_draws_revisions_in_proportion_to_expected_utility() -> None:
    d = flaw("D-1", LOW_T_VEL, NARROW_PASSAGE, IN_DOOR)
    eus = {"R-1": 5.0, "R-2": 3.0, "R-6": 2.0}
    cands = [Candidate(rule_named(n), d, 1.0, eu) for n, eu in eus.items()]
    cands.append(Candidate(rule_named("R-5"), d, 1.0, 0.0))
    rng = random.Random(7)
    counts = Counter(choose(cands, rng).rule.name for _ in range(2000))
    assert "R-5" not in counts
    for name, eu in eus.items():
        assert counts[name] / 2000 == pytest.approx(eu / 10.0, abs=0.05)
    assert choose([], rng) is None


def test_rule_statistics_follow_eq_5_1_and_persist(tmp_path: Path) -> None:
    stats = RuleStats.load(tmp_path / "none.json")
    assert stats.p_success("R-3", "D-3") == 0.5  # h+ = h- = 1 before any test
    stats.record("R-3", "D-3", False)
    stats.record("R-3", "D-3", False)
    stats.record(rule_named("R-1"), "D-1", True)
    assert stats.counts("R-3", "D-3") == (1, 3) and stats.p_success("R-3", "D-3") == 0.25
    assert stats.p_success("R-3", "D-4") == 0.5  # per diagnosis
    path = tmp_path / "stats" / "rules.json"
    stats.save(path)
    again = RuleStats.load(path)
    assert again.counts("R-3", "D-3") == (1, 3) and again.p_success("R-1", "D-1") == pytest.approx(2 / 3)
    for text in ("{oops", '[{"rule": "R-1", "diagnosis": "D-1", "h+": 0, "h-": 1}]'):
        path.write_text(text)
        with pytest.raises(ValueError, match=str(path)):
            RuleStats.load(path)


# --- test-step statistics --------------------------------------------------------------------

# Fig. 5.15: the same SRNP against the original on two days.
DAY1_ORIGINAL = [127.3, 172.2, 131.4, 169.2, 122.0, 220.2]
DAY1_LEARNED = [107.8, 112.9, 110.8, 108.0, 106.8, 106.8]
DAY2_ORIGINAL = [265.9, 148.5, 487.6, 195.3, 167.4, 145.3]
DAY2_LEARNED = [184.5, 97.9, 108.6, 138.3, 95.6, 93.6]


def test_describe_gives_fig_5_11s_rows() -> None:
    d = describe(DAY2_ORIGINAL)
    assert set(d) == {"n", "mean", "std", "min", "max", "median", "var", "range"}
    # Fig. 5.13's minimum and maximum of the original plan are these runs' (its range, 342.2,
    # is the difference of unrounded durations).
    assert (d["min"], d["max"]) == (145.3, 487.6)
    assert d["range"] == pytest.approx(342.3)
    assert describe(DAY2_LEARNED)["max"] == 184.5
    assert d["n"] == 6 and d["mean"] == pytest.approx(235.0) and d["median"] == pytest.approx(181.35)
    assert d["var"] == pytest.approx(pystats.variance(DAY2_ORIGINAL))
    assert d["std"] == pytest.approx(pystats.stdev(DAY2_ORIGINAL))
    one = describe([80.0])
    assert (one["std"], one["var"], one["range"]) == (0.0, 0.0, 0.0)
    with pytest.raises(ValueError):
        describe([])


def test_faster_accepts_a_clear_improvement_and_rejects_equal_plans() -> None:
    rng = random.Random(3)
    original = [100.0 + rng.gauss(0, 5) for _ in range(7)]
    revised = [80.0 + rng.gauss(0, 5) for _ in range(7)]
    ok, p = faster(original, revised)
    assert ok and p < 0.01
    assert faster(original, original) == (False, pytest.approx(0.5))
    assert faster(revised, original)[0] is False  # slower is never accepted
    assert faster(DAY1_ORIGINAL, DAY1_LEARNED)[0] and faster(DAY2_ORIGINAL, DAY2_LEARNED)[0]
    assert faster([100.0], [50.0]) == (False, 1.0)  # one run each proves nothing
    assert faster([100.0] * 7, [80.0] * 7) == (True, 0.0)  # no variance, clearly separated
    assert faster([100.0] * 7, [100.0] * 7)[0] is False


def test_variance_dropped_and_improvement() -> None:
    assert variance_dropped(DAY1_ORIGINAL, DAY1_LEARNED) > 0.95
    assert variance_dropped(DAY1_LEARNED, DAY1_ORIGINAL) < 0.05
    assert variance_dropped(DAY1_ORIGINAL, DAY1_LEARNED, seed=5) == variance_dropped(
        DAY1_ORIGINAL, DAY1_LEARNED, seed=5
    )
    assert improvement([100.0, 120.0], [80.0, 96.0]) == pytest.approx(0.2)
    assert improvement(DAY1_ORIGINAL, DAY1_LEARNED) == pytest.approx(1 - 108.85 / 157.05)


_json = st.recursive(
    st.none() | st.booleans() | st.floats() | st.integers() | st.text(max_size=6),
    lambda c: st.lists(c, max_size=4) | st.dictionaries(st.text(max_size=10), c, max_size=5),
    max_leaves=15,
)


@settings(max_examples=300, deadline=None)
@given(_json)
def test_arbitrary_json_is_a_plan_or_a_value_error(value) -> None:
    """A plan library holds whatever its file held: every malformed plan raises ValueError."""
    for parse in (Srnp.from_json, lambda v: Srnp.from_json({"start": "a", "goal": "b", "subplans": [v]})):
        try:
            parse(value)
        except ValueError:
            pass
