"""Checks of a museum map that need the path planner: can the robot get to every exhibit?

A presentation pose may lie in free space and still be useless: walled in by pillars, plinths or
rope barriers, or too close to them for the robot's body. The planner's own model of free space
(`modules.planner.navfn`: robot-height obstacles inflated by the robot radius) decides, offline,
without zenoh: one value iteration seeded at the robot's start pose gives the cost to go from
every cell (the grid graph is symmetric, so reachable from there means reachable to there);
a name whose pose has no finite cost is unreachable. Doors count as open (museum doors are).
"""

from __future__ import annotations

import math
from collections.abc import Iterable

from maps.satd import SatdMap
from modules.planner.navfn import Planner, PlannerParams


def unreachable(
    satd: SatdMap,
    names: Iterable[str],
    start: tuple[float, float] | None = None,
    params: PlannerParams | None = None,
) -> list[str]:
    """The names (exhibits, places, furniture: anything `resolve_pose` knows) the robot cannot
    drive to from `start` (default: the map's robot start), in the order given."""
    sx, sy = start if start is not None else satd.robot_start[:2]
    navfn = Planner(satd, params or PlannerParams()).navfn((sx, sy))
    out = []
    for name in names:
        x, y, _ = satd.resolve_pose(name)
        if not math.isfinite(navfn.cost_to_go(x, y)):
            out.append(name)
    return out


def unreachable_exhibits(satd: SatdMap, start: tuple[float, float] | None = None) -> list[str]:
    """The exhibits whose presentation pose the robot cannot reach from its start (map order)."""
    return unreachable(satd, satd.exhibits, start)
