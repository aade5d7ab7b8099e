"""Clocks: the same interpreter runs on virtual time (projection) and on real/bus time (execution).

The interpreter asks its clock two things: ``now()`` and ``wait(deadline, ready)`` – "return when
sim time reaches ``deadline`` (None: no timer pending) or as soon as ``ready()`` is true".
``ready`` reports whether another thread posted work (:meth:`Interpreter.post`), which also
notifies :attr:`Clock.condition`; nothing busy-polls.

* :class:`VirtualClock` jumps straight to the deadline: event-to-event, as fast as the CPU goes,
  deterministic for a seed.
* :class:`RealtimeClock` sleeps on the condition with a timeout of
  ``(deadline - now) / rate_hint`` wall seconds. ``time_source`` gives sim seconds – by default
  wall time scaled by ``rate_hint``; the bus binding passes the world's clock (e.g. a
  :class:`SettableTime` fed by ``rhino/clock`` messages) and calls :meth:`Clock.wake` when the
  time jumps or the speed changes, so waits are recomputed.
"""

from __future__ import annotations

import math
import threading
import time
from collections.abc import Callable


class Clock:
    """Base of interpreter clocks; ``condition`` is shared with the interpreter's post queue."""

    virtual = False

    def __init__(self) -> None:
        self.condition = threading.Condition()

    def now(self) -> float:
        raise NotImplementedError

    def wait(self, deadline: float | None, ready: Callable[[], bool]) -> None:
        raise NotImplementedError

    def wake(self) -> None:
        """Make a pending :meth:`wait` re-check (time source jumped, rate changed, work posted)."""
        with self.condition:
            self.condition.notify_all()


class VirtualClock(Clock):
    """Simulated time that advances only when the interpreter has nothing to do before a timer."""

    virtual = True

    def __init__(self, start: float = 0.0):
        super().__init__()
        self._t = float(start)

    def now(self) -> float:
        return self._t

    def wait(self, deadline: float | None, ready: Callable[[], bool]) -> None:
        if deadline is not None and not ready() and deadline > self._t:
            self._t = deadline


class RealtimeClock(Clock):
    """Wall-clock or bus-clock time; waits block on a condition with a computed timeout."""

    def __init__(self, time_source: Callable[[], float] | None = None, rate_hint: float = 1.0):
        super().__init__()
        if rate_hint <= 0:
            raise ValueError("rate_hint must be positive")
        self.rate_hint = float(rate_hint)
        if time_source is None:
            origin = time.monotonic()

            def time_source() -> float:
                return (time.monotonic() - origin) * self.rate_hint

        self._source: Callable[[], float] = time_source

    def now(self) -> float:
        return self._source()

    def set_rate(self, rate_hint: float) -> None:
        """Tell the clock the current speed ratio (sim seconds per wall second)."""
        if rate_hint <= 0:
            raise ValueError("rate_hint must be positive")
        self.rate_hint = float(rate_hint)
        self.wake()

    def wait(self, deadline: float | None, ready: Callable[[], bool]) -> None:
        with self.condition:
            while not ready():
                if deadline is None:
                    self.condition.wait()
                    continue
                remaining = (deadline - self._source()) / self.rate_hint
                if remaining <= 0:
                    return
                # a deadline further off than the OS can wait: wait as long as it can, then look again;
                # a NaN deadline never comes (the plan is woken by posted work only)
                self.condition.wait(None if math.isnan(remaining) else min(remaining, threading.TIMEOUT_MAX))


class SettableTime:
    """A sim-time source fed from outside (the bus clock), interpolated between updates.

    ``set(t)`` may be called from any thread; between updates the time advances at ``rate``
    sim seconds per wall second, so deadlines between two clock messages are met on time.
    """

    def __init__(self, start: float = 0.0, rate: float = 1.0, on_set: Callable[[], None] | None = None):
        self._lock = threading.Lock()
        self._sim = float(start)
        self._wall = time.monotonic()
        self.rate = float(rate)
        self.on_set = on_set

    def set(self, sim_time: float, rate: float | None = None) -> None:
        with self._lock:
            self._sim = float(sim_time)
            self._wall = time.monotonic()
            if rate is not None:
                self.rate = float(rate)
        if self.on_set is not None:
            self.on_set()

    def __call__(self) -> float:
        with self._lock:
            return self._sim + (time.monotonic() - self._wall) * self.rate
