"""The B21's lead-acid batteries: drain with time and motion, charge at the docking place.

Calibrated so that a full battery lasts about two hours of office driving (0.5 m/s on
average): idle electronics alone would empty it in four hours, each metre driven costs as
much as two idle seconds. Docked (within DOCK_RADIUS of the map's charger place: the A-wing's
`parking`) it charges from empty to full in 90 minutes. At level 0 the motors get no power.
"""

from __future__ import annotations

import math

IDLE_DRAIN = 1.0 / (4 * 3600)  # per s
DRIVE_DRAIN = 1.0 / 7200  # per m driven
CHARGE_RATE = 1.0 / 5400  # per s when docked
DOCK_RADIUS = 0.3  # m


class Battery:
    def __init__(self, level: float, dock: tuple[float, float] | None) -> None:
        self.level = min(max(level, 0.0), 1.0)
        self.dock = dock
        self.charging = False

    def update(self, h: float, distance: float, x: float, y: float) -> None:
        self.charging = (
            self.dock is not None and math.hypot(x - self.dock[0], y - self.dock[1]) <= DOCK_RADIUS
        )
        if self.charging:
            self.level = min(1.0, self.level + CHARGE_RATE * h)
        else:
            self.level = max(0.0, self.level - IDLE_DRAIN * h - DRIVE_DRAIN * abs(distance))

    def set_level(self, level: float) -> None:
        self.level = min(max(level, 0.0), 1.0)

    @property
    def powered(self) -> bool:
        return self.level > 0.0
