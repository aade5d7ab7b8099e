"""Projection of museum tours (book §6.2 with chapter 4): how long will a tour take?

The guide's own controller (`src_agent.guide.Guide`: its plans, its TOUR-COMPOSITION adaptor,
its travel-time table) runs on a virtual clock against process-module models instead of the
bus, once per sampled execution scenario. The model that matters is navigation: ROBOT-GOTO
from one place to the next lasts a trip time drawn from the learned table's maximum-likelihood
estimate for that pair — a normal of its mean and standard deviation, truncated at half the
mean (the prior's straight-line estimate where the table has no example), its spread pooled with
the table's typical one where the pair has few examples (`TripSpread`) — which is what makes
the projection the table's client the book describes (the table "is shared by projection").
Talks last their known `talk_s` (the plan waits for them), speech acts, travel modes and facing
are instantaneous (on the real system an exhibit's presentation starts within 0.1 s of the
arrival: the goal pose faces it), relocalization and the battery are not modelled.

Each sample composes its tour as the guide would at its start and again after every
presentation (with the same table: a projection learns nothing, `NotLearning`), so an adaptive
tour's projected spread is what the composition leaves of the trips' spread; a static tour keeps
its exhibits whatever the trips take. `project_tours` returns every sample's duration and
exhibits; `summary` the figures `rhino tours project` prints. Compare it with real tours
(`bench/tours.py`), never with itself.
"""

from __future__ import annotations

import math
import random
import statistics
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

from maps.satd import SatdMap
from src_agent.guide import Guide
from src_agent.knowledge import MapKnowledge
from src_agent.rpl import Interpreter, VirtualClock
from src_agent.rpl.process_modules import Activation, ProcessModule
from src_agent.tours.travel_times import Estimate, NotLearning, TravelModel

CENTRAL_AREA = "central-area"
MIN_SHARE = 0.5  # a sampled trip takes at least this share of its mean
PSEUDO_EXAMPLES = 2.0  # weight of the table's typical spread beside a pair's own examples
FALLBACK_CV = 0.25  # a trip's coefficient of variation when no pair has examples enough to tell
STEP_S = 10.0  # sim s the interpreter runs between looks at the tour


@dataclass(frozen=True)
class TripSpread:
    """The standard deviation a trip is drawn with. A pair's maximum-likelihood std from a few
    examples understates its spread (from one example it is 0: bench/tours.py's projection of
    learned tours came out 6x too narrow), so it is pooled with the table's typical coefficient
    of variation `cv`, weighted as PSEUDO_EXAMPLES examples, and widened by the uncertainty of
    the pair's mean (a predictive spread: var·(1 + 1/n)). Many examples: the pair's own std."""

    cv: float

    @classmethod
    def of(cls, times: TravelModel) -> TripSpread:
        """The median coefficient of variation of the table's pairs with >= 3 examples (FALLBACK_CV
        for a model without such pairs)."""
        pairs = getattr(times, "pairs", None)
        rows = [p for p in pairs() if p.n >= 3 and p.mean > 0] if callable(pairs) else []
        return cls(statistics.median(p.std / p.mean for p in rows) if rows else FALLBACK_CV)

    def std(self, est: Estimate) -> float:
        if est.n == 0:  # the prior's own spread
            return est.std
        k = PSEUDO_EXAMPLES
        pooled = math.sqrt((est.n * est.std**2 + k * (self.cv * est.mean) ** 2) / (est.n + k))
        return pooled * math.sqrt(1.0 + 1.0 / est.n)


class SampledGoto(ProcessModule):
    """ROBOT-GOTO: the robot is at its goal after a trip time drawn from the travel-time table."""

    exclusive = True

    def __init__(
        self, km: MapKnowledge, times: TravelModel, rng: random.Random, at: str, spread: TripSpread
    ) -> None:
        super().__init__("ROBOT-GOTO")
        self.km, self.times, self.rng, self.at, self.spread = km, times, rng, at, spread

    def trip(self, a: str, b: str) -> float:
        if a == b:
            return 0.0
        est = self.times.estimate(a, b)
        return max(MIN_SHARE * est.mean, self.rng.gauss(est.mean, self.spread.std(est)))

    def activate(self, activation: Activation) -> None:
        ip = self._kernel()
        goal = self.km.place(activation.params["place"])

        def arrive() -> None:
            self.at = goal.name
            for name, value in (("ROBOT-X", goal.x), ("ROBOT-Y", goal.y), ("ROBOT-O", goal.theta)):
                ip.fluents[name].set(value)
            activation.succeed({"x": goal.x, "y": goal.y})

        activation.handle = ip.call_later(self.trip(self.at, goal.name), arrive)

    def deactivate(self, activation: Activation) -> None:
        activation.handle.cancel()


class _Instant(ProcessModule):
    """A process module whose action takes no time (speech, travel modes)."""

    def activate(self, activation: Activation) -> None:
        activation.succeed(True)


@dataclass
class TourProjection:
    """The sampled tours: duration (sim s) and exhibits of each, and the budget asked for."""

    budget_s: float
    durations: list[float] = field(default_factory=list)
    exhibits: list[list[str]] = field(default_factory=list)

    def summary(self) -> dict[str, Any]:
        d = self.durations
        if not d:
            return {"n": 0, "budget": self.budget_s}
        return {
            "n": len(d),
            "budget": self.budget_s,
            "mean": round(statistics.fmean(d), 1),
            "std": round(statistics.stdev(d), 1) if len(d) > 1 else 0.0,
            "min": round(min(d), 1),
            "max": round(max(d), 1),
            "p_over_budget": round(sum(x > self.budget_s for x in d) / len(d), 3),
            "exhibits_mean": round(statistics.fmean(len(e) for e in self.exhibits), 2),
        }


def project_tours(
    satd: SatdMap,
    times: TravelModel,
    *,
    budget_s: float = 360.0,
    topic: str | None = None,
    exhibits: Sequence[str] | None = None,
    n: int = 200,
    seed: int = 0,
) -> TourProjection:
    """`n` sampled executions of one tour from the central area (see the module docstring).
    `exhibits`: a static tour of these; otherwise composed on the fly (about `topic`, if given).
    Bad requests raise as `Guide.request_tour` does (an unknown topic names the known ones)."""
    if n < 1:
        raise ValueError(f"n must be at least 1, got {n}")
    km = MapKnowledge(satd.to_dict())
    out = TourProjection(float(budget_s))
    spread = TripSpread.of(times)
    for i in range(n):
        rng = random.Random(seed * 1_000_003 + i)
        ip = Interpreter(VirtualClock(), seed=seed + i)
        guide = Guide(ip, km, satd.exhibits, satd.tour_pairs, lambda kind, **data: None, NotLearning(times))
        for pm in (
            SampledGoto(km, times, rng, CENTRAL_AREA, spread),
            _Instant("EXECUTE-SPEECH-ACT"),
            _Instant("SET-TRAVEL-MODE"),
        ):
            ip.register_process_module(pm)
        p = km.place(CENTRAL_AREA)
        for name, value in (("ROBOT-X", p.x), ("ROBOT-Y", p.y), ("ROBOT-O", p.theta), ("POS-ACCURACY", 0.1)):
            ip.fluents[name].set(value)
        guide.start()
        tid = guide.request_tour(topic=topic, budget_s=budget_s, exhibits=exhibits)
        limit = 10.0 * budget_s + 600.0
        tour = guide.tour(tid)
        while ip.now < limit and not (tour["status"] == "ended" and guide.parked):
            ip.run_until(ip.now + STEP_S)
            tour = guide.tour(tid)
        guide.close()
        if tour["status"] == "ended" and tour["duration"] is not None and math.isfinite(tour["duration"]):
            out.durations.append(float(tour["duration"]))
            out.exhibits.append(list(tour["exhibits"]))
    return out
