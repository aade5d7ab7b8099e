"""Travel modes of the collision avoidance: how boldly the robot drives and which sensors it trusts.

The book's navigation plans (§3.1.1, §3.2.1, Fig. 3.9) switch the collision avoidance between
modes as the robot crosses region boundaries: careful and slow in cluttered offices (sonars on,
they see table tops the low lasers miss), with maximal clearance but a small safety margin in
doorways (sonars off: their wide cones and crosstalk make a 1 m doorway look blocked), and fast
in the hallway. A mode weighs the terms of the dynamic window objective (§5.1: clearance,
translational velocity and progress towards the target).

`choose_travel_mode` is colli's choice in each control step (the Fig. 3.9 plan, with the speed
capped on the way to a doorway of the route); `doors_on_path` names the doorways a planned path
goes through.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Collection, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from maps import b21
from maps.satd import SatdMap

DOORWAY_RADIUS = 0.8  # m from a doorway's centre where doorway mode starts (Fig. 3.9)
APPROACH_DECEL = 0.45  # m/s^2 planned when slowing down for a doorway (3/4 of the B21's: latency)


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


def choose_travel_mode(
    satd: SatdMap,
    x: float,
    y: float,
    travel_mode: str = "auto",
    route_doors: Collection[str] = (),
    lost: bool = False,
) -> tuple[str, TravelMode]:
    """The travel mode at (x, y) (and its parameters, the speed capped ahead of a doorway).

    `auto` is the book's Fig. 3.9 navigation plan: doorway mode near a doorway the route goes
    through (`route_doors`), hallway mode in the hallway, office mode elsewhere. A doorway merely
    passed in the hallway does not count. Driving while not localized (`lost`: active
    localization's moves), the region is a guess: office mode, slow and with sonars, since a
    doorway the belief does not know of may be right ahead. A mode set by a client
    (`travel_mode` other than auto: the SRC's own Fig. 3.9 policy) is taken as it is.

    Whatever the mode, on the way to a doorway of the route the speed is capped so that the
    robot can slow down to doorway speed by the time it reaches the doorway: that is braking
    physics, not policy, and a client that switches to doorway mode only at the doorway
    region would otherwise arrive at hallway speed.
    """
    if travel_mode != "auto":
        name = travel_mode
    elif lost:
        name = "office"
    else:
        name = mode_for_position(satd, x, y, DOORWAY_RADIUS)
        if name == "doorway":
            door = min(satd.doors.values(), key=lambda d: math.hypot(x - d.centre[0], y - d.centre[1]))
            if door.name not in route_doors:
                region = satd.region_at(x, y)
                name = "hallway" if region is not None and region.kind in ("hallway", "doorway") else "office"
    m = MODES[name]
    ahead = [math.hypot(x - satd.doors[d].centre[0], y - satd.doors[d].centre[1]) for d in route_doors]
    if ahead and name != "doorway":
        d = min(ahead)
        door_speed = MODES["doorway"].max_speed
        cap = math.sqrt(door_speed**2 + 2.0 * APPROACH_DECEL * max(0.0, d - DOORWAY_RADIUS))
        if cap < m.max_speed:
            m = dataclasses.replace(m, max_speed=cap)
    return name, m


def doors_on_path(satd: SatdMap, path: Sequence[Any]) -> set[str]:
    """The doors whose doorway (widened by 0.3 m on both sides) a planned path [[x, y], ...] enters."""
    pts = np.asarray(
        [p[:2] for p in path if isinstance(p, (list, tuple)) and len(p) >= 2], dtype=float
    ).reshape(-1, 2)
    out = set()
    for name, door in satd.doors.items():
        r = door.doorway
        inside = (
            (pts[:, 0] >= r.x0) & (pts[:, 0] <= r.x1) & (pts[:, 1] >= r.y0 - 0.3) & (pts[:, 1] <= r.y1 + 0.3)
        )
        if inside.any():
            out.add(name)
    return out
