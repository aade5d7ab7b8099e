"""Tracing: one hook on every construct, for logging, the event trace and tests.

The interpreter calls each tracer with a :class:`TraceEvent` when a task starts, ends, is
suspended or resumed, and when a plan is swapped into it. :class:`EventTrace` is a ready-made
tracer that keeps the events and prints them with the book's code paths.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING

from .printer import format_task_path

if TYPE_CHECKING:
    from .tasks import Task

#: Kinds of trace events.
START, END, SUSPEND, RESUME, SWAP = "start", "end", "suspend", "resume", "swap"

Tracer = Callable[["TraceEvent"], None]


@dataclass(frozen=True)
class TraceEvent:
    time: float
    kind: str
    task: Task

    def __str__(self) -> str:
        node = self.task.node
        label = node.kind if node.name is None else f"{node.kind} {node.name}"
        status = f" {self.task.status.value}" if self.kind == END else ""
        failure = f" {self.task.failure}" if self.kind == END and self.task.failure else ""
        return f"{self.time:10.3f} {self.kind:<7} {label}{status}{failure}  {format_task_path(self.task)}"


class EventTrace:
    """A tracer that records events, optionally only of some node kinds."""

    def __init__(self, kinds: set[str] | None = None):
        self.kinds = kinds
        self.events: list[TraceEvent] = []

    def __call__(self, event: TraceEvent) -> None:
        if self.kinds is None or event.task.node.kind in self.kinds:
            self.events.append(event)

    def of(self, kind: str) -> list[TraceEvent]:
        return [e for e in self.events if e.kind == kind]

    def lines(self) -> list[str]:
        return [str(e) for e in self.events]
