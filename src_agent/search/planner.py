"""Resource-adaptive search plans (book §6.4.3, Figs 6.13-6.15).

A search plan is a sequence of search actions: drive to a viewpoint, take some looks there
(point the camera, run the target detection). What makes a plan good depends on the resources
the task grants (Fig. 6.13):

* no deadline: find the item as soon as possible on average — minimise the expected time to
  find, E[T] = ∫ P(not found by t) dt over the plan;
* a deadline: maximise the probability of finding the item by then, P(found by the deadline),
  and only among such plans the expected time; a step that cannot end before the deadline is
  never planned.

The planner works on looks. A look's gain is the probability mass it detects given that every
earlier look failed, Σ_cells prior · P(missed so far) · P(detect); gains shrink as the plan
grows (two looks at the same cells share their mass). Construction is greedy on gain per second
(travel there plus the look) — the order that is optimal when looks cost fixed times (Stone's
rule for searching boxes) — and is then improved by local search: every 2-opt reversal and
every relocation of a step is scored at once (vectorised) on the steps' masses, the best move is
taken, and the result is re-evaluated exactly (masses change with the order where looks
overlap). With a deadline the local search is the orienteering one: shorten the route, fill the
time freed with the best insertions that still end by the deadline, repeat; it starts both from
the deadline-constrained greedy plan and from the deadline-free plan cut at the deadline, so it
is never worse than the latter.

`SearchState` carries a search under way: the looks taken (the posterior given that they failed)
and what is out of reach; `replan_without_room` (a closed door, Fig. 6.15) and
`alternative_viewpoint` (a blocked viewpoint, Fig. 6.14) replan from it.
"""

from __future__ import annotations

import dataclasses
import functools
import math
import time
from collections.abc import Callable, Collection, Sequence
from dataclasses import dataclass

import numpy as np

from src_agent.search.hints import PriorGrid
from src_agent.search.viewpoints import Viewpoint, ViewpointSet

TravelTime = Callable[[tuple[float, float], tuple[float, float]], float]
Route = list[tuple[int, list[int]]]  # (viewpoint id, look ids) per step
Figures = tuple[list[float], list[list[float]], float]  # arrival per step, mass per look, end time

MIN_GAIN = 1e-5  # a look that finds less than this probability mass is not worth planning
COVERAGE = 0.95  # without a deadline the plan ends once it finds the item with this probability
ROUNDS = 6  # local search rounds (moves on fixed masses, then an exact evaluation)
BUDGET_S = 1.0  # s of wall time the local search may take (the plan must be ready in 2 s)
ALTERNATIVE_SHARE = 0.25  # an alternative viewpoint must see this share of what the blocked one saw
SWAPS = 4  # steps a deadline plan tries to drop for others (those that find least)
SOONER = 0.1  # probability a plan with a deadline gives up for finding the item sooner (see value)
START = -1  # the route's origin in travel-time rows


@dataclass(frozen=True)
class Step:
    """Drive to `viewpoint` (arriving `eta_s` after the plan starts), take `looks` there (camera
    bearings `bearings`); `p_looks` is each look's chance to find the item, `p_found_by` the
    chance that the item has been found by the end of this step."""

    viewpoint: Viewpoint
    looks: tuple[int, ...]
    bearings: tuple[float, ...]
    eta_s: float
    p_looks: tuple[float, ...]
    p_found_by: float


@dataclass(frozen=True)
class SearchPlan:
    """A search plan and what it promises under the prior it was evaluated with.

    `expected_time_to_find` is E[min(T, end of plan)]: the expected time to find when the plan
    finds the item surely (`p_found` = 1), else the expected search time.
    """

    steps: list[Step]
    expected_time_to_find: float
    p_found: float
    p_found_by_deadline: float  # = p_found without a deadline
    deadline: float | None
    duration_s: float
    look_s: float
    generation_s: float = 0.0

    def schedule(self) -> list[tuple[float, int]]:
        """(time the look is done, look id) for every look, in order."""
        return [(s.eta_s + (i + 1) * self.look_s, look) for s in self.steps for i, look in enumerate(s.looks)]

    def p_found_at(self, t: float) -> float:
        """P(found by time t) (s from the plan's start)."""
        p = (q for s in self.steps for q in s.p_looks)
        return float(sum(q for (done, _), q in zip(self.schedule(), p) if done <= t + 1e-9))


def plan_search(
    prior: PriorGrid,
    viewpoints: ViewpointSet,
    start_xy: tuple[float, float],
    travel_time: TravelTime,
    deadline: float | None = None,
    informed: bool = True,
    exclude: Collection[int] = (),
    budget_s: float = BUDGET_S,
) -> SearchPlan:
    """The search plan from `start_xy` for the item distributed as `prior` (Fig. 6.13).

    `deadline` (s from now): maximise P(found by then), else minimise the expected time to find.
    `informed=False` plans as if nothing were known (the uniform prior over the same cells): the
    systematic search of Fig. 6.13 (a, c); the plan's figures are then those of that prior.
    `exclude` names viewpoints out of reach; `budget_s` bounds the local search's wall time.
    """
    t0 = time.perf_counter()
    search = _Search(prior if informed else prior.uniform(), viewpoints, start_xy, travel_time, exclude)
    route = search.improve(search.greedy(None), None, t0 + budget_s)
    if deadline is not None:
        cut = search.cut(route, deadline)
        floor = search.p_by(cut, deadline) - 1e-9  # never worse than the deadline-free plan
        plans = []
        for i, seed in enumerate((cut, search.greedy(deadline))):  # each seed its share of the time left
            now = time.perf_counter()
            plans.append(search.orienteer(seed, deadline, now + (t0 + budget_s - now) / (2 - i)))
        route = max(
            (r for r in [cut, *plans] if search.p_by(r, deadline) >= floor),
            key=lambda r: search.value(r, deadline),
        )
    plan = search.plan(route, deadline)
    return dataclasses.replace(plan, generation_s=time.perf_counter() - t0)


def plan_from_order(
    prior: PriorGrid,
    viewpoints: ViewpointSet,
    start_xy: tuple[float, float],
    travel_time: TravelTime,
    order: Sequence[tuple[int, Sequence[int]]],
    deadline: float | None = None,
) -> SearchPlan:
    """The plan that visits the viewpoints and takes the looks of `order` as given, evaluated
    under `prior`: a fixed (systematic) search, or another planner's plan judged by other beliefs."""
    search = _Search(prior, viewpoints, start_xy, travel_time, ())
    return search.plan([(vp, list(looks)) for vp, looks in order], deadline)


class _Search:
    """One planning problem: the prior's mass over the cells, the looks, travel times (kept by row)."""

    def __init__(
        self,
        prior: PriorGrid,
        viewpoints: ViewpointSet,
        start_xy: tuple[float, float],
        travel_time: TravelTime,
        exclude: Collection[int],
    ) -> None:
        if not prior.space.compatible(viewpoints.space):
            raise ValueError("the prior and the viewpoints are defined over different search spaces")
        self.w = prior.weights
        self.vs = viewpoints
        self.start = start_xy
        self.travel = travel_time
        self.look_vp = np.arange(viewpoints.n_looks) // viewpoints.looks
        self.usable = np.ones(len(viewpoints.viewpoints), dtype=bool)
        self.usable[list(exclude)] = False
        self.by_cell = viewpoints.detection.tocsc()  # column slices: which looks see a cell
        self._rows: dict[int, np.ndarray] = {}
        self._figures: dict[tuple[tuple[int, tuple[int, ...]], ...], Figures] = {}

    # ------------------------------------------------------------------ evaluation
    def row(self, src: int) -> np.ndarray:
        """Travel times from `src` (START or a viewpoint id) to every viewpoint (inf: excluded)."""
        r = self._rows.get(src)
        if r is None:
            a = self.start if src == START else self.vs.viewpoints[src].xy
            r = np.array(
                [self.travel(a, vp.xy) if self.usable[vp.id] else math.inf for vp in self.vs.viewpoints]
            )
            self._rows[src] = r
        return r

    def figures(self, route: Route) -> Figures:
        """`run`'s arrival times, masses and end time, kept: the local search asks for the same
        routes again and again."""
        key = tuple((vp, tuple(looks)) for vp, looks in route)
        out = self._figures.get(key)
        if out is None:
            etas, found, end, _ = self.run(route)
            out = self._figures[key] = (etas, found, end)
        return out

    def run(self, route: Route) -> tuple[list[float], list[list[float]], float, np.ndarray]:
        """Arrival times, the mass each look finds, the end time, and P(missed | cell) afterwards."""
        miss = np.ones(self.vs.space.size)
        t, pos = 0.0, START
        etas: list[float] = []
        found: list[list[float]] = []
        for vp, looks in route:
            t += float(self.row(pos)[vp])
            etas.append(t)
            pos = vp
            found.append([self._see(look, miss) for look in looks])
            t += len(looks) * self.vs.look_s
        return etas, found, t, miss

    def _see(self, look: int, miss: np.ndarray, gains: np.ndarray | None = None) -> float:
        """Take `look`: the mass it finds; `miss` (and every look's gain in `gains`) updated."""
        cols, p = self.vs.look_cells(look)
        found = self.w[cols] * miss[cols] * p
        if gains is not None:
            gains -= self.by_cell[:, cols] @ found
        miss[cols] *= 1.0 - p
        return float(found.sum())

    def expected(self, route: Route) -> float:
        """E[min(T, end)]: the integral over the plan of P(not found yet)."""
        etas, found, end = self.figures(route)
        ls = self.vs.look_s
        mass = sum(m for ms in found for m in ms)
        when = sum(m * (eta + (i + 1) * ls) for eta, ms in zip(etas, found) for i, m in enumerate(ms))
        return when + end * max(0.0, 1.0 - mass)

    def p_by(self, route: Route, deadline: float) -> float:
        etas, found, _ = self.figures(route)
        ls = self.vs.look_s
        return sum(
            m
            for eta, ms in zip(etas, found)
            for i, m in enumerate(ms)
            if eta + (i + 1) * ls <= deadline + 1e-9
        )

    def plan(self, route: Route, deadline: float | None) -> SearchPlan:
        etas, found, end, _ = self.run(route)
        steps, total = [], 0.0
        for (vp, looks), eta, ms in zip(route, etas, found):
            total += sum(ms)
            steps.append(
                Step(
                    self.vs.viewpoints[vp],
                    tuple(looks),
                    tuple(self.vs.bearing(look) for look in looks),
                    eta,
                    tuple(ms),
                    total,
                )
            )
        return SearchPlan(
            steps,
            self.expected(route),
            total,
            total if deadline is None else self.p_by(route, deadline),
            deadline,
            end,
            self.vs.look_s,
        )

    # ------------------------------------------------------------------ construction
    def greedy(self, deadline: float | None) -> Route:
        """Looks by gain per second of getting there and looking, while they find enough: until
        `COVERAGE` without a deadline, else while they end by the deadline."""
        miss = np.ones(self.vs.space.size)
        gains = np.asarray(self.vs.detection @ self.w, dtype=float)
        used = np.zeros(self.vs.n_looks, dtype=bool)
        route: Route = []
        t, pos, found = 0.0, START, 0.0
        while deadline is not None or found < COVERAGE:
            cost = self.row(pos)[self.look_vp] + self.vs.look_s
            ok = ~used & (gains > MIN_GAIN) & np.isfinite(cost)
            if deadline is not None:
                ok &= t + cost <= deadline + 1e-9
            if not ok.any():
                return route
            look = int(np.argmax(np.where(ok, gains / cost, -np.inf)))
            vp = int(self.look_vp[look])
            if route and route[-1][0] == vp:
                route[-1][1].append(look)
            else:
                route.append((vp, [look]))
            t += float(cost[look])
            pos = vp
            used[look] = True
            found += self._see(look, miss, gains)
        return route

    def cut(self, route: Route, deadline: float) -> Route:
        """The route's looks that end by the deadline."""
        out: Route = []
        t, pos = 0.0, START
        for vp, looks in route:
            t += float(self.row(pos)[vp])
            pos = vp
            kept = [look for i, look in enumerate(looks) if t + (i + 1) * self.vs.look_s <= deadline + 1e-9]
            if len(kept) < len(looks):
                return out + [(vp, kept)] if kept else out
            out.append((vp, kept))
            t += len(looks) * self.vs.look_s
        return out

    # ------------------------------------------------------------------ local search
    def improve(self, route: Route, deadline: float | None, until: float) -> Route:
        """Reorder the steps to lower the expected time to find (ending by the deadline, if any)."""
        best, best_e = route, self.expected(route)
        for _ in range(ROUNDS):
            if time.perf_counter() > until or len(best) < 3:
                break
            _, found, _ = self.figures(best)
            cand = _merged([best[i] for i in self._reorder(best, [sum(ms) for ms in found], deadline, until)])
            e = self.expected(cand)
            if not e < best_e - 1e-9:
                break
            best, best_e = cand, e
        return best

    def orienteer(self, route: Route, deadline: float, until: float) -> Route:
        """Fill the time before the deadline with looks, then change the route while that is worth
        more: shorten it (2-opt and relocations on its duration) and fill the time freed, or drop a
        step and fill its time with other looks."""
        route = self.improve(self._insert(route, deadline) or route, deadline, until)
        while time.perf_counter() < until:
            better = self._shortened(route, deadline, until) or self._swapped(route, deadline, until)
            if better is None:
                return route
            route = better
        return route

    def _shortened(self, route: Route, deadline: float, until: float) -> Route | None:
        if len(route) < 3:
            return None
        longer = self._insert(
            _merged([route[i] for i in self._reorder(route, None, deadline, until)]), deadline
        )
        return self._if_better(longer, route, deadline, until)

    def _swapped(self, route: Route, deadline: float, until: float) -> Route | None:
        """Drop one of the `SWAPS` steps that find least and fill the time with other looks (not the
        dropped ones): the first such route worth more, if any."""
        _, found, _ = self.figures(route)
        for k in np.argsort([sum(ms) for ms in found])[:SWAPS]:
            if time.perf_counter() > until:
                break
            rest = route[:k] + route[k + 1 :]
            better = self._if_better(self._insert(rest, deadline, tabu=route[k][1]), route, deadline, until)
            if better is not None:
                return better
        return None

    def _if_better(self, cand: Route | None, route: Route, deadline: float, until: float) -> Route | None:
        """`cand`, ordered for E[T], if it is worth more than `route`."""
        if cand is None:
            return None
        cand = self.improve(cand, deadline, until)
        return cand if self.value(cand, deadline) > self.value(route, deadline) + 1e-9 else None

    def value(self, route: Route, deadline: float) -> float:
        """What a plan is worth with a deadline: P(found by it) first, but finding the item sooner
        on average is worth a little probability — `SOONER` for E[T] from 0 to the deadline, 1 %
        for a tenth of it — so that a plan does not postpone the likely places for a few looks more."""
        return self.p_by(route, deadline) - SOONER * self.expected(route) / deadline

    def _insert(self, route: Route, deadline: float, tabu: Sequence[int] = ()) -> Route | None:
        """Insert looks (not `tabu`) by gain per added second while the route ends by the deadline;
        None if none fits.

        A look at a viewpoint the route visits joins that step; another goes where it delays the
        rest of the route least in expectation (its delay times P(not found yet) there), so that
        filling the time left does not postpone the likely places.
        """
        _, found, end, miss = self.run(route)
        gains = np.asarray(self.vs.detection @ (self.w * miss), dtype=float)
        survival = 1.0 - np.cumsum([0.0] + [sum(ms) for ms in found])  # P(not found) after each stop
        used = np.zeros(self.vs.n_looks, dtype=bool)
        used[list(tabu)] = True
        for _, looks in route:
            used[looks] = True
        route = [(vp, list(looks)) for vp, looks in route]
        columns = np.arange(len(self.vs.viewpoints))
        inserted = False
        while True:
            stops = [START] + [vp for vp, _ in route]
            rows = np.array([self.row(s) for s in stops])  # (stops, viewpoints)
            delay = rows + self.vs.look_s  # appending after the last stop costs the way there
            if len(stops) > 1:
                nxt = np.array(stops[1:])
                delay[:-1] += rows[1:] - rows[np.arange(len(stops) - 1), nxt][:, None]
            for i, (vp, _) in enumerate(route):  # another look where the robot stands anyway
                delay[:, vp] = np.inf
                delay[i + 1, vp] = self.vs.look_s
            weighted = np.where(end + delay <= deadline + 1e-9, delay * survival[:, None], np.inf)
            where = np.argmin(weighted, axis=0)
            cost = np.where(np.isfinite(weighted[where, columns]), delay[where, columns], np.inf)[
                self.look_vp
            ]
            ok = ~used & (gains > MIN_GAIN) & np.isfinite(cost)
            if not ok.any():
                return route if inserted else None
            look = int(np.argmax(np.where(ok, gains / cost, -np.inf)))
            vp = int(self.look_vp[look])
            at = int(where[vp])  # after stop `at`
            if at > 0 and route[at - 1][0] == vp:
                route[at - 1][1].append(look)
            else:
                route.insert(at, (vp, [look]))
                survival = np.insert(survival, at + 1, survival[at])
                at += 1
            end += float(cost[look])
            used[look] = True
            inserted = True
            survival[at:] -= self._see(look, miss, gains)

    def _reorder(
        self, route: Route, masses: list[float] | None, deadline: float | None, until: float
    ) -> list[int]:
        """A better order of the route's steps by best-improvement 2-opt and relocation moves.

        With `masses` it lowers the expected time to find on those fixed masses — E = Σ_k travel
        into step k · P(not found before k) + Σ_k its looks · P(not found after k) up to a constant —
        keeping the end by the deadline; without, it shortens the route.
        """
        n = len(route)
        vps = np.array([vp for vp, _ in route])
        travel = np.array([self.row(s)[vps] for s in [START, *vps.tolist()]])  # (n + 1, n)
        durs = np.array([len(looks) for _, looks in route]) * self.vs.look_s
        m = np.zeros(n) if masses is None else np.array(masses)
        rest = max(0.0, 1.0 - float(m.sum()))
        moves = _moves(n)
        order = np.arange(n)
        best = _score(order[None, :], travel, durs, m, rest, masses is None, deadline)[0]
        while time.perf_counter() < until:
            perms = order[moves]
            scores = _score(perms, travel, durs, m, rest, masses is None, deadline)
            i = int(np.argmin(scores))
            if not scores[i] < best - 1e-9:
                break
            order, best = perms[i], float(scores[i])
        return order.tolist()


@functools.cache
def _moves(n: int) -> np.ndarray:
    """Every 2-opt reversal and every relocation of one step, as permutations of positions."""
    p = np.arange(n)[None, :]
    i, j = np.triu_indices(n, 1)
    i, j = i[:, None], j[:, None]
    reversals = np.where((p >= i) & (p <= j), i + j - p, p)
    a, b = np.nonzero(~np.eye(n, dtype=bool))  # move the step at position a to position b
    a, b = a[:, None], b[:, None]
    forward = (a < b) & (p >= a) & (p < b)
    backward = (a > b) & (p > b) & (p <= a)
    moved = np.where(p == b, a, np.where(forward, p + 1, np.where(backward, p - 1, p)))
    return np.vstack([reversals, moved])


def _score(
    perms: np.ndarray,
    travel: np.ndarray,
    durs: np.ndarray,
    masses: np.ndarray,
    rest: float,
    duration_only: bool,
    deadline: float | None,
) -> np.ndarray:
    """Objective of each order (rows of `perms`): route duration, or E[T] up to a constant; inf
    where the route would end after the deadline."""
    prev = np.hstack([np.zeros((len(perms), 1), dtype=np.int64), perms[:, :-1] + 1])
    legs = travel[prev, perms]
    total = legs.sum(axis=1) + durs.sum()
    if duration_only:
        score = total
    else:
        m = masses[perms]
        before = rest + np.cumsum(m[:, ::-1], axis=1)[:, ::-1]  # P(not found before step k)
        score = (legs * before).sum(axis=1) + (durs[perms] * (before - m)).sum(axis=1)
    if deadline is not None:
        score = np.where(total <= deadline + 1e-9, score, np.inf)
    return np.where(np.isfinite(total), score, np.inf)


def _merged(route: Route) -> Route:
    """Consecutive steps at the same viewpoint as one step."""
    out: Route = []
    for vp, looks in route:
        if out and out[-1][0] == vp:
            out[-1] = (vp, out[-1][1] + looks)
        else:
            out.append((vp, list(looks)))
    return out


@dataclass(frozen=True)
class SearchState:
    """A search under way: the planning prior, the looks taken so far (all failed), where the robot
    is and since when it searches, and the viewpoints out of reach."""

    prior: PriorGrid
    viewpoints: ViewpointSet
    travel_time: TravelTime
    position: tuple[float, float]
    deadline: float | None = None  # s from the start of the search
    elapsed_s: float = 0.0
    looked: tuple[int, ...] = ()
    excluded: frozenset[int] = frozenset()

    def posterior(self) -> PriorGrid:
        """Where the item is, given that the looks taken did not see it."""
        miss = np.ones(self.prior.space.size)
        for look in self.looked:
            cols, p = self.viewpoints.look_cells(look)
            miss[cols] *= 1.0 - p
        return self.prior.given_not_seen(miss)

    def after(self, step: Step, elapsed_s: float) -> SearchState:
        """The state once `step` has been carried out without finding the item."""
        return dataclasses.replace(
            self, position=step.viewpoint.xy, elapsed_s=elapsed_s, looked=self.looked + step.looks
        )

    def plan(self) -> SearchPlan:
        """The plan for the rest of the search (times from now; probabilities given the failures)."""
        remaining = None if self.deadline is None else max(0.0, self.deadline - self.elapsed_s)
        return plan_search(
            self.posterior(),
            self.viewpoints,
            self.position,
            self.travel_time,
            remaining,
            exclude=self.excluded,
        )


def replan_without_room(state: SearchState, room: str) -> tuple[SearchState, SearchPlan]:
    """A door found closed (Fig. 6.15): the item is not where the robot cannot look, so the room's
    probability goes to the other rooms and its viewpoints are out of reach; the rest is replanned.

    The viewpoints' sight lines into the room stay as they were: the room's cells carry no mass.
    """
    closed = dataclasses.replace(
        state,
        prior=state.prior.without_room(room),
        excluded=state.excluded | frozenset(state.viewpoints.in_region(room)),
    )
    return closed, closed.plan()


def alternative_viewpoint(
    state: SearchState, vp: Viewpoint, blocked: Collection[int], looks: Sequence[int] | None = None
) -> Viewpoint | None:
    """The viewpoint to use instead of a blocked one (Fig. 6.14): the reachable viewpoint that sees
    most of the probability mass `vp`'s looks (all of them unless `looks` is given) would have
    seen; None if the best sees less than `ALTERNATIVE_SHARE` of it — then the search action fails."""
    vs = state.viewpoints
    cells = np.zeros(vs.space.size)
    for look in range(vp.id * vs.looks, (vp.id + 1) * vs.looks) if looks is None else looks:
        cols, p = vs.look_cells(look)
        cells[cols] = 1.0 - (1.0 - cells[cols]) * (1.0 - p)
    mass = state.posterior().weights * cells
    seen = np.asarray(vs.coverage @ mass, dtype=float).ravel()
    out = set(blocked) | set(state.excluded) | {vp.id}
    seen[list(out)] = -1.0
    best = int(np.argmax(seen))
    if seen[best] < ALTERNATIVE_SHARE * float(mass.sum()) or seen[best] <= 0:
        return None
    return vs.viewpoints[best]
