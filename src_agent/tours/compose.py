"""On-the-fly tour composition (book §6.2.2).

"After the presentation of an exhibit is completed, MINERVA selects the exhibits and their
sequence so that the whole tour best fits the desired time constraint. If the remaining time is
below a threshold, the tour is terminated and MINERVA returns to the center area of the museum."

A tour from `at` is a sequence of exhibits not yet `visited` in which every consecutive step is
one of the map's tour pairs (they fit together topic-wise); the first step too when `at` is an
exhibit, while from a place (the central area) any exhibit may come first. Its predicted
duration is the travel estimate of every step plus each exhibit's `talk_s`, plus the travel from
the last exhibit to the `end` place. The composer minimises |predicted - time_left| among the
tours predicted to overrun the time left by at most `slack_s` (SLACK_S = 15 s by default: a
quarter of a typical presentation, well inside the spread of a single trip through visitors);
equally good fits are decided for the longer tour (more exhibits for the visitors), then for the
one found first (map order, so the result is deterministic). The empty tour (go to the end place
now) is always a candidate: when no exhibit fits, the tour is empty.

Search: a depth-first branch and bound over the pair graph. A prefix is cut when no extension can
fit (its elapsed time plus the cheapest trip to the end overruns time_left + slack) or can fit
better than the best tour so far (it already overruns by more than the best tour's deviation).
On the museum map (23 exhibits, 77 pairs) a six-minute tour from the central area expands about
1,800 prefixes and is exact in about 4 ms; from an exhibit in the middle of a tour (fewer first
steps, less time left) a few dozen to a hundred, under 1 ms (bench/tours_compose.py). The search
is also bounded: at most `max_nodes` prefixes (MAX_NODES = 20,000, about 30 ms) are expanded,
after which the best tour found so far is returned with `Tour.exact` False, so a long budget over
a dense pair graph (a ten-minute tour comes close to it or reaches it) cannot stall the
controller; `max_len` bounds the number of exhibits.
"""

from __future__ import annotations

import random
from collections.abc import Collection, Iterable, Mapping
from dataclasses import dataclass

from maps.satd import Exhibit
from src_agent.tours.travel_times import TravelModel

SLACK_S = 15.0
MAX_NODES = 20_000
END_THRESHOLD_S = 45.0  # s left below which a tour ends: no presentation (30-90 s) plus its trip fits
_TIE = 1e-6  # s: deviations closer than this are equally good fits


@dataclass(frozen=True)
class Tour:
    """The exhibits still to present, in order, and what that is predicted to take (s), ending at
    `end`; `budget_s` is the time that was left when it was composed."""

    exhibits: tuple[str, ...]
    predicted_s: float
    budget_s: float
    end: str = "central-area"
    exact: bool = True  # False when the search hit its node bound
    nodes: int = 0  # prefixes the search expanded

    @property
    def deviation_s(self) -> float:
        return abs(self.predicted_s - self.budget_s)


def should_end(time_left: float, threshold: float = END_THRESHOLD_S) -> bool:
    """Whether the tour is over: the remaining time is below the threshold (then MINERVA returns
    to the central area)."""
    return time_left < threshold


def _pairset(pairs: Iterable[Collection[str]]) -> frozenset[frozenset[str]]:
    return frozenset(frozenset(p) for p in pairs)


def compose_tour(
    at: str,
    visited: Collection[str],
    time_left: float,
    exhibits: Mapping[str, Exhibit],
    pairs: Iterable[Collection[str]],
    times: TravelModel,
    *,
    end: str = "central-area",
    max_len: int | None = None,
    slack_s: float = SLACK_S,
    among: Collection[str] | None = None,
    max_nodes: int = MAX_NODES,
) -> Tour:
    """The tour from `at` that best fits `time_left` (see the module docstring). `among` restricts
    the exhibits (a tour about one topic)."""
    pairset = _pairset(pairs)
    seen = set(visited) | {at}
    names = [n for n in exhibits if n not in seen and (among is None or n in among)]
    limit = time_left + slack_s
    talk = [exhibits[n].talk_s for n in names]
    to_end = [times.estimate(n, end).mean for n in names]
    index = {n: i for i, n in enumerate(names)}
    adj: list[list[tuple[int, float]]] = [[] for _ in names]
    for p in pairset:
        a, b = sorted(p)
        if a in index and b in index:
            i, j = index[a], index[b]
            adj[i].append((j, times.estimate(a, b).mean + talk[j]))
            adj[j].append((i, times.estimate(b, a).mean + talk[i]))
    for row in adj:
        row.sort()  # map order: deterministic ties
    if at in exhibits:
        first = [index[n] for n in names if frozenset((at, n)) in pairset]
    else:
        first = list(range(len(names)))
    first_cost = {j: times.estimate(at, names[j]).mean + talk[j] for j in first}
    min_end = min(to_end, default=0.0)
    depth_cap = len(names) if max_len is None else max(0, min(max_len, len(names)))

    home = 0.0 if at == end else times.estimate(at, end).mean
    best_seq: tuple[int, ...] = ()
    best_dev, best_len, best_pred = abs(home - time_left), 0, home
    nodes = 0
    exhausted = False
    seq: list[int] = []

    def consider(elapsed: float, i: int) -> None:
        nonlocal best_dev, best_len, best_seq, best_pred
        predicted = elapsed + to_end[i]
        if predicted > limit:
            return
        dev = abs(predicted - time_left)
        if dev < best_dev - _TIE or (dev <= best_dev + _TIE and len(seq) > best_len):
            best_dev, best_len, best_seq, best_pred = dev, len(seq), tuple(seq), predicted

    def promising(elapsed: float) -> bool:
        floor = elapsed + min_end  # no extension ends sooner than this
        return floor <= limit and floor - time_left <= best_dev + _TIE

    def expand(i: int, elapsed: float, mask: int) -> None:
        nonlocal nodes, exhausted
        nodes += 1
        if nodes > max_nodes:
            exhausted = True
            return
        consider(elapsed, i)
        if len(seq) >= depth_cap:
            return
        for j, step in adj[i]:
            if mask >> j & 1:
                continue
            e2 = elapsed + step
            if not promising(e2):
                continue
            seq.append(j)
            expand(j, e2, mask | 1 << j)
            seq.pop()
            if exhausted:
                return

    if depth_cap > 0:
        for j in first:
            e = first_cost[j]
            if not promising(e):
                continue
            seq.append(j)
            expand(j, e, 1 << j)
            seq.pop()
            if exhausted:
                break
    best_tour = tuple(names[i] for i in best_seq)
    return Tour(best_tour, best_pred, time_left, end, exact=not exhausted, nodes=min(nodes, max_nodes))


def predicted_duration(
    tour: Iterable[str],
    at: str,
    exhibits: Mapping[str, Exhibit],
    times: TravelModel,
    end: str = "central-area",
) -> float:
    """What a given sequence is predicted to take from `at`, ending at `end` (s)."""
    total, here = 0.0, at
    for name in tour:
        total += (0.0 if here == name else times.estimate(here, name).mean) + exhibits[name].talk_s
        here = name
    return total + (0.0 if here == end else times.estimate(here, end).mean)


def static_tours(
    exhibits: Mapping[str, Exhibit],
    pairs: Iterable[Collection[str]],
    n: int,
    seed: int,
    *,
    times: TravelModel,
    budget_s: float = 360.0,
    start: str = "central-area",
    end: str = "central-area",
    tries: int = 200,
) -> list[Tour]:
    """The baseline of the book's Fig. 6.10 ("tours were precomposed by static sequences of
    exhibits"): `n` different fixed tours from `start`, each a valid sequence (consecutive
    exhibits form tour pairs) whose duration under `times` (the prior, for the bench) is about
    `budget_s`. Each is the best fit among `tries` random walks over the pair graph (seeded, so
    the list is fixed). Fewer than `n` come back only when there are not that many walks."""
    rng = random.Random(seed)
    pairset = _pairset(pairs)
    neighbours: dict[str, list[str]] = {name: [] for name in exhibits}
    for p in sorted(tuple(sorted(p)) for p in pairset):
        a, b = p
        neighbours[a].append(b)
        neighbours[b].append(a)
    names = list(exhibits)
    out: list[Tour] = []
    chosen: set[tuple[str, ...]] = set()
    for _ in range(n):
        best: Tour | None = None
        for _ in range(tries):
            walk = [rng.choice(names)]
            tour = Tour((), 0.0, budget_s, end)
            while True:
                pred = predicted_duration(walk, start, exhibits, times, end)
                if pred > budget_s + SLACK_S:
                    break
                candidate = Tour(tuple(walk), pred, budget_s, end)
                if candidate.deviation_s <= tour.deviation_s or not tour.exhibits:
                    tour = candidate
                options = [x for x in neighbours[walk[-1]] if x not in walk]
                if not options:
                    break
                walk.append(rng.choice(options))
            if (
                tour.exhibits
                and tour.exhibits not in chosen
                and (best is None or tour.deviation_s < best.deviation_s)
            ):
                best = tour
        if best is None:
            break
        chosen.add(best.exhibits)
        out.append(best)
    return out
