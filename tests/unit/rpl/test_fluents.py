"""Fluents and fluent networks: notification, propagation, pulses, garbage, printing."""

import gc

import pytest

from src_agent.rpl import (
    DerivedFluent,
    Fluent,
    FluentRegistry,
    Interpreter,
    TaskStatus,
    fl_and,
    fl_apply,
    fl_or,
    par,
    prim,
    pulse,
    ref,
    seq,
    wait_for,
    wait_time,
    whenever,
)


def test_set_notifies_only_on_change():
    f = Fluent("ROBOT-X", 1.0)
    seen = []
    f.add_waiter(lambda fl: seen.append(fl.value))
    f.set(1.0)
    f.set(2.0)
    f.set(2.0)
    f.set(3)
    assert seen == [2.0, 3]
    assert str(f) == "ROBOT-X"


def test_fluents_have_no_truth_value():
    f = Fluent("X", True)
    with pytest.raises(TypeError):
        bool(f)
    with pytest.raises(TypeError):
        (f > 1).set(3)


def test_arithmetic_comparison_and_logic_networks():
    x, y = Fluent("X", 1.0), Fluent("Y", 2.0)
    total = x + y * 2
    near = abs(x - y) < 0.5
    either = (x > 5) | ~(y > 1)
    assert total.value == 5.0 and near.value is False and either.value is False
    x.set(2.2)
    assert total.value == pytest.approx(6.2) and near.value is True
    y.set(0.5)
    assert either.value is True
    assert str(total) == "(+ X (* Y 2))"
    assert str(either) == "(or (> X 5) (not (> Y 1)))"
    assert (10 - x).value == pytest.approx(7.8) and str(10 - x) == "(- 10 X)"
    assert x.eq(2.2).value is True and x.ne(2.2).value is False


def test_n_ary_networks_and_custom_functions():
    a, b, c = Fluent("A", True), Fluent("B", True), Fluent("C", False)
    both = fl_and(a, b, c)
    some = fl_or(a, b, c)
    clamp = fl_apply(lambda v, lo, hi: max(lo, min(hi, v)), Fluent("V", 5), 0, 3, name="CLAMPED")
    assert both.value is False and some.value is True and clamp.value == 3
    c.set(True)
    assert both.value is True
    assert str(clamp) == "CLAMPED"


def test_unknown_inputs_give_unknown_outputs():
    y = Fluent("ROBOT-Y")
    in_hallway = (y > 7.8) & (y < 13.3)
    assert (y > 7.8).value is None and in_hallway.value is False
    square = fl_apply(lambda v: v * v, y)
    assert square.value is None
    y.set(3.0)
    assert square.value == 9.0


def test_propagation_is_glitch_free():
    """A diamond network must never show a transient value to a waiter."""
    y = Fluent("Y", 0.0)
    low, high = y > 5, y < 10
    inside = low & high  # depends on y twice
    seen = []
    inside.add_waiter(lambda f: seen.append(f.value))
    y.set(20.0)  # low becomes true before high becomes false in a naive order
    y.set(7.0)
    y.set(2.0)
    assert seen == [True, False]


def test_dead_networks_are_garbage_collected():
    y = Fluent("Y", 0.0)
    net = (y > 1) & (y < 3)
    assert y.n_dependents == 2
    del net
    gc.collect()
    assert y.n_dependents == 0
    y.set(2.0)  # nothing left to propagate into


def test_free_standing_pulse_wakes_every_waiter_even_though_the_value_returns():
    f = Fluent("DONE?", False)
    seen = []
    f.add_waiter(lambda fl: seen.append(fl.value))
    f.pulse()
    assert seen == [True, False] and f.value is False
    f.set(True)
    seen.clear()
    f.pulse(True)  # a pulse notifies even if the value does not change
    assert seen == [True]


def test_interpreter_pulse_lasts_one_cycle_and_no_waiter_misses_it():
    ip = Interpreter()
    done = ip.fluent("DONE?", False)
    woken = []
    ip.register_primitive("MARK", lambda ctx, who: woken.append((who, ip.now)))
    waiters = [ip.spawn(seq(wait_for(ref("DONE?")), prim("MARK", i))) for i in range(5)]
    ip.spawn(seq(wait_time(1), pulse("DONE?")))
    ip.run_until(10)
    assert sorted(woken) == [(i, 1.0) for i in range(5)]
    assert all(t.status is TaskStatus.SUCCEEDED for t in waiters)
    assert done.value is False  # reset at the end of the cycle


def test_derived_fluent_sees_interpreter_pulse():
    ip = Interpreter()
    new_mail = ip.fluent("NEW-EMAIL?", False)
    count = ip.fluent("N", 0)
    flag = new_mail & (count > 0)
    hits = []
    ip.register_primitive("HIT", lambda ctx: hits.append(ip.now))
    ip.spawn(seq(wait_for(flag), prim("HIT")))
    count.set(1)
    ip.call_at(2.0, new_mail.pulse)
    ip.run_until(5)
    assert hits == [2.0] and flag.value is False


def test_whenever_runs_the_body_on_every_pulse():
    ip = Interpreter()
    ip.fluent("PING", False)
    runs = []
    ip.register_primitive("RUN", lambda ctx: runs.append(ip.now))
    ip.spawn(whenever(ref("PING"), prim("RUN")))
    for t in (1.0, 2.0, 2.5, 7.0):
        ip.call_at(t, ip.fluents["PING"].pulse)
    ip.run_until(10)
    assert runs == [1.0, 2.0, 2.5, 7.0]


def test_whenever_remembers_a_trigger_that_comes_while_the_body_runs():
    ip = Interpreter()
    ip.fluent("PING", False)
    runs = []
    ip.register_primitive("RUN", lambda ctx: runs.append(ip.now))
    ip.spawn(whenever(ref("PING"), seq(prim("RUN"), wait_time(3))))
    for t in (1.0, 2.0, 2.5):
        ip.call_at(t, ip.fluents["PING"].pulse)
    ip.run_until(20)
    assert runs == [1.0, 4.0]  # the pulses at 2.0 and 2.5 came during the body: one more run


def test_registry():
    reg = FluentRegistry()
    x = reg.create("ROBOT-X", 1)
    assert reg.get_or_create("ROBOT-X") is x and "ROBOT-X" in reg and len(reg) == 1
    with pytest.raises(KeyError):
        reg.create("ROBOT-X")
    with pytest.raises(ValueError):
        reg.add(Fluent(None))
    reg.add(Fluent("Y", 2))
    assert reg.snapshot() == {"ROBOT-X": 1, "Y": 2} and list(reg) == ["ROBOT-X", "Y"]
    assert isinstance(x > 0, DerivedFluent)


def test_wait_for_a_network_built_from_names_in_a_plan():
    ip = Interpreter()
    y = ip.fluent("ROBOT-Y", 0.0)
    ip.register_primitive("MARK", lambda ctx: None)
    task = ip.spawn(par(wait_for((ref("ROBOT-Y") > 7.8) & (ref("ROBOT-Y") < 13.3)), wait_time(0)))
    for t, v in ((1.0, 5.0), (2.0, 14.0), (3.0, 9.0)):
        ip.call_at(t, y.set, v)
    ip.run_until_complete(task)
    assert ip.now == 3.0 and task.result == (True, None)
    gc.collect()
    assert y.n_dependents == 0  # the wait's network died with the wait
