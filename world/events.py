"""Firing the scenario's events: each once, at its time or when its condition first holds.

Conditions are judged on ground truth (the robot's true pose), not on what the robot
believes: a scenario describes what happens in the world.
"""

from __future__ import annotations

import math

from maps.satd import SatdMap
from world.scenario import AtTime, Event, OnEvent, RobotIn, RobotNear


class EventRunner:
    def __init__(self, satd: SatdMap, events: tuple[Event, ...]) -> None:
        self.satd = satd
        self.timed = sorted(
            (e for e in events if isinstance(e.trigger, AtTime)), key=lambda e: (e.trigger.t, e.index)
        )
        self.conditional = [e for e in events if not isinstance(e.trigger, AtTime)]
        self._notified: set[str] = set()

    def notify(self, kind: str) -> None:
        """Someone (the SRC's trace) reports an event of this kind."""
        self._notified.add(kind)

    def fire(self, t: float, x: float, y: float) -> list[Event]:
        """The events that fall due at sim time `t` with the robot truly at (x, y), in file order."""
        out = []
        while self.timed and self.timed[0].trigger.t <= t + 1e-9:
            out.append(self.timed.pop(0))
        if self.conditional:
            room = self.satd.room_of(x, y)
            still = []
            for e in self.conditional:
                (out if self._holds(e, room, x, y) else still).append(e)
            self.conditional = still
        self._notified.clear()
        return sorted(out, key=lambda e: e.index)

    def _holds(self, e: Event, room: str | None, x: float, y: float) -> bool:
        trig = e.trigger
        if isinstance(trig, RobotIn):
            return room == trig.room
        if isinstance(trig, RobotNear):
            return math.hypot(x - trig.x, y - trig.y) <= trig.radius
        if isinstance(trig, OnEvent):
            return trig.kind in self._notified
        return False

    @property
    def pending(self) -> int:
        return len(self.timed) + len(self.conditional)
