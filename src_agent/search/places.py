"""The courier's search: which desks and tables to look at, in which order (book §6.4.3).

The courier looks for a letter the way it picks one up: it drives to a desk's or a table's
place and checks the colours on its top with the camera (CHECK-LETTER-COLOUR, which the letter
checks of every pick-up use). So its search plan is an order of places. The sender's hints
become the grid prior of `hints.prior_grid` (Fig. 6.12); a place's share is the prior mass on
its top and on the floor within `NEAR` of it (a letter "next to Michael's desk" lies on the
desk or beside it, and nothing of an office lies on its floor: the robot looks at the desk);
the order is the index policy of search theory — next, the place with the largest detection
probability × mass per second of travel and looking — from where the robot is, over the travel times
of the planner's grid (`travel.GridTravelTime`). Places are added until they hold `COVER` of the
mass on tops outside the rooms left out (doors believed closed), so a hint that puts little mass
anywhere does not send the robot to every desk of the building.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from functools import cached_property
from typing import Any

import numpy as np

from maps.satd import SatdMap
from modules.planner.navfn import NavGrid
from src_agent.knowledge import MapKnowledge, Place
from src_agent.search.hints import Hint, prior_grid
from src_agent.search.space import SearchSpace
from src_agent.search.travel import GridTravelTime
from src_agent.search.viewpoints import P_OPERATOR

LOOK_S = 8.0  # sim s at a place: the camera points down, an image is grabbed, Recipe segments it
COVER = 0.95  # share of the mass on reachable tops the order covers
MIN_SHARE = 1e-3  # a place with less of the mass on tops is not looked at
NEAR = 1.0  # m: floor this close to a top counts for it (the nearest top, when several are)
SIDES = {"left": math.pi / 2, "right": -math.pi / 2, "back": math.pi}  # from a piece's front


def hints_of(data: Sequence[dict[str, Any]]) -> list[Hint]:
    """Hints from plain data ({room, relation, landmark, p}); `HintError` names a bad one."""
    return [Hint(h.get("room"), h.get("relation"), h.get("landmark"), float(h.get("p", 0.0))) for h in data]


def add_viewpoints(km: MapKnowledge, satd: SatdMap) -> dict[str, list[Place]]:
    """Fig. 6.14's alternative viewpoints, added to `km`'s places: per desk and table, poses
    beside and behind it at the approach distance, facing it, in the planner's (inflated) free
    space of the same room — `<name>/view-left` etc. As places of the map knowledge they are
    driven to by at-location like any place (by the SRC and by the projector's models)."""
    grid = NavGrid(satd)
    out: dict[str, list[Place]] = {}
    for name, piece in satd.furniture.items():
        if name not in km.places or piece.category not in ("desk", "table"):
            continue
        room = km.room_of_place(name)
        x, y, th = piece.pose
        views = []
        for side, turn in SIDES.items():
            a = th + turn
            reach = (piece.size[0] if side != "back" else piece.size[1]) / 2 + satd.approach_distance
            vx, vy = x + reach * math.cos(a), y + reach * math.sin(a)
            r, c = grid.cell(vx, vy)
            if grid.inside(r, c) and grid.free[r, c] and satd.room_of(vx, vy) == room:
                heading = math.atan2(math.sin(a + math.pi), math.cos(a + math.pi))
                views.append(Place(f"{name}/view-{side}", vx, vy, heading, room))
                km.places.setdefault(views[-1].name, views[-1])
        out[name] = views
    return out


class PlaceSearch:
    """`order(hints, start, without)`: the courier's `SearchPlanning` (see the module docstring).

    The grid of the search space and the travel times take about a second to build: `warm`
    builds them (the controller calls it on a thread of its own at start), else the first
    search does."""

    def __init__(self, km: MapKnowledge, map_name: str = "a-wing") -> None:
        self.km, self.map_name = km, map_name
        self.views = add_viewpoints(km, self.satd)

    def alternatives(self, place: str) -> list[str]:
        """Fig. 6.14: the places to look at `place` from when its approach is blocked."""
        return [v.name for v in self.views.get(place, [])]

    def warm(self) -> None:
        """Build what `order` needs now (cached properties: thread-safe to race with `order`)."""
        _ = self.travel, self._cells

    @cached_property
    def satd(self) -> SatdMap:
        return SatdMap.load(self.map_name)

    @cached_property
    def space(self) -> SearchSpace:
        return SearchSpace.from_map(self.satd)

    @cached_property
    def travel(self) -> GridTravelTime:
        return GridTravelTime(self.satd)

    @cached_property
    def places(self) -> list[str]:
        return [name for name in self.space.tops if name in self.km.places]

    @cached_property
    def _cells(self) -> dict[str, np.ndarray]:
        return self._nearest_top()

    def _nearest_top(self) -> dict[str, np.ndarray]:
        """Per place, the possible cells that count for it: its top, and floor within NEAR."""
        xy = self.space.centres[:, :2]
        top_of_cell = self.space.top.ravel()[self.space.flat]
        best = np.full(len(xy), np.inf)
        owner = np.full(len(xy), -1)
        for i, name in enumerate(self.places):
            x0, y0, x1, y1 = self.satd.furniture[name].footprint()
            d = np.hypot(
                np.maximum(0.0, np.maximum(x0 - xy[:, 0], xy[:, 0] - x1)),
                np.maximum(0.0, np.maximum(y0 - xy[:, 1], xy[:, 1] - y1)),
            )
            on_top = top_of_cell == self.space.tops.index(name)
            d = np.where(on_top, -1.0, np.where(top_of_cell >= 0, np.inf, d))  # another top is not ours
            closer = (d < best) & (d <= NEAR)
            best[closer], owner[closer] = d[closer], i
        return {name: owner == i for i, name in enumerate(self.places)}

    def shares(self, hints: Sequence[dict[str, Any]]) -> dict[str, float]:
        """Each place's share of the prior mass on desk and table tops."""
        prior = prior_grid(hints_of(hints), self.satd, space=self.space)
        mass = {p: float(prior.weights[cells].sum()) for p, cells in self._cells.items()}
        total = sum(mass.values()) or 1.0
        return {p: m / total for p, m in mass.items()}

    def order(
        self, hints: Sequence[dict[str, Any]], start: tuple[float, float], without: frozenset[str]
    ) -> list[str]:
        share = self.shares(hints)
        left = {p: s for p, s in share.items() if s >= MIN_SHARE and self.km.room_of_place(p) not in without}
        goal = COVER * sum(left.values())
        here, covered, out = start, 0.0, []
        while left and covered < goal:

            def index(p: str, here: tuple[float, float] = here) -> float:
                place = self.km.place(p)
                seconds = self.travel(here, (place.x, place.y)) + LOOK_S
                return P_OPERATOR * left[p] / seconds if np.isfinite(seconds) else 0.0

            best = max(left, key=index)
            if index(best) <= 0.0:
                break  # what is left cannot be reached
            out.append(best)
            covered += left.pop(best)
            place = self.km.place(best)
            here = (place.x, place.y)
        return out
