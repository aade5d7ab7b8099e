"""Ray casting: culling the segments to a wedge of bearings never changes what a ray in the wedge hits."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from maps.raycast import Segments, cast
from maps.satd import LASER_HEIGHT, SatdMap

SATD = SatdMap.load("a-wing")
SCENE = Segments.from_boxes([b for b in SATD.boxes() if b.seen_at(LASER_HEIGHT)])


@settings(max_examples=200, deadline=None)
@given(
    x=st.floats(1.0, 40.0),
    y=st.floats(1.0, 20.0),
    centre=st.floats(-math.pi, math.pi),
    lo=st.floats(-3.0, 0.0),
    width=st.floats(0.0, 3.0),
)
def test_a_wedge_keeps_every_segment_a_ray_inside_it_can_hit(
    x: float, y: float, centre: float, lo: float, width: float
) -> None:
    hi = min(lo + width, 3.0)
    rays = centre + np.linspace(lo, hi, 64)
    full = cast((x, y), rays, SCENE, 8.0)
    culled = cast((x, y), rays, SCENE.in_wedge(x, y, centre, lo, hi), 8.0)
    np.testing.assert_allclose(culled[0], full[0])


def test_a_narrow_wedge_drops_most_segments() -> None:
    kept = SCENE.in_wedge(10.6, 12.3, -math.pi / 2, -0.2, 0.2)
    assert 0 < kept.p.shape[0] < SCENE.p.shape[0] / 4
