"""Spawn-time checks: a plan that refers to an undefined fluent, primitive, process module or
function is refused by spawn and swap_plan, naming the names and their code paths."""

import pytest

from src_agent.rpl import (
    Interpreter,
    Match,
    Node,
    PlanCheckError,
    ProcessModule,
    RevisionRule,
    SimulatedProcessModule,
    TaskStatus,
    at_location,
    fcall,
    find_named,
    get_at,
    if_,
    loop,
    named,
    no_op,
    par,
    pm_call,
    prim,
    pulse,
    ref,
    revise_running,
    seq,
    set_fluent,
    swap_plan,
    value_of,
    wait_for,
    wait_time,
    whenever,
    with_failure_handler,
    with_local_fluents,
    with_valve,
)


@pytest.fixture
def ip():
    interp = Interpreter()
    interp.fluent("KNOWN", 1)
    interp.register_primitive("NOP", lambda ctx, *a, **k: None)
    interp.register_function("DOUBLE", lambda x: 2 * x)
    interp.register_process_module(SimulatedProcessModule("GOTO", 1.0))
    return interp


def refused(ip, plan):
    with pytest.raises(PlanCheckError) as info:
        ip.spawn(plan)
    assert isinstance(info.value, ValueError)
    assert ip.top_tasks == [] and ip.step() is False  # nothing was started
    return info.value


def test_an_unknown_fluent_is_refused_at_spawn(ip):
    error = refused(ip, seq(prim("NOP"), wait_for(ref("NO-SUCH?") & ref("KNOWN"))))
    assert [(p.kind, p.name) for p in error.problems] == [("fluent", "NO-SUCH?")]
    assert "fluent NO-SUCH?" in str(error) and "(TOP (STEP 2))" in str(error)


def test_an_unknown_primitive_is_refused_at_spawn(ip):
    error = refused(ip, par(prim("NOP"), seq(wait_time(1), prim("ROBOT-STOP"))))
    assert [(p.kind, p.name, p.path) for p in error.problems] == [("primitive", "ROBOT-STOP", (0, 1, 1))]
    assert "unknown primitive 'ROBOT-STOP' at (TOP (BRANCH 2) (STEP 2))" in str(error)


def test_an_unknown_process_module_is_refused_at_spawn(ip):
    error = refused(ip, named("GO", seq(pm_call("GOTO", x=1), pm_call("ROBOT-GOTO", x=ref("KNOWN")))))
    assert [(p.kind, p.name) for p in error.problems] == [("process module", "ROBOT-GOTO")]
    assert "(TOP (TAGGED GO) (STEP 2))" in str(error)


def test_an_unknown_function_is_refused_at_spawn(ip):
    error = refused(ip, if_(fcall("DOUBLE", fcall("FACING-DIR?", 5)), no_op()))
    assert [(p.kind, p.name) for p in error.problems] == [("function", "FACING-DIR?")]


def test_every_unknown_name_is_reported_at_once_with_all_its_places(ip):
    plan = seq(
        prim("A", ref("F1")),
        whenever(ref("F1"), pm_call("PM", done=ref("F2"))),
        set_fluent("F3", value_of(fcall("FN"))),
        prim("A"),
    )
    error = refused(ip, plan)
    text = str(error)
    assert text.splitlines()[0] == (
        "plan TOP refers to unknown names: fluent F1, fluent F2, fluent F3, primitive A, "
        "process module PM, function FN"
    )
    assert "unknown primitive 'A' at (TOP (STEP 1)), (TOP (STEP 4))" in text
    assert "unknown fluent 'F1' at (TOP (STEP 1)), (TOP (STEP 2))" in text


def test_names_in_untaken_branches_and_conditions_count_too(ip):
    refused(ip, if_(ref("KNOWN"), no_op(), prim("NEVER-RUN")))
    refused(ip, loop(prim("NOP"), until=ref("DONE?")))
    refused(ip, with_valve("WHEELS", no_op(), interrupted="INTERRUPTED?"))
    refused(ip, pulse("RING"))


def test_local_fluents_are_not_errors(ip):
    plan = with_local_fluents(
        [("dist", fcall("DOUBLE", ref("KNOWN"))), ("near?", ref("dist") < 5), "done?"],
        seq(wait_for(ref("near?")), set_fluent("done?", True), pulse("done?"), wait_for(ref("done?"))),
    )
    task = ip.run_until_complete(plan)
    assert task.status is TaskStatus.SUCCEEDED


def test_a_local_fluent_is_only_bound_inside_its_scope(ip):
    error = refused(ip, seq(with_local_fluents(["x"], no_op()), wait_for(ref("x"))))
    assert "(TOP (STEP 2))" in str(error)
    # an initial value sees only the declarations before it
    error = refused(ip, with_local_fluents([("a", ref("b")), ("b", 1)], no_op()))
    assert [(p.kind, p.name) for p in error.problems] == [("fluent", "b")]


def test_the_failure_of_a_handler_is_bound_in_the_handler_only(ip):
    handled = with_failure_handler(prim("NOP"), prim("NOP", value_of(ref("FAILURE"))))
    assert ip.run_until_complete(handled).status is TaskStatus.SUCCEEDED
    refused(ip, with_failure_handler(prim("NOP", ref("FAILURE")), no_op()))


def test_the_local_fluents_of_the_at_location_schema_are_bound_in_its_body(ip):
    ip.register_process_module(SimulatedProcessModule("ROBOT-GOTO", 1.0))
    ip.library.register("achieve", ("LOC", "ROBOT", "?loc"), lambda loc: pm_call("ROBOT-GOTO", at=loc))
    body = prim("NOP", value_of(ref("at-location-interrupted?")))
    assert ip.run_until_complete(at_location((1, 2), body)).status is TaskStatus.SUCCEEDED


class Odometer(ProcessModule):
    """A module with a feedback fluent it creates when it is registered."""

    def setup(self, interpreter):
        super().setup(interpreter)
        self.feedback_fluent("DISTANCE-LEFT", 10.0)

    def activate(self, activation):
        activation.feedback("DISTANCE-LEFT", 0.0)
        activation.succeed()


def test_a_feedback_fluent_of_a_registered_process_module_is_fine(ip):
    plan = par(pm_call("ODOMETER"), wait_for(ref("DISTANCE-LEFT") < 1.0))
    refused(ip, plan)  # not registered yet: neither the module nor its fluent exists
    ip.register_process_module(Odometer("ODOMETER"))
    assert ip.run_until_complete(plan).status is TaskStatus.SUCCEEDED


def test_a_plan_is_checked_against_the_registrations_at_spawn_time(ip):
    plan = seq(prim("LATE"), wait_for(ref("LATE?")))
    refused(ip, plan)
    ip.register_primitive("LATE", lambda ctx: ctx.fluent("LATE?").set(True))
    ip.fluent("LATE?", False)
    assert ip.run_until_complete(plan).status is TaskStatus.SUCCEEDED


def test_constructs_without_an_executor_are_refused_and_custom_ones_may_bind_names(ip):
    error = refused(ip, Node("teleport", (), (prim("NOP"),)))
    assert [(p.kind, p.name) for p in error.problems] == [("construct", "teleport")]

    def ex_with_counter(k, task):  # binds COUNTER for its body, as with-local-fluents does
        task.env = {"COUNTER": k.new_fluent("COUNTER", 0)}
        return (yield from k.run_child(task, 0, task.node.children[0]))

    ip.register_executor("with-counter", ex_with_counter)
    plan = Node("with-counter", (), (seq(set_fluent("COUNTER", 1), wait_for(ref("COUNTER"))),))
    assert ip.run_until_complete(plan).status is TaskStatus.SUCCEEDED
    refused(ip, Node("with-counter", (), (prim("UNDEFINED"),)))  # registries are still checked


# ---------------------------------------------------------------- swapping into a running plan


def running(ip):
    top = ip.spawn(
        with_local_fluents(
            ["step-done?"],
            par(named("NAV-STEP", seq(wait_time(10), prim("NOP"))), loop(wait_time(1))),
        )
    )
    ip.run_until(2.0)
    return top


def test_swap_plan_refuses_a_plan_with_an_unknown_name_and_changes_nothing(ip):
    top = running(ip)
    before = top.node
    nav = ip.find_task("NAV-STEP", top)
    with pytest.raises(PlanCheckError) as info:
        ip.swap_named(top, "NAV-STEP", seq(wait_time(1), prim("ROBOT-STOP")))
    assert "the plan swapped in at (TOP (BODY) (BRANCH 1) (TAGGED NAV-STEP))" in str(info.value)
    assert "unknown primitive 'ROBOT-STOP' at (TOP (BODY) (BRANCH 1) (TAGGED NAV-STEP) (STEP 2))" in str(
        info.value
    )
    assert top.node is before and ip.find_task("NAV-STEP", top) is nav and not nav.done
    ip.run_until(20.0)
    assert nav.status is TaskStatus.SUCCEEDED  # the old plan ran on


def test_swap_plan_accepts_local_fluents_bound_where_the_plan_goes(ip):
    top = running(ip)
    body = seq(set_fluent("step-done?", True), wait_for(ref("step-done?")))
    ip.swap_named(top, "NAV-STEP", body)
    ip.run_until(3.0)
    nav = ip.find_task("NAV-STEP", top)
    assert nav.status is TaskStatus.SUCCEEDED and get_at(top.node, find_named(top.node, "NAV-STEP")) == named(
        "NAV-STEP", body
    )
    with pytest.raises(ValueError, match="step-done"):  # not bound at the top of the plan
        ip.spawn(body)


def test_revise_running_installs_all_substitutions_or_none(ip):
    top = running(ip)
    before = top.node

    def applicable(plan):
        return Match(find_named(plan, "NAV-STEP"), None, {})

    def transform(plan, match):
        path = match.path
        return [(path + (0,), prim("NOP")), ((0, 0, 1), loop(prim("UNDEFINED")))]

    with pytest.raises(PlanCheckError, match="UNDEFINED"):
        revise_running(ip, top, RevisionRule("HALF-BAD", applicable, transform))
    assert top.node is before


def test_a_generated_plan_with_unknown_names_fails_the_swap_plan_step(ip):
    ip.register_function("GENERATE", lambda: seq(prim("NOT-REGISTERED")), lifted=False)
    plan = par(
        named("TARGET", wait_time(5)),
        with_failure_handler(swap_plan(fcall("GENERATE"), "TARGET"), prim("NOP", value_of(ref("FAILURE")))),
    )
    failures = []
    ip.register_primitive("NOP", lambda ctx, *a: failures.extend(a))
    task = ip.run_until_complete(plan)
    assert task.status is TaskStatus.SUCCEEDED
    [failure] = failures
    assert failure.keyword == ":unknown-names" and failure.data == {"names": ("primitive NOT-REGISTERED",)}


def test_a_process_module_may_be_missing_where_the_plan_handles_its_failure(ip):
    """LOAD-LETTER looks at the desk inside a failure handler: without a camera (projection has
    none) the look fails with :unknown-process-module and the button press decides."""
    look = with_failure_handler(seq(pm_call("GRAB-IMAGE"), prim("NOP")), no_op())
    task = ip.run_until_complete(seq(look, pm_call("GOTO")))
    assert task.status is TaskStatus.SUCCEEDED
    caught = with_failure_handler(
        pm_call("GRAB-IMAGE"), no_op(), catch=(":timeout", ":unknown-process-module")
    )
    assert ip.run_until_complete(caught).status is TaskStatus.SUCCEEDED
    # not when the handler does not catch that failure, nor in the handler itself, nor for
    # the controller's own names (primitives, fluents, functions)
    refused(ip, with_failure_handler(pm_call("GRAB-IMAGE"), no_op(), catch=":timeout"))
    refused(ip, with_failure_handler(no_op(), pm_call("GRAB-IMAGE")))
    error = refused(ip, with_failure_handler(seq(pm_call("GRAB-IMAGE"), prim("SHOOT")), no_op()))
    assert [(p.kind, p.name) for p in error.problems] == [("primitive", "SHOOT")]


def test_a_swapped_in_plan_may_call_a_missing_module_under_a_handler_of_the_running_plan(ip):
    top = ip.spawn(with_failure_handler(named("LOOK", wait_time(10)), no_op()))
    ip.run_until(1.0)
    ip.swap_named(top, "LOOK", pm_call("GRAB-IMAGE"))
    ip.run_until_complete(top)
    assert top.status is TaskStatus.SUCCEEDED and ip.now == 1.0
    top = ip.spawn(named("LOOK", wait_time(10)))
    with pytest.raises(PlanCheckError, match="GRAB-IMAGE"):
        ip.swap_named(top, "LOOK", pm_call("GRAB-IMAGE"))
