"""Tasks: the running instances of plan nodes (CRAM's task layer, separate from the walker).

Each node that runs becomes a :class:`Task` with a status, a result or the
:class:`~.failures.Failure` that ended it, and a code path: the tuple of child slots from the
top-level task down (printable in the book's notation with
:func:`~.printer.format_task_path`). Tasks form a tree that mirrors the plan; a loop keeps only
its latest iteration, so long-running controllers do not grow without bound.

A task's status is also available as a fluent (:attr:`Task.status_fluent`, created on first
use), so plans and monitors can wait on it.
"""

from __future__ import annotations

from collections.abc import Iterator
from enum import StrEnum
from typing import TYPE_CHECKING, Any

from .fluents import Fluent

if TYPE_CHECKING:
    from .failures import Failure
    from .nodes import Node
    from .sync import Group
    from .threads import Thread


class TaskStatus(StrEnum):
    CREATED = "created"
    RUNNING = "running"
    SUSPENDED = "suspended"
    SUCCEEDED = "succeeded"
    FAILED = "failed"
    EVAPORATED = "evaporated"

    def __str__(self) -> str:
        return self.value


CREATED = TaskStatus.CREATED
RUNNING = TaskStatus.RUNNING
SUSPENDED = TaskStatus.SUSPENDED
SUCCEEDED = TaskStatus.SUCCEEDED
FAILED = TaskStatus.FAILED
EVAPORATED = TaskStatus.EVAPORATED
ENDED = frozenset((SUCCEEDED, FAILED, EVAPORATED))


class Task:
    """A node being (or having been) executed.

    ``slot`` is the index of the node among its parent's children (or ``REDUCTION``); ``env``
    holds local fluents; ``ext`` is per-construct state (order scope, reduction record);
    ``suspended`` counts the suspensions currently applied to this task.
    """

    __slots__ = (
        "node",
        "parent",
        "slot",
        "status",
        "result",
        "failure",
        "children",
        "thread",
        "env",
        "ext",
        "iteration",
        "suspended",
        "group",
        "reported",
        "started_at",
        "ended_at",
        "_status_fluent",
    )

    def __init__(self, node: Node, parent: Task | None, slot: int, thread: Thread):
        self.node = node
        self.parent = parent
        self.slot = slot
        self.thread = thread
        self.status = CREATED
        self.result: Any = None
        self.failure: Failure | None = None
        self.children: dict[int, Task] | None = None
        self.env: dict[str, Fluent] | None = None
        self.ext: Any = None
        self.iteration = 0
        self.suspended = 0
        self.group: Group | None = None
        self.reported = False
        self.started_at: float | None = None
        self.ended_at: float | None = None
        self._status_fluent: Fluent | None = None

    @property
    def done(self) -> bool:
        return self.status in ENDED

    @property
    def path(self) -> tuple[int, ...]:
        """Child slots from the top-level task down to this task."""
        slots = []
        task = self
        while task.parent is not None:
            slots.append(task.slot)
            task = task.parent
        return tuple(reversed(slots))

    @property
    def root(self) -> Task:
        task = self
        while task.parent is not None:
            task = task.parent
        return task

    @property
    def status_fluent(self) -> Fluent:
        """A fluent that always holds this task's status."""
        if self._status_fluent is None:
            self._status_fluent = Fluent(f"STATUS{self.path}", self.status)
        return self._status_fluent

    def _set_status(self, status: TaskStatus) -> None:
        self.status = status
        if self._status_fluent is not None:
            self._status_fluent.set(status)

    def ancestors(self) -> Iterator[Task]:
        task = self.parent
        while task is not None:
            yield task
            task = task.parent

    def descendants(self) -> Iterator[Task]:
        """All tasks below this one that are still recorded (depth first)."""
        for child in (self.children or {}).values():
            yield child
            yield from child.descendants()

    def __repr__(self) -> str:
        label = self.node.name or self.node.kind
        return f"<Task {label} {self.status.value} path={self.path}>"
