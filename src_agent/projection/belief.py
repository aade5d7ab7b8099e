"""The courier's probabilistic belief state, and execution scenarios sampled from it (§6.1.3).

What the robot does not know but a schedule depends on is held as random variables: the colour
of every letter it has not loaded yet and whose colour nobody said (the robot only learns it
from the button pressed at loading; uniform over the envelope colours), and, for every door it
believes closed where it still has to go, whether and when the door opens during the tour
(open with the map's P(door open), at one of a few times spread over the projection horizon).
`scenarios` draws the execution scenarios the schedule debugger projects: the whole support,
weighted by probability, when it is no larger than the sample budget (then the flaw
probabilities are exact), otherwise that many random draws of equal weight.
"""

from __future__ import annotations

import itertools
import random
from collections.abc import Iterable
from dataclasses import dataclass, field

from src_agent.knowledge import MapKnowledge
from src_agent.requests import COLOURS, Request

DOOR_STRATA = 3  # opening times of a closed door considered within the horizon


@dataclass(frozen=True)
class Sample:
    """One execution scenario's values of the random variables."""

    weight: float
    colours: dict[str, str] = field(default_factory=dict)  # request id -> letter colour
    door_opens: dict[str, float | None] = field(
        default_factory=dict
    )  # room -> sim time it opens (None: stays closed)


@dataclass
class BeliefState:
    colours: dict[str, dict[str, float]]  # request id -> P(colour)
    doors: dict[str, dict[float | None, float]]  # room believed closed -> P(opening time)

    @classmethod
    def of(
        cls,
        requests: Iterable[Request],
        phases: dict[str, str],
        closed: set[str],
        km: MapKnowledge,
        now: float,
        horizon: float,
    ) -> BeliefState:
        pending = [r for r in requests if not r.ended]
        colours = {
            r.id: {c: 1.0 / len(COLOURS) for c in COLOURS}
            for r in pending
            if r.kind == "letter"
            and r.colour is None
            and phases.get(r.id, "to-be-acquired") == "to-be-acquired"
        }
        rooms = {km.room_of_place(p) for r in pending for p in (r.at, r.to) if p is not None}
        doors: dict[str, dict[float | None, float]] = {}
        for room in sorted(rooms & closed):
            p_open = float(km.doors[room].get("p_open", 0.5))
            times = [now + horizon * (k + 1) / (DOOR_STRATA + 1) for k in range(DOOR_STRATA)]
            doors[room] = {None: 1.0 - p_open, **{t: p_open / DOOR_STRATA for t in times}}
        return cls(colours, doors)

    def support(self) -> int:
        n = 1
        for dist in [*self.colours.values(), *self.doors.values()]:
            n *= len(dist)
        return n

    def scenarios(self, budget: int, rng: random.Random) -> list[Sample]:
        variables = [("colour", rid, dist) for rid, dist in self.colours.items()] + [
            ("door", room, dist) for room, dist in self.doors.items()
        ]
        if self.support() <= budget:
            out = []
            for values in itertools.product(*[list(dist.items()) for _, _, dist in variables]):
                weight = 1.0
                colours, doors = {}, {}
                for (kind, name, _), (value, p) in zip(variables, values):
                    weight *= p
                    (colours if kind == "colour" else doors)[name] = value
                out.append(Sample(weight, colours, doors))
            return out
        draws = []
        for _ in range(budget):
            colours, doors = {}, {}
            for kind, name, dist in variables:
                value = rng.choices(list(dist), weights=list(dist.values()))[0]
                (colours if kind == "colour" else doors)[name] = value
            draws.append(Sample(1.0 / budget, colours, doors))
        return draws
