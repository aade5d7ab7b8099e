"""A standing robot in a still office: the laser and sonar rays are cast once, yet the robot
still sees at once whatever changes — a door moving, being pushed — and the noise stays fresh."""

from __future__ import annotations

import numpy as np

from world.sim import World

STANDING = "name: memo\nrobot: {pose: [2.2, 10.4, -90]}\n"  # in the hallway, facing A-122's door


def _settle(world: World, seconds: float) -> None:
    for _ in range(int(seconds / 0.02)):
        world.step(0.02)


def test_still_scene_scans_differ_only_by_noise_and_match_a_fresh_cast(make_world):
    world = make_world(STANDING, seed=4)
    world.set_base_command(0.0, 0.0)
    _settle(world, 0.5)
    ideal = world.laser_scan(noise=False)
    a, b = world.laser_scan(), world.laser_scan()
    assert not np.array_equal(a, b)  # fresh noise every scan
    hit = ideal < 8.0
    assert np.median(np.abs(a[hit] - ideal[hit])) < 0.05
    fresh = World(world.satd, world.scenario, seed=4)  # nothing cached: the same ideal scan
    fresh.physics.teleport(*world.truth_pose())
    assert np.array_equal(fresh.laser_scan(noise=False), ideal)


def test_a_door_moving_in_front_of_a_standing_robot_shows_in_the_next_scan(make_world):
    world = make_world(STANDING, seed=4)
    world.set_base_command(0.0, 0.0)
    _settle(world, 0.5)
    before = world.laser_scan(noise=False)
    sonar_before = world.sonar_scan()
    world.set_door("A-122", "close" if world.door_angles()["A-122"] > 0.5 else "open")
    _settle(world, 0.2)  # a person moves the leaf at human speed: it has started to swing
    after = world.laser_scan(noise=False)
    assert np.sum(np.abs(after - before) > 0.05) >= 3
    assert world.sonar_scan().shape == sonar_before.shape


def test_a_push_shows_in_the_next_scan(make_world):
    world = make_world(STANDING, seed=4)
    world.set_base_command(0.0, 0.0)
    _settle(world, 0.5)
    before = world.laser_scan(noise=False)
    x, y, th = world.truth_pose()
    world.physics.teleport(x + 0.3, y, th)  # pushed (kidnapped) 30 cm
    assert np.sum(np.abs(world.laser_scan(noise=False) - before) > 0.05) >= 10
