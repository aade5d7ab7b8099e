"""Search plans (book §6.4.3, Figs 6.13-6.15) on hand-made cases: a corridor of ten 1 m cells."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from scipy import sparse

from src_agent.search.hints import Hint, PriorGrid, prior_grid
from src_agent.search.planner import (
    SearchState,
    alternative_viewpoint,
    plan_from_order,
    plan_search,
    replan_without_room,
)
from src_agent.search.space import SearchSpace
from src_agent.search.travel import GridTravelTime
from src_agent.search.viewpoints import Viewpoint, ViewpointSet, build_viewpoints
from tests.unit.search.conftest import tiny

START = (5.0, 0.5)


def _corridor() -> SearchSpace:
    """Cells 0..9 (centres x = 0.5 .. 9.5): "left" is 0..4, "right" 5..9."""
    region = np.array([[0] * 5 + [1] * 5])
    return SearchSpace(
        (0.0, 0.0), 1.0, ("left", "right"), region, np.zeros((1, 10)), (), np.full((1, 10), -1)
    )


def _viewpoints(space: SearchSpace, sees: list[tuple[float, dict[int, float]]]) -> ViewpointSet:
    """One look per viewpoint at x (y = 0.5), detecting the cells given with their probabilities."""
    rows = [i for i, (_, cells) in enumerate(sees) for _ in cells]
    cols = [c for _, cells in sees for c in cells]
    vals = [p for _, cells in sees for p in cells.values()]
    detection = sparse.csr_matrix((vals, (rows, cols)), shape=(len(sees), space.size))
    vps = tuple(
        Viewpoint(i, x, 0.5, space.regions[space.cell_region[int(x)]]) for i, (x, _) in enumerate(sees)
    )
    return ViewpointSet(space, vps, detection, looks=1, look_s=1.0)


def _walk(a: tuple[float, float], b: tuple[float, float]) -> float:
    return abs(a[0] - b[0])  # 1 m/s along the corridor


def _prior(space: SearchSpace, mass: dict[int, float]) -> PriorGrid:
    w = np.zeros(space.size)
    for cell, m in mass.items():
        w[cell] = m
    return PriorGrid(space, w)


def test_the_no_deadline_plan_is_as_good_as_any_fixed_order() -> None:
    space = _corridor()
    vs = _viewpoints(space, [(0.5, {0: 0.9}), (3.5, {3: 0.9}), (6.5, {6: 0.9}), (9.5, {9: 0.9})])
    prior = _prior(space, {0: 0.1, 3: 0.2, 6: 0.2, 9: 0.5})
    plan = plan_search(prior, vs, START, _walk)
    assert sorted(s.viewpoint.id for s in plan.steps) == [0, 1, 2, 3]
    fixed = plan_from_order(prior, vs, START, _walk, [(v, [v]) for v in range(4)])  # left to right
    every = [
        plan_from_order(prior, vs, START, _walk, [(v, [v]) for v in order])
        for order in itertools.permutations(range(4))
    ]
    assert plan.expected_time_to_find <= fixed.expected_time_to_find
    assert plan.expected_time_to_find == pytest.approx(min(p.expected_time_to_find for p in every))
    assert plan.p_found == pytest.approx(0.9)
    first = plan.steps[0]
    assert first.eta_s == pytest.approx(_walk(START, first.viewpoint.xy))
    assert [s.p_found_by for s in plan.steps] == sorted(s.p_found_by for s in plan.steps)


def test_the_deadline_plan_goes_for_what_it_can_get_in_time() -> None:
    """Near and little (0.3 at 1.5 m) or far and much (0.6 at 4.5 m the other way), 6 s to go:
    without a deadline near-then-far is the quicker on average; by the deadline far pays more."""
    space = _corridor()
    vs = _viewpoints(space, [(6.5, {6: 1.0}), (0.5, {0: 1.0})])
    prior = _prior(space, {6: 0.3, 0: 0.6, 9: 0.1})  # the tenth in cell 9 nobody sees
    free = plan_search(prior, vs, START, _walk)
    assert [s.viewpoint.id for s in free.steps] == [0, 1]
    bound = plan_search(prior, vs, START, _walk, deadline=6.0)
    assert [s.viewpoint.id for s in bound.steps] == [1]
    assert bound.p_found_by_deadline == pytest.approx(0.6)
    assert bound.p_found_by_deadline >= free.p_found_at(6.0) + 0.2


def test_the_deadline_plan_never_plans_what_cannot_be_reached_in_time() -> None:
    space = _corridor()
    vs = _viewpoints(space, [(1.5, {1: 1.0}), (6.5, {6: 1.0}), (9.5, {9: 1.0}), (5.5, {5: 0.5})])
    prior = _prior(space, {1: 0.5, 6: 0.1, 9: 0.3, 5: 0.1})

    def walls(a: tuple[float, float], b: tuple[float, float]) -> float:
        return math.inf if min(a[0], b[0]) < 2.0 else _walk(a, b)  # nothing left of x = 2 is reachable

    plan = plan_search(prior, vs, START, walls, deadline=4.0)
    assert plan.steps and all(math.isfinite(s.eta_s) for s in plan.steps)
    assert {s.viewpoint.id for s in plan.steps} <= {1, 3}  # 9.5 would end at 5.5 s
    assert all(done <= 4.0 for done, _ in plan.schedule())
    assert plan.duration_s <= 4.0


def test_a_closed_door_moves_the_rooms_probability_elsewhere() -> None:
    space = _corridor()
    vs = _viewpoints(space, [(1.5, {0: 0.9, 1: 0.9, 2: 0.9}), (7.5, {6: 0.9, 7: 0.9, 8: 0.9})])
    prior = _prior(space, {1: 0.6, 7: 0.4})
    state = SearchState(prior, vs, _walk, START)
    assert state.plan().steps[0].viewpoint.id == 0
    closed, plan = replan_without_room(state, "left")
    assert closed.prior.p_room("left") == 0 and closed.prior.p_room("right") == pytest.approx(1.0)
    assert closed.excluded == {0}
    assert [s.viewpoint.id for s in plan.steps] == [1]
    assert plan.p_found == pytest.approx(0.9)


def test_a_blocked_viewpoint_is_replaced_by_one_that_sees_the_same_cells() -> None:
    space = _corridor()
    vs = _viewpoints(
        space,
        [(2.5, {1: 0.9, 2: 0.9, 3: 0.9}), (2.0, {1: 0.8, 2: 0.8}), (8.5, {7: 0.9, 8: 0.9}), (4.5, {3: 0.2})],
    )
    prior = _prior(space, {1: 0.3, 2: 0.3, 3: 0.1, 8: 0.3})
    state = SearchState(prior, vs, _walk, START)
    assert alternative_viewpoint(state, vs.viewpoints[0], {0}) == vs.viewpoints[1]
    assert alternative_viewpoint(state, vs.viewpoints[0], {0, 1}) is None  # 4.5 sees too little of it


def test_after_a_failed_step_the_posterior_moves_on() -> None:
    space = _corridor()
    vs = _viewpoints(space, [(1.5, {1: 0.9}), (7.5, {7: 0.9})])
    state = SearchState(_prior(space, {1: 0.5, 7: 0.5}), vs, _walk, START, deadline=30.0)
    step = state.plan().steps[0]
    later = state.after(step, elapsed_s=step.eta_s + vs.look_s)
    seen = (1, 7)[step.viewpoint.id]
    assert later.posterior().weights[seen] == pytest.approx(0.05 / 0.55)
    assert later.plan().steps[0].viewpoint.id == 1 - step.viewpoint.id


def test_informed_beats_uninformed_on_a_map() -> None:
    satd = tiny()
    space = SearchSpace.from_map(satd)
    vs = build_viewpoints(satd, space)
    travel = GridTravelTime(satd)
    prior = prior_grid([Hint("N-1", None, None, 0.9)], satd, space=space)
    start = satd.robot_start[:2]
    informed = plan_search(prior, vs, start, travel)
    uninformed = plan_search(prior, vs, start, travel, informed=False)
    judged = plan_from_order(prior, vs, start, travel, [(s.viewpoint.id, s.looks) for s in uninformed.steps])
    assert informed.expected_time_to_find < judged.expected_time_to_find
    assert informed.steps[0].eta_s == pytest.approx(travel(start, informed.steps[0].viewpoint.xy))
    assert informed.generation_s < 2.0
