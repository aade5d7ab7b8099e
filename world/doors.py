"""Door leaves moved by people at a human pace.

Nobody slams a door shut in zero time: a target angle set by `set_target` is approached at
~45 deg/s. A person pauses while the leaf, moving towards the robot, touches it (`blocked`), so doors
never shove the robot through a wall; a leaf that swings away from a robot leaning on it
moves freely. Angles are in radians: 0 closed, pi/2 fully open.
"""

from __future__ import annotations

import math

from maps.satd import SatdMap

DOOR_SPEED = math.radians(45.0)  # rad/s, a person pushing a door
MAX_ANGLE = math.pi / 2


def parse_door_state(state: str | float) -> float:
    """'open' | 'close' | 'closed' | degrees -> target angle (rad), clamped to [0, 90] deg."""
    if isinstance(state, str):
        if state == "open":
            return MAX_ANGLE
        if state in ("close", "closed"):
            return 0.0
        raise ValueError(f"door state must be open, close or an angle in degrees, got {state!r}")
    deg = float(state)
    if not math.isfinite(deg):
        raise ValueError(f"door angle must be finite, got {state!r}")
    return math.radians(min(max(deg, 0.0), 90.0))


class Doors:
    """Current and target angle of every door of the map."""

    def __init__(self, satd: SatdMap, initial: dict[str, float]) -> None:
        self.satd = satd
        self.angle: dict[str, float] = {name: initial.get(name, MAX_ANGLE) for name in satd.doors}
        self.target: dict[str, float] = dict(self.angle)
        self.blocked: set[str] = set()  # doors whose leaf touches the robot

    def set_target(self, door: str, angle: float) -> None:
        if door not in self.angle:
            raise KeyError(f"unknown door {door!r} (expected one of: {', '.join(self.angle)})")
        self.target[door] = min(max(angle, 0.0), MAX_ANGLE)

    def moving(self) -> list[str]:
        return [d for d, a in self.angle.items() if a != self.target[d]]

    def rates(self, h: float, robot: tuple[float, float]) -> dict[str, float]:
        """Angular speed (rad/s, opening positive) each moving door has during the next substep."""
        out = {}
        for d in self.moving():
            delta = self.target[d] - self.angle[d]
            out[d] = (
                0.0
                if d in self.blocked and self._towards(d, delta, robot)
                else math.copysign(min(abs(delta), DOOR_SPEED * h), delta) / h
            )
        return out

    def _towards(self, door: str, delta: float, robot: tuple[float, float]) -> bool:
        """Whether turning the leaf by `delta` (opening positive) sweeps it towards `robot`."""
        hx, hy, ex, ey = self.leaf(door)
        side = (ex - hx) * (robot[1] - hy) - (ey - hy) * (robot[0] - hx)  # > 0: robot left of the leaf
        turn_ccw = (delta > 0) == (self.satd.doors[door].side == "north")  # south leaves open clockwise
        return (side > 0) == turn_ccw

    def advance(self, rates: dict[str, float], h: float) -> list[str]:
        """Apply the rates for `h` s; returns the doors that reached their target."""
        arrived = []
        for d, rate in rates.items():
            if rate == 0.0:
                continue
            self.angle[d] += rate * h
            if abs(self.angle[d] - self.target[d]) < 1e-9:
                self.angle[d] = self.target[d]
                arrived.append(d)
        return arrived

    def leaf(self, door: str) -> tuple[float, float, float, float]:
        """The leaf as a line hinge -> free end, in world coordinates."""
        d = self.satd.doors[door]
        ex, ey = d.leaf_end(self.angle[door])
        return (d.hinge[0], d.hinge[1], ex, ey)
