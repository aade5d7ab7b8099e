"""The value-iteration planner: exact against a Dijkstra oracle, paths through doorways, door
beliefs, via-points."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import dijkstra

from maps.satd import SatdMap
from modules.planner.navfn import BLOCK_COST, Planner, ValueIteration


def oracle(cost: np.ndarray, resolution: float, sources: np.ndarray) -> np.ndarray:
    """Dijkstra on the same graph: 8-connected free cells, edge = length x mean cell cost."""
    ny, nx = cost.shape
    free = cost < BLOCK_COST
    idx = np.arange(ny * nx).reshape(ny, nx)
    rows, cols, weights = [], [], []
    for dr, dc in ((0, 1), (1, 0), (1, 1), (1, -1)):
        a = idx[0 : ny - dr, max(0, -dc) : nx - max(0, dc)].ravel()
        b = idx[dr:ny, max(0, dc) : nx - max(0, -dc) or None].ravel()
        ok = free.ravel()[a] & free.ravel()[b]
        a, b = a[ok], b[ok]
        w = math.hypot(dr, dc) * resolution * 0.5 * (cost.ravel()[a] + cost.ravel()[b])
        rows += [a, b]
        cols += [b, a]
        weights += [w, w]
    graph = coo_matrix(
        (np.concatenate(weights), (np.concatenate(rows), np.concatenate(cols))), shape=(ny * nx, ny * nx)
    )
    return dijkstra(graph.tocsr(), indices=sources, min_only=True).reshape(ny, nx)


def assert_agree(values: np.ndarray, reference: np.ndarray) -> None:
    assert np.array_equal(np.isfinite(values), np.isfinite(reference)), "reachability differs from the oracle"
    fin = np.isfinite(reference)
    rel = np.abs(values[fin] - reference[fin]) / np.maximum(reference[fin], 1e-9)
    assert rel.max() < 1e-6, f"max relative difference {rel.max():.2e}"


def random_cost(rng: np.random.Generator, ny: int, nx: int, p_block: float) -> np.ndarray:
    cost = 1.0 + 3.0 * rng.random((ny, nx))
    cost[rng.random((ny, nx)) < p_block] = BLOCK_COST
    return cost


@pytest.mark.parametrize("seed", range(4))
def test_values_equal_dijkstra_on_random_grids(seed: int) -> None:
    rng = np.random.default_rng(seed)
    cost = random_cost(rng, 37, 53, 0.25)
    free = np.flatnonzero(cost.ravel() < BLOCK_COST)
    sources = rng.choice(free, size=3, replace=False)
    seeds = np.full(cost.shape, np.inf)
    seeds.ravel()[sources] = 0.0
    values, _, converged = ValueIteration(cost, 0.1).solve(seeds)
    assert converged
    assert_agree(values, oracle(cost, 0.1, sources))


@settings(max_examples=40, deadline=None)
@given(st.integers(2, 14), st.integers(2, 14), st.floats(0.0, 0.5), st.integers(0, 2**31 - 1))
def test_values_equal_dijkstra_property(ny: int, nx: int, p_block: float, seed: int) -> None:
    rng = np.random.default_rng(seed)
    cost = random_cost(rng, ny, nx, p_block)
    free = np.flatnonzero(cost.ravel() < BLOCK_COST)
    if free.size == 0:
        return
    source = rng.choice(free, size=1)
    seeds = np.full(cost.shape, np.inf)
    seeds.ravel()[source] = 0.0
    values, _, converged = ValueIteration(cost, 0.1).solve(seeds)
    assert converged
    assert_agree(values, oracle(cost, 0.1, source))


def test_a_wing_navigation_function_equals_dijkstra(planner: Planner, satd: SatdMap) -> None:
    nf = planner.navfn(satd.resolve_pose("michael-desk")[:2])
    assert nf.converged
    sources = np.flatnonzero(np.isfinite(nf.seeds.ravel()))
    assert_agree(nf.values, oracle(planner.grid.cost, planner.grid.resolution, sources))


def _path_cost(planner: Planner, path: np.ndarray) -> float:
    g = planner.grid
    cells = [g.cell(x, y) for x, y in path]
    total = 0.0
    for (r0, c0), (r1, c1) in zip(cells[:-1], cells[1:]):
        total += math.hypot(r1 - r0, c1 - c0) * g.resolution * 0.5 * (g.cost[r0, c0] + g.cost[r1, c1])
    return total


def test_path_from_a117_to_michaels_desk_avoids_walls_and_uses_the_a120_doorway(
    planner: Planner, satd: SatdMap
) -> None:
    start = satd.resolve_pose("A-117")
    goal = satd.resolve_pose("michael-desk")
    plan = planner.plan(goal[:2])
    path = plan.path(*start[:2])
    assert len(path) > 0 and plan.reachable(*start[:2])
    assert all(planner.grid.is_free(x, y) for x, y in path), "a path cell lies in the inflated obstacles"
    steps = np.hypot(*np.diff(path, axis=0).T)
    assert steps.max() <= planner.grid.resolution * math.sqrt(2) + 1e-9, "the path jumps"
    assert any(satd.doors["A-120"].doorway.contains(x, y) for x, y in path), (
        "the path misses the A-120 doorway"
    )
    assert any(satd.doors["A-117"].doorway.contains(x, y) for x, y in path), (
        "the path misses the A-117 doorway"
    )
    assert math.hypot(path[-1][0] - goal[0], path[-1][1] - goal[1]) <= planner.grid.resolution
    assert _path_cost(planner, path) == pytest.approx(
        plan.cost(*start[:2]), rel=1e-9
    )  # greedy policy is optimal


def test_path_keeps_to_the_middle_of_the_doorway(planner: Planner, satd: SatdMap) -> None:
    path = planner.plan(satd.resolve_pose("michael-desk")[:2]).path(*satd.resolve_pose("A-117")[:2])
    door = satd.doors["A-120"]
    xs = [x for x, y in path if door.doorway.contains(x, y)]
    assert abs(np.mean(xs) - door.centre[0]) < 0.15


def test_closed_door_makes_the_room_unreachable_and_reopening_restores_it(
    planner: Planner, satd: SatdMap
) -> None:
    start = satd.resolve_pose("A-117")[:2]
    goal = satd.resolve_pose("michael-desk")[:2]
    planner.set_door_beliefs({"A-120": 0.0})
    plan = planner.plan(goal)
    assert not plan.reachable(*start) and math.isinf(plan.cost(*start)) and len(plan.path(*start)) == 0
    planner.set_door_beliefs({"A-120": math.radians(35.0)})  # ajar: the B21 does not fit either
    assert not planner.plan(goal).reachable(*start)
    planner.set_door_beliefs({"A-120": math.radians(90.0)})
    plan = planner.plan(goal)
    assert plan.reachable(*start) and len(plan.path(*start)) > 0


def test_via_points_are_passed_in_order(planner: Planner, satd: SatdMap) -> None:
    start = satd.resolve_pose("A-117")[:2]
    goal = satd.resolve_pose("michael-desk")[:2]
    west = satd.places["hallway-west"].pose[:2]  # far beyond the A-120 door: a detour
    via_door = satd.doors["A-119"].doorway
    direct = planner.plan(goal).cost(*start)
    plan = planner.plan(goal, via=[via_door, west])
    path = plan.path(*start)
    assert len(plan.stages) == 3 and plan.cost(*start) > direct
    in_door = [i for i, (x, y) in enumerate(path) if via_door.contains(x, y)]
    near_west = [
        i
        for i, (x, y) in enumerate(path)
        if math.hypot(x - west[0], y - west[1]) <= planner.params.waypoint_radius + 1e-9
    ]
    assert in_door and near_west and in_door[0] < near_west[0], "via-points not passed in order"
    assert all(planner.grid.is_free(x, y) for x, y in path)
    assert math.hypot(path[-1][0] - goal[0], path[-1][1] - goal[1]) <= planner.grid.resolution


def test_policy_points_along_the_path(planner: Planner, satd: SatdMap) -> None:
    nf = planner.navfn(satd.resolve_pose("michael-desk")[:2])
    dx, dy = nf.descent(20.0, 10.6)  # in the hallway east of A-120: head west
    assert float(dx) < -0.9
    assert nf.value_at(20.0, 10.6) > nf.value_at(19.0, 10.6)
