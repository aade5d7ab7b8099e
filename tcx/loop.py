"""The module's own event loop: where every callback of a module runs.

Zenoh delivers samples on its own threads; the bus only hands them to this loop (`post`, or
`post_latest` for sensor streams where the newest sample wins), so no module code ever blocks
a zenoh thread. Timers run on wall time; the loop sleeps on a condition variable until the
next timer or posted event — no polling.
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
        self._cv = threading.Condition()
        self._fifo: deque[Callable[[], Any]] = deque()
        self._latest: dict[Any, Callable[[], Any]] = {}
        self._timers: list[tuple[float, int, Timer]] = []
        self._seq = itertools.count()
        self._stopping = False
        self.errors = 0

    # ------------------------------------------------------------ thread-safe entry points
    def post(self, fn: Callable[[], Any]) -> None:
        with self._cv:
            self._fifo.append(fn)
            self._cv.notify()

    def post_latest(self, slot: Any, fn: Callable[[], Any]) -> None:
        """Queue `fn` under `slot`, replacing an earlier one not yet run (a ring of size 1)."""
        with self._cv:
            self._latest[slot] = fn
            self._cv.notify()

    def call_later(self, delay: float, fn: Callable[[], Any]) -> Timer:
        return self._add(Timer(time.monotonic() + _delay(delay), None, fn))

    def call_every(self, period: float, fn: Callable[[], Any], first: float | None = None) -> Timer:
        if not (math.isfinite(period) and period > 0):
            raise ValueError(f"a timer's period must be a positive number of seconds, not {period!r}")
        return self._add(Timer(time.monotonic() + _delay(period if first is None else first), period, fn))

    def stop(self) -> None:
        with self._cv:
            self._stopping = True
            self._cv.notify()

    @property
    def stopping(self) -> bool:
        return self._stopping

    def _add(self, timer: Timer) -> Timer:
        with self._cv:
            heapq.heappush(self._timers, (timer.when, next(self._seq), timer))
            self._cv.notify()
        return timer

    # ------------------------------------------------------------ the loop
    def run(self) -> None:
        while True:
            batch: list[Callable[[], Any]] = []
            with self._cv:
                while not self._stopping and not self._fifo and not self._latest and not self._due():
                    timeout = self._timers[0][0] - time.monotonic() if self._timers else None
                    self._cv.wait(None if timeout is None else min(timeout, threading.TIMEOUT_MAX))
                if self._stopping:
                    return
                batch.extend(self._fifo)
                self._fifo.clear()
                batch.extend(self._latest.values())
                self._latest.clear()
                now = time.monotonic()
                while self._timers and self._timers[0][0] <= now:
                    _, _, timer = heapq.heappop(self._timers)
                    if timer.cancelled:
                        continue
                    batch.append(timer.fn)
                    if timer.period is not None:
                        timer.when = max(timer.when + timer.period, now)
                        heapq.heappush(self._timers, (timer.when, next(self._seq), timer))
            for fn in batch:
                self._run_one(fn)

    def _due(self) -> bool:
        return bool(self._timers) and self._timers[0][0] <= time.monotonic()

    def _run_one(self, fn: Callable[[], Any]) -> None:
        try:
            fn()
        except Exception:  # a bug in one handler must not take the module down
            self.errors += 1
            log.exception("%s: handler failed", self.name)
