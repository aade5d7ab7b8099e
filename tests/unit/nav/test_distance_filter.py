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


def test_the_recovery_hedge_does_not_widen_a_right_belief():
    """Scans that fit worse than the long-term average (a robot leaving a plinth it stood at for a
    talk, visitors next to walls) make the filter inject recovery particles. They are a hedge for
    the next scan, not part of this one's belief: the estimate must stay narrow at the true pose
    (it used to widen past `localized_accuracy`, and the guide relocalized a robot that was
    within centimetres of its pose)."""
    museum = SatdMap.load("museum")
    text = "name: t\nmap: museum\nrobot: {pose: [4.0, 11.0, -90]}\n"
    world = World(museum, parse_scenario(text, "t", museum), seed=0)
    angles = b21.laser_angles()
    mcl = Mcl.from_map(museum, 0.05, MclParams(distance_filter=True, beam_step=12, n_max=1500), seed=0)
    mcl.init_pose(4.0, 11.0, -math.pi / 2, sigma=(0.05, math.radians(2.0)))
    for _ in range(5):
        mcl.update_scan(world.laser_scan().astype(float), angles)
    resets = mcl.resets
    for _ in range(8):
        mcl.w_slow = 1.25 * mcl.w_fast  # the fit is a fifth below its average: inject
        mcl.update_scan(world.laser_scan().astype(float), angles)
        e = mcl.estimate()
        assert e.accuracy < 0.5 and math.hypot(e.x - 4.0, e.y - 11.0) < 0.15, e.accuracy
    assert mcl.resets > resets  # the recovery did inject
