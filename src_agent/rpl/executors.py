"""Executors: how each plan construct runs (the walker, separate from plans and tasks).

An executor is a generator ``executor(ip, task)`` that reads its node from ``task.node``
(re-read where a swapped-in plan must take effect), runs children inline with
``yield from ip.run_child(task, slot, node)`` or concurrently in a :class:`~.sync.Group`,
yields while it waits, returns the task's result or raises
:class:`~.failures.PlanFailure`. Whatever it acquired it gives back in ``finally``, because
evaporation closes the generator: that is how cleanups run on every exit path.

Process-module calls and valves have their executors next to their runtime objects
(``process_modules.py``, ``valves.py``); :data:`DEFAULT_EXECUTORS` collects them all.
"""

from __future__ import annotations

from collections.abc import Callable, Generator
from typing import TYPE_CHECKING, Any

from .checks import PlanCheckError
from .expr import ref, value_of
from .failures import Failure, PlanFailure
from .fluents import Fluent, truthy
from .nodes import REDUCTION, Node, derived_plan, prim, seq, wait_for, whenever, with_failure_handler
from .process_modules import ex_pm_call
from .query import find_named, walk
from .sync import UNSET, Group, LatchWaiter, TriggerWaiter
from .tasks import FAILED, SUCCEEDED, Task
from .valves import ex_with_valve

if TYPE_CHECKING:
    from .kernel import Kernel
    from .state import StateStore

Gen = Generator[None, None, Any]
#: How a construct runs: a generator ``executor(kernel, task)`` (see the module docstring).
Executor = Callable[["Kernel", Task], Gen]


class PrimitiveContext:
    """What a registered primitive gets as its first argument."""

    __slots__ = ("interpreter", "task")

    def __init__(self, interpreter: Kernel, task: Task):
        self.interpreter = interpreter
        self.task = task

    @property
    def now(self) -> float:
        return self.interpreter.now

    def fluent(self, name: str) -> Fluent:
        """The fluent ``name`` as seen from the calling task (local fluents first)."""
        return self.interpreter.lookup(self.task, name)

    @property
    def state(self) -> StateStore:
        return self.interpreter.state

    @property
    def top(self) -> Task:
        """The top-level task the primitive runs in (for plan adaptors that revise it)."""
        return self.task.root

    @property
    def adaptor(self) -> str | None:
        """The plan adaptor whose method this primitive runs as (None outside an adaptation)."""
        child = self.task
        for ancestor in self.task.ancestors():
            if ancestor.node.kind == "with-plan-adaptor" and child.slot == REDUCTION:
                name: str = ancestor.node.args[0]
                return name
            child = ancestor
        return None


def _branch_failure(task: Task) -> Failure:
    if task.status is FAILED and task.failure is not None:
        return task.failure
    return Failure(":branch-evaporated", path=task.path)


# ---- sequencing ----------------------------------------------------------------------------


def ex_top_level(ip: Kernel, task: Task) -> Gen:
    return (yield from ip.run_child(task, 0, task.node.children[0]))


def ex_seq(ip: Kernel, task: Task) -> Gen:
    result = None
    i = 0
    while True:
        children = task.node.children
        if i >= len(children):
            return result
        result = yield from ip.run_child(task, i, children[i])
        i += 1


def ex_if(ip: Kernel, task: Task) -> Gen:
    node = task.node
    taken = 0 if ip.truth(task, node.args[0]) else 1
    for slot, branch in enumerate(node.children):
        if slot != taken:
            order_skipped(task, branch)
    if taken < len(node.children):
        return (yield from ip.run_child(task, taken, node.children[taken]))
    return None


def ex_n_times(ip: Kernel, task: Task) -> Gen:
    n = ip.value_of(task, task.node.args[0])
    until = task.node.get("until")
    result = None
    for i in range(int(n)):
        task.iteration = i + 1
        result = yield from ip.run_child(task, 0, task.node.children[0])
        if until is not None and ip.truth(task, until):
            break
    return result


def ex_loop(ip: Kernel, task: Task) -> Gen:
    until = task.node.get("until")
    while True:
        task.iteration += 1
        before = ip.dispatches
        result = yield from ip.run_child(task, 0, task.node.children[0])
        if until is not None and ip.truth(task, until):
            return result
        if ip.dispatches == before:  # the body never waited: let other threads run
            ip.wake(task.thread)
            yield


# ---- concurrency ---------------------------------------------------------------------------


def _all_succeed(ip: Kernel, task: Task) -> Gen:
    group = Group(ip, task)
    try:
        for i, child in enumerate(task.node.children):
            group.spawn(i, child)
        results: dict[int, Any] = {}
        while group.pending:
            ended = group.take()
            if ended is None:
                yield
                continue
            if ended.status is not SUCCEEDED:
                raise PlanFailure(_branch_failure(ended))
            results[ended.slot] = ended.result
        return tuple(results[i] for i in sorted(results))
    finally:
        group.close()


def ex_par(ip: Kernel, task: Task) -> Gen:
    return (yield from _all_succeed(ip, task))


def _first_success(ip: Kernel, task: Task, first_failure_ends: bool) -> Gen:
    """The first branch to succeed ends the group (the rest evaporate). A failed branch ends it
    too with `first_failure_ends` (pursue: a race); otherwise only when all failed (try)."""
    group = Group(ip, task)
    try:
        for i, child in enumerate(task.node.children):
            group.spawn(i, child)
        failures = []
        while group.pending:
            ended = group.take()
            if ended is None:
                yield
                continue
            if ended.status is SUCCEEDED:
                return ended.result
            if first_failure_ends:
                raise PlanFailure(_branch_failure(ended))
            failures.append(_branch_failure(ended))
        if first_failure_ends:
            return None
        raise PlanFailure(Failure(":all-alternatives-failed", causes=tuple(failures)))
    finally:
        group.close()


def ex_try_par(ip: Kernel, task: Task) -> Gen:
    return (yield from _first_success(ip, task, first_failure_ends=False))


def ex_pursue(ip: Kernel, task: Task) -> Gen:
    return (yield from _first_success(ip, task, first_failure_ends=True))


def _constrained(ip: Kernel, task: Task, body_slot: int, spawns: tuple[tuple[int, Node], ...]) -> Gen:
    """Run the children `spawns` (slot, node) concurrently, in that order; end with the outcome of
    the one in `body_slot`. Another that fails fails the construct, one that succeeds just stops."""
    group = Group(ip, task)
    try:
        for slot, node in spawns:
            group.spawn(slot, node)
        while True:
            ended = group.take()
            if ended is None:
                yield
                continue
            if ended.status is not SUCCEEDED:
                raise PlanFailure(_branch_failure(ended))
            if ended.slot == body_slot:
                return ended.result
    finally:
        group.close()


def ex_with_policy(ip: Kernel, task: Task) -> Gen:
    policy, body = task.node.children
    return (yield from _constrained(ip, task, 1, ((0, policy), (1, body))))


def adaptation_loop(node: Node) -> Node:
    """What a with-plan-adaptor runs beside its body: whenever the trigger happens, (wait for
    its ``when``,) run each tactical then each strategic method, a failing one reported through
    the built-in primitive ADAPTATION-FAILED and skipped. Built once per adaptor node."""
    return derived_plan("adaptation-loop", (node,), lambda: _adaptation_loop(node))


def _adaptation_loop(node: Node) -> Node:
    name, trigger = node.args
    methods = [
        with_failure_handler(prim(method), prim("ADAPTATION-FAILED", name, method, value_of(ref("FAILURE"))))
        for method in (*node.get("tactical", ()), *node.get("strategic", ()))
    ]
    when = node.get("when")
    return whenever(trigger, seq(*([wait_for(when)] if when is not None else []), *methods))


def ex_with_plan_adaptor(ip: Kernel, task: Task) -> Gen:
    """The body runs in slot 0 (so code paths into it are the plan's own), the adaptation loop
    beside it in the REDUCTION slot; the construct ends with the body."""
    spawns = ((0, task.node.children[0]), (REDUCTION, adaptation_loop(task.node)))
    return (yield from _constrained(ip, task, 0, spawns))


def ex_interrupt_primary(ip: Kernel, task: Task) -> Gen:
    primary = None
    child = task
    for ancestor in task.ancestors():
        if ancestor.node.kind == "with-policy" and child.slot == 0:
            primary = (ancestor.children or {}).get(1)
            break
        child = ancestor
    if primary is None:
        raise PlanFailure(Failure(":no-primary-to-interrupt", path=task.path))
    ip.suspend(primary)
    try:
        return (yield from ip.run_child(task, 0, task.node.children[0]))
    finally:
        ip.resume(primary)


# ---- partial order -------------------------------------------------------------------------


class OrderScope:
    """The ``:order`` constraints of one running ``plan``: which names wait for which."""

    __slots__ = ("before", "done")

    def __init__(self, ip: Kernel, order: tuple[tuple[str, str], ...]):
        self.before: dict[str, list[str]] = {}
        self.done: dict[str, Fluent] = {}
        for first, second in order:
            self.before.setdefault(second, []).append(first)
            for name in (first, second):
                if name not in self.done:
                    self.done[name] = ip.new_fluent(f"{name}-DONE?", False)


def _scopes(task: Task) -> list[OrderScope]:
    """The order scopes of the plans around ``task``, innermost first (a loop, not a generator:
    every named subplan asks before and after it runs)."""
    scopes = []
    ancestor = task.parent
    while ancestor is not None:
        if ancestor.node.kind == "plan" and isinstance(ancestor.ext, OrderScope):
            scopes.append(ancestor.ext)
        ancestor = ancestor.parent
    return scopes


def order_wait(ip: Kernel, task: Task, name: str) -> Gen:
    """Block until every subplan ordered before ``name`` in an enclosing plan has completed."""
    return _order_wait(ip, task, name, _scopes(task))


def _order_wait(ip: Kernel, task: Task, name: str, scopes: list[OrderScope]) -> Gen:
    for scope in scopes:
        for first in scope.before.get(name, ()):
            done = scope.done[first]
            if done.value:
                continue
            waiter = LatchWaiter(ip, task.thread)
            done.add_waiter(waiter)
            try:
                while waiter.value is UNSET:
                    yield
            finally:
                done.remove_waiter(waiter)


def order_done(task: Task, name: str) -> None:
    _order_done(_scopes(task), name)


def _order_done(scopes: list[OrderScope], name: str) -> None:
    for scope in scopes:
        done = scope.done.get(name)
        if done is not None:
            done.set(True)


def order_skipped(task: Task, branch: Node) -> None:
    """Subplans in a branch that will not run in this activation (a restartable step that is
    already done) count as completed for ``:order``, so nothing waits for them forever."""
    scopes = list(_scopes(task))
    if not scopes:
        return
    for _, node in walk(branch):
        if node.name is not None:
            for scope in scopes:
                done = scope.done.get(node.name)
                if done is not None:
                    done.set(True)


def ex_plan(ip: Kernel, task: Task) -> Gen:
    task.ext = OrderScope(ip, task.node.get("order", ()))
    return (yield from _all_succeed(ip, task))


def ex_named(ip: Kernel, task: Task) -> Gen:
    name = task.node.args[0]
    scopes = _scopes(task)  # (a task's ancestors and their scopes stay what they are)
    if scopes:
        yield from _order_wait(ip, task, name, scopes)
    result = yield from ip.run_child(task, 0, task.node.children[0])
    _order_done(scopes, name)
    return result


# ---- waiting -------------------------------------------------------------------------------


def ex_wait_for(ip: Kernel, task: Task) -> Gen:
    fluent = ip.fluent_of(task, task.node.args[0])
    value = fluent.peek()
    if truthy(value):
        return value
    waiter = LatchWaiter(ip, task.thread)
    fluent.add_waiter(waiter)
    try:
        while waiter.value is UNSET:
            yield
        return waiter.value
    finally:
        fluent.remove_waiter(waiter)


def ex_wait_time(ip: Kernel, task: Task) -> Gen:
    seconds = task.node.args[0]
    if type(seconds) not in (int, float):
        seconds = ip.value_of(task, seconds)
    deadline = ip.now + seconds
    ip.add_timer(deadline, task.thread)
    while ip.now < deadline:
        yield


def ex_whenever(ip: Kernel, task: Task) -> Gen:
    fluent = ip.fluent_of(task, task.node.args[0])
    trigger = TriggerWaiter(ip, task.thread)
    fluent.add_waiter(trigger)
    try:
        trigger.fired = truthy(fluent.peek())
        while True:
            if not trigger.fired:
                yield
                continue
            trigger.fired = False
            task.iteration += 1
            yield from ip.run_child(task, 0, task.node.children[0])
    finally:
        fluent.remove_waiter(trigger)


# ---- scoping, cleanup, failures ------------------------------------------------------------


def ex_with_cleanup(ip: Kernel, task: Task) -> Gen:
    failure = None
    result = None
    try:
        result = yield from ip.run_child(task, 0, task.node.children[0])
    except PlanFailure as pf:
        failure = pf.failure
    except BaseException:  # evaporated or replaced: the cleanup runs on as a detached task
        ip.spawn_detached(task, 1, task.node.children[1])
        raise
    cleanup = ip.spawn_detached(task, 1, task.node.children[1])
    while not cleanup.done:
        yield
    if failure is not None:
        raise PlanFailure(failure)
    if cleanup.status is not SUCCEEDED:
        raise PlanFailure(_branch_failure(cleanup))
    return result


def ex_with_local_fluents(ip: Kernel, task: Task) -> Gen:
    env: dict[str, Fluent] = {}
    task.env = env
    for name, init in task.node.args[0]:
        value = None if init is None else ip.evaluate(task, init)
        if isinstance(value, Fluent):
            if value.name is None:
                value.name = name
            env[name] = value
        else:
            env[name] = ip.new_fluent(name, value)
    return (yield from ip.run_child(task, 0, task.node.children[0]))


def ex_with_failure_handler(ip: Kernel, task: Task) -> Gen:
    catch = task.node.get("catch")
    try:
        return (yield from ip.run_child(task, 0, task.node.children[0]))
    except PlanFailure as pf:
        if catch is not None and pf.failure.keyword not in catch:
            raise
        failure = pf.failure
    task.env = {"FAILURE": ip.new_fluent("FAILURE", failure)}
    return (yield from ip.run_child(task, 1, task.node.children[1]))


def ex_fail(ip: Kernel, task: Task) -> Gen:
    node = task.node
    data = {k: ip.value_of(task, v) for k, v in node.kwargs}
    raise PlanFailure(Failure(node.args[0], data, task.path))
    yield  # unreachable – marks this executor as a generator


# ---- goals, locations, plan swapping -------------------------------------------------------


def ex_goal(ip: Kernel, task: Task) -> Gen:
    goal = ip.value_of(task, task.node.args[0])
    reduced = ip.library.reduce(task.node.kind, goal)
    task.ext = reduced
    return (yield from ip.run_child(task, REDUCTION, reduced))


def ex_at_location(ip: Kernel, task: Task) -> Gen:
    node = task.node
    name = node.get("name")
    scopes = _scopes(task) if name is not None else []
    if scopes:
        yield from _order_wait(ip, task, name, scopes)
    loc = ip.value_of(task, node.args[0])
    reduced = ip.library.at_location_plan(loc, node.children[0], node.get("priority", 0))
    task.ext = reduced
    result = yield from ip.run_child(task, REDUCTION, reduced)
    _order_done(scopes, name)
    return result


def ex_swap_plan(ip: Kernel, task: Task) -> Gen:
    plan_arg, target = task.node.args
    new = ip.value_of(task, plan_arg)
    if not isinstance(new, Node):
        raise PlanFailure(Failure(":not-a-plan", {"value": repr(new)}, task.path))
    for ancestor in task.ancestors():
        path = find_named(ancestor.node, target)
        if path is not None:
            try:
                ip.swap_plan(ancestor, new, path + (0,))
            except PlanCheckError as error:  # a generated plan that refers to undefined names
                names = tuple(dict.fromkeys(f"{p.kind} {p.name}" for p in error.problems))
                raise PlanFailure(Failure(":unknown-names", {"names": names}, task.path)) from error
            return new
    raise PlanFailure(Failure(":unknown-subplan", {"name": target}, task.path))
    yield  # unreachable – marks this executor as a generator


# ---- primitive actions ---------------------------------------------------------------------


def _target_fluent(ip: Kernel, task: Task, target: Any) -> Fluent:
    return ip.lookup(task, target) if isinstance(target, str) else ip.fluent_of(task, target)


def ex_prim(ip: Kernel, task: Task) -> Gen:
    node = task.node
    name = node.args[0]
    fn = ip.primitive(name)
    args = [ip.evaluate(task, a) for a in node.args[1:]]
    kwargs = {k: ip.evaluate(task, v) for k, v in node.kwargs} if node.kwargs else {}
    try:
        return fn(PrimitiveContext(ip, task), *args, **kwargs)
    except PlanFailure:
        raise
    except Exception as error:
        raise PlanFailure(
            Failure(":primitive-error", {"primitive": name, "error": repr(error)}, task.path)
        ) from error
    yield  # unreachable – marks this executor as a generator


def ex_set_fluent(ip: Kernel, task: Task) -> Gen:
    target, value = task.node.args
    value = ip.value_of(task, value)
    _target_fluent(ip, task, target).set(value)
    return value
    yield  # unreachable – marks this executor as a generator


def ex_pulse(ip: Kernel, task: Task) -> Gen:
    target, value = task.node.args
    _target_fluent(ip, task, target).pulse(ip.value_of(task, value))
    return None
    yield  # unreachable – marks this executor as a generator


def ex_set_state(ip: Kernel, task: Task) -> Gen:
    key, value = task.node.args
    value = ip.value_of(task, value)
    ip.state.set(key, value, ip.now)
    return value
    yield  # unreachable – marks this executor as a generator


def ex_drive(ip: Kernel, task: Task) -> Gen:
    target = _target_fluent(ip, task, task.node.args[0])
    source = _target_fluent(ip, task, task.node.args[1])

    def follow(fluent: Fluent) -> None:
        target.set(fluent.peek())

    target.set(source.peek())
    source.add_waiter(follow)
    try:
        return (yield from ip.run_child(task, 0, task.node.children[0]))
    finally:
        source.remove_waiter(follow)


def ex_no_op(ip: Kernel, task: Task) -> Gen:
    return None
    yield  # unreachable – marks this executor as a generator


DEFAULT_EXECUTORS: dict[str, Executor] = {
    "top-level": ex_top_level,
    "seq": ex_seq,
    "par": ex_par,
    "try-in-parallel": ex_try_par,
    "try-all": ex_try_par,
    "pursue": ex_pursue,
    "with-policy": ex_with_policy,
    "with-plan-adaptor": ex_with_plan_adaptor,
    "interrupt-primary": ex_interrupt_primary,
    "plan": ex_plan,
    "named": ex_named,
    "if": ex_if,
    "n-times": ex_n_times,
    "loop": ex_loop,
    "wait-for": ex_wait_for,
    "wait-time": ex_wait_time,
    "whenever": ex_whenever,
    "with-cleanup": ex_with_cleanup,
    "with-local-fluents": ex_with_local_fluents,
    "with-failure-handler": ex_with_failure_handler,
    "fail": ex_fail,
    "achieve": ex_goal,
    "perceive": ex_goal,
    "maintain": ex_goal,
    "at-location": ex_at_location,
    "swap-plan": ex_swap_plan,
    "prim": ex_prim,
    "set-fluent": ex_set_fluent,
    "pulse": ex_pulse,
    "set-state": ex_set_state,
    "drive": ex_drive,
    "no-op": ex_no_op,
    "pm-call": ex_pm_call,
    "with-valve": ex_with_valve,
}
