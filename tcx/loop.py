"""The module's own event loop: where every callback of a module runs.

Zenoh delivers samples on its own threads; the bus only hands them to this loop (`post`, or
`post_latest` for sensor streams where the newest sample wins), so no module code ever blocks
a zenoh thread. Timers run on wall time; the loop sleeps until the next timer or posted event
— no polling.

The hand-off is the hot path of every sample (bench/bus.py): a post appends to a deque and
wakes the loop only when it sleeps, by releasing a plain lock the loop blocks on. A
`threading.Condition` costs about twice as much per wake-up (a waiter lock allocated per wait,
and a woken loop that first blocks again on the condition's own lock while the poster still
holds it). `post(fn, *args)` takes the arguments along, so a caller need not allocate a
closure per sample.
"""

from __future__ import annotations

import heapq
import itertools
import logging
import math
import threading
import time
from collections import deque
from collections.abc import Callable
from typing import Any

log = logging.getLogger(__name__)
MAX_DELAY = 1e7  # wall s (about 4 months): a longer delay (or NaN) is scheduled this far out


def _delay(delay: float) -> float:
    """A delay the loop can wait for: negative → now, NaN or huge → MAX_DELAY."""
    return min(max(0.0, delay), MAX_DELAY) if not math.isnan(delay) else MAX_DELAY


class Timer:
    """A handle to a scheduled call; `cancel()` stops it (and its repetitions)."""

    __slots__ = ("when", "period", "fn", "cancelled")

    def __init__(self, when: float, period: float | None, fn: Callable[[], Any]) -> None:
        self.when, self.period, self.fn, self.cancelled = when, period, fn, False

    def cancel(self) -> None:
        self.cancelled = True


class EventLoop:
    def __init__(self, name: str = "loop") -> None:
        self.name = name
        self._lock = threading.Lock()  # guards `_latest` and `_timers` (the deque needs none)
        self._wake = threading.Lock()  # held while nobody has woken the loop; released to wake it
        self._wake.acquire()
        self._sleeping = False  # the loop is about to block (or blocks) on `_wake`
        self._fifo: deque[tuple[Callable[..., Any], tuple[Any, ...]]] = deque()
        self._latest: dict[Any, tuple[Callable[..., Any], tuple[Any, ...]]] = {}
        self._timers: list[tuple[float, int, Timer]] = []
        self._seq = itertools.count()
        self._stopping = False
        self.errors = 0

    # ------------------------------------------------------------ thread-safe entry points
    def post(self, fn: Callable[..., Any], *args: Any) -> None:
        """Run `fn(*args)` on the loop, after everything posted before it."""
        self._fifo.append((fn, args))
        if self._sleeping:  # `_wakeup`, inlined: this is every sample's path
            self._sleeping = False
            try:
                self._wake.release()
            except RuntimeError:  # another thread woke it first
                pass

    def post_latest(self, slot: Any, fn: Callable[..., Any], *args: Any) -> None:
        """Queue `fn(*args)` under `slot`, replacing an earlier one not yet run (a ring of size 1)."""
        with self._lock:
            self._latest[slot] = (fn, args)
        if self._sleeping:
            self._wakeup()

    def call_later(self, delay: float, fn: Callable[[], Any]) -> Timer:
        return self._add(Timer(time.monotonic() + _delay(delay), None, fn))

    def call_every(self, period: float, fn: Callable[[], Any], first: float | None = None) -> Timer:
        if not (math.isfinite(period) and period > 0):
            raise ValueError(f"a timer's period must be a positive number of seconds, not {period!r}")
        return self._add(Timer(time.monotonic() + _delay(period if first is None else first), period, fn))

    def stop(self) -> None:
        self._stopping = True
        self._wakeup()

    @property
    def stopping(self) -> bool:
        return self._stopping

    def _add(self, timer: Timer) -> Timer:
        with self._lock:
            heapq.heappush(self._timers, (timer.when, next(self._seq), timer))
        if self._sleeping:
            self._wakeup()  # it may sleep until a later timer
        return timer

    def _wakeup(self) -> None:
        self._sleeping = False
        try:
            self._wake.release()
        except RuntimeError:  # another thread woke it first
            pass

    # ------------------------------------------------------------ the loop
    def run(self) -> None:
        """Run until `stop`: each round the posts waiting (not those they post), then the
        newest of each slot, then the timers due."""
        fifo = self._fifo
        while True:
            if not fifo and not self._latest and not self._stopping:
                self._sleep()
            if self._stopping:
                return
            for _ in range(len(fifo)):
                fn, args = fifo.popleft()
                self._run_one(fn, args)
            if self._latest or self._timers:
                for fn, args in self._take_latest_and_due():
                    self._run_one(fn, args)

    def _run_one(self, fn: Callable[..., Any], args: tuple[Any, ...]) -> None:
        try:
            fn(*args)
        except Exception:  # a bug in one handler must not take the module down
            self.errors += 1
            log.exception("%s: handler failed", self.name)

    def _take_latest_and_due(self) -> list[tuple[Callable[..., Any], tuple[Any, ...]]]:
        with self._lock:
            batch = list(self._latest.values())
            self._latest.clear()
            now = time.monotonic()
            while self._timers and self._timers[0][0] <= now:
                _, _, timer = heapq.heappop(self._timers)
                if timer.cancelled:
                    continue
                batch.append((timer.fn, ()))
                if timer.period is not None:
                    timer.when = max(timer.when + timer.period, now)
                    heapq.heappush(self._timers, (timer.when, next(self._seq), timer))
        return batch

    def _sleep(self) -> None:
        """Block until a post, a stop or the next timer. Announce the sleep first, then look at
        the queues again: a poster appends first, then looks at `_sleeping`, so one of the two
        sees the other and no wake-up is lost."""
        with self._lock:
            timeout = self._timers[0][0] - time.monotonic() if self._timers else None
        if timeout is not None and timeout <= 0:
            return
        self._sleeping = True
        if not self._fifo and not self._latest and not self._stopping:
            self._wake.acquire(True, -1 if timeout is None else min(timeout, threading.TIMEOUT_MAX))
        self._sleeping = False
