"""The distance filter of the MCL (Fox et al.; RHINO's and MINERVA's museums): a visitor in front
of a tracked robot is left out of the sensor update, the map's surfaces are not."""

from __future__ import annotations

import math

import numpy as np

from maps import b21
from maps.satd import SatdMap
from modules.localization.mcl import Mcl, MclParams
from world.scenario import parse_scenario
from world.sim import World


def test_a_visitor_ahead_is_filtered_out_and_the_walls_are_kept():
    museum = SatdMap.load("museum")
    text = "name: t\nmap: museum\nrobot: {pose: [16.0, 8.5, 0]}\n"
    text += 'visitors: {attracted: 0, schedule: [["00:00", 1]]}\n'
    world = World(museum, parse_scenario(text, "t", museum), seed=0)
    assert world.visitors is not None
    (v,) = world.visitors.people
    v.x, v.y, v.vx, v.vy, v.state, v.until = 17.5, 8.5, 0.0, 0.0, "viewing", 1e9
    scan = world.laser_scan(noise=False).astype(float)
    assert scan[180] < 1.5  # the visitor, 1.5 m ahead
    angles = b21.laser_angles()
    mcl = Mcl.from_map(museum, 0.05, MclParams(distance_filter=True), seed=0)
    mcl.init_pose(16.0, 8.5, 0.0, sigma=(0.05, math.radians(2.0)))
    out = mcl.distance_filtered(scan, angles)
    assert out[180] == b21.LASER_RANGE and mcl.filtered >= 1
    kept = np.ones(360, bool)
    kept[170:191] = False  # around the visitor
    assert np.array_equal(out[kept], scan[kept])  # pillars, plinths and walls stay
    spread = Mcl.from_map(museum, 0.05, MclParams(distance_filter=True), seed=0)
    spread.init_global()
    assert np.array_equal(spread.distance_filtered(scan, angles), scan)  # no pose to filter against
