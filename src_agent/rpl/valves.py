"""Valves: named semaphores with priorities and pre-emption (WHEELS, CAMERA, BUTTONS).

Any plan that moves the robot must own WHEELS, one that points the camera CAMERA, and so on
(book 3.2.2, 3.3.2). A request is granted when the valve is free, or at once when the requester
runs inside the holder's own subtree (a navigation plan inside an at-location that already owns
WHEELS). A request with a *strictly higher* priority pre-empts the holder: every
``interrupted`` fluent of the holder's with-valve blocks is set true and the holder's body is
suspended; the holder waits at the head of its priority in the queue, and when the valve comes
back its interrupted fluents are reset and its body resumes – exactly what the interruptible
ACHIEVE(LOC) plan needs to notice the interruption and re-plan from where the robot now is.
Equal priorities queue first come, first served.
"""

from __future__ import annotations

from collections.abc import Generator, Iterator
from typing import TYPE_CHECKING, Any

from .fluents import Fluent

if TYPE_CHECKING:
    from .kernel import Kernel
    from .tasks import Task


class ValveRequest:
    """One with-valve block's claim on a valve."""

    __slots__ = (
        "task",
        "priority",
        "seq",
        "thread",
        "interrupted",
        "granted",
        "preempted",
        "nested",
        "outer",
    )

    def __init__(self, task: Task, priority: int, seq: int, interrupted: Fluent | None):
        self.task = task
        self.priority = priority
        self.seq = seq
        self.thread = task.thread
        self.interrupted = interrupted
        self.granted = False
        self.preempted = False
        self.nested: list[ValveRequest] = []
        self.outer: ValveRequest | None = None


class Valve:
    """A semaphore with a priority queue; ``holder`` is a fluent holding the owning task."""

    def __init__(self, ip: Kernel, name: str):
        self.ip = ip
        self.name = name
        self.owner: ValveRequest | None = None
        self.queue: list[ValveRequest] = []
        self.holder = ip.new_fluent(f"{name}-HOLDER", None)
        self._seq = 0

    def request(self, task: Task, priority: int = 0, interrupted: Fluent | None = None) -> ValveRequest:
        self._seq += 1
        req = ValveRequest(task, priority, self._seq, interrupted)
        owner = self.owner
        if owner is None:
            self._grant(req, wake=False)
        elif owner.task is task or owner.task in task.ancestors():
            req.outer = owner
            req.granted = True
            owner.nested.append(req)
        elif priority > owner.priority:
            self._preempt(owner)
            self._grant(req, wake=False)
        else:
            self.queue.append(req)
        return req

    def release(self, req: ValveRequest) -> None:
        """Give the claim back (granted, waiting or pre-empted – whatever it is now)."""
        if req.outer is not None:
            if req in req.outer.nested:
                req.outer.nested.remove(req)
            return
        if self.owner is req:
            self.owner = None
            self.holder.set(None)
            self._grant_next()
        elif req in self.queue:
            self.queue.remove(req)

    def _preempt(self, owner: ValveRequest) -> None:
        owner.preempted = True
        for r in (owner, *owner.nested):
            if r.interrupted is not None:
                r.interrupted.set(True)
        self.ip.suspend(owner.task)
        self.queue.append(owner)
        self.owner = None

    def _grant(self, req: ValveRequest, wake: bool = True) -> None:
        self.owner = req
        req.granted = True
        self.holder.set(req.task)
        if req.preempted:
            req.preempted = False
            for r in (req, *req.nested):
                if r.interrupted is not None:
                    r.interrupted.set(False)
            self.ip.resume(req.task)
        elif wake:
            self.ip.wake(req.thread)

    def _grant_next(self) -> None:
        if self.queue:
            best = max(self.queue, key=lambda r: (r.priority, -r.seq))
            self.queue.remove(best)
            self._grant(best)


class ValveTable:
    """The valves of one interpreter, created on first use."""

    def __init__(self, ip: Kernel):
        self._ip = ip
        self._valves: dict[str, Valve] = {}

    def get(self, name: str) -> Valve:
        valve = self._valves.get(name)
        if valve is None:
            valve = self._valves[name] = Valve(self._ip, name)
        return valve

    __getitem__ = get

    def __iter__(self) -> Iterator[Valve]:
        return iter(self._valves.values())


def ex_with_valve(ip: Kernel, task: Task) -> Generator[None, None, Any]:
    node = task.node
    valve = ip.valves.get(node.args[0])
    flag = node.get("interrupted")
    interrupted = None
    if flag is not None:
        interrupted = ip.lookup(task, flag) if isinstance(flag, str) else ip.fluent_of(task, flag)
    req = valve.request(task, node.get("priority", 0), interrupted)
    try:
        while not req.granted:
            yield
        return (yield from ip.run_child(task, 0, node.children[0]))
    finally:
        valve.release(req)
