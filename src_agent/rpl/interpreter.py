"""The RPL interpreter: a generator-based discrete-event scheduler for plan trees.

Design (why it looks like this):

* **Threads of control are Python generators.** A node's executor (``executors.py``) is a
  generator that yields whenever it has to wait; sequential constructs run their children in
  the *same* thread with ``yield from`` (a failure is an exception that unwinds the stack and
  marks every task on the way), parallel constructs spawn one thread per child. Evaporating a
  thread closes its generator, which runs every ``finally`` on its stack: valves are released,
  process modules deactivated, cleanups started, child threads evaporated – on every exit path.
* **No polling.** A thread waits by registering itself with the thing it waits for (a timer in
  the heap, a waiter on a fluent, a completion event of a child) and yielding; only those wake
  it by putting it on the ready queue.
* **One interpreter, two clocks.** Time comes from a :class:`~.clocks.Clock`: a virtual clock
  jumps from timer to timer (projection: fast and deterministic for a seed), a realtime clock
  sleeps on a condition until the next timer or until another thread :meth:`post`\\ s work (the
  bus binding: fluent updates, process-module completions). Plans cannot tell the difference.
* **Interpreter cycle.** Posted work is taken in, ready threads run until none is ready, then
  pulsed fluents are reset – so a pulse is true for exactly one cycle – and only then does time
  advance.
* **Suspension** (valve pre-emption, ``interrupt_primary``) marks a task; a thread whose current
  task lies under a suspended task is parked when woken and re-queued when the suspension ends,
  so waits survive suspension.
* **Plans stay data and stay current.** Each task points to its node; :meth:`swap_plan`
  installs a new subtree both in the running tasks (evaporating and restarting what runs there)
  and in the nodes of all ancestors, so printing ``task.node`` always shows the plan as it is
  being executed.

* **Evaporation from inside.** A running generator cannot be closed; a thread evaporated while
  it runs (a plan that evaporates its own top-level task) starts no further task and is closed
  as soon as its current step ends.

Thread safety: everything here runs on one thread (the interpreter's); other threads may only
call :meth:`post` (alias :meth:`call_soon_threadsafe`), :meth:`set_fluent_threadsafe`,
:meth:`stop`, the clock's ``wake`` and the reporting methods of process-module activations
(which post by themselves).
"""

from __future__ import annotations

import logging
import operator
import random
import threading
from collections import deque
from collections.abc import Callable, Generator, Iterable
from heapq import heappop, heappush
from itertools import count
from typing import Any

from . import trace as tr
from .checks import (
    Known,
    PlanCheckError,
    declared_names,
    find_problems,
    install_context,
    install_labels,
    located,
)
from .clocks import Clock, VirtualClock
from .executors import DEFAULT_EXECUTORS, Executor
from .expr import Expr
from .failures import Failure, PlanFailure, Stalled
from .fluents import Fluent, FluentRegistry, truthy
from .library import PlanLibrary
from .nodes import REDUCTION, Node, top_level
from .printer import (
    format_code_path,
    format_node_head,
    format_path,
    format_task_path,
    root_label,
    task_path_labels,
)
from .process_modules import ProcessModule, ProcessModuleRegistry
from .query import find_named
from .state import StateStore
from .tasks import EVAPORATED, FAILED, RUNNING, SUCCEEDED, SUSPENDED, Task, TaskStatus
from .threads import Thread, TimerHandle
from .transform import replace_at
from .valves import ValveTable

log = logging.getLogger("src_agent.rpl")

_PLAIN = (int, float, str, bool, type(None))


class _Replace(BaseException):
    """Thrown into a thread to evaporate an inline task and run a swapped-in plan in its slot."""

    def __init__(self, task: Task, node: Node):
        super().__init__()
        self.task = task
        self.node = node


class Interpreter:
    """Executes plan trees on a clock.

    ``Interpreter(clock=VirtualClock(), seed=0)`` for projection and tests;
    ``Interpreter(clock=RealtimeClock(bus_time, rate_hint=speed))`` for execution, driven by
    :meth:`run_forever` on its own thread while the bus binding calls :meth:`post`.

    It implements :class:`~.kernel.Kernel`, the interface the executors, waiters, valves and
    process modules are written against.
    """

    def __init__(
        self,
        clock: Clock | None = None,
        *,
        seed: int = 0,
        fluents: FluentRegistry | None = None,
        library: PlanLibrary | None = None,
        process_modules: ProcessModuleRegistry | None = None,
        state: StateStore | None = None,
        functions: dict[str, Callable[..., Any]] | None = None,
        primitives: dict[str, Callable[..., Any]] | None = None,
        check_plans: bool = True,
    ):
        self.clock = clock if clock is not None else VirtualClock()
        # a projector runs plans the executing controller has checked already: it may skip it
        self.check_plans = check_plans
        self.now = self.clock.now()
        self.rng = random.Random(seed)
        self.fluents = fluents if fluents is not None else FluentRegistry()
        self._pulse_sink = self._pulse  # one bound method for every fluent of this interpreter
        self.fluents.bind_pulse_sink(self._pulse_sink)
        self.library = library if library is not None else PlanLibrary()
        self.process_modules = process_modules if process_modules is not None else ProcessModuleRegistry()
        self.state = state if state is not None else StateStore()
        self.valves = ValveTable(self)
        self.dispatches = 0
        self.errors: list[tuple[float, str]] = []
        self.top_tasks: list[Task] = []
        self._executors: dict[str, Executor] = dict(DEFAULT_EXECUTORS)
        self._functions: dict[str, tuple[Callable[..., Any], bool]] = {}
        for name, fn in _BUILTIN_FUNCTIONS.items():
            self.register_function(name, fn)
        for name, fn in (functions or {}).items():
            self.register_function(name, fn)
        self._primitives: dict[str, Callable[..., Any]] = dict(primitives or {})
        # plan adaptors' methods that failed, per adaptor; told to `on_adaptation_failed` too
        self.adaptation_failures: dict[str, int] = {}
        self.on_adaptation_failed: list[Callable[[str, str, Any], None]] = []
        self._primitives.setdefault("ADAPTATION-FAILED", self._adaptation_failed)
        self._ready: deque[Thread] = deque()
        self._timers: list[tuple[float, int, Thread | TimerHandle]] = []
        self._timer_seq = count()
        self._inbox: deque[tuple[Callable[..., Any], tuple[Any, ...]]] = deque()
        self._pulsed: dict[Fluent, tuple[Any, Any]] = {}
        self._tracers: list[tr.Tracer] = []
        self._n_suspended = 0
        self._parked: list[Thread] = []
        self._current: Thread | None = None
        self._deferred_kills: list[Thread] = []
        self._running = False
        self._owner_ident = threading.get_ident()  # the thread that runs (or last ran) the plans
        self._stop_requested = False
        self._known_cache: Known | None = None
        for module in self.process_modules:
            module.setup(self)

    def _adaptation_failed(self, ctx: Any, adaptor: str, method: str, failure: Any) -> None:
        """A with-plan-adaptor's method failed (it raised, or its revision was refused): the
        plan runs on unrevised."""
        self.adaptation_failures[adaptor] = self.adaptation_failures.get(adaptor, 0) + 1
        reason = getattr(failure, "description", str(failure))
        log.warning("plan adaptor %s: %s failed (%s); the plan is not revised", adaptor, method, reason)
        self.errors.append((self.now, f"plan adaptor {adaptor}: {method} failed: {reason}"))
        for hook in list(self.on_adaptation_failed):
            hook(adaptor, method, failure)

    # ------------------------------------------------------------------ registration
    def register_function(self, name: str, fn: Callable[..., Any], lifted: bool = True) -> None:
        """Make ``fn`` callable from plans as ``fcall(name, ...)``.

        A *lifted* function applied to fluents yields a fluent network that follows them; an
        unlifted one (e.g. a function that itself builds a fluent, like FACING-DIR?) gets its
        arguments as they are.
        """
        self._functions[name] = (fn, lifted)

    def register_primitive(self, name: str, fn: Callable[..., Any]) -> None:
        """Make ``fn(ctx, *args, **kwargs)`` callable from plans as ``prim(name, ...)``.

        Primitives are instantaneous; anything that takes time is a process module.
        """
        self._primitives[name] = fn

    def register_process_module(self, module: ProcessModule) -> None:
        """Add (or replace) a process module; plans call it by ``module.name``."""
        self.process_modules.register(module)
        module.setup(self)

    def register_executor(self, kind: str, executor: Executor) -> None:
        """Teach this interpreter a new node kind (a generator ``executor(ip, task)``)."""
        self._executors[kind] = executor

    def add_tracer(self, tracer: tr.Tracer) -> None:
        self._tracers.append(tracer)

    def remove_tracer(self, tracer: tr.Tracer) -> None:
        self._tracers.remove(tracer)

    def primitive(self, name: str) -> Callable[..., Any]:
        fn = self._primitives.get(name)
        if fn is None:
            raise PlanFailure(Failure(":unknown-primitive", {"name": name}))
        return fn

    def function(self, name: str) -> tuple[Callable[..., Any], bool]:
        entry = self._functions.get(name)
        if entry is None:
            raise PlanFailure(Failure(":unknown-function", {"name": name}))
        return entry

    # ------------------------------------------------------------------ expressions and scope
    def evaluate(self, task: Task | None, x: Any) -> Any:
        """Evaluate a node argument: expressions become fluents or values, constants stay."""
        if type(x) in _PLAIN:
            return x
        if isinstance(x, Expr):
            return x.evaluate(self, task)
        if type(x) is tuple:
            return tuple(self.evaluate(task, e) for e in x)
        return x

    def value(self, x: Any) -> Any:
        """Current value of an evaluated argument (fluents are read, tuples element-wise)."""
        if isinstance(x, Fluent):
            return x.peek()
        if type(x) is tuple:
            return tuple(self.value(e) for e in x)
        return x

    def value_of(self, task: Task | None, x: Any) -> Any:
        if type(x) in _PLAIN:
            return x
        return self.value(self.evaluate(task, x))

    def fluent_of(self, task: Task | None, x: Any) -> Fluent:
        """The argument as a fluent (a constant becomes an unnamed constant fluent)."""
        r = self.evaluate(task, x)
        return r if isinstance(r, Fluent) else Fluent(None, r)

    def truth(self, task: Task | None, x: Any) -> bool:
        return truthy(self.value_of(task, x))

    def lookup(self, task: Task | None, name: str) -> Fluent:
        """Resolve a fluent name: local fluents of the task and its ancestors, then globals."""
        t = task
        while t is not None:
            env = t.env
            if env is not None and name in env:
                return env[name]
            t = t.parent
        fluent = self.fluents.get(name)
        if fluent is None:
            raise PlanFailure(
                Failure(":unknown-fluent", {"name": name}, path=task.path if task is not None else None)
            )
        return fluent

    def read_state(self, key: Any, default: Any = None) -> Any:
        return self.state.get(key, default)

    def new_fluent(self, name: str | None, value: Any = None) -> Fluent:
        """A fluent owned by this interpreter (its pulses last one cycle)."""
        fluent = Fluent(name, value)
        fluent._pulse_sink = self._pulse_sink
        return fluent

    def fluent(self, name: str, value: Any = None) -> Fluent:
        """The global fluent ``name``, created with ``value`` if it does not exist yet."""
        return self.fluents.get_or_create(name, value)

    # ------------------------------------------------------------------ pulses and posts
    def _pulse(self, fluent: Fluent, value: Any) -> None:
        if fluent not in self._pulsed:
            self._pulsed[fluent] = (fluent.peek(), value)
        else:
            self._pulsed[fluent] = (self._pulsed[fluent][0], value)
        fluent.force(value)

    def _end_pulses(self) -> None:
        pulsed = list(self._pulsed.items())
        self._pulsed.clear()
        for fluent, (old, pulsed_value) in pulsed:
            if fluent.peek() is pulsed_value:
                fluent.set(old)

    def post(self, fn: Callable[..., Any], *args: Any) -> None:
        """Thread-safe: run ``fn(*args)`` on the interpreter thread at the start of the next cycle."""
        with self.clock.condition:
            self._inbox.append((fn, args))
            self.clock.condition.notify_all()

    call_soon_threadsafe = post

    def set_fluent_threadsafe(self, fluent: Fluent | str, value: Any) -> None:
        """Thread-safe fluent update (by fluent or global name)."""
        self.post(self._set_named, fluent, value)

    def _set_named(self, fluent: Fluent | str, value: Any) -> None:
        (self.fluent(fluent) if isinstance(fluent, str) else fluent).set(value)

    def in_interpreter_thread(self) -> bool:
        """True when called from the thread that runs the interpreter (the one that created it
        until it first runs)."""
        return self._owner_ident == threading.get_ident()

    def stop(self) -> None:
        """Thread-safe: make :meth:`run_forever` (or any run) return after the current cycle."""

        def request() -> None:
            self._stop_requested = True

        self.post(request)

    def _process_inbox(self) -> None:
        inbox = self._inbox
        while inbox:
            fn, args = inbox.popleft()
            try:
                fn(*args)
            except Exception as error:  # bad input from the bus must not kill the controller
                self.errors.append((self.now, repr(error)))
                log.exception("posted callable %r failed", fn)

    def _has_work(self) -> bool:
        return bool(self._inbox)

    # ------------------------------------------------------------------ timers
    def add_timer(self, when: float, target: Thread | TimerHandle) -> None:
        """At sim time ``when``, wake ``target`` (a thread) or run it (a timer handle)."""
        heappush(self._timers, (when, next(self._timer_seq), target))

    def call_at(self, when: float, fn: Callable[..., Any], *args: Any) -> TimerHandle:
        """Run ``fn(*args)`` on the interpreter thread when the clock reaches ``when``."""
        handle = TimerHandle(when, fn, args)
        heappush(self._timers, (when, next(self._timer_seq), handle))  # (add_timer inlined)
        return handle

    def call_later(self, delay: float, fn: Callable[..., Any], *args: Any) -> TimerHandle:
        return self.call_at(self.now + delay, fn, *args)

    def next_due(self) -> float | None:
        """When the next timer falls due (cancelled ones dropped); None if none is set. A
        projector asks it to know how long the world's state stays as it is."""
        timers = self._timers
        while timers and isinstance(timers[0][2], TimerHandle) and timers[0][2].cancelled:
            heappop(timers)
        return timers[0][0] if timers else None

    def pending(self, upto: float) -> bool:
        """Whether running until ``upto`` would do anything: a thread ready, work posted, a
        pulse to end or a timer due by then. A projector asks before each step, most of which
        find the interpreter idle."""
        if self._ready or self._inbox or self._pulsed:
            return True
        timers = self._timers
        return bool(timers) and timers[0][0] <= upto

    def _fire_due(self, upto: float) -> None:
        timers = self._timers
        while timers and timers[0][0] <= upto:
            target = heappop(timers)[2]
            if isinstance(target, Thread):
                self.wake(target)
            elif not target.cancelled:
                target.fn(*target.args)

    # ------------------------------------------------------------------ threads
    def wake(self, th: Thread) -> None:
        """Put ``th`` on the ready queue (no-op if it is queued, done or parked)."""
        if th.queued or th.done or th.parked:
            return
        th.queued = True
        self._ready.append(th)

    def spawn_thread(
        self, node: Node, parent: Task | None, slot: int, on_end: Callable[[Task], None] | None
    ) -> Task:
        """Start ``node`` as child ``slot`` of ``parent`` in a thread of its own (parallel
        branches); ``on_end(task)`` is called when the thread ends. Not checked: use
        :meth:`spawn` for new plans."""
        th = Thread(on_end)
        task = Task(node, parent, slot, th)
        th.task = task
        th.gen = self._execute(task)
        if parent is not None:
            if parent.children is None:
                parent.children = {}
            parent.children[slot] = task
        th.queued = True  # wake(th) inlined: a new thread is neither queued, done nor parked
        self._ready.append(th)
        return task

    def spawn_detached(self, parent: Task, slot: int, node: Node) -> Task:
        """A child task with a thread of its own that outlives its parent (cleanups)."""
        owner = parent.thread
        return self.spawn_thread(node, parent, slot, lambda _task: self.wake(owner))

    def _step(self, th: Thread) -> None:
        previous = self._current
        self._current = th
        self.dispatches += 1
        finished = False
        try:
            exc = th.pending_throw
            if exc is None:
                th.gen.send(None)
            else:
                th.pending_throw = None
                target = exc.task if isinstance(exc, _Replace) else None
                if target is not None and (target.done or target.thread is not th):
                    th.gen.send(None)
                else:
                    th.gen.throw(exc)
        except (StopIteration, PlanFailure, GeneratorExit):
            finished = True
        finally:
            self._current = previous
        if finished:
            th.done = True
            if th.on_end is not None:
                th.on_end(th.task)
        if previous is None and self._deferred_kills:
            kills, self._deferred_kills = self._deferred_kills, []
            for victim in kills:
                self.kill(victim)

    def kill(self, th: Thread) -> None:
        """Evaporate a thread: close its generator so every ``finally`` on its stack runs."""
        if th.done:
            return
        if th is self._current:  # cannot close a running generator: stop it at its next task
            th.doomed = True
            self._deferred_kills.append(th)
            return
        th.done = True
        try:
            th.gen.close()
        finally:
            task = th.task
            if not task.done:
                self._end(task, EVAPORATED)
            if th.on_end is not None:
                th.on_end(task)

    def _blocked(self, th: Thread) -> bool:
        t: Task | None = th.current or th.task
        while t is not None:
            if t.suspended:
                return True
            t = t.parent
        return False

    def _drain(self) -> None:
        ready = self._ready
        while True:
            while ready:
                th = ready.popleft()
                th.queued = False
                if th.done:
                    continue
                if self._n_suspended and self._blocked(th):
                    th.parked = True
                    self._parked.append(th)
                    continue
                self._step(th)
            if self._inbox:
                self._process_inbox()
                continue
            if self._pulsed:
                self._end_pulses()
                continue
            return

    # ------------------------------------------------------------------ task lifecycle
    def _execute(self, task: Task) -> Generator[None, None, Any]:
        executor = self._executors.get(task.node.kind)
        if executor is None:
            raise ValueError(f"no executor for plan node kind {task.node.kind!r}")
        th = task.thread
        if th.doomed:
            self._end(task, EVAPORATED)
            raise GeneratorExit
        previous = th.current
        th.current = task
        task.status = RUNNING
        if task._status_fluent is not None:
            task._status_fluent.set(RUNNING)
        task.started_at = self.now
        if self._tracers:
            self._trace(tr.START, task)
        replacement = None
        try:
            result = yield from executor(self, task)
        except PlanFailure as pf:
            if pf.failure.path is None:
                pf.failure.path = task.path
            self._end(task, FAILED, None, pf.failure)
            raise
        except _Replace as replace:
            self._end(task, EVAPORATED)
            if replace.task is not task:
                raise
            replacement = replace.node
        except GeneratorExit:
            self._end(task, EVAPORATED)
            raise
        except Exception as error:
            self._end(task, FAILED, None, Failure(":internal-error", {"error": repr(error)}, task.path))
            raise
        finally:
            th.current = previous
        if replacement is not None:  # a swapped-in plan takes this task's slot
            parent = task.parent
            assert parent is not None  # swap_plan never replaces a top-level task
            return (yield from self.run_child(parent, task.slot, replacement))
        self._end(task, SUCCEEDED, result)
        return result

    def _end(
        self, task: Task, status: TaskStatus, result: Any = None, failure: Failure | None = None
    ) -> None:
        task.status = status
        if task._status_fluent is not None:
            task._status_fluent.set(status)
        task.result = result
        task.failure = failure
        task.ended_at = self.now
        if task.suspended:
            self._n_suspended -= task.suspended
            task.suspended = 0
        if self._tracers:
            self._trace(tr.END, task)

    def run_child(self, parent: Task, slot: int, node: Node) -> Generator[None, None, Any]:
        """Run ``node`` as child ``slot`` of ``parent`` inline: ``yield from ip.run_child(...)``."""
        task = Task(node, parent, slot, parent.thread)
        children = parent.children
        if children is None:
            parent.children = children = {}
        children[slot] = task
        return self._execute(task)

    def _trace(self, kind: str, task: Task) -> None:
        event = tr.TraceEvent(self.now, kind, task)
        for tracer in self._tracers:
            tracer(event)

    # ------------------------------------------------------------------ public task control
    def spawn(self, plan: Node, name: str = "TOP") -> Task:
        """Start ``plan`` as a new top-level task (it runs when the interpreter runs).

        Raises :class:`~.checks.PlanCheckError` (a ``ValueError``) if the plan refers to a fluent,
        primitive, process module or function that is not defined (:mod:`.checks`): register
        them before spawning.
        """
        node = plan if plan.kind == "top-level" else top_level(name, plan)
        self.check_plan(node)
        task = self.spawn_thread(node, None, 0, self._top_ended)
        self.top_tasks.append(task)
        return task

    def _known(self) -> Known:
        """What is defined, for :mod:`.checks` (the registries themselves, so it stays current)."""
        known = self._known_cache
        if (
            known is None
            or known.fluents is not self.fluents
            or known.process_modules is not self.process_modules
        ):
            known = self._known_cache = Known(
                self.fluents,
                self._primitives,
                self.process_modules,
                self._functions,
                self._executors,
                DEFAULT_EXECUTORS,
                self._at_location_scope,
            )
        return known

    def _at_location_scope(self, node: Node) -> frozenset[str]:
        """The local fluents the plan library's at-location schema binds around the body."""
        body = node.children[0]
        schema = self.library.at_location_plan(node.args[0], body, node.get("priority", 0))
        return declared_names(schema, stop=body)

    def check_plan(self, plan: Node, where: Task | None = None, path: Iterable[int] = ()) -> None:
        """Raise :class:`~.checks.PlanCheckError` if ``plan`` refers to fluents, primitives,
        process modules, functions or constructs that are not defined (:mod:`.checks`).

        ``where`` and ``path``: the plan is to be installed at node ``path`` below the running task
        ``where`` (:meth:`swap_plan`), so the local fluents bound there count as defined. Done by
        :meth:`spawn` and :meth:`swap_plan` themselves.
        """
        if not self.check_plans:
            return
        problems = find_problems(plan, self._known())
        if not problems:
            return
        if where is None:
            raise PlanCheckError(f"plan {root_label(plan)}", problems, lambda p: format_path(plan, p))
        path = tuple(path)
        if any(p.kind in ("fluent", "process module") for p in problems):  # the running plan's
            problems = find_problems(plan, self._known(), install_context(where, path, self._known()))
            if not problems:  # constructs around the install point bind them or catch their failure
                return
        parts = install_labels(where, path, task_path_labels(where))
        what = f"the plan swapped in at {format_code_path(parts)}"
        raise PlanCheckError(what, problems, located(parts, plan))

    def _top_ended(self, task: Task) -> None:
        if task in self.top_tasks:
            self.top_tasks.remove(task)

    def evaporate(self, task: Task) -> None:
        """Deactivate a running top-level task (or a parallel branch): its subtree evaporates."""
        if task.done:
            return
        if task.thread.task is not task:
            raise ValueError(
                "only tasks with their own thread (top-level tasks, parallel branches) "
                "can be evaporated from outside; swap_plan replaces inline subplans"
            )
        self.kill(task.thread)

    def suspend(self, task: Task) -> None:
        """Suspend ``task``'s subtree until a matching :meth:`resume` (suspensions nest)."""
        if task.done:
            return
        task.suspended += 1
        self._n_suspended += 1
        if task.suspended == 1:
            task._set_status(SUSPENDED)
            if self._tracers:
                self._trace(tr.SUSPEND, task)

    def resume(self, task: Task) -> None:
        if task.done or task.suspended == 0:
            return
        task.suspended -= 1
        self._n_suspended -= 1
        if task.suspended == 0:
            task._set_status(RUNNING)
            if self._tracers:
                self._trace(tr.RESUME, task)
        parked, self._parked = self._parked, []
        for th in parked:
            th.parked = False
            if not th.done:
                if self._n_suspended and self._blocked(th):
                    th.parked = True
                    self._parked.append(th)
                else:
                    self.wake(th)

    # ------------------------------------------------------------------ plan swapping
    def swap_plan(self, where: Task, new_node: Node, path: Iterable[int] = ()) -> Task | None:
        """Install ``new_node`` at ``path`` (node path relative to ``where``'s node).

        * The subplan is running: its task is evaporated and ``new_node`` started in its slot
          (restartable plans then skip what they already did). Inline subplans are replaced when
          their thread next runs if that thread is the caller's own or is suspended.
        * Not started yet: only the plan is rewritten; the new subplan runs when its turn comes.
        * Finished: the plan is rewritten; a finished branch of a parallel construct that is
          still running is started again with the new plan.

        Ancestors' nodes are updated so that ``where.root.node`` prints the current plan.
        Returns the new task if one was started at once. Raises
        :class:`~.checks.PlanCheckError` (a ``ValueError``), changing nothing, if ``new_node``
        refers to names that are not defined there (see :meth:`spawn`).
        """
        rest = tuple(path)
        self.check_plan(new_node, where, rest)
        target = where
        while rest:
            child = target.children.get(rest[0]) if target.children else None
            if child is None:
                break
            target, rest = child, rest[1:]
        if rest:
            self._set_task_node(target, replace_at(target.node, rest, new_node))
            return None
        return self._replace_task(target, new_node)

    def _set_task_node(self, task: Task, node: Node) -> None:
        while True:
            task.node = node
            parent = task.parent
            if parent is None:
                return
            if task.slot == REDUCTION:
                parent.ext = node
                return
            node = parent.node.with_child(task.slot, node)
            task = parent

    def _replace_task(self, task: Task, node: Node) -> Task | None:
        parent = task.parent
        if parent is None:
            raise ValueError("the top-level task cannot be swapped; swap its plan at path (0,)")
        if task.slot == REDUCTION:
            parent.ext = node
        else:
            self._set_task_node(parent, parent.node.with_child(task.slot, node))
        if self._tracers:
            self._trace(tr.SWAP, task)
        group = task.group
        if group is not None:
            if group.closed or parent.done:
                return None
            return group.replace(task.slot, node)
        if task.done:
            return None
        th = task.thread
        if th.task is task:
            raise ValueError("detached tasks (cleanups) cannot be swapped")
        replace = _Replace(task, node)
        pending = th.pending_throw
        if isinstance(pending, _Replace) and pending.task in task.ancestors():
            return None
        if th is self._current or th.parked or self._blocked(th):
            th.pending_throw = replace
            self.wake(th)
            return None
        th.pending_throw = replace
        self._step(th)
        return parent.children.get(task.slot) if parent.children else None

    def swap_named(self, where: Task, name: str, new_body: Node) -> Task | None:
        """Install ``new_body`` as the body of the first subplan named ``name`` under ``where``."""
        path = find_named(where.node, name)
        if path is None:
            raise KeyError(f"no subplan named {name!r} under {where}")
        return self.swap_plan(where, new_body, path + (0,))

    # ------------------------------------------------------------------ running
    def _enter(self) -> None:
        if self._running:
            raise RuntimeError("the interpreter is already running")
        self._running = True
        self._owner_ident = threading.get_ident()
        self._refresh_now()

    def _refresh_now(self) -> None:
        now = self.clock.now()
        if now > self.now:
            self.now = now

    def _exit(self) -> None:
        self._running = False

    def _run(self, done: Callable[[], bool] | None, until: float | None) -> bool:
        clock = self.clock
        virtual = clock.virtual
        has_work = self._has_work
        self._enter()
        try:
            while True:
                self._drain()
                if done is not None and done():
                    return True
                if self._stop_requested:
                    self._stop_requested = False
                    return False
                timers = self._timers
                t_next = timers[0][0] if timers else None
                if until is not None and (t_next is None or t_next > until):
                    if self.now >= until:
                        return False
                    deadline: float | None = until
                else:
                    deadline = t_next
                if deadline is None and virtual:
                    return False
                clock.wait(deadline, has_work)
                now = clock.now()  # (_refresh_now inlined: once per timer)
                if now > self.now:
                    self.now = now
                if t_next is not None and self.now >= t_next:
                    self._fire_due(self.now)
        finally:
            self._exit()

    def run_until_complete(self, plan: Node | Task, timeout: float | None = None) -> Task:
        """Run until ``plan`` (a node, spawned here, or a task) has ended; return its task.

        On a virtual clock, raises :class:`Stalled` if nothing is left that could end it.
        ``timeout`` (sim seconds) returns the still-running task instead.
        """
        task = self.spawn(plan) if isinstance(plan, Node) else plan
        self._refresh_now()
        until = None if timeout is None else self.now + timeout
        finished = self._run(lambda: task.done, until)
        if not finished and not task.done and self.clock.virtual and until is None:
            raise Stalled(
                f"nothing can happen any more but {task} is still running; waiting: "
                + "; ".join(self.describe_waiting(task))
            )
        return task

    def run_until(self, when: float) -> None:
        """Run until the clock reaches ``when`` (everything due at ``when`` included)."""
        self._run(None, when)

    def run_for(self, seconds: float) -> None:
        self._refresh_now()
        self._run(None, self.now + seconds)

    def run_forever(self) -> None:
        """Run until :meth:`stop` (realtime use: call from the interpreter's own thread)."""
        self._run(None, None)

    def step(self) -> bool:
        """Do one unit of work: one thread dispatch, posted inputs, a pulse reset, or advance the
        clock to the next timer. Returns False when there is nothing to do at all."""
        self._enter()
        try:
            if self._ready:
                th = self._ready.popleft()
                th.queued = False
                if not th.done:
                    if self._n_suspended and self._blocked(th):
                        th.parked = True
                        self._parked.append(th)
                    else:
                        self._step(th)
                return True
            if self._inbox:
                self._process_inbox()
                return True
            if self._pulsed:
                self._end_pulses()
                return True
            if not self._timers:
                return False
            t_next = self._timers[0][0]
            self.clock.wait(t_next, self._has_work)
            self._refresh_now()
            if self.now >= t_next:
                self._fire_due(self.now)
            return True
        finally:
            self._exit()

    # ------------------------------------------------------------------ introspection
    def describe_waiting(self, task: Task) -> list[str]:
        """The running leaves under ``task``: what the plan is blocked on."""
        out = []
        for t in [task, *task.descendants()]:
            if t.done:
                continue
            if not any(not c.done for c in (t.children or {}).values()):
                out.append(f"{format_node_head(t.node)} at {format_task_path(t)}")
        return out

    def find_task(self, name: str, root: Task | None = None) -> Task | None:
        """The most recent task of the subplan named ``name`` (running ones first)."""
        roots = [root] if root is not None else list(self.top_tasks)
        found = [t for r in roots for t in [r, *r.descendants()] if t.node.name == name]
        running = [t for t in found if not t.done]
        if running:
            return running[-1]
        return found[-1] if found else None


_BUILTIN_FUNCTIONS: dict[str, Callable[..., Any]] = {
    "REMAINDER": operator.mod,
    "ABS": abs,
    "MIN": min,
    "MAX": max,
    "LENGTH": len,
}
