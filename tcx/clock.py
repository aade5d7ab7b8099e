"""`tcx.Clock`: the shared time of the system.

When a world runs, it owns simulated time and publishes it on `rhino/clock`; every module and
the SRC read sim time from here, extrapolated between clock messages by the achieved speed
(capped, so a stalled world stalls time rather than letting it run ahead). Without a world
(`RHINO_CLOCK=wall`) the clock is wall time since the process started.

Readings from the bus are checked before they are believed (`ClockGuard`): one forged
`rhino/clock` message with t = 1e12 once killed the plan interpreter, whose waits then
overflowed. A reading must be finite and within MAX_SIM_TIME, never go back, and never jump
further than the world could have stepped since the last one; a bad one is counted
(`rejected`), logged once per kind, and ignored. A run of consistent readings on a new time
line (a new world) is believed after RESYNC_AFTER of them.
"""

from __future__ import annotations

import logging
import math
import os
import time
from collections import Counter
from collections.abc import Callable
from typing import TYPE_CHECKING

from tcx import keys
from tcx.messages import Clock as ClockMsg
from tcx.topics import CLOCK

if TYPE_CHECKING:
    from tcx.bus import Bus

log = logging.getLogger(__name__)
MIN_TICK_PERIOD, MAX_TICK_PERIOD = 0.02, 0.1  # wall s between the world's clock messages
TICK_SIM_PERIOD = 0.1  # sim s: a tick at least this often in sim time, as fast as MIN_TICK_PERIOD allows
TICKS_MISSED = 3  # clock periods without a tick after which sim time stands still
MAX_SIM_TIME = 1e9  # s (about 31 years): no run is longer
MAX_SPEED = 1000.0  # sim s per wall s: the world refuses to run faster
JUMP_SLACK = 0.25  # wall s added to the time between two readings (scheduling delays)
RESYNC_AFTER = (
    25  # consistent readings on a new time line (half a wall second of ticks) before it is believed
)


def tick_period(speed: float) -> float:
    """Wall s between clock messages at a requested `speed`: every 0.1 sim s, but no more than
    50 a wall second and no fewer than 10 (×1: 10 Hz, ×5 and faster: 50 Hz). Every module
    wakes for each tick, so at ×1 the ticks of ×20 cost the idle system a third of a core."""
    if not (math.isfinite(speed) and speed > 0):
        return MIN_TICK_PERIOD
    return min(MAX_TICK_PERIOD, max(MIN_TICK_PERIOD, TICK_SIM_PERIOD / speed))


def max_extrapolation(speed: float) -> float:
    """Wall s a module carries sim time on past its last tick before it stands still (a
    stalled world stalls time): three tick periods, so sim time can run ahead of a stopped
    world by at most 3 × 0.1 sim s (×1..×5) or 0.06 wall s × speed (faster)."""
    return TICKS_MISSED * tick_period(speed)


class ClockGuard:
    """Decides whether a clock reading from the bus can be true (plain class: unit-testable).

    `check(t, speed, now)` returns None for a believable reading (and takes it as the last
    one), or the kind of fault. A jump is bounded by what the world could have stepped at
    twice the speed believed so far (a forged reading cannot claim its own speed).
    """

    def __init__(self) -> None:
        self.last: tuple[float, float] | None = None  # (sim t, wall monotonic) of the last believed reading
        self.speed = 1.0  # the largest requested speed believed so far
        self.rejected: Counter[str] = Counter()
        self._candidate: list[tuple[float, float]] = []  # readings of a new time line, oldest first

    def check(self, t: float, speed: float, now: float) -> str | None:
        fault = self._fault(t, speed, now)
        if fault in ("backwards", "jump") and self._resynced(t, now):
            fault, self.speed = None, max(speed, 1.0)  # a new world: its time line from now on
        elif fault is None:
            self._candidate.clear()
            self.speed = max(self.speed, speed)
        if fault is not None:
            self.rejected[fault] += 1
            return fault
        self.last = (t, now)
        return None

    def _fault(self, t: float, speed: float, now: float) -> str | None:
        if not (math.isfinite(t) and 0.0 <= t <= MAX_SIM_TIME):
            return "out of range"
        if not (math.isfinite(speed) and 0.0 <= speed <= MAX_SPEED):
            return "bad speed"
        if self.last is None:
            return None
        last_t, last_at = self.last
        if t < last_t - 1e-6:
            return "backwards"
        if t - last_t > (now - last_at + JUMP_SLACK) * 2.0 * max(self.speed, 1.0):
            return "jump"
        return None

    def _resynced(self, t: float, now: float) -> bool:
        """Readings that keep arriving on another, self-consistent time line: a new world."""
        if self._candidate:
            c_t, c_at = self._candidate[-1]
            bound = (now - c_at + JUMP_SLACK) * 2.0 * MAX_SPEED
            if not (c_t - 1e-6 <= t <= c_t + bound):
                self._candidate.clear()
        self._candidate.append((t, now))
        if len(self._candidate) < RESYNC_AFTER:
            return False
        self._candidate.clear()
        return True


class Clock:
    def __init__(self, bus: Bus | None = None, mode: str | None = None) -> None:
        self.mode = mode or os.environ.get("RHINO_CLOCK", "sim")
        if self.mode not in ("sim", "wall"):
            raise ValueError(f"RHINO_CLOCK must be sim or wall, not {self.mode!r}")
        self._t0 = time.monotonic()
        # (sim t, wall monotonic of it, achieved speed, paused): one tuple, swapped whole, so a
        # reader on any thread sees one reading, never the fields of two
        self._reading = (0.0, self._t0, 1.0, False)
        self._extrapolation = max_extrapolation(1.0)  # of the requested speed
        self.requested = 1.0
        self.synced = self.mode == "wall"
        self._listeners: list[Callable[[float], None]] = []
        self._loop = bus.loop if bus is not None else None
        self.guard = ClockGuard()
        if bus is not None and self.mode == "sim":
            bus.on_direct(CLOCK, self._on_tick)  # on zenoh's thread: a tick wakes no loop

    @property
    def speed(self) -> float:
        """Achieved sim s per wall s."""
        return self._reading[2]

    @property
    def paused(self) -> bool:
        return self._reading[3]

    def _on_tick(self, msg: ClockMsg) -> None:
        """A tick from the bus, on zenoh's thread (only ever one thread calls this)."""
        fault = self.guard.check(msg.t, msg.speed, time.monotonic())
        if fault is not None:
            if self.guard.rejected[fault] == 1:
                log.warning(
                    "ignored a clock reading on %s: %s (t=%r, speed=%r)", keys.CLOCK, fault, msg.t, msg.speed
                )
            return
        achieved = msg.achieved if 0 < msg.achieved <= MAX_SPEED else msg.speed
        self.update(msg.t, achieved, msg.speed, msg.paused)

    def update(self, t: float, speed: float, requested: float | None = None, paused: bool = False) -> None:
        """Take a clock reading (from the bus, or from the world itself). Listeners run on the
        loop: at once for the world's own readings, posted (newest wins) for the bus's."""
        self.requested = requested if requested is not None else speed
        self._extrapolation = max_extrapolation(self.requested)
        self._reading = (t, time.monotonic(), max(speed, 1e-6), paused)
        self.synced = True
        if not self._listeners:
            return
        if self._loop is None:
            self._notify(t)
        else:
            self._loop.post_latest(self, self._notify, t)

    def _notify(self, t: float) -> None:
        for fn in self._listeners:
            fn(t)

    def on_tick(self, fn: Callable[[float], None]) -> None:
        self._listeners.append(fn)

    def now(self) -> float:
        if self.mode == "wall":
            return time.monotonic() - self._t0
        t, at, speed, paused = self._reading
        if paused:
            return t
        return t + min(time.monotonic() - at, self._extrapolation) * speed

    def wall_delay(self, sim_seconds: float) -> float:
        """How long to wait on the wall clock for `sim_seconds` to pass at the current speed."""
        if self.mode == "wall":
            return max(0.0, sim_seconds)
        return max(0.0, sim_seconds) / max(self.speed, 1e-6)
