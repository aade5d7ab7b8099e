"""RUNTIME-PLAN: execution-time planning as a process module (book §3.1.3, Figs. 3.5 and 3.6).

"Planning processes behave like sensing routines": the module is activated with a planning task
— a `CourierSnapshot`, the plan and the belief state it is to be debugged for — and updates
three fluents of the courier's belief set while it works:

    BEST-PLAN      the best plan found so far (a `Debugging`: the constraints PPSD adds and why)
    BETTER-PLAN?   pulsed when that plan is better than the one running
    DONE?          false while the planner looks, true when it has finished

The plan swaps the better plan in by itself: the courier's adaptor
``(with-plan-adaptor RUNTIME-PLAN BETTER-PLAN? :tactical (SWAP-BEST-PLAN) ...)``. One round runs
at a time; of the tasks given meanwhile only the newest waits (the others were for situations
that have passed), and the answer of every round that finishes is news.

The projections run in a worker process of their own (`PlanningWorker`), never on the
interpreter's: a debugging round of a second or more then cannot delay the plan loop (on a
thread it would, holding the interpreter's GIL). The worker is spawned, not forked (the SRC
process runs zenoh's threads), once, and is handed the map description at its start.
"""

from __future__ import annotations

import multiprocessing
import os
import random
import signal
import threading
from concurrent.futures import Future
from itertools import count
from multiprocessing.connection import Connection
from typing import Any

from maps.satd import SatdMap
from src_agent.beliefs import BEST_PLAN, BETTER_PLAN
from src_agent.beliefs import PLANNING_DONE as DONE
from src_agent.knowledge import MapKnowledge
from src_agent.projection.ppsd import SAMPLES, Debugging, ppsd
from src_agent.projection.routes import routes_for
from src_agent.rpl import Activation, ProcessModule
from src_agent.search.places import add_viewpoints
from src_agent.snapshot import CourierSnapshot

Job = tuple[int, CourierSnapshot, int, int]  # id, task, seed, samples
NICE = 5  # the worker's niceness above the SRC's


def _plan(km: MapKnowledge, job: Job) -> tuple[bool, Any]:
    _, snap, seed, samples = job
    try:
        return True, ppsd(snap, km, random.Random(seed), samples)
    except Exception as error:  # a bad task is an answer, never the worker's end
        return False, f"{type(error).__name__}: {error}"


def _serve(conn: Connection, description: dict[str, Any]) -> None:
    """The worker process: PPSD rounds, one at a time, until the pipe closes."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the SRC stops it (a ^C goes to the group)
    os.nice(NICE)  # deliberation yields to the control loops of the modules on a busy machine
    km = MapKnowledge(description)
    add_viewpoints(km, SatdMap.load(km.name))  # a search plan's alternative viewpoints are places
    routes_for(km.name).warm([(p.x, p.y) for p in km.places.values()])
    while True:
        try:
            job = conn.recv()
        except (EOFError, OSError):
            return
        conn.send(_plan(km, job))


class PlanningWorker:
    """PPSD rounds in a spawned worker process (`process=False`: on a thread of this process,
    for comparison in `bench/courier.py`). One round at a time; of the tasks that come while it
    runs only the newest waits (`submit` cancels the future of the one it replaces): a task
    for a situation that has passed is not worth the worker's time."""

    def __init__(self, description: dict[str, Any], process: bool = True) -> None:
        self._ids = count(1)
        self._cond = threading.Condition()
        self._waiting: tuple[Job, Future[Debugging]] | None = None
        self._closed = False
        self._proc: Any = None
        if process:
            ctx = multiprocessing.get_context("spawn")
            self._conn, child = ctx.Pipe()
            self._proc = ctx.Process(
                target=_serve, args=(child, description), name="runtime-plan", daemon=True
            )
            self._proc.start()
            child.close()
        else:
            self._km = MapKnowledge(description)
            add_viewpoints(self._km, SatdMap.load(self._km.name))
        self._runner = threading.Thread(target=self._run, name="runtime-plan", daemon=True)
        self._runner.start()

    def submit(self, snap: CourierSnapshot, seed: int, samples: int = SAMPLES) -> Future[Debugging]:
        future: Future[Debugging] = Future()
        with self._cond:
            if self._closed:
                raise RuntimeError("the planning worker is closed")
            if self._waiting is not None:
                self._waiting[1].cancel()  # superseded before it started
            self._waiting = ((next(self._ids), snap, seed, samples), future)
            self._cond.notify()
        return future

    def _run(self) -> None:
        while True:
            with self._cond:
                self._cond.wait_for(lambda: self._waiting is not None or self._closed)
                if self._closed:
                    break
                assert self._waiting is not None
                (job, future), self._waiting = self._waiting, None
            if not future.set_running_or_notify_cancel():
                continue
            if self._proc is None:
                ok, value = _plan(self._km, job)
            else:
                try:
                    self._conn.send(job)
                    ok, value = self._conn.recv()
                except (EOFError, OSError):
                    future.set_exception(RuntimeError("the planning worker process ended"))
                    break
            if ok:
                future.set_result(value)
            else:
                future.set_exception(RuntimeError(value))
        with self._cond:  # closed, or the worker is gone: nothing waiting will be planned
            self._closed = True
            if self._waiting is not None:
                self._waiting[1].cancel()
                self._waiting = None

    def close(self) -> None:
        """Stop at once (SIGTERM of the SRC: no round is waited for)."""
        with self._cond:
            self._closed = True
            self._cond.notify()
        if self._proc is not None:
            self._proc.terminate()
            self._proc.join(1.0)
            self._conn.close()


class RuntimePlan(ProcessModule):
    """RUNTIME-PLAN. `activation.params`: {"task": CourierSnapshot, "seed": int}. Tasks are
    planned one after the other; one given while another is planned waits, and is superseded
    (its activation fails with :superseded) by a newer one that comes before it started. Every
    round that finishes is news: BEST-PLAN, BETTER-PLAN? if it revised the plan."""

    def __init__(self, worker: PlanningWorker, samples: int = SAMPLES) -> None:
        super().__init__("RUNTIME-PLAN")
        self.worker, self.samples = worker, samples
        self.started = self.rounds = self.failures = 0  # tasks given, rounds finished, failed

    def activate(self, activation: Activation) -> None:
        ip = self._kernel()
        self.started += 1
        ip.fluents[DONE].set(False)
        future = self.worker.submit(
            activation.params["task"], int(activation.params.get("seed", 0)), self.samples
        )
        activation.handle = future
        future.add_done_callback(lambda f: ip.post(self._finished, activation, f))

    def deactivate(self, activation: Activation) -> None:
        activation.handle.cancel()  # not started yet: never planned; running: its answer is dropped
        self._idle_unless(activation)

    def _finished(self, activation: Activation, future: Future[Debugging]) -> None:
        if not activation.active:
            return  # deactivated
        ip = self._kernel()
        if future.cancelled():
            activation.fail(":superseded", module=self.name)
        elif future.exception() is not None:
            self.rounds += 1
            self.failures += 1
            activation.fail(":planning-failed", error=str(future.exception()))
        else:
            self.rounds += 1
            best = future.result()
            ip.fluents[BEST_PLAN].set(best)
            if best.revisions:
                ip.fluents[BETTER_PLAN].pulse()
            activation.succeed(best)
        self._idle_unless(activation)

    def _idle_unless(self, ended: Activation) -> None:
        """DONE?: no task left to plan."""
        if all(a is ended for a in self.active):
            self._kernel().fluents[DONE].set(True)
