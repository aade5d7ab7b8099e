"""Tour composition on the fly (book §6.2.2): the best fit of the time left over valid pairs,
against brute force on a small museum; ending; the static baseline; the real museum."""

from __future__ import annotations

import itertools
from collections.abc import Iterator

import pytest

from maps.satd import Exhibit, SatdMap
from src_agent.tours.compose import (
    SLACK_S,
    Tour,
    compose_tour,
    predicted_duration,
    should_end,
    static_tours,
)
from src_agent.tours.travel_times import Estimate, PriorTimes, positions_of

TALK = {"a": 60.0, "b": 45.0, "c": 30.0, "d": 90.0, "e": 50.0, "f": 40.0}
EXHIBITS = {n: Exhibit(n, "t", (0.0, 0.0), (0.0, 0.0, 0.0), t) for n, t in TALK.items()}
PAIRS = frozenset(frozenset(p) for p in ("ab", "bc", "cd", "de", "ac", "ef", "bf"))
HUB = "hub"


class FixedTimes:
    """Travel means by hand: 20 s between neighbours in the alphabet, 10 s per letter further, and
    a→b differs from b→a by a second so that directions matter."""

    def estimate(self, a: str, b: str) -> Estimate:
        if a == b:
            return Estimate(0.0, 0.0, 0, prior=True)
        if HUB in (a, b):
            other = b if a == HUB else a
            return Estimate(15.0 + 2 * (ord(other) - ord("a")), 5.0, 3)
        gap = abs(ord(a) - ord(b))
        return Estimate(20.0 + 10.0 * (gap - 1) + (1.0 if a > b else 0.0), 5.0, 3)


TIMES = FixedTimes()


def valid_tours(at: str, visited: set[str]) -> Iterator[tuple[str, ...]]:
    names = [n for n in EXHIBITS if n not in visited and n != at]
    for k in range(1, len(names) + 1):
        for seq in itertools.permutations(names, k):
            steps = ([(at, seq[0])] if at in EXHIBITS else []) + list(zip(seq, seq[1:]))
            if all(frozenset(s) in PAIRS for s in steps):
                yield seq


def brute_force(at: str, visited: set[str], time_left: float, end: str = HUB) -> tuple[float, int]:
    best = (abs(predicted_duration((), at, EXHIBITS, TIMES, end) - time_left), 0)
    for seq in valid_tours(at, visited):
        pred = predicted_duration(seq, at, EXHIBITS, TIMES, end)
        if pred <= time_left + SLACK_S:
            best = min(best, (round(abs(pred - time_left), 6), -len(seq)))
    return best


def check(tour: Tour, at: str, visited: set[str], time_left: float, end: str = HUB) -> None:
    steps = ([(at, tour.exhibits[0])] if at in EXHIBITS and tour.exhibits else []) + list(
        zip(tour.exhibits, tour.exhibits[1:])
    )
    assert all(frozenset(s) in PAIRS for s in steps), tour
    assert not set(tour.exhibits) & (visited | {at}) and len(set(tour.exhibits)) == len(tour.exhibits)
    assert tour.predicted_s == pytest.approx(predicted_duration(tour.exhibits, at, EXHIBITS, TIMES, end))
    assert tour.end == end and tour.budget_s == time_left and tour.exact


@pytest.mark.parametrize("time_left", [60.0, 100.0, 150.0, 200.0, 260.0, 333.0, 420.0, 600.0])
@pytest.mark.parametrize(("at", "visited"), [(HUB, set()), ("b", {"a"}), ("c", {"b", "d"}), ("e", set())])
def test_the_tour_is_the_best_fit_brute_force_finds(at: str, visited: set[str], time_left: float) -> None:
    tour = compose_tour(at, visited, time_left, EXHIBITS, PAIRS, TIMES, end=HUB)
    check(tour, at, visited, time_left)
    dev, neg_len = brute_force(at, visited, time_left)
    assert tour.deviation_s == pytest.approx(dev, abs=1e-6)
    if tour.exhibits:
        assert tour.predicted_s <= time_left + SLACK_S
        assert len(tour.exhibits) == -neg_len


def test_nothing_fits_gives_the_empty_tour_straight_to_the_end() -> None:
    tour = compose_tour("d", {"c", "e"}, 200.0, EXHIBITS, PAIRS, TIMES, end=HUB)
    assert tour.exhibits == ()  # d's partners are both visited
    assert tour.predicted_s == TIMES.estimate("d", HUB).mean
    short = compose_tour(HUB, set(), 20.0, EXHIBITS, PAIRS, TIMES, end=HUB)
    assert short.exhibits == () and short.predicted_s == 0.0
    everything = compose_tour(HUB, set(EXHIBITS), 600.0, EXHIBITS, PAIRS, TIMES, end=HUB)
    assert everything.exhibits == ()


def test_equal_fits_go_to_the_longer_tour_and_max_len_and_among_bound_it() -> None:
    flat = {n: Exhibit(n, "t", (0.0, 0.0), (0.0, 0.0, 0.0), 50.0) for n in "xyz"}
    pairs = frozenset(frozenset(p) for p in ("xy", "yz"))

    class Zero:
        def estimate(self, a: str, b: str) -> Estimate:
            return Estimate(0.0, 0.0, 1)

    # 125 s: one exhibit (50) is 75 off, two (100) 25 under, three (150) 25 over: with a slack
    # of 30 s the three win the tie; with the default 15 s they overrun too much
    tour = compose_tour(HUB, set(), 125.0, flat, pairs, Zero(), end=HUB, slack_s=30.0)
    assert len(tour.exhibits) == 3 and tour.predicted_s == 150.0 > 125.0
    assert len(compose_tour(HUB, set(), 125.0, flat, pairs, Zero(), end=HUB).exhibits) == 2
    assert (
        len(compose_tour(HUB, set(), 125.0, flat, pairs, Zero(), end=HUB, slack_s=30.0, max_len=2).exhibits)
        == 2
    )
    assert compose_tour(HUB, set(), 125.0, flat, pairs, Zero(), end=HUB, max_len=0).exhibits == ()
    assert set(compose_tour(HUB, set(), 500.0, flat, pairs, Zero(), end=HUB, among={"x", "y"}).exhibits) == {
        "x",
        "y",
    }


def test_the_node_bound_returns_the_best_found_so_far() -> None:
    tour = compose_tour(HUB, set(), 600.0, EXHIBITS, PAIRS, TIMES, end=HUB, max_nodes=3)
    assert not tour.exact and tour.nodes == 3
    check_steps = list(zip(tour.exhibits, tour.exhibits[1:]))
    assert all(frozenset(s) in PAIRS for s in check_steps)


def test_should_end_below_the_threshold() -> None:
    assert should_end(29.9, 30.0) and not should_end(30.0, 30.0) and not should_end(200.0, 30.0)
    assert should_end(-5.0, 0.0)


M = SatdMap.load("museum")
PRIOR = PriorTimes(positions_of(M))


def test_a_six_minute_tour_of_the_museum_from_the_central_area() -> None:
    tour = compose_tour("central-area", set(), 360.0, M.exhibits, M.tour_pairs, PRIOR)
    assert tour.exact and 3 <= len(tour.exhibits) and abs(tour.predicted_s - 360.0) <= 36.0
    steps = list(zip(tour.exhibits, tour.exhibits[1:]))
    assert all(frozenset(s) in M.tour_pairs for s in steps)
    assert tour.predicted_s == pytest.approx(
        predicted_duration(tour.exhibits, "central-area", M.exhibits, PRIOR)
    )
    nxt = compose_tour(tour.exhibits[0], {tour.exhibits[0]}, 360.0 - 120.0, M.exhibits, M.tour_pairs, PRIOR)
    assert nxt.exhibits and frozenset((tour.exhibits[0], nxt.exhibits[0])) in M.tour_pairs


def test_static_tours_are_fixed_valid_and_about_the_budget() -> None:
    tours = static_tours(M.exhibits, M.tour_pairs, 8, seed=1, times=PRIOR)
    assert tours == static_tours(M.exhibits, M.tour_pairs, 8, seed=1, times=PRIOR)
    assert len({t.exhibits for t in tours}) == 8
    for t in tours:
        assert all(frozenset(s) in M.tour_pairs for s in zip(t.exhibits, t.exhibits[1:]))
        assert abs(t.predicted_s - 360.0) <= 36.0
