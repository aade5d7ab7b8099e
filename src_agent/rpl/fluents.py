"""Fluents: program variables that signal changes of their values (book 2.3.2, Fig. 2.11).

Why this shape:

* A :class:`Fluent` holds a value and a set of *waiters* (callbacks). ``set`` notifies them only
  when the value changes; ``pulse`` always notifies, so a waiter sees a pulse even when the value
  returns at once (no missed pulses). Waiters never run plan code: the interpreter's waiters just
  latch what they saw and put the waiting thread on the ready queue. Nothing polls.
* Fluent networks (digital circuits such as ``(ROBOT_Y > 7.8) & (ROBOT_Y < 13.3)``) are
  :class:`DerivedFluent` objects built by Python operators, :func:`fl_apply` or
  :func:`fl_distance`. A change propagates through the network in topological order (by level),
  so every derived fluent is recomputed once, after all of its inputs: no glitches that could
  wake a ``wait_for`` on a transient value.
* Inputs reference their dependents through weak references: a network that nobody holds any
  more (its wait ended) is garbage, and its inputs forget it.
* A pulse is "true for one interpreter cycle": fluents created by an interpreter get a
  *pulse sink* that resets them at the end of the current cycle; a free-standing fluent resets
  immediately after notifying.
* Fluents print as their names, derived fluents as their expressions.
"""

from __future__ import annotations

import heapq
import math
import operator
import weakref
from collections.abc import Callable, Iterator
from itertools import count
from typing import Any

Waiter = Callable[["Fluent"], None]


def truthy(value: Any) -> bool:
    """RPL truth: ``None`` (unknown) and false values are false."""
    return value is not None and bool(value)


def _same(a: Any, b: Any) -> bool:
    if a is b:
        return True
    if type(a) is not type(b):
        return False
    try:
        return bool(a == b)
    except Exception:  # values without a scalar equality (arrays): treat as changed
        return False


def _none2(fn: Callable[[Any, Any], Any]) -> Callable[[Any, Any], Any]:
    def op(a: Any, b: Any) -> Any:
        return None if a is None or b is None else fn(a, b)

    return op


def _none1(fn: Callable[[Any], Any]) -> Callable[[Any], Any]:
    def op(a: Any) -> Any:
        return None if a is None else fn(a)

    return op


def _and(*args: Any) -> bool:
    return all(truthy(a) for a in args)


def _or(*args: Any) -> bool:
    return any(truthy(a) for a in args)


def _distance(*xs: Any) -> Any:
    if any(x is None for x in xs):
        return None
    half = len(xs) // 2
    return math.dist(xs[:half], xs[half:])


#: Operator table shared by fluent networks and plan expressions (None means "unknown").
OPS: dict[str, Callable[..., Any]] = {
    ">": _none2(operator.gt),
    "<": _none2(operator.lt),
    ">=": _none2(operator.ge),
    "<=": _none2(operator.le),
    "+": _none2(operator.add),
    "-": _none2(operator.sub),
    "*": _none2(operator.mul),
    "/": _none2(operator.truediv),
    "mod": _none2(operator.mod),
    "=": operator.eq,
    "/=": operator.ne,
    "and": _and,
    "or": _or,
    "not": lambda a: not truthy(a),
    "neg": _none1(operator.neg),
    "abs": _none1(abs),
    "distance": _distance,
}


def format_value(value: Any) -> str:
    """Print a constant the way plans print it (symbols bare, tuples as lists)."""
    if isinstance(value, Fluent):
        return str(value)
    if value is True:
        return "true"
    if value is False:
        return "false"
    if value is None:
        return "nil"
    if isinstance(value, str):
        return value if value and not any(c.isspace() or c in '()"' for c in value) else f'"{value}"'
    if isinstance(value, (tuple, list)):
        return "(" + " ".join(format_value(v) for v in value) + ")"
    return repr(value)


class Fluent:
    """A named value that notifies waiters and dependent networks when it changes.

    ``bool(fluent)`` is an error on purpose: use ``.value`` for the current value, ``& | ~`` to
    build networks, and ``wait_for`` to wait. ``==`` is identity (fluents are dict keys); use
    :meth:`eq` / :meth:`ne` for comparison networks.
    """

    __slots__ = ("name", "_value", "_waiters", "_deps", "_pulse_sink", "level", "__weakref__")

    def __init__(self, name: str | None = None, value: Any = None):
        self.name = name
        self._value = value
        self._waiters: dict[Waiter, None] | None = None
        self._deps: dict[int, weakref.ref[DerivedFluent]] | None = None
        self._pulse_sink: Callable[[Fluent, Any], None] | None = None
        self.level = 0

    @property
    def value(self) -> Any:
        """The current value."""
        return self._value

    def peek(self) -> Any:
        """The current value, read without any side effect: nothing is registered or woken.

        ``.value`` is the same today; the runtime (waiters, the interpreter, executors) reads with
        ``peek`` so that it stays side-effect free whatever ``.value`` may do in the future.
        """
        return self._value

    def set(self, value: Any) -> None:
        """Assign ``value``; waiters and dependents are notified if it differs from the old one."""
        old = self._value
        if old is value or (type(old) is type(value) and _same(old, value)):
            return
        self._value = value
        self._changed()

    def pulse(self, value: Any = True) -> None:
        """Set ``value`` for one interpreter cycle, then restore the previous value.

        Every waiter is notified even if the value already was ``value``.
        """
        if self._pulse_sink is not None:
            self._pulse_sink(self, value)
            return
        old = self._value
        self.force(value)
        self.set(old)

    def force(self, value: Any) -> None:
        """Assign and notify unconditionally (used by pulses)."""
        self._value = value
        self._changed()

    def add_waiter(self, waiter: Waiter) -> None:
        """Call ``waiter(fluent)`` after every change until removed."""
        if self._waiters is None:
            self._waiters = {}
        self._waiters[waiter] = None

    def remove_waiter(self, waiter: Waiter) -> None:
        if self._waiters:
            self._waiters.pop(waiter, None)

    @property
    def n_waiters(self) -> int:
        return len(self._waiters) if self._waiters else 0

    @property
    def n_dependents(self) -> int:
        """Live derived fluents that read this one (dead networks do not count)."""
        n = 0
        for r in (self._deps or {}).values():
            if r() is not None:
                n += 1
        return n

    def _changed(self) -> None:
        waiters = self._waiters
        if waiters:
            for waiter in tuple(waiters):
                waiter(self)
        if self._deps:
            _propagate(self)

    def _add_dependent(self, dependent: DerivedFluent) -> None:
        if self._deps is None:
            self._deps = {}
        deps = self._deps
        key = id(dependent)

        def forget(
            ref: weakref.ref[DerivedFluent],
            deps: dict[int, weakref.ref[DerivedFluent]] = deps,
            key: int = key,
        ) -> None:
            if deps.get(key) is ref:
                del deps[key]

        deps[key] = weakref.ref(dependent, forget)

    def __bool__(self) -> bool:
        raise TypeError(f"fluent {self} has no truth value: use .value, & | ~, or wait_for")

    def __str__(self) -> str:
        return self.name if self.name is not None else format_value(self._value)

    def __repr__(self) -> str:
        return f"<{type(self).__name__} {self} = {self._value!r}>"

    # ---- network construction --------------------------------------------------------------
    def eq(self, other: Any) -> DerivedFluent:
        return DerivedFluent(OPS["="], (self, other), op="=")

    def ne(self, other: Any) -> DerivedFluent:
        return DerivedFluent(OPS["/="], (self, other), op="/=")

    def __invert__(self) -> DerivedFluent:
        return DerivedFluent(OPS["not"], (self,), op="not")

    def __neg__(self) -> DerivedFluent:
        return DerivedFluent(OPS["neg"], (self,), op="-")

    def __abs__(self) -> DerivedFluent:
        return DerivedFluent(OPS["abs"], (self,), op="abs")


def _binary(op: str, reflected: bool = False) -> Callable[[Fluent, Any], DerivedFluent]:
    fn = OPS[op]
    if reflected:

        def method(self: Fluent, other: Any) -> DerivedFluent:
            return DerivedFluent(fn, (other, self), op=op)
    else:

        def method(self: Fluent, other: Any) -> DerivedFluent:
            return DerivedFluent(fn, (self, other), op=op)

    return method


for _dunder, _op in (
    ("gt", ">"),
    ("lt", "<"),
    ("ge", ">="),
    ("le", "<="),
    ("add", "+"),
    ("sub", "-"),
    ("mul", "*"),
    ("truediv", "/"),
    ("mod", "mod"),
    ("and", "and"),
    ("or", "or"),
):
    setattr(Fluent, f"__{_dunder}__", _binary(_op))
for _dunder, _op in (
    ("radd", "+"),
    ("rsub", "-"),
    ("rmul", "*"),
    ("rtruediv", "/"),
    ("rmod", "mod"),
    ("rand", "and"),
    ("ror", "or"),
):
    setattr(Fluent, f"__{_dunder}__", _binary(_op, reflected=True))
del _dunder, _op


class DerivedFluent(Fluent):
    """A fluent computed from other fluents (and constants) by a function.

    It holds its inputs strongly and is held by them weakly, so the network lives exactly as
    long as somebody holds its output.
    """

    __slots__ = ("fn", "inputs", "op", "label", "none_passthrough", "_fluent_slots")

    def __init__(
        self,
        fn: Callable[..., Any],
        inputs: tuple[Any, ...],
        *,
        op: str | None = None,
        name: str | None = None,
        label: str | None = None,
        none_passthrough: bool = False,
    ):
        super().__init__(name)
        self.fn = fn
        self.label = label
        self.inputs = tuple(inputs)
        self.op = op if op is not None else getattr(fn, "__name__", "fn")
        self.none_passthrough = none_passthrough
        level = 0
        for source in self.inputs:
            if isinstance(source, Fluent):
                level = max(level, source.level)
                source._add_dependent(self)
        self.level = level + 1
        # where the inputs that are fluents are (the others are constants): read at every change
        self._fluent_slots = tuple(i for i, source in enumerate(self.inputs) if isinstance(source, Fluent))
        self._value = self._compute()

    def _compute(self) -> Any:
        args = list(self.inputs)
        for i in self._fluent_slots:
            args[i] = args[i]._value
        if self.none_passthrough:
            for a in args:
                if a is None:
                    return None
        return self.fn(*args)

    def set(self, value: Any) -> None:
        raise TypeError(f"derived fluent {self} is computed from its inputs and cannot be set")

    def force(self, value: Any) -> None:
        raise TypeError(f"derived fluent {self} is computed from its inputs and cannot be set")

    def _recompute(self) -> bool:
        value = self._compute()
        old = self._value
        if old is value or (type(old) is type(value) and _same(old, value)):
            return False
        self._value = value
        return True

    def __str__(self) -> str:
        if self.name is not None:
            return self.name
        if self.label is not None:
            return self.label
        return "(" + " ".join([self.op, *(format_value(s) for s in self.inputs)]) + ")"


def _propagate(source: Fluent) -> None:
    """Recompute the dependents of ``source`` level by level; notify those that changed."""
    heap: list[tuple[int, int, DerivedFluent]] = []
    tie = count()
    _push_dependents(source, heap, tie)
    seen: set[Fluent] = set()
    while heap:
        _, _, dependent = heapq.heappop(heap)
        if dependent in seen:
            continue
        seen.add(dependent)
        if dependent._recompute():
            waiters = dependent._waiters
            if waiters:
                for waiter in tuple(waiters):
                    waiter(dependent)
            if dependent._deps:
                _push_dependents(dependent, heap, tie)


def _push_dependents(fluent: Fluent, heap: list[tuple[int, int, DerivedFluent]], tie: count[int]) -> None:
    """Queue the live dependents of ``fluent`` by level (a module function, not a closure made
    at every change: every ROBOT-X/-Y update propagates)."""
    for ref in tuple((fluent._deps or {}).values()):
        dependent = ref()
        if dependent is not None:
            heapq.heappush(heap, (dependent.level, next(tie), dependent))


def fl_apply(
    fn: Callable[..., Any], *inputs: Any, name: str | None = None, none_passthrough: bool = True
) -> DerivedFluent:
    """A fluent that is ``fn(*values of inputs)`` and follows its inputs.

    With ``none_passthrough`` (default) the result is ``None`` while any input is unknown.
    """
    return DerivedFluent(fn, inputs, name=name, none_passthrough=none_passthrough)


def fl_distance(p: tuple[Any, ...], q: tuple[Any, ...], *, name: str | None = None) -> DerivedFluent:
    """Euclidean distance between two points whose coordinates are fluents or numbers."""
    if len(p) != len(q):
        raise ValueError("points of different dimension")
    label = f"(distance {format_value(tuple(p))} {format_value(tuple(q))})"
    return DerivedFluent(OPS["distance"], (*p, *q), op="distance", label=label, name=name)


def fl_and(*inputs: Any) -> DerivedFluent:
    """N-ary conjunction network."""
    return DerivedFluent(OPS["and"], inputs, op="and")


def fl_or(*inputs: Any) -> DerivedFluent:
    """N-ary disjunction network."""
    return DerivedFluent(OPS["or"], inputs, op="or")


class FluentRegistry:
    """The global fluents of one controller, by name (ROBOT-X, POS-ACCURACY, NEW-EMAIL?, ...).

    The fluent table writes into it, plans refer to its fluents by name. Fluents created here
    pulse for one interpreter cycle once an interpreter has bound its pulse sink.
    """

    def __init__(self) -> None:
        self._fluents: dict[str, Fluent] = {}
        self._pulse_sink: Callable[[Fluent, Any], None] | None = None

    def bind_pulse_sink(self, sink: Callable[[Fluent, Any], None]) -> None:
        self._pulse_sink = sink
        for fluent in self._fluents.values():
            fluent._pulse_sink = sink

    def create(self, name: str, value: Any = None) -> Fluent:
        if name in self._fluents:
            raise KeyError(f"fluent {name} already exists")
        fluent = Fluent(name, value)
        return self.add(fluent)

    def add(self, fluent: Fluent) -> Fluent:
        if fluent.name is None:
            raise ValueError("only named fluents can be registered")
        self._fluents[fluent.name] = fluent
        if self._pulse_sink is not None and not isinstance(fluent, DerivedFluent):
            fluent._pulse_sink = self._pulse_sink
        return fluent

    def get_or_create(self, name: str, value: Any = None) -> Fluent:
        fluent = self._fluents.get(name)
        return fluent if fluent is not None else self.create(name, value)

    def get(self, name: str, default: Fluent | None = None) -> Fluent | None:
        return self._fluents.get(name, default)

    def __getitem__(self, name: str) -> Fluent:
        return self._fluents[name]

    def __contains__(self, name: object) -> bool:
        return name in self._fluents

    def __iter__(self) -> Iterator[str]:
        return iter(self._fluents)

    def __len__(self) -> int:
        return len(self._fluents)

    def snapshot(self) -> dict[str, Any]:
        """Name → current value (for ``rhino fluents``)."""
        return {name: f.value for name, f in self._fluents.items()}
