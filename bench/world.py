"""Benchmark: how many sim seconds the world core runs per wall second, sensors included.

The robot drives laps of the hallway (a simple ground-truth waypoint follower) while the world
steps at the world process's physics period and every sensor is read at its `maps.b21` rate
(laser 10 Hz, sonar 4 Hz) and odometry every step, all on one core. Target: >= 20x real time,
so that `--speed 20` leaves the world process headroom. Also prints the cost of one laser and
one sonar scan.

    .venv/bin/python bench/world.py [--sim-seconds 300]
"""

from __future__ import annotations

import os

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import argparse
import math
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from maps import b21
from maps.satd import SatdMap
from world.scenario import parse_scenario
from world.sim import World

TARGET = 20.0
PHYSICS_DT = 0.02  # the world process's default step
LAP = [(26.0, 10.2), (26.0, 11.8), (4.0, 11.8), (4.0, 10.2)]


def command_toward(world: World, goal: tuple[float, float]) -> bool:
    """Set a velocity toward `goal`; True when it is reached."""
    x, y, th = world.truth_pose()
    dx, dy = goal[0] - x, goal[1] - y
    if math.hypot(dx, dy) < 0.15:
        return True
    err = (math.atan2(dy, dx) - th + math.pi) % (2 * math.pi) - math.pi
    v = 0.8 * max(0.0, math.cos(err)) ** 4 if abs(err) < 0.7 else 0.0
    world.set_base_command(v, max(-b21.MAX_TURN_RATE, min(b21.MAX_TURN_RATE, 2.5 * err)))
    return False


def run(sim_seconds: float) -> dict[str, float]:
    satd = SatdMap.load("a-wing")
    scenario = parse_scenario("name: bench\nrobot: {pose: [4.0, 10.2, 0]}\n", "bench", satd)
    world = World(satd, scenario, seed=1)
    next_laser = next_sonar = 0.0
    laser_time = sonar_time = 0.0
    n_laser = n_sonar = 0
    goal = 0
    t0 = time.perf_counter()
    while world.t < sim_seconds:
        if command_toward(world, LAP[goal]):
            goal = (goal + 1) % len(LAP)
        world.step(PHYSICS_DT)
        world.odometry()
        world.bumpers()
        if world.t + 1e-9 >= next_laser:
            s = time.perf_counter()
            world.laser_scan()
            laser_time += time.perf_counter() - s
            n_laser += 1
            next_laser += 1.0 / b21.LASER_RATE
        if world.t + 1e-9 >= next_sonar:
            s = time.perf_counter()
            world.sonar_scan()
            sonar_time += time.perf_counter() - s
            n_sonar += 1
            next_sonar += 1.0 / b21.SONAR_RATE
    wall = time.perf_counter() - t0
    return {
        "sim": world.t,
        "wall": wall,
        "rtf": world.t / wall,
        "laser_ms": 1e3 * laser_time / n_laser,
        "sonar_ms": 1e3 * sonar_time / n_sonar,
        "distance": world.distance,
        "collisions": len(world.collisions),
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sim-seconds", type=float, default=300.0)
    r = run(ap.parse_args().sim_seconds)
    print(
        f"world: {r['sim']:.0f} sim s in {r['wall']:.2f} wall s, driven {r['distance']:.0f} m, "
        f"{r['collisions']} collisions"
    )
    print(f"laser_scan: {r['laser_ms']:.3f} ms/call   sonar_scan: {r['sonar_ms']:.3f} ms/call")
    verdict = "PASS" if r["rtf"] >= TARGET else "MISS"
    print(f"real-time factor: {r['rtf']:.1f}x (target >= {TARGET:.0f}x) {verdict}")


if __name__ == "__main__":
    main()
