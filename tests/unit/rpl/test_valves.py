"""Valves: mutual exclusion, FIFO within a priority, pre-emption with suspension and resumption."""

from src_agent.rpl import (
    Interpreter,
    TaskStatus,
    fail,
    par,
    prim,
    ref,
    seq,
    wait_time,
    whenever,
    with_local_fluents,
    with_valve,
)


def make():
    ip = Interpreter()
    ip.log = []
    ip.register_primitive("LOG", lambda ctx, what: ip.log.append((ip.now, what)))
    return ip


def log(what):
    return prim("LOG", what)


def test_valve_excludes_and_serves_first_come_first_served():
    ip = make()
    for name in ("A", "B", "C"):
        ip.spawn(with_valve("CAMERA", seq(log(f"{name} in"), wait_time(2), log(f"{name} out"))))
    ip.run_until(10)
    assert ip.log == [(0, "A in"), (2, "A out"), (2, "B in"), (4, "B out"), (4, "C in"), (6, "C out")]
    assert ip.valves["CAMERA"].holder.value is None


def test_higher_priority_waiting_request_goes_first():
    ip = make()
    ip.spawn(with_valve("WHEELS", wait_time(2)))
    ip.spawn(with_valve("WHEELS", log("low")))
    ip.spawn(seq(wait_time(1), with_valve("WHEELS", log("high"), priority=0)))
    ip.spawn(seq(wait_time(1), with_valve("BUTTONS", log("other valve"))))
    ip.run_until(5)
    assert ip.log == [(1, "other valve"), (2, "low"), (2, "high")]


def test_preemption_suspends_the_holder_and_resumes_it_with_its_waits_intact():
    ip = make()
    ip.fluent("interrupted?", False)
    seen = []
    ip.fluents["interrupted?"].add_waiter(lambda f: seen.append((ip.now, f.value)))
    holder = ip.spawn(
        with_valve("WHEELS", seq(log("start"), wait_time(3), log("end")), interrupted="interrupted?")
    )
    urgent = ip.spawn(seq(wait_time(1), with_valve("WHEELS", seq(log("urgent"), wait_time(4)), priority=5)))
    ip.run_until(2)
    valve_task = holder.children[0]
    assert valve_task.status is TaskStatus.SUSPENDED
    assert ip.valves["WHEELS"].holder.value is urgent.children[0].children[1]
    ip.run_until_complete(holder)
    # the holder's 3 s wait ended while it was suspended; it completes as soon as it gets WHEELS back
    assert ip.log == [(0, "start"), (1, "urgent"), (5, "end")]
    assert seen == [(1, True), (5, False)]
    assert urgent.status is TaskStatus.SUCCEEDED


def test_equal_priority_does_not_preempt():
    ip = make()
    ip.spawn(with_valve("WHEELS", seq(wait_time(3), log("first")), priority=2))
    ip.spawn(seq(wait_time(1), with_valve("WHEELS", log("second"), priority=2)))
    ip.run_until(5)
    assert ip.log == [(3, "first"), (3, "second")]


def test_nested_requests_of_the_holder_are_granted_at_once():
    ip = make()
    plan = with_valve(
        "WHEELS",
        seq(
            log("outer"),
            par(
                with_valve("WHEELS", log("inner 1")), with_valve("WHEELS", seq(wait_time(1), log("inner 2")))
            ),
        ),
    )
    task = ip.run_until_complete(plan)
    assert task.status is TaskStatus.SUCCEEDED
    assert ip.log == [(0, "outer"), (0, "inner 1"), (1, "inner 2")]


def test_preemption_sets_the_interrupted_fluents_of_nested_holds_too():
    ip = make()
    ip.fluent("outer-int", False)
    ip.fluent("inner-int", False)
    ip.spawn(
        with_valve(
            "WHEELS", with_valve("WHEELS", wait_time(10), interrupted="inner-int"), interrupted="outer-int"
        )
    )
    ip.spawn(seq(wait_time(1), with_valve("WHEELS", wait_time(1), priority=1)))
    ip.run_until(1.5)
    assert ip.fluents["outer-int"].value is True and ip.fluents["inner-int"].value is True
    ip.run_until(2.5)
    assert ip.fluents["outer-int"].value is False and ip.fluents["inner-int"].value is False


def test_interrupted_plan_notices_the_interruption():
    """The pattern of the book's navigation plan: a branch that waits for the interruption."""
    ip = make()
    plan = with_local_fluents(
        [("int?", False)],
        with_valve(
            "WHEELS", par(whenever(ref("int?"), log("was interrupted")), wait_time(5)), interrupted="int?"
        ),
    )
    task = ip.spawn(plan)
    ip.spawn(seq(wait_time(1), with_valve("WHEELS", wait_time(1), priority=3)))
    ip.run_until(10)
    assert ip.log == [(2, "was interrupted")]
    assert task.status is TaskStatus.RUNNING  # the whenever runs forever


def test_valve_released_on_failure_and_on_evaporation():
    ip = make()
    failed = ip.run_until_complete(with_valve("WHEELS", seq(wait_time(1), fail(":bump"))))
    assert failed.status is TaskStatus.FAILED and ip.valves["WHEELS"].holder.value is None
    gone = ip.spawn(with_valve("WHEELS", wait_time(100)))
    waiting = ip.spawn(with_valve("WHEELS", log("got it")))
    ip.run_for(1)
    ip.evaporate(gone)
    ip.run_for(1)
    assert ip.log == [(2.0, "got it")]  # granted the moment the holder evaporated
    assert waiting.status is TaskStatus.SUCCEEDED


def test_evaporated_waiter_and_preempted_holder_leave_the_queue():
    ip = make()
    holder = ip.spawn(with_valve("WHEELS", wait_time(10)))
    waiter = ip.spawn(with_valve("WHEELS", log("waiter")))
    ip.spawn(seq(wait_time(1), with_valve("WHEELS", wait_time(2), priority=9)))
    ip.run_for(2)
    ip.evaporate(holder)  # pre-empted and suspended: evaporates cleanly
    ip.evaporate(waiter)
    ip.run_until(10)
    assert ip.log == [] and ip.valves["WHEELS"].queue == [] and ip.valves["WHEELS"].holder.value is None
