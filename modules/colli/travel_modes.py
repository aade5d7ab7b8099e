"""Travel modes of the collision avoidance: how boldly the robot drives and which sensors it trusts.

The book's navigation plans (§3.1.1, §3.2.1, Fig. 3.9) switch the collision avoidance between
modes as the robot crosses region boundaries: careful and slow in cluttered offices (sonars on,
they see table tops the low lasers miss), with maximal clearance but a small safety margin in
doorways (sonars off: their wide cones and crosstalk make a 1 m doorway look blocked), and fast
in the hallway. A mode weighs the terms of the dynamic window objective (§5.1: clearance,
translational velocity and progress towards the target).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from maps import b21
from maps.satd import SatdMap


@dataclass(frozen=True)
class TravelMode:
    name: str
    max_speed: float  # m/s
    max_turn: float  # rad/s
    security: float  # m of margin kept beyond the robot radius when checking arcs
    clearance_cap: float  # m: clearance beyond this earns no more reward
    progress_weight: float
    heading_weight: float
    clearance_weight: float
    velocity_weight: float
    use_sonar: bool


MODES: dict[str, TravelMode] = {
    "office": TravelMode("office", 0.45, math.radians(60.0), 0.08, 0.6, 1.0, 0.3, 0.3, 0.1, True),
    "doorway": TravelMode("doorway", 0.3, math.radians(45.0), 0.02, 0.35, 1.0, 0.4, 0.6, 0.05, False),
    "hallway": TravelMode("hallway", b21.MAX_SPEED, b21.MAX_TURN_RATE, 0.12, 1.0, 1.0, 0.2, 0.2, 0.2, True),
}


def mode(name: str) -> TravelMode:
    """The travel mode called `name` (office, doorway or hallway)."""
    try:
        return MODES[name]
    except KeyError:
        raise ValueError(f"unknown travel mode {name!r} (known: {', '.join(MODES)})") from None


def mode_for_position(satd: SatdMap, x: float, y: float, doorway_radius: float = 1.0) -> str:
    """The mode a Fig. 3.9 navigation plan would set here: doorway within `doorway_radius` of a
    doorway centre, hallway in the hallway, office elsewhere (rooms)."""
    for door in satd.doors.values():
        cx, cy = door.centre
        if math.hypot(x - cx, y - cy) < doorway_radius:
            return "doorway"
    region = satd.region_at(x, y)
    return "hallway" if region is not None and region.kind == "hallway" else "office"
