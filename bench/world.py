"""Benchmark: how many sim seconds the world core runs per wall second, sensors included.

The robot drives laps of the hallway (a simple ground-truth waypoint follower) while the world
steps at the world process's physics period and every sensor is read at its `maps.b21` rate
(laser 10 Hz, sonar 4 Hz) and odometry every step, all on one core. Target: >= 20x real time,
so that `--speed 20` leaves the world process headroom. Also prints the cost of one laser and
one sonar scan.

`--map museum` drives laps of the exhibition hall instead; `--visitors N` fills the museum with
N visitors (world/visitors.py, 30 % of them drawn to the robot), to compare the crowd's cost
with the empty hall's (`--visitors 0`).

    .venv/bin/python bench/world.py [--sim-seconds 300] [--map museum [--visitors 15]]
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
LAPS = {
    "a-wing": [(26.0, 10.2), (26.0, 11.8), (4.0, 11.8), (4.0, 10.2)],
    "museum": [(32.0, 8.5), (32.0, 9.5), (8.0, 9.5), (8.0, 8.5)],  # between the rows of pillars
}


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


def run(sim_seconds: float, map_name: str = "a-wing", visitors: int | None = None) -> dict[str, float]:
    satd = SatdMap.load(map_name)
    lap = LAPS[map_name]
    text = f"name: bench\nmap: {map_name}\nrobot: {{pose: [{lap[-1][0]}, {lap[-1][1]}, 0]}}\n"
    if visitors is not None:
        text += f'visitors: {{attracted: 0.3, schedule: [["00:00", {visitors}]]}}\n'
    scenario = parse_scenario(text, "bench", satd)
    world = World(satd, scenario, seed=1)
    next_laser = next_sonar = 0.0
    laser_time = sonar_time = 0.0
    n_laser = n_sonar = 0
    goal = 0
    t0 = time.perf_counter()
    while world.t < sim_seconds:
        if command_toward(world, lap[goal]):
            goal = (goal + 1) % len(lap)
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
    ap.add_argument("--map", default="a-wing", choices=sorted(LAPS))
    ap.add_argument("--visitors", type=int, help="museum visitors (a `visitors:` section with this count)")
    args = ap.parse_args()
    r = run(args.sim_seconds, args.map, args.visitors)
    crowd = "" if args.visitors is None else f", {args.visitors} visitors"
    print(
        f"world ({args.map}{crowd}): {r['sim']:.0f} sim s in {r['wall']:.2f} wall s, "
        f"driven {r['distance']:.0f} m, {r['collisions']} collisions"
    )
    print(f"laser_scan: {r['laser_ms']:.3f} ms/call   sonar_scan: {r['sonar_ms']:.3f} ms/call")
    verdict = "PASS" if r["rtf"] >= TARGET else "MISS"
    print(f"real-time factor: {r['rtf']:.1f}x (target >= {TARGET:.0f}x) {verdict}")


if __name__ == "__main__":
    main()
