"""`tcx.Clock`: the shared time of the system.

When a world runs, it owns simulated time and publishes it on `rhino/clock`; every module and
the SRC read sim time from here, extrapolated between clock messages by the achieved speed
(capped, so a stalled world stalls time rather than letting it run ahead). Without a world
(`RHINO_CLOCK=wall`) the clock is wall time since the process started.
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable

from tcx import keys
from tcx.messages import Clock as ClockMsg

MAX_EXTRAPOLATION = 0.06  # wall s (three clock periods): beyond this without a tick, sim time stands still


class Clock:
    def __init__(self, bus: Bus | None = None, mode: str | None = None) -> None:  # noqa: F821
        self.mode = mode or os.environ.get("RHINO_CLOCK", "sim")
        if self.mode not in ("sim", "wall"):
            raise ValueError(f"RHINO_CLOCK must be sim or wall, not {self.mode!r}")
        self._t0 = time.monotonic()
        self._sim_t = 0.0
        self._mono_at = self._t0
        self.speed = 1.0  # achieved sim s per wall s
        self.requested = 1.0
        self.paused = False
        self.synced = self.mode == "wall"
        self._listeners: list[Callable[[float], None]] = []
        if bus is not None and self.mode == "sim":
            bus.subscribe(keys.CLOCK, ClockMsg, self._on_tick, latest=True)

    def _on_tick(self, msg: ClockMsg, _key: str) -> None:
        self.update(msg.t, msg.achieved if msg.achieved > 0 else msg.speed, msg.speed, msg.paused)

    def update(self, t: float, speed: float, requested: float | None = None, paused: bool = False) -> None:
        """Take a clock reading (from the bus, or from the world itself)."""
        self._sim_t, self._mono_at = t, time.monotonic()
        self.speed, self.paused, self.synced = max(speed, 1e-6), paused, True
        self.requested = requested if requested is not None else speed
        for fn in self._listeners:
            fn(t)

    def on_tick(self, fn: Callable[[float], None]) -> None:
        self._listeners.append(fn)

    def now(self) -> float:
        if self.mode == "wall":
            return time.monotonic() - self._t0
        if self.paused:
            return self._sim_t
        dt = min(time.monotonic() - self._mono_at, MAX_EXTRAPOLATION)
        return self._sim_t + dt * self.speed

    def wall_delay(self, sim_seconds: float) -> float:
        """How long to wait on the wall clock for `sim_seconds` to pass at the current speed."""
        if self.mode == "wall":
            return max(0.0, sim_seconds)
        return max(0.0, sim_seconds) / max(self.speed, 1e-6)
