"""Projection of museum tours from the travel-time table (`src_agent.projection.tours`): the
guide's plans on a virtual clock, trips drawn from the table; called directly."""

from __future__ import annotations

import math

import pytest

from maps.satd import SatdMap
from src_agent.projection.tours import FALLBACK_CV, PSEUDO_EXAMPLES, TripSpread, project_tours
from src_agent.tours.travel_times import Estimate, PairStats

SATD = SatdMap.load("museum")
STATIC = ["newcomen-engine", "watt-engine", "corliss-engine"]


class Table:
    """Every trip `mean` s with spread `std`; remembers whether anything was recorded."""

    def __init__(self, mean: float, std: float) -> None:
        self.mean, self.std, self.recorded = mean, std, 0

    def estimate(self, a: str, b: str) -> Estimate:
        return Estimate(self.mean, self.std, 5)

    def pairs(self) -> list[PairStats]:
        return [PairStats("a", "b", 5, self.mean, self.std)]

    def record(self, a: str, b: str, seconds: float, at: float | None = None) -> Estimate:
        self.recorded += 1
        return self.estimate(a, b)


def test_a_static_tour_with_known_trips_lasts_its_trips_and_talks():
    table = Table(20.0, 0.0)
    p = project_tours(SATD, table, exhibits=STATIC, n=3)
    talks = sum(SATD.exhibits[e].talk_s for e in STATIC)
    assert p.durations == pytest.approx([4 * 20.0 + talks] * 3, abs=0.5)  # 4 legs: out, 2 between, back
    assert p.exhibits == [STATIC] * 3 and table.recorded == 0  # a projection learns nothing


def test_spread_trips_spread_the_tour_and_the_composition_keeps_it_near_its_budget():
    table = Table(25.0, 10.0)
    static = project_tours(SATD, table, exhibits=STATIC, n=40, seed=1).summary()
    learned = project_tours(SATD, table, budget_s=360.0, n=40, seed=1).summary()
    assert static["std"] > 5.0 and learned["n"] == 40
    assert abs(learned["mean"] - 360.0) < 0.15 * 360.0
    assert 0.0 <= learned["p_over_budget"] <= 1.0 and learned["exhibits_mean"] >= 2
    assert math.isfinite(learned["std"])


def test_bad_requests_are_refused_as_the_guide_refuses_them():
    with pytest.raises(ValueError, match="unknown topic 'opera'"):
        project_tours(SATD, Table(20.0, 0.0), topic="opera", n=1)
    with pytest.raises(ValueError, match="n must be at least 1"):
        project_tours(SATD, Table(20.0, 0.0), n=0)


def test_a_pairs_spread_from_few_examples_is_pooled_with_the_tables_and_many_keep_their_own():
    spread = TripSpread(cv=0.1)
    assert spread.std(Estimate(20.0, 0.0, 1)) == pytest.approx(
        math.sqrt(PSEUDO_EXAMPLES * 2.0**2 / (1 + PSEUDO_EXAMPLES)) * math.sqrt(2.0)
    )  # one example says std 0; the table's 10 % of 20 s, and the mean itself uncertain
    assert spread.std(Estimate(20.0, 3.0, 10_000)) == pytest.approx(3.0, rel=1e-3)
    assert spread.std(Estimate(30.0, 12.0, 0, prior=True)) == 12.0  # the prior keeps its own
    assert TripSpread.of(Table(20.0, 4.0)).cv == pytest.approx(0.2)  # the median over pairs with n >= 3

    class PriorOnly:  # a model without examples to pool
        def estimate(self, a: str, b: str) -> Estimate:
            return Estimate(20.0, 20.0, 0, prior=True)

    assert TripSpread.of(PriorOnly()).cv == FALLBACK_CV
