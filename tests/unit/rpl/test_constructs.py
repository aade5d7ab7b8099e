"""Semantics of every control construct: outcomes, evaporation, cleanups, statuses, paths."""

import pytest

from src_agent.rpl import (
    EventTrace,
    Failure,
    Interpreter,
    Stalled,
    TaskStatus,
    achieve,
    drive,
    exec_state,
    fail,
    format_task_path,
    if_,
    interrupt_primary,
    loop,
    n_times,
    named,
    no_op,
    not_,
    par,
    plan,
    prim,
    pulse,
    pursue,
    ref,
    seq,
    set_fluent,
    set_state,
    try_all,
    try_par,
    value_of,
    wait_for,
    wait_time,
    whenever,
    with_cleanup,
    with_failure_handler,
    with_local_fluents,
    with_policy,
)

S, F, E = TaskStatus.SUCCEEDED, TaskStatus.FAILED, TaskStatus.EVAPORATED


@pytest.fixture
def ip():
    interp = Interpreter()
    interp.log = []
    interp.register_primitive("LOG", lambda ctx, what: interp.log.append((interp.now, what)) or what)
    return interp


def log(what):
    return prim("LOG", what)


def test_seq_runs_in_order_and_returns_the_last_result(ip):
    task = ip.run_until_complete(seq(log("a"), wait_time(2), log("b")))
    assert task.status is S and task.result == "b" and ip.log == [(0.0, "a"), (2.0, "b")]


def test_seq_stops_at_the_first_failure(ip):
    task = ip.run_until_complete(seq(log("a"), fail(":broken", part="x"), log("never")))
    assert task.status is F and task.failure.keyword == ":broken" and task.failure.data == {"part": "x"}
    assert ip.log == [(0.0, "a")]
    assert format_task_path_of_failure(task) == "(TOP (STEP 2))"


def format_task_path_of_failure(task):
    from src_agent.rpl import format_path

    return format_path(task.node, task.failure.path)


def test_par_waits_for_all_and_collects_results(ip):
    task = ip.run_until_complete(par(seq(wait_time(3), log("slow")), seq(wait_time(1), log("fast"))))
    assert task.status is S and task.result == ("slow", "fast") and ip.now == 3.0


def test_par_fails_when_one_branch_fails_and_evaporates_the_rest_with_their_cleanups(ip):
    task = ip.spawn(
        par(seq(wait_time(1), fail(":boom")), with_cleanup(seq(wait_time(10), log("never")), log("cleaned")))
    )
    ip.run_until_complete(task)
    assert task.status is F and task.failure.keyword == ":boom"
    par_task = task.children[0]
    assert par_task.children[1].status is E
    assert ip.log == [(1.0, "cleaned")]  # cleanup ran on evaporation
    assert ip.now == 1.0


def test_par_failure_is_not_swallowed_even_when_others_run_forever(ip):
    task = ip.run_until_complete(par(loop(wait_time(1)), seq(wait_time(5), fail(":late"))))
    assert task.status is F and task.failure.keyword == ":late" and ip.now == 5.0


def test_try_par_first_success_wins(ip):
    task = ip.run_until_complete(
        try_par(seq(wait_time(5), log("slow")), seq(wait_time(2), log("fast")), fail(":quick-failure"))
    )
    assert task.status is S and task.result == "fast" and ip.now == 2.0
    assert ip.log == [(2.0, "fast")]


def test_try_par_fails_only_when_all_fail(ip):
    task = ip.run_until_complete(try_par(seq(wait_time(1), fail(":a")), seq(wait_time(2), fail(":b"))))
    assert task.status is F and task.failure.keyword == ":all-alternatives-failed"
    assert [c.keyword for c in task.failure.causes] == [":a", ":b"] and ip.now == 2.0


def test_try_all_is_try_in_parallel_under_its_other_name(ip):
    ip.fluent("confidence", 0.0)
    ip.call_at(1.5, ip.fluents["confidence"].set, 0.8)
    task = ip.run_until_complete(
        try_all(seq(wait_time(4), log("pipeline done")), wait_for(ref("confidence") > 0.7), wait_time(5))
    )
    assert task.status is S and task.result is True and ip.now == 1.5


def test_pursue_ends_with_the_first_branch_to_end(ip):
    won = ip.run_until_complete(pursue(loop(wait_time(1)), seq(wait_time(3), log("done"))))
    assert won.status is S and won.result == "done" and ip.now == 3.0
    lost = ip.run_until_complete(pursue(wait_time(10), seq(wait_time(1), fail(":first"))))
    assert lost.status is F and lost.failure.keyword == ":first"


def test_with_policy_ends_with_the_body_and_evaporates_the_policy(ip):
    task = ip.run_until_complete(
        with_policy(loop(seq(wait_time(1), log("tick"))), seq(wait_time(2.5), log("body")))
    )
    assert task.status is S and task.result == "body"
    assert ip.log == [(1.0, "tick"), (2.0, "tick"), (2.5, "body")]
    policy_task = task.children[0].children[0]
    assert policy_task.status is E


def test_policy_failure_fails_the_construct(ip):
    task = ip.run_until_complete(with_policy(seq(wait_time(1), fail(":policy-violated")), wait_time(9)))
    assert task.status is F and task.failure.keyword == ":policy-violated" and ip.now == 1.0


def test_policy_interrupts_the_primary(ip):
    ip.fluent("LOST?", False)
    ip.call_at(2.0, ip.fluents["LOST?"].set, True)
    body = seq(log("start"), wait_time(3), log("primary done"))
    policy = whenever(
        ref("LOST?"),
        interrupt_primary(seq(log("relocalize"), wait_time(4), set_fluent("LOST?", False), log("ok"))),
    )
    task = ip.run_until_complete(with_policy(policy, body))
    assert task.status is S
    # the primary's 3 s wait ended at t=3 while it was suspended; it continues when resumed at 6
    assert ip.log == [(0.0, "start"), (2.0, "relocalize"), (6.0, "ok"), (6.0, "primary done")]


def test_suspended_task_status_is_visible(ip):
    ip.fluent("GO", False)
    ip.call_at(1.0, ip.fluents["GO"].set, True)
    task = ip.spawn(with_policy(whenever(ref("GO"), interrupt_primary(wait_time(5))), wait_time(2)))
    ip.run_until(3.0)
    primary = task.children[0].children[1]
    assert primary.status is TaskStatus.SUSPENDED
    assert primary.status_fluent.value is TaskStatus.SUSPENDED
    ip.run_until_complete(task)
    assert primary.status is S and ip.now == 6.0


def test_wait_time_uses_the_clock(ip):
    ip.fluent("D", 2.5)
    ip.run_until_complete(seq(wait_time(1), wait_time(ref("D")), log("x")))
    assert ip.log == [(3.5, "x")]


def test_wait_for_an_already_true_condition_returns_at_once(ip):
    ip.fluent("READY", 7)
    task = ip.run_until_complete(wait_for(ref("READY")))
    assert task.result == 7 and ip.now == 0.0


def test_n_times_with_until(ip):
    ip.fluent("count", 0)
    ip.register_primitive("INC", lambda ctx: ctx.fluent("count").set(ctx.fluent("count").value + 1))
    ip.run_until_complete(n_times(5, prim("INC")))
    assert ip.fluents["count"].value == 5
    ip.run_until_complete(n_times(5, seq(prim("INC"), wait_time(1)), until=ref("count") >= 7))
    assert ip.fluents["count"].value == 7


def test_loop_until_and_iteration_counts(ip):
    ip.fluent("n", 0)
    ip.register_primitive("INC", lambda ctx: ctx.fluent("n").set(ctx.fluent("n").value + 1))
    task = ip.spawn(loop(seq(prim("INC"), wait_time(1)), until=ref("n") > 3))
    ip.run_until_complete(task)
    loop_task = task.children[0]
    assert ip.fluents["n"].value == 4 and loop_task.iteration == 4 and ip.now == 4.0
    assert format_task_path(loop_task.children[0]) == "(TOP (ITERATION 4))"


def test_loop_that_never_waits_does_not_starve_others(ip):
    ip.fluent("n", 0)
    ip.register_primitive("INC", lambda ctx: ctx.fluent("n").set(ctx.fluent("n").value + 1))
    task = ip.run_until_complete(pursue(loop(prim("INC")), seq(log("other"), no_op())))
    assert task.status is S and ip.log == [(0.0, "other")]
    assert ip.fluents["n"].value >= 1


def test_if_branches(ip):
    ip.fluent("open?", False)
    task = ip.run_until_complete(if_(ref("open?"), log("enter"), log("knock")))
    assert task.result == "knock"
    ip.fluents["open?"].set(True)
    assert ip.run_until_complete(if_(ref("open?"), log("enter"))).result == "enter"
    ip.fluents["open?"].set(False)
    assert ip.run_until_complete(if_(ref("open?"), log("enter"))).result is None
    assert ip.run_until_complete(if_(not_(ref("open?")), log("no"))).result == "no"


def test_cleanup_runs_on_success_failure_and_evaporation(ip):
    ok = ip.run_until_complete(with_cleanup(log("body"), seq(wait_time(1), log("clean-ok"))))
    assert ok.status is S and ok.result == "body" and ip.now == 1.0  # waits for its cleanup
    bad = ip.run_until_complete(with_cleanup(fail(":x"), log("clean-fail")))
    assert bad.status is F and bad.failure.keyword == ":x"
    gone = ip.spawn(with_cleanup(wait_time(100), seq(wait_time(2), log("clean-evap"))))
    ip.run_for(1)
    ip.evaporate(gone)
    assert gone.status is E
    ip.run_for(5)
    assert [w for _, w in ip.log] == ["body", "clean-ok", "clean-fail", "clean-evap"]
    assert ip.log[-1][0] == pytest.approx(4.0)  # evaporated at 2, +2 s


def test_cleanup_failure_after_success_fails_the_construct(ip):
    task = ip.run_until_complete(with_cleanup(log("body"), fail(":cleanup-failed")))
    assert task.status is F and task.failure.keyword == ":cleanup-failed"


def test_local_fluents_are_scoped_and_shadow_globals(ip):
    ip.fluent("x", "global")
    plan_ = seq(
        with_local_fluents(
            [("x", "local"), ("y", ref("x"))],
            seq(
                log(value_of(ref("x"))),
                log(value_of(ref("y"))),
                set_fluent("x", "changed"),
                log(value_of(ref("x"))),
            ),
        ),
        log(value_of(ref("x"))),
    )
    ip.run_until_complete(plan_)
    assert [w for _, w in ip.log] == ["local", "local", "changed", "global"]


def test_unknown_fluent_fails_cleanly(ip):
    with pytest.raises(ValueError, match="NO-SUCH-FLUENT"):  # refused at spawn (test_spawn_checks.py)
        ip.spawn(wait_for(ref("NO-SUCH-FLUENT")))
    # a plan made at run time (a goal reduction) is not checked: it fails when it reaches the name
    ip.library.register("achieve", ("WAITED", "?x"), lambda x: wait_for(ref("NO-SUCH-FLUENT")))
    task = ip.run_until_complete(achieve(("WAITED", 1)))
    assert task.status is F and task.failure.keyword == ":unknown-fluent"


def test_failure_handler_catches_by_keyword(ip):
    ip.register_primitive("WHY", lambda ctx: ctx.fluent("FAILURE").value.keyword)
    caught = ip.run_until_complete(
        with_failure_handler(fail(":door-closed", room="A-120"), prim("WHY"), catch=":door-closed")
    )
    assert caught.status is S and caught.result == ":door-closed"
    passed = ip.run_until_complete(
        with_failure_handler(fail(":other"), log("handled"), catch=(":door-closed", ":lost"))
    )
    assert passed.status is F and passed.failure.keyword == ":other" and ip.log == []
    anything = ip.run_until_complete(with_failure_handler(fail(":other"), log("handled")))
    assert anything.status is S


def test_plan_order_constraints(ip):
    steps = plan(
        named("A", seq(wait_time(2), log("A"))),
        named("B", seq(wait_time(1), log("B"))),
        named("C", log("C")),
        order=[("A", "B"), ("C", "B")],
    )
    task = ip.run_until_complete(steps)
    assert task.status is S
    assert ip.log == [(0.0, "C"), (2.0, "A"), (3.0, "B")]


def test_plan_order_on_nested_names(ip):
    steps = plan(
        named(
            "D1",
            seq(named("PICK-1", seq(wait_time(1), log("p1"))), named("PUT-1", seq(wait_time(5), log("d1")))),
        ),
        named(
            "D2",
            seq(named("PICK-2", seq(wait_time(1), log("p2"))), named("PUT-2", seq(wait_time(1), log("d2")))),
        ),
        order=[("PUT-1", "PICK-2")],
    )
    ip.run_until_complete(steps)
    assert ip.log == [(1.0, "p1"), (6.0, "d1"), (7.0, "p2"), (8.0, "d2")]


def test_plan_rejects_unknown_order_names():
    with pytest.raises(ValueError):
        plan(named("A", no_op()), order=[("A", "NOPE")])


def test_execution_state_guards(ip):
    guarded = if_(
        exec_state("D1", "to-be-acquired").eq("to-be-acquired"), seq(log("pickup"), set_state("D1", "loaded"))
    )
    ip.run_until_complete(guarded)
    ip.run_until_complete(guarded)
    assert ip.log == [(0.0, "pickup")] and ip.state.get("D1") == "loaded"
    assert ip.state.log == [(0.0, "D1", "loaded")]


def test_drive_makes_a_fluent_follow_another(ip):
    ip.fluent("src", 1)
    out = ip.fluent("out", None)
    ip.run_until_complete(drive(ref("out"), ref("src"), seq(set_fluent("src", 2), set_fluent("src", 3))))
    assert out.value == 3
    ip.fluents["src"].set(4)
    assert out.value == 3  # only while the body runs


def test_pulse_node_and_status_fluent_of_a_task(ip):
    ip.fluent("P", False)
    waiter = ip.spawn(wait_for(ref("P")))
    status = waiter.status_fluent
    seen = []
    status.add_waiter(lambda f: seen.append(f.value))
    ip.spawn(seq(wait_time(1), pulse("P")))
    ip.run_until(2)
    assert (
        seen == [TaskStatus.RUNNING, TaskStatus.SUCCEEDED]
        and waiter.status is S
        and ip.fluents["P"].value is False
    )


def test_tracer_sees_every_construct(ip):
    trace = EventTrace()
    ip.add_tracer(trace)
    ip.run_until_complete(seq(par(wait_time(1), log("x")), fail(":end")))
    kinds = [(e.kind, e.task.node.kind) for e in trace.events]
    assert ("start", "par") in kinds and ("end", "wait-time") in kinds and ("end", "fail") in kinds
    ends = {e.task.node.kind: e.task.status for e in trace.of("end")}
    assert ends["seq"] is F and ends["par"] is S
    assert all("(TOP" in line for line in trace.lines())


def test_stalled_plan_is_reported(ip):
    ip.fluent("never", False)
    with pytest.raises(Stalled) as info:
        ip.run_until_complete(seq(log("a"), wait_for(ref("never"))))
    assert "wait-for never" in str(info.value)


def test_failures_print_and_carry_their_keyword():
    f = Failure(":uncompleted-turn :angle 12", {"angle": 12})
    assert f.keyword == ":uncompleted-turn" and ":angle 12" in str(f)


def test_evaporating_an_inline_task_is_refused(ip):
    task = ip.spawn(seq(wait_time(5)))
    ip.run_for(1)
    with pytest.raises(ValueError):
        ip.evaporate(task.children[0])


def test_step_api(ip):
    task = ip.spawn(seq(log("a"), wait_time(1), log("b")))
    steps = 0
    while ip.step():
        steps += 1
    assert task.status is S and ip.now == 1.0 and steps >= 3
    assert ip.step() is False


def test_a_plan_can_evaporate_its_own_top_level_task(ip):
    ip.register_primitive("QUIT", lambda ctx: ip.evaporate(ctx.top))
    task = ip.spawn(
        par(seq(wait_time(1), prim("QUIT"), log("after quit")), with_cleanup(wait_time(10), log("cleanup")))
    )
    ip.run_until(20)
    assert task.status is E
    assert ip.log == [(1.0, "cleanup")]  # nothing after QUIT started
    assert all(t.done for t in task.descendants())


def test_parallel_branches_are_threads_and_inline_steps_share_one(ip):
    task = ip.spawn(seq(par(wait_time(1), wait_time(2)), wait_time(1)))
    ip.run_until(0.5)
    seq_task = task.children[0]
    par_task = seq_task.children[0]
    branches = list(par_task.children.values())
    assert seq_task.thread is task.thread is par_task.thread
    assert len({b.thread for b in branches}) == 2 and all(b.thread is not task.thread for b in branches)
