"""The navigation parameters a plan gives colli by region (`modules.colli.nav_params`), and a
control step under a subplan, called directly (no process)."""

from __future__ import annotations

import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from maps.satd import SatdMap
from modules.colli.controller import ColliController
from modules.colli.nav_params import ModeRegion, parameterized, parameters_at, parse_subplans
from modules.colli.travel_modes import MODES
from modules.planner.navfn import Planner
from tests.unit.nav.test_colli_controller import HALLWAY_Y, PARAMS, goto, inputs


def test_a_subplan_region_is_parsed_with_its_parameters_checked() -> None:
    (sp,) = parse_subplans(
        [{"name": "TRAVERSE-NARROW-PASSAGE", "region": [10, 7.5, 11, 8.5], "parameters": {"sonar": False}}]
    )
    assert sp.contains(10.5, 8.0) and not sp.contains(12.0, 8.0)
    assert sp.parameters == {"sonar": False}


@pytest.mark.parametrize(
    "bad, says",
    [
        ([{"name": "A", "region": [0, 0, 1, 1], "parameters": {"max-speed": 2.0}}], "max-speed"),
        ([{"name": "A", "region": [0, 0, 1, 1], "parameters": {"sonar": "maybe"}}], "sonar"),
        ([{"name": "A", "region": [0, 0, 1, 1], "parameters": {"turbo": 1}}], "turbo"),
        ([{"name": "A", "region": [1, 0, 0, 1]}], "region"),
        ([{"name": "A", "region": [0, 0, 1, float("nan")]}], "region"),
        ([{"name": "", "region": [0, 0, 1, 1]}], "name"),
        ([{"name": "A", "region": [0, 0, 1, 1], "extra": 1}], "subplan 0"),
        ("everything", "list"),
    ],
)
def test_bad_subplans_are_refused_with_the_reason_never_clipped(bad, says) -> None:
    with pytest.raises(ValueError, match=says):
        parse_subplans(bad)


@settings(max_examples=200, deadline=None)
@given(
    st.recursive(
        st.none() | st.booleans() | st.floats() | st.text(max_size=5),
        lambda c: st.lists(c, max_size=4) | st.dictionaries(st.text(max_size=8), c, max_size=4),
        max_leaves=12,
    )
)
def test_arbitrary_subplans_arguments_parse_or_raise_value_error(value) -> None:
    try:
        parse_subplans(value)
    except ValueError:
        pass


def test_the_inner_region_wins_where_subplans_overlap() -> None:
    wide = ModeRegion("HALLWAY", (0.0, 0.0, 10.0, 10.0), {"max-speed": 0.9, "sonar": True})
    inner = ModeRegion("DOOR", (4.0, 4.0, 5.0, 5.0), {"sonar": False})
    assert parameters_at([inner, wide], 4.5, 4.5, {}) == {"max-speed": 0.9, "sonar": False}
    assert parameters_at([inner, wide], 8.0, 8.0, {"security": 0.1}) == {
        "security": 0.1,
        "max-speed": 0.9,
        "sonar": True,
    }
    slow = parameterized(MODES["hallway"], {"max-speed": 0.4, "sonar": False, "security": 0.05})
    assert (slow.max_speed, slow.use_sonar, slow.security) == (0.4, False, 0.05)


def test_inside_a_subplan_the_step_drives_its_parameterization_and_reports_it(
    satd: SatdMap, planner: Planner
) -> None:
    pose = (20.0, HALLWAY_Y, math.pi)  # in the free hallway, facing the goal
    region = ModeRegion(
        "SLOW-HALLWAY", (18.0, 10.0, 22.0, 11.2), {"travel-mode": "hallway", "max-speed": 0.2}
    )
    fast = ColliController(satd, PARAMS)
    slow = ColliController(satd, PARAMS)
    free_g = goto(planner, (12.0, HALLWAY_Y, None))
    slow_g = goto(planner, (12.0, HALLWAY_Y, None), subplans=(region,))
    v_free = fast.step(free_g, inputs(10.0, pose, velocity=(0.2, 0.0)))
    v_slow = slow.step(slow_g, inputs(10.0, pose, velocity=(0.2, 0.0)))
    assert v_free.v > 0.25 and v_slow.v <= 0.2 + 1e-6  # hallway mode speeds up; the subplan holds 0.2 m/s
    assert v_slow.feedback is None or v_slow.feedback["subplan"] == "SLOW-HALLWAY"
    first = ColliController(satd, PARAMS).step(
        goto(planner, (12.0, HALLWAY_Y, None), subplans=(region,)), inputs(10.0, pose)
    )
    assert first.feedback is not None and first.feedback["subplan"] == "SLOW-HALLWAY"
    outside = ColliController(satd, PARAMS).step(
        goto(planner, (12.0, HALLWAY_Y, None), subplans=(region,)), inputs(10.0, (15.0, HALLWAY_Y, math.pi))
    )
    assert outside.feedback is not None and outside.feedback["subplan"] is None
