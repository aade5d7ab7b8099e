"""The scheduler's records: threads of control and timer handles (data only, no behaviour).

A :class:`Thread` is a generator stack executing one task and its inline descendants; the
interpreter creates, wakes, steps and kills threads (:class:`~.kernel.Kernel`), everything else
treats them as opaque handles (``task.thread``) to pass back to it. A :class:`TimerHandle` is a
callback scheduled on the interpreter's clock (``call_at`` / ``call_later``).
"""

from __future__ import annotations

from collections.abc import Callable, Generator
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from .tasks import Task


class Thread:
    """A thread of control: a generator stack executing ``task`` and its inline descendants.

    ``gen`` and ``task`` are set by the interpreter right after creation (a task needs its
    thread and the thread its task).
    """

    __slots__ = ("gen", "task", "current", "queued", "done", "on_end", "pending_throw", "parked", "doomed")

    gen: Generator[None, None, Any]
    task: Task

    def __init__(self, on_end: Callable[[Task], None] | None):
        self.current: Task | None = None
        self.queued = False
        self.done = False
        self.on_end = on_end
        self.pending_throw: BaseException | None = None
        self.parked = False
        self.doomed = False  # evaporated while running: start no further task


class TimerHandle:
    """A callback scheduled on the interpreter's clock; ``cancel()`` drops it."""

    __slots__ = ("time", "fn", "args", "cancelled")

    def __init__(self, time: float, fn: Callable[..., Any], args: tuple[Any, ...]):
        self.time = time
        self.fn = fn
        self.args = args
        self.cancelled = False

    def cancel(self) -> None:
        self.cancelled = True
