"""Synchronisation helpers shared by the interpreter and the construct executors.

* :class:`LatchWaiter` – what ``wait_for`` registers on a fluent: it remembers the first true
  value it is notified of and wakes the waiting thread. Because it latches, a pulse that is reset
  in the same instant still completes the wait, and a wake that arrives while the task is
  suspended survives until it resumes.
* :class:`TriggerWaiter` – what ``whenever`` registers: a sticky "became true" flag.
* :class:`WakeWaiter` – wakes on any change (process-module calls watching an activation).
* :class:`Group` – the children of a parallel construct (par, try-in-parallel, pursue,
  with-policy, plan): one thread per child, completion events queued for the owner, and
  replacement of a child by a swapped-in plan.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from .fluents import Fluent

if TYPE_CHECKING:
    from .kernel import Kernel
    from .nodes import Node
    from .tasks import Task
    from .threads import Thread

UNSET: Any = object()


class LatchWaiter:
    """Fluent waiter that latches the first true value and wakes ``thread``."""

    __slots__ = ("ip", "thread", "value")

    def __init__(self, ip: Kernel, thread: Thread):
        self.ip = ip
        self.thread = thread
        self.value: Any = UNSET

    def __call__(self, fluent: Fluent) -> None:
        if self.value is UNSET:
            value = fluent.peek()  # (truthy() inlined: a waiter runs at every change)
            if value is not None and value:
                self.value = value
                self.ip.wake(self.thread)


class TriggerWaiter:
    """Fluent waiter that sets ``fired`` whenever the fluent is notified with a true value."""

    __slots__ = ("ip", "thread", "fired")

    def __init__(self, ip: Kernel, thread: Thread):
        self.ip = ip
        self.thread = thread
        self.fired = False

    def __call__(self, fluent: Fluent) -> None:
        value = fluent.peek()  # (truthy() inlined: a waiter runs at every change)
        if value is not None and value:
            self.fired = True
            self.ip.wake(self.thread)


class WakeWaiter:
    """Fluent waiter that wakes ``thread`` on every change (the thread re-checks what it needs)."""

    __slots__ = ("ip", "thread")

    def __init__(self, ip: Kernel, thread: Thread):
        self.ip = ip
        self.thread = thread

    def __call__(self, fluent: Fluent) -> None:
        self.ip.wake(self.thread)


class Group:
    """Concurrent children of one owner task, one thread each.

    ``pending`` counts children whose end the owner has not yet taken. The owner loops
    ``take()``/``yield`` and must ``close()`` the group in a ``finally`` so that leaving the
    construct for any reason evaporates the children still running.
    """

    __slots__ = ("ip", "owner", "slots", "events", "pending", "closed", "_on_end")

    def __init__(self, ip: Kernel, owner: Task):
        self.ip = ip
        self.owner = owner
        self.slots: dict[int, Task] = {}
        self.events: list[Task] = []  # (a list: it holds a child or two, a deque's block is 0.5 KiB)
        self.pending = 0
        self.closed = False
        self._on_end = self._ended  # one bound method for all the children

    def spawn(self, slot: int, node: Node) -> Task:
        task = self.ip.spawn_thread(node, self.owner, slot, self._on_end)
        task.group = self
        self.slots[slot] = task
        self.pending += 1
        return task

    def _ended(self, task: Task) -> None:
        if not self.closed and self.slots.get(task.slot) is task:
            self.events.append(task)
            self.ip.wake(self.owner.thread)

    def take(self) -> Task | None:
        """The next child that ended and has not been taken yet, or None."""
        while self.events:
            task = self.events.pop(0)
            if self.slots.get(task.slot) is task and not task.reported:
                task.reported = True
                self.pending -= 1
                return task
        return None

    def replace(self, slot: int, node: Node) -> Task:
        """Run ``node`` in ``slot`` instead of the current child (which is evaporated if running)."""
        old = self.slots.get(slot)
        if old is not None and not old.reported:
            self.pending -= 1
        new = self.spawn(slot, node)
        if old is not None and not old.done:
            self.ip.kill(old.thread)
        return new

    def running(self) -> list[Task]:
        return [t for t in self.slots.values() if not t.done]

    def close(self) -> None:
        self.closed = True
        for task in list(self.slots.values()):
            if not task.done:
                self.ip.kill(task.thread)
