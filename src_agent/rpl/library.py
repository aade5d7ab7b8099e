"""The plan library: goal patterns → plan schemata (book 3.3: "reduce achieve g p").

Plans say *what* they want – ``achieve(("LOC", "ROBOT", (x, y)))`` – and the library says *how*:
an entry is a goal kind (achieve / perceive / maintain), a goal pattern with ``?variables`` and
a builder that turns the bindings into a plan node. The interpreter reduces a goal when its task
starts; the reduced plan becomes the goal task's child, so the task tree keeps the purpose of
every subplan visible (transparency). Entries are tried newest first, so a more specific plan
registered later overrides a general one.

The library also holds the schema of the at-location construct (book 3.3.2): own WHEELS, achieve
the location, perform the body, and start over after an interruption.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from .expr import ref
from .failures import Failure, PlanFailure
from .nodes import (
    Node,
    achieve,
    derived_plan,
    loop,
    pursue,
    seq,
    set_fluent,
    wait_for,
    with_local_fluents,
    with_valve,
)
from .query import unify

Builder = Callable[..., Node]


@dataclass(frozen=True)
class LibraryEntry:
    kind: str
    pattern: Any
    builder: Builder
    name: str


class PlanLibrary:
    """Goal → plan schemata. ``builder(**bindings)`` gets the variables without their ``?``."""

    def __init__(self) -> None:
        self._entries: list[LibraryEntry] = []

    def register(self, kind: str, pattern: Any, builder: Builder, name: str | None = None) -> None:
        if kind not in ("achieve", "perceive", "maintain"):
            raise ValueError(f"unknown goal kind {kind!r}")
        self._entries.append(LibraryEntry(kind, pattern, builder, name or getattr(builder, "__name__", kind)))

    def entries(self) -> list[LibraryEntry]:
        return list(self._entries)

    def lookup(self, kind: str, goal: Any) -> tuple[LibraryEntry, dict[str, Any]] | None:
        for entry in reversed(self._entries):
            if entry.kind == kind:
                bindings = unify(entry.pattern, goal)
                if bindings is not None:
                    return entry, bindings
        return None

    def reduce(self, kind: str, goal: Any) -> Node:
        """The plan for ``kind goal``; fails with ``:no-plan-for-goal`` if there is none."""
        found = self.lookup(kind, goal)
        if found is None:
            raise PlanFailure(Failure(":no-plan-for-goal", {"kind": kind, "goal": goal}))
        entry, bindings = found
        node = entry.builder(**{k[1:]: v for k, v in bindings.items()})
        if not isinstance(node, Node):
            raise PlanFailure(Failure(":not-a-plan", {"entry": entry.name, "value": repr(node)}))
        return node

    def at_location_plan(self, loc: Any, body: Node, priority: int = 0) -> Node:
        """The reduction of ``at_location(loc, body)``."""
        return at_location_schema(loc, body, priority)


def at_location_schema(loc: Any, body: Node, priority: int = 0) -> Node:
    """with valve WHEELS: loop { pursue: wait for interrupted? |
    seq(achieve LOC(ROBOT, loc), body, done <- true) } until done.

    ``pursue`` rather than try-in-parallel, so that a failing body fails the at-location instead
    of waiting for an interruption that may never come. Built once per place, body and
    priority (`derived_plan`): every at-location that runs is reduced to it.
    """
    if type(loc) is not str or type(priority) is not int:  # (a place name, as plans give it)
        return _at_location_schema(loc, body, priority)
    return derived_plan(
        ("at-location", loc, priority), (body,), lambda: _at_location_schema(loc, body, priority)
    )


def _at_location_schema(loc: Any, body: Node, priority: int) -> Node:
    interrupted, done = "at-location-interrupted?", "at-location-done?"
    return with_local_fluents(
        [(interrupted, False), (done, False)],
        with_valve(
            "WHEELS",
            loop(
                pursue(
                    wait_for(ref(interrupted)),
                    seq(achieve(("LOC", "ROBOT", loc)), body, set_fluent(done, True)),
                ),
                until=ref(done),
            ),
            priority=priority,
            interrupted=interrupted,
        ),
    )
