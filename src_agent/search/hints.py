"""Hints about where an item is, and the prior grid distribution they define (book §6.4.3, Fig. 6.12).

The book's search task tells the robot `P(IN-ROOM = A-120) = 0.4 ∧ P(NEXT-TO = MICHAELS-DESK |
IN-ROOM = A-120) = 0.6 ∧ ...`. Here a `Hint` is one joint statement — "with probability p the
item is <relation> <landmark> in <room>" — so the book's conditional reads as the hint
(A-120, next-to, michael-desk, 0.4 * 0.6). Each hint becomes a density over the possible cells
of its room (`SearchSpace`): a spatial relation is a bivariate Gaussian around the landmark's
geometry, as the book defines "in front of" after Gapp (1994) —

* next-to: a Gaussian in the distance from the landmark's outline (around its edges, off its top),
* in-front-of: a Gaussian centred an approach distance in front of its front side, as wide as
  the front, off its top,
* on: a Gaussian over its top (desks and tables: the only tops the camera sees),
* in (or a room alone): uniform over the room —

normalised to the hint's probability. What the hints leave open, 1 - Σp, is spread uniformly over
every possible cell of the map (the rooms and the hallway), so the robot still finds the item
where nobody expected it.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from maps.satd import Furniture, SatdMap
from src_agent.search.space import TOP_CATEGORIES, SearchSpace

RELATIONS = ("next-to", "in-front-of", "on", "in")
NEXT_TO_SIGMA = 0.5  # m: spread of "next to" around the outline
FRONT_SIGMA = 0.4  # m: spread of "in front of" away from the front side
SUM_TOLERANCE = 1e-9  # hints summing to 1 + rounding are not contradictory


class HintError(ValueError):
    """A hint (or a set of hints) that cannot describe where an item is, with the reason."""


@dataclass(frozen=True)
class Hint:
    """With `probability` the item is `relation` `landmark` in `room`.

    `room` may be omitted when a landmark names it; `relation` and `landmark` may both be omitted
    (or the relation be "in" without a landmark): the item is somewhere in the room.
    """

    room: str | None
    relation: str | None
    landmark: str | None
    probability: float

    def __post_init__(self) -> None:
        p = self.probability
        if not (isinstance(p, (int, float)) and math.isfinite(p) and 0.0 <= p <= 1.0):
            raise HintError(f"probability {p!r} of {self.text()} is not a probability in [0, 1]")
        if self.relation is not None and self.relation not in RELATIONS:
            raise HintError(f"unknown relation {self.relation!r} (known: {', '.join(RELATIONS)})")
        if self.relation == "in" and self.landmark is not None:
            raise HintError(f"{self.text()}: 'in' takes a room, not a landmark")
        if self.relation not in (None, "in") and self.landmark is None:
            raise HintError(f"{self.text()}: the relation {self.relation!r} needs a landmark")
        if self.relation is None and self.landmark is not None:
            raise HintError(f"{self.text()}: a landmark needs a relation ({', '.join(RELATIONS[:3])})")
        if self.room is None and self.landmark is None:
            raise HintError(f"{self.text()}: a hint needs a room or a landmark")

    def text(self) -> str:
        words = [w for w in (self.relation, self.landmark) if w and w != "in"]
        words += [f"in {self.room}"] if self.room else []
        return f"P({' '.join(words) or 'in ?'}) = {self.probability}"


@dataclass(frozen=True, eq=False)
class PriorGrid:
    """A distribution over the possible cells of a search space; `array` sums to 1.

    `array` is the whole grid (rows = y from `origin`, cells of `resolution` m), zero where no
    item can lie; `weights` is the same mass as a vector over the possible cells, the planner's view.
    """

    space: SearchSpace
    weights: np.ndarray

    def __post_init__(self) -> None:
        if self.weights.shape != (self.space.size,):
            raise ValueError(f"weights must have one entry per possible cell ({self.space.size})")

    @classmethod
    def from_mass(cls, space: SearchSpace, mass: np.ndarray) -> PriorGrid:
        """Normalised `mass` (a vector over the possible cells); ValueError if there is none."""
        total = float(mass.sum())
        if not (total > 0 and math.isfinite(total)):
            raise ValueError("no probability mass is left anywhere in the search space")
        return cls(space, mass / total)

    @property
    def array(self) -> np.ndarray:
        grid = np.zeros(self.space.shape)
        grid.ravel()[self.space.flat] = self.weights
        return grid

    @property
    def origin(self) -> tuple[float, float]:
        return self.space.origin

    @property
    def resolution(self) -> float:
        return self.space.resolution

    def p_room(self, room: str) -> float:
        """P(the item is in `room`) (or in the hallway)."""
        return float(self.weights[self.space.cell_region == self.space.region_index(room)].sum())

    def sample(self, rng: np.random.Generator) -> tuple[float, float]:
        """A position drawn from the distribution: a cell by its mass, uniform inside the cell."""
        i = min(
            int(np.searchsorted(self._cumulative, rng.uniform(0.0, self._cumulative[-1]), side="right")),
            self.space.size - 1,
        )
        x, y, _ = self.space.centres[i]
        half = self.space.resolution / 2
        return (float(x + rng.uniform(-half, half)), float(y + rng.uniform(-half, half)))

    @cached_property
    def _cumulative(self) -> np.ndarray:
        return np.cumsum(self.weights)

    def without_room(self, room: str) -> PriorGrid:
        """The distribution given that the item is not in `room` (its door is closed: Fig. 6.15)."""
        out = self.space.cell_region == self.space.region_index(room)
        return PriorGrid.from_mass(self.space, np.where(out, 0.0, self.weights))

    def given_not_seen(self, miss: np.ndarray) -> PriorGrid:
        """The posterior after looks that did not find the item: `miss[i]` is P(not seen | cell i)."""
        return PriorGrid.from_mass(self.space, self.weights * miss)

    def uniform(self) -> PriorGrid:
        """The uninformed distribution over the same space: every possible cell alike."""
        return PriorGrid(self.space, np.full(self.space.size, 1.0 / self.space.size))


def uniform_prior(satd: SatdMap, resolution: float = 0.1) -> PriorGrid:
    """The uninformed prior: the item is anywhere in the rooms or the hallway, all cells alike."""
    return prior_grid((), satd, resolution)


def prior_grid(
    hints: Sequence[Hint], satd: SatdMap, resolution: float = 0.1, space: SearchSpace | None = None
) -> PriorGrid:
    """The grid distribution the hints define over `satd` (Fig. 6.12).

    `space` (built from `satd` at `resolution` when omitted) lets a prior share its cells with a
    viewpoint set. Raises `HintError` for hints that contradict each other (Σp > 1), name an
    unknown room or landmark, place a landmark in a room it is not in, or leave no possible cell.
    """
    space = space or SearchSpace.from_map(satd, resolution)
    if not math.isclose(space.resolution, resolution):
        raise ValueError(f"the space's resolution {space.resolution} is not {resolution}")
    total = sum(h.probability for h in hints)
    if total > 1.0 + SUM_TOLERANCE:
        raise HintError(
            f"contradictory hints: the probabilities sum to {total:.3g} > 1 "
            f"({'; '.join(h.text() for h in hints)})"
        )
    mass = np.full(space.size, max(0.0, 1.0 - total) / space.size)
    for h in hints:
        density = _density(h, satd, space)
        mass += h.probability * density / density.sum()
    return PriorGrid.from_mass(space, mass)


def _density(hint: Hint, satd: SatdMap, space: SearchSpace) -> np.ndarray:
    """The hint's unnormalised density over the possible cells (not all zero)."""
    landmark = _landmark(hint, satd)
    room = hint.room or (landmark.room if landmark else None)
    assert room is not None  # Hint's own checks: a room or a landmark
    if room not in space.regions:
        raise HintError(f"{hint.text()}: unknown room {room!r} (known: {', '.join(space.regions)})")
    if landmark is not None and landmark.room != room:
        raise HintError(f"{hint.text()}: {landmark.name} is in {landmark.room}, not in {room}")
    in_room = space.cell_region == space.region_index(room)
    x, y, _ = space.centres.T
    if landmark is None:
        density = np.ones(space.size)
    else:
        off_it = ~_within(landmark, x, y)
        if hint.relation == "next-to":
            density = np.where(off_it, _gauss(_outline_distance(landmark, x, y), NEXT_TO_SIGMA), 0.0)
        elif hint.relation == "in-front-of":
            density = np.where(off_it, _front_gauss(landmark, satd.approach_distance, x, y), 0.0)
        else:  # on
            if landmark.category not in TOP_CATEGORIES:
                raise HintError(
                    f"{hint.text()}: nothing can be seen lying on a {landmark.category} "
                    f"(only on {' and '.join(TOP_CATEGORIES)} tops)"
                )
            cx, cy, _ = landmark.pose
            x0, y0, x1, y1 = landmark.footprint()
            on_it = space.top.ravel()[space.flat] == space.tops.index(landmark.name)
            density = np.where(on_it, _gauss(x - cx, (x1 - x0) / 2) * _gauss(y - cy, (y1 - y0) / 2), 0.0)
    density = np.where(in_room, density, 0.0)
    if not density.sum() > 0:
        raise HintError(f"{hint.text()}: no place in {room} where the item could lie")
    return density


def _landmark(hint: Hint, satd: SatdMap) -> Furniture | None:
    if hint.landmark is None:
        return None
    if hint.landmark not in satd.furniture:
        raise HintError(
            f"{hint.text()}: unknown landmark {hint.landmark!r} (map objects: {', '.join(satd.furniture)})"
        )
    return satd.furniture[hint.landmark]


def _gauss(d: np.ndarray, sigma: float) -> np.ndarray:
    return np.exp(-0.5 * (d / sigma) ** 2)


def _within(f: Furniture, x: np.ndarray, y: np.ndarray) -> np.ndarray:
    x0, y0, x1, y1 = f.footprint()
    return (x >= x0) & (x <= x1) & (y >= y0) & (y <= y1)


def _outline_distance(f: Furniture, x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Distance from points outside the footprint to its outline."""
    x0, y0, x1, y1 = f.footprint()
    dx = np.maximum(np.maximum(x0 - x, x - x1), 0.0)
    dy = np.maximum(np.maximum(y0 - y, y - y1), 0.0)
    return np.hypot(dx, dy)


def _front_gauss(f: Furniture, distance: float, x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """A Gaussian `distance` in front of the front side (where a person stands), as wide as the
    front, zero behind the front side."""
    cx, cy, th = f.pose
    width, depth, _ = f.size
    ux, uy = math.cos(th), math.sin(th)
    ahead = (x - cx) * ux + (y - cy) * uy - depth / 2  # beyond the front side
    lateral = -(x - cx) * uy + (y - cy) * ux
    g = _gauss(ahead - distance, FRONT_SIGMA) * _gauss(lateral, max(width / 2, FRONT_SIGMA))
    return np.where(ahead > 0, g, 0.0)
