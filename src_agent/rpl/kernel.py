"""The kernel interface: what the rest of the runtime needs from the interpreter.

Construct executors (``executors.py``), waiters and parallel groups (``sync.py``), valves,
process modules and revision helpers (``transform.py``) are written against these
protocols, never against :class:`~.interpreter.Interpreter` itself, and use only its public
members. The interpreter implements them; that is the whole dependency: the helpers import
this module, the interpreter imports the helpers, and nothing imports the interpreter back.

* :class:`Scope` – what evaluating a plan expression needs (``expr.py``): resolve a fluent
  name (local fluents of the task and its ancestors first, then the globals), call a
  registered function, read the execution state.
* :class:`Kernel` – a scope plus the scheduler: the clock (``now``, timers, ``post``), threads
  of control (wake, spawn, kill; see :mod:`~.threads`), inline children (``run_child``),
  suspension and plan swapping, and the controller's registries.

This module is a leaf: it imports nothing from the runtime except for type checking.
"""

from __future__ import annotations

from collections.abc import Callable, Generator, Iterable
from typing import TYPE_CHECKING, Any, Protocol, runtime_checkable

if TYPE_CHECKING:
    import random

    from .fluents import Fluent, FluentRegistry
    from .library import PlanLibrary
    from .nodes import Node
    from .process_modules import ProcessModuleRegistry
    from .state import StateStore
    from .tasks import Task
    from .threads import Thread, TimerHandle
    from .valves import ValveTable


@runtime_checkable
class Scope(Protocol):
    """What expression evaluation needs from the interpreter."""

    def evaluate(self, task: Task | None, x: Any) -> Any:
        """A node argument evaluated: expressions become fluents (networks) or values."""
        ...

    def value(self, x: Any) -> Any:
        """The current value of an evaluated argument (fluents read, tuples element-wise)."""
        ...

    def lookup(self, task: Task | None, name: str) -> Fluent:
        """The fluent ``name`` as seen from ``task``: its and its ancestors' local fluents, then
        the globals; fails with ``:unknown-fluent``."""
        ...

    def function(self, name: str) -> tuple[Callable[..., Any], bool]:
        """The function registered as ``name`` and whether it is lifted."""
        ...

    def read_state(self, key: Any, default: Any = None) -> Any:
        """The execution state recorded under ``key``."""
        ...


@runtime_checkable
class Kernel(Scope, Protocol):
    """The interpreter as the runtime's helpers see it.

    Only the interpreter's own thread may call these (other threads: ``post`` only).
    """

    # ---- the controller's state and registries ----------------------------------------------
    @property
    def now(self) -> float:
        """The interpreter's clock, in sim seconds."""
        ...

    @property
    def dispatches(self) -> int:
        """Threads dispatched so far (a loop whose body never waited yields once)."""
        ...

    @property
    def rng(self) -> random.Random:
        """The interpreter's seeded random generator (reproducible projections)."""
        ...

    @property
    def fluents(self) -> FluentRegistry: ...

    @property
    def library(self) -> PlanLibrary: ...

    @property
    def process_modules(self) -> ProcessModuleRegistry: ...

    @property
    def state(self) -> StateStore: ...

    @property
    def valves(self) -> ValveTable: ...

    # ---- threads of control -------------------------------------------------------------------
    def wake(self, thread: Thread) -> None:
        """Put ``thread`` on the ready queue (no-op if queued, done or parked)."""
        ...

    def spawn_thread(
        self, node: Node, parent: Task | None, slot: int, on_end: Callable[[Task], None] | None
    ) -> Task:
        """Start ``node`` as child ``slot`` of ``parent`` in a thread of its own; ``on_end(task)``
        is called when that thread ends. The thread runs when the scheduler next gets to it."""
        ...

    def spawn_detached(self, parent: Task, slot: int, node: Node) -> Task:
        """A child with a thread of its own that outlives its parent (cleanups)."""
        ...

    def kill(self, thread: Thread) -> None:
        """Evaporate ``thread``: close its generator so every ``finally`` on its stack runs."""
        ...

    def run_child(self, parent: Task, slot: int, node: Node) -> Generator[None, None, Any]:
        """Run ``node`` as child ``slot`` of ``parent`` inline: ``yield from kernel.run_child(...)``."""
        ...

    def suspend(self, task: Task) -> None: ...

    def resume(self, task: Task) -> None: ...

    def swap_plan(self, where: Task, new_node: Node, path: Iterable[int] = ()) -> Task | None:
        """Install ``new_node`` at ``path`` below ``where`` (see ``Interpreter.swap_plan``)."""
        ...

    def check_plan(self, plan: Node, where: Task | None = None, path: Iterable[int] = ()) -> None:
        """Raise ``PlanCheckError`` (a ``ValueError``) if ``plan`` refers to undefined names
        (see ``checks.py``); ``where``/``path``: where in a running plan it is to be installed."""
        ...

    # ---- time -----------------------------------------------------------------------------
    def add_timer(self, when: float, target: Thread | TimerHandle) -> None:
        """At sim time ``when``, wake ``target`` (a thread) or run it (a timer handle)."""
        ...

    def call_at(self, when: float, fn: Callable[..., Any], *args: Any) -> TimerHandle: ...

    def call_later(self, delay: float, fn: Callable[..., Any], *args: Any) -> TimerHandle: ...

    def post(self, fn: Callable[..., Any], *args: Any) -> None:
        """Thread-safe: run ``fn(*args)`` on the interpreter thread at the start of the next cycle."""
        ...

    def in_interpreter_thread(self) -> bool: ...

    # ---- values and fluents ---------------------------------------------------------------
    def value_of(self, task: Task | None, x: Any) -> Any:
        """The current value of node argument ``x``."""
        ...

    def fluent_of(self, task: Task | None, x: Any) -> Fluent:
        """Node argument ``x`` as a fluent (a constant becomes a constant fluent)."""
        ...

    def truth(self, task: Task | None, x: Any) -> bool: ...

    def new_fluent(self, name: str | None, value: Any = None) -> Fluent:
        """A fluent owned by the interpreter (its pulses last one cycle)."""
        ...

    def fluent(self, name: str, value: Any = None) -> Fluent:
        """The global fluent ``name``, created with ``value`` if it does not exist yet."""
        ...

    def primitive(self, name: str) -> Callable[..., Any]:
        """The primitive registered as ``name``; fails with ``:unknown-primitive``."""
        ...
