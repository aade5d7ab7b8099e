"""Hints and the prior grid (book §6.4.3, Fig. 6.12): relations as Gaussians, errors, conditioning."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from maps.satd import SatdMap
from src_agent.search.hints import NEXT_TO_SIGMA, Hint, HintError, PriorGrid, prior_grid, uniform_prior
from src_agent.search.space import TOP_CATEGORIES, SearchSpace
from tests.unit.search.conftest import awing, awing_space


def _outline_distance(satd: SatdMap, name: str, pts: np.ndarray) -> np.ndarray:
    x0, y0, x1, y1 = satd.furniture[name].footprint()
    dx = np.maximum(np.maximum(x0 - pts[:, 0], pts[:, 0] - x1), 0.0)
    dy = np.maximum(np.maximum(y0 - pts[:, 1], pts[:, 1] - y1), 0.0)
    return np.hypot(dx, dy)


def test_next_to_puts_its_mass_around_the_landmark(satd: SatdMap, space: SearchSpace) -> None:
    prior = prior_grid([Hint("A-120", "next-to", "michael-desk", 1.0)], satd, space=space)
    d = _outline_distance(satd, "michael-desk", space.centres)
    w = prior.weights
    assert w[d <= 3 * NEXT_TO_SIGMA].sum() > 0.99  # within three sigmas of the outline
    assert w[d == 0].sum() == 0  # next to, not on it
    assert float(w @ d) < 1.5 * NEXT_TO_SIGMA  # most of it close to the edges
    assert prior.p_room("A-120") == pytest.approx(1.0)


def test_the_book_hints_sum_to_one_with_the_rest_spread_over_every_room(
    satd: SatdMap, space: SearchSpace
) -> None:
    hints = [Hint("A-120", "next-to", "michael-desk", 0.6), Hint("A-111", None, None, 0.3)]
    prior = prior_grid(hints, satd, space=space)
    assert prior.array.sum() == pytest.approx(1.0)
    assert prior.weights.min() > 0  # the unexplained tenth: anywhere
    rest = 0.1 / space.size
    a111 = space.cell_region == space.region_index("A-111")
    assert prior.p_room("A-111") == pytest.approx(0.3 + rest * a111.sum())
    assert prior.p_room("A-113") == pytest.approx(
        rest * (space.cell_region == space.region_index("A-113")).sum()
    )
    assert sum(prior.p_room(r) for r in space.regions) == pytest.approx(1.0)


def test_on_and_in_front_of_follow_the_landmark(satd: SatdMap, space: SearchSpace) -> None:
    on = prior_grid([Hint(None, "on", "meeting-table", 1.0)], satd, space=space)
    top = space.top.ravel()[space.flat] == space.tops.index("meeting-table")
    assert on.weights[~top].sum() == pytest.approx(0.0)
    front = prior_grid([Hint("A-111", "in-front-of", "wolfram-desk", 1.0)], satd, space=space)
    desk = satd.furniture["wolfram-desk"]
    ahead = (space.centres[:, 0] - desk.pose[0]) * math.cos(desk.pose[2]) - desk.size[
        1
    ] / 2  # front faces east
    assert front.weights[ahead > 0].sum() == pytest.approx(1.0)
    assert float(front.weights @ ahead) == pytest.approx(satd.approach_distance, abs=0.25)


def test_the_uninformed_prior_is_uniform_over_the_possible_cells(satd: SatdMap) -> None:
    prior = uniform_prior(satd)
    assert np.allclose(prior.weights, 1.0 / prior.space.size)
    assert prior.array.sum() == pytest.approx(1.0)
    assert prior.array[~prior.space.possible].sum() == 0
    assert prior.origin == (0.0, 0.0) and prior.resolution == 0.1


@pytest.mark.parametrize(
    ("hints", "reason"),
    [
        ([Hint("A-120", None, None, 0.7), Hint("A-111", None, None, 0.5)], "contradictory"),
        ([Hint("A-999", None, None, 0.5)], "unknown room 'A-999'"),
        ([Hint("A-120", "next-to", "bob-desk", 0.5)], "unknown landmark 'bob-desk'"),
        ([Hint("A-111", "next-to", "michael-desk", 0.5)], "michael-desk is in A-120, not in A-111"),
        ([Hint("A-111", "on", "wolfram-shelf", 0.5)], "nothing can be seen lying on a shelf"),
    ],
)
def test_hints_that_cannot_be_raise_with_their_reason(
    satd: SatdMap, space: SearchSpace, hints: list[Hint], reason: str
) -> None:
    with pytest.raises(HintError, match=reason):
        prior_grid(hints, satd, space=space)


@pytest.mark.parametrize("p", [1.5, -0.1, math.nan, math.inf])
def test_a_probability_outside_0_1_is_refused(p: float) -> None:
    with pytest.raises(HintError, match=r"not a probability in \[0, 1\]"):
        Hint("A-120", None, None, p)


@pytest.mark.parametrize(
    ("room", "relation", "landmark", "reason"),
    [
        ("A-120", "beside", "michael-desk", "unknown relation 'beside'"),
        ("A-120", "next-to", None, "needs a landmark"),
        ("A-120", None, "michael-desk", "a landmark needs a relation"),
        ("A-120", "in", "michael-desk", "'in' takes a room"),
        (None, None, None, "needs a room or a landmark"),
    ],
)
def test_malformed_hints_are_refused(
    room: str | None, relation: str | None, landmark: str | None, reason: str
) -> None:
    with pytest.raises(HintError, match=reason):
        Hint(room, relation, landmark, 0.5)


def test_without_room_removes_its_mass_and_renormalises(satd: SatdMap, space: SearchSpace) -> None:
    prior = prior_grid(
        [Hint("A-120", "next-to", "michael-desk", 0.6), Hint("A-111", None, None, 0.3)], satd, space=space
    )
    closed = prior.without_room("A-120")
    assert closed.p_room("A-120") == 0
    assert closed.weights.sum() == pytest.approx(1.0)
    scale = 1.0 / (1.0 - prior.p_room("A-120"))
    for room in ("A-111", "A-117", "hallway"):
        assert closed.p_room(room) == pytest.approx(prior.p_room(room) * scale)
    with pytest.raises(ValueError, match="unknown room"):
        prior.without_room("A-999")
    only = prior_grid([Hint("A-120", None, None, 1.0)], satd, space=space)
    with pytest.raises(ValueError, match="no probability mass"):
        only.without_room("A-120")


def test_samples_follow_the_distribution(satd: SatdMap, space: SearchSpace) -> None:
    prior = prior_grid([Hint("A-120", "next-to", "michael-desk", 0.6)], satd, space=space)
    rng = np.random.default_rng(1)
    cells = [space.cell_at(*prior.sample(rng)) for _ in range(2000)]
    assert min(cells) >= 0  # every sample lies in a possible cell
    share = np.mean(space.cell_region[cells] == space.region_index("A-120"))
    assert share == pytest.approx(prior.p_room("A-120"), abs=0.04)


def test_the_posterior_after_a_failed_look_moves_mass_elsewhere(space: SearchSpace) -> None:
    prior = PriorGrid(space, np.full(space.size, 1.0 / space.size))
    miss = np.ones(space.size)
    miss[: space.size // 2] = 0.0
    post = prior.given_not_seen(miss)
    assert post.weights[: space.size // 2].sum() == 0
    assert post.weights.sum() == pytest.approx(1.0)


def _valid_hint(draw: st.DrawFn) -> Hint:
    satd = awing()
    relation = draw(st.sampled_from(("next-to", "in-front-of", "on", "in", None)))
    if relation in ("in", None):
        return Hint(draw(st.sampled_from(awing_space().regions)), relation, None, 0.0)
    names = [f.name for f in satd.furniture.values() if relation != "on" or f.category in TOP_CATEGORIES]
    name = draw(st.sampled_from(names))
    room = draw(st.sampled_from((satd.furniture[name].room, None)))
    return Hint(room, relation, name, 0.0)


@st.composite
def _hint_sets(draw: st.DrawFn) -> list[Hint]:
    hints = [_valid_hint(draw) for _ in range(draw(st.integers(0, 5)))]
    shares = [draw(st.floats(0.0, 1.0)) for _ in range(len(hints) + 1)]  # the last one: the rest
    total = sum(shares) or 1.0
    return [Hint(h.room, h.relation, h.landmark, s / total) for h, s in zip(hints, shares)]


@settings(max_examples=40, deadline=None)
@given(_hint_sets())
def test_prior_grid_never_produces_nan_or_negative_mass(hints: list[Hint]) -> None:
    prior = prior_grid(hints, awing(), space=awing_space())
    assert np.isfinite(prior.weights).all()
    assert prior.weights.min() >= 0
    assert prior.weights.sum() == pytest.approx(1.0)
