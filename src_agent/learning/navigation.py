"""The learned plans in the courier's navigation: ROBOT-GOTO runs the SRNP of its task (book §5.3).

A navigation task is the place the robot sets out from and the place it is sent to. When the
plan library holds a learned SRNP for the task, the goto request carries its macro expansion:
the subplans' path constraints as intermediate goals (`via`) and their parameterizations with
their activation regions (`subplans`, which colli sets on entering a region and resets on
leaving it). Otherwise the default plan runs: the MDP navigation alone. The start is the
named place the robot stands at (within `near` m), so a learned plan is used exactly for the
task it was learned on.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

from src_agent.knowledge import MapKnowledge
from src_agent.learning.srnp import PlanLibrary, Srnp

NEAR = 1.0  # m from a place that count as setting out from it


class LearnedNavigation:
    """Which SRNP a goto runs, and its expansion into colli's request."""

    def __init__(
        self,
        library: PlanLibrary,
        km: MapKnowledge,
        robot_xy: Callable[[], tuple[float, float] | None],
        near: float = NEAR,
    ) -> None:
        self.library, self.km, self.robot_xy, self.near = library, km, robot_xy, near

    def start_place(self, x: float, y: float) -> str | None:
        """The named place the robot stands at, if any."""
        best = min(self.km.places.values(), key=lambda p: math.hypot(p.x - x, p.y - y), default=None)
        return best.name if best is not None and math.hypot(best.x - x, best.y - y) <= self.near else None

    def plan_for(self, place: str) -> Srnp | None:
        xy = self.robot_xy()
        start = self.start_place(*xy) if xy is not None else None
        return self.library.get(start, place) if start is not None else None

    def expansion(self, place: str) -> dict[str, Any]:
        """The goto request's part from the learned plan of the task ({} for the default plan)."""
        srnp, xy = self.plan_for(place), self.robot_xy()
        if srnp is None or xy is None:
            return {}
        goal = self.km.place(place)
        return {
            "via": [list(p) for p in srnp.path_constraints(xy, (goal.x, goal.y))],
            "subplans": [m.to_json() for m in srnp.colli_subplans()],
            "srnp": f"{srnp.task} v{srnp.version}",
        }
