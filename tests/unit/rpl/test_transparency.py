"""Plans as data: printing, pattern-directed queries, code paths, revision rules, swap_plan."""

import pytest

from src_agent.rpl import (
    Interpreter,
    P,
    PlanLibrary,
    RevisionRule,
    TaskStatus,
    achieve,
    at_location,
    at_location_subplans,
    fcall,
    find,
    find_named,
    format_path,
    format_plan,
    format_task_tree,
    get_at,
    goal_of,
    goals,
    insert_child,
    maintain,
    n_times,
    named,
    no_op,
    par,
    perceive,
    plan,
    prim,
    ref,
    remove_child,
    replace_at,
    revise_running,
    seq,
    swap_plan,
    try_par,
    unify,
    wait_for,
    wait_time,
    walk,
    with_valve,
)


def tour():
    return plan(
        named(
            "D1",
            seq(
                at_location((10, 20), prim("PICK-UP", "letter"), name="PICKUP-D1"),
                at_location((30, 5), prim("PUT-DOWN", "letter"), name="PUTDOWN-D1"),
            ),
        ),
        named(
            "D2",
            seq(
                at_location((12, 20), prim("PICK-UP", "book"), name="PICKUP-D2"),
                at_location((40, 8), prim("PUT-DOWN", "book"), name="PUTDOWN-D2"),
            ),
        ),
        order=[("PUTDOWN-D1", "PICKUP-D2")],
    )


def test_short_plans_print_on_one_line():
    p = n_times(3, try_par(wait_time(10), seq(prim("ROBOT-START-TURN-RIGHT"), wait_for(ref("turned?")))))
    assert format_plan(p, width=100) == (
        "(n-times 3 (try-in-parallel (wait-time 10) (seq (ROBOT-START-TURN-RIGHT) (wait-for turned?))))"
    )


def test_long_plans_are_indented():
    text = format_plan(tour(), width=60)
    lines = text.splitlines()
    assert lines[0] == "(plan"
    assert lines[1].startswith("  (named-subplan D1")
    assert any(line.strip().startswith("(at-location (10 20)") for line in lines)
    assert lines[-1].strip() == "(:order PUTDOWN-D1 PICKUP-D2))"
    assert all(len(line) <= 60 for line in lines if "(" in line[:10])


def test_nodes_compare_structurally_and_are_immutable_data():
    assert tour() == tour()
    assert tour() != plan(named("D1", no_op()))
    with pytest.raises(TypeError):
        seq(lambda: None)
    with pytest.raises(TypeError):
        hash(tour())


def test_query_at_location_subplans_for_a_scheduler():
    found = at_location_subplans(tour())
    assert [(m.bindings["?name"], m.bindings["?loc"]) for m in found] == [
        ("PICKUP-D1", (10, 20)),
        ("PUTDOWN-D1", (30, 5)),
        ("PICKUP-D2", (12, 20)),
        ("PUTDOWN-D2", (40, 8)),
    ]
    assert format_path(tour(), found[3].path) == "(TOP (STEP D2) (TAGGED D2) (STEP 2))"


def test_find_by_pattern_with_variables():
    p = tour()
    matches = find(p, P("at-location", "?loc", name="PUTDOWN-?_"))
    assert matches == []  # variables only match whole values
    matches = find(p, P("at-location", ("?x", 20)))
    assert [m.bindings["?x"] for m in matches] == [10, 12]
    [m] = find(p, P("prim", "PUT-DOWN", "book"))
    assert get_at(p, m.path) is m.node
    assert unify(("LOC", "ROBOT", ("?x", "?y")), ("LOC", "ROBOT", (1, 2))) == {"?x": 1, "?y": 2}
    assert unify(("?a", "?a"), (1, 2)) is None


def test_find_named_subplan_and_its_goal():
    p = seq(named("NAV-STEP", with_valve("WHEELS", achieve(("LOC", "ROBOT", (1, 2))))), no_op())
    path = find_named(p, "NAV-STEP")
    assert path == (0,)
    assert goal_of(p, path) == ("achieve", ("LOC", "ROBOT", (1, 2)))
    assert goal_of(p, (1,)) is None
    assert [m.bindings["?goal"] for m in goals(p)] == [("LOC", "ROBOT", (1, 2))]
    assert len(list(walk(p))) == 5


def test_tree_editing_helpers_share_unchanged_subtrees():
    p = tour()
    q = replace_at(p, (1, 0, 1), at_location((41, 8), prim("PUT-DOWN", "book"), name="PUTDOWN-D2"))
    assert q.children[0] is p.children[0] and q != p
    assert len(remove_child(p, 0).children) == 1
    assert insert_child(p, 0, named("D0", no_op())).children[0].name == "D0"


def test_revision_rule_on_a_plan_tree():
    rule = RevisionRule(
        "SLOW-DOWN-IN-DOORWAYS",
        lambda plan_: find(plan_, P("at-location", (30, 5))),
        lambda plan_, match: with_valve("CAMERA", match.node),
    )
    revised = rule.apply(tour())
    assert revised is not None
    [m] = find(revised, P("with-valve", "CAMERA"))
    assert m.node.children[0].get("name") == "PUTDOWN-D1"
    assert rule.apply(plan(named("X", no_op()))) is None


def test_swap_plan_node_rewrites_a_subplan_that_has_not_started():
    ip = Interpreter()
    made = []
    ip.register_function("MAKE-PLAN", lambda n: made.append(n) or prim("SAY", n))
    said = []
    ip.register_primitive("SAY", lambda ctx, what: said.append(what))
    p = n_times(2, seq(swap_plan(fcall("MAKE-PLAN", 7), "STEP"), named("STEP", no_op())))
    task = ip.run_until_complete(p)
    assert task.status is TaskStatus.SUCCEEDED and said == [7, 7] and made == [7, 7]
    assert "(named-subplan STEP (SAY 7))" in format_plan(task.node)


def test_swap_plan_replaces_a_running_inline_subplan_and_keeps_the_rest():
    ip = Interpreter()
    said = []
    ip.register_primitive("SAY", lambda ctx, what: said.append((ip.now, what)))
    top = ip.spawn(
        seq(
            prim("SAY", "before"),
            named("NAV-STEP", seq(wait_time(10), prim("SAY", "old"))),
            prim("SAY", "after"),
        )
    )
    ip.run_until(3)
    ip.swap_named(top, "NAV-STEP", seq(wait_time(1), prim("SAY", "new")))
    ip.run_until_complete(top)
    assert said == [(0, "before"), (4, "new"), (4, "after")]
    assert "(named-subplan NAV-STEP (seq (wait-time 1) (SAY new)))" in format_plan(top.node)
    nav = top.children[0].children[1]
    assert nav.node.name == "NAV-STEP" and nav.children[0].status is TaskStatus.SUCCEEDED


def test_swap_plan_replaces_a_running_parallel_branch():
    ip = Interpreter()
    said = []
    ip.register_primitive("SAY", lambda ctx, what: said.append((ip.now, what)))
    top = ip.spawn(
        par(named("A", seq(wait_time(5), prim("SAY", "A"))), named("B", seq(wait_time(2), prim("SAY", "B"))))
    )
    ip.run_until(1)
    old_a = top.children[0].children[0]
    new_a = ip.swap_plan(top, named("A", seq(wait_time(1), prim("SAY", "A'"))), (0, 0))
    assert old_a.status is TaskStatus.EVAPORATED and new_a is top.children[0].children[0]
    ip.run_until_complete(top)
    assert said == [(2, "B"), (2, "A'")] and top.status is TaskStatus.SUCCEEDED


def test_revise_running_applies_a_rule_to_a_running_plan():
    ip = Interpreter()
    done = []
    ip.register_primitive("DO", lambda ctx, what: done.append((ip.now, what)))
    top = ip.spawn(
        plan(
            named("S1", seq(wait_time(1), prim("DO", "s1"))), named("S2", seq(wait_time(4), prim("DO", "s2")))
        )
    )
    ip.run_until(2)
    rule = RevisionRule(
        "SPEED-UP-S2",
        lambda p: find(p, P("named", "S2")),
        lambda p, m: named("S2", seq(wait_time(0.5), prim("DO", "s2-fast"))),
    )
    assert revise_running(ip, top, rule)
    ip.run_until_complete(top)
    assert done == [(1, "s1"), (2.5, "s2-fast")]  # S1 was complete and was not run again
    assert revise_running(ip, top, RevisionRule("NEVER", lambda p: None, lambda p, m: p)) is False


def test_swap_into_a_finished_branch_of_a_running_par_starts_it_again():
    ip = Interpreter()
    done = []
    ip.register_primitive("DO", lambda ctx, what: done.append((ip.now, what)))
    top = ip.spawn(par(named("LONG", wait_time(10)), named("OPPORTUNITIES", par())))
    ip.run_until(1)
    ip.swap_plan(top, named("OPPORTUNITIES", seq(wait_time(1), prim("DO", "opportunity"))), (0, 1))
    ip.run_until_complete(top)
    assert done == [(2, "opportunity")] and ip.now == 10


def test_top_level_cannot_be_swapped_and_missing_names_raise():
    ip = Interpreter()
    top = ip.spawn(wait_time(1))
    with pytest.raises(ValueError):
        ip.swap_plan(top, no_op())
    with pytest.raises(KeyError):
        ip.swap_named(top, "NOPE", no_op())


def test_plan_library_reduces_goals_and_records_the_reduction():
    lib = PlanLibrary()
    lib.register("achieve", ("LOC", "ROBOT", ("?x", "?y")), lambda x, y: prim("GOTO", x, y), name="GO")
    lib.register("perceive", ("DOOR-STATE", "?door"), lambda door: prim("LOOK", door))
    ip = Interpreter(library=lib)
    ip.register_primitive("GOTO", lambda ctx, x, y: (x, y))
    ip.register_primitive("LOOK", lambda ctx, door: "open")
    task = ip.run_until_complete(seq(achieve(("LOC", "ROBOT", (3, 4))), perceive(("DOOR-STATE", "A-120"))))
    assert task.status is TaskStatus.SUCCEEDED and task.result == "open"
    goal_task = task.children[0].children[0]
    assert goal_task.ext == prim("GOTO", 3, 4) and goal_task.children[-1].result == (3, 4)
    lib.register("maintain", ("LOCALIZED", "ROBOT"), lambda: prim("GOTO", 0, 0))
    lib.register("achieve", ("LOC", "ROBOT", (0, 0)), lambda: prim("LOOK", "home"), name="HOME")
    assert ip.run_until_complete(maintain(("LOCALIZED", "ROBOT"))).result == (0, 0)
    assert ip.run_until_complete(achieve(("LOC", "ROBOT", (0, 0)))).result == "open"  # newest first
    assert lib.lookup("achieve", ("LOC", "ROBOT", (5, 5)))[0].name == "GO"
    missing = ip.run_until_complete(achieve(("ON", "A", "B")))
    assert missing.failure.keyword == ":no-plan-for-goal"
    assert "succeeded" in format_task_tree(task)


def test_swap_into_a_suspended_subplan_takes_effect_when_it_resumes():
    ip = Interpreter()
    said = []
    ip.register_primitive("SAY", lambda ctx, what: said.append((ip.now, what)))
    ip.fluent("URGENT", False)
    ip.call_at(1.0, ip.fluents["URGENT"].set, True)
    from src_agent.rpl import interrupt_primary, whenever, with_policy

    top = ip.spawn(
        with_policy(
            whenever(ref("URGENT"), interrupt_primary(wait_time(3))),
            seq(named("WORK", seq(wait_time(10), prim("SAY", "old"))), prim("SAY", "end")),
        )
    )
    ip.run_until(2.0)
    ip.swap_named(top, "WORK", seq(wait_time(1), prim("SAY", "new")))
    ip.run_until(3.5)
    assert said == []  # still suspended: nothing ran
    ip.run_until_complete(top)
    assert said == [(5.0, "new"), (5.0, "end")]  # resumed at 4, the new subplan took 1 s
