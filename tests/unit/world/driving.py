"""A tiny ground-truth waypoint follower for world tests (the real controllers live in modules/)."""

from __future__ import annotations

import math

from maps import b21
from world.sim import World


def wrap(a: float) -> float:
    return (a + math.pi) % (2 * math.pi) - math.pi


def drive_to(
    world: World,
    x: float,
    y: float,
    speed: float = 0.6,
    tol: float = 0.08,
    timeout: float = 60.0,
    dt: float = 0.05,
) -> bool:
    """Turn toward (x, y) and drive there on true pose; False on timeout (e.g. blocked)."""
    end = world.t + timeout
    while world.t < end:
        px, py, th = world.truth_pose()
        dist = math.hypot(x - px, y - py)
        if dist < tol:
            world.set_base_command(0.0, 0.0)
            return True
        err = wrap(math.atan2(y - py, x - px) - th)
        w = max(-b21.MAX_TURN_RATE, min(b21.MAX_TURN_RATE, 2.5 * err))
        v = min(speed, 0.8 * dist + 0.05) * max(0.0, math.cos(err)) ** 4 if abs(err) < 0.7 else 0.0
        world.set_base_command(v, w)
        world.step(dt)
    world.set_base_command(0.0, 0.0)
    return False


def drive_path(world: World, points: list[tuple[float, float]], **kw: float) -> bool:
    return all(drive_to(world, x, y, **kw) for x, y in points)


def turn_to(world: World, heading: float, timeout: float = 20.0, dt: float = 0.05) -> bool:
    end = world.t + timeout
    while world.t < end:
        err = wrap(heading - world.truth_pose()[2])
        if abs(err) < 0.01 and abs(world.velocity[1]) < 0.05:
            world.set_base_command(0.0, 0.0)
            return True
        world.set_base_command(0.0, max(-b21.MAX_TURN_RATE, min(b21.MAX_TURN_RATE, 2.0 * err)))
        world.step(dt)
    world.set_base_command(0.0, 0.0)
    return False


def hold_command(world: World, v: float, w: float, seconds: float, dt: float = 0.05) -> None:
    """Command (v, w) at every step for `seconds`, as a controller does (the base's watchdog
    drops a command that is not repeated)."""
    for _ in range(int(round(seconds / dt))):
        world.set_base_command(v, w)
        world.step(dt)


def settle(world: World, seconds: float, dt: float = 0.05) -> None:
    world.set_base_command(0.0, 0.0)
    for _ in range(int(round(seconds / dt))):
        world.step(dt)
