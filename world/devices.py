"""Small devices on the robot: the pan-tilt head and the four coloured buttons with lights.

The pan-tilt unit slews at a finite rate within its mechanical limits (a Directed Perception
PTU-46-like head), so an image grabbed right after a pointing command may still show the old
view. Buttons are pressed by people (or an operator) and drained by the buttons server.
"""

from __future__ import annotations

import math

from maps import b21

PAN_LIMIT = math.radians(159.0)
TILT_MIN, TILT_MAX = math.radians(-47.0), math.radians(31.0)
PAN_RATE = math.radians(90.0)  # rad/s
TILT_RATE = math.radians(90.0)
LIGHT_MODES = ("off", "on", "blink")


def _toward(x: float, target: float, step: float) -> float:
    return target if abs(target - x) <= step else x + math.copysign(step, target - x)


class PanTilt:
    """Pan (left positive) and tilt (up positive) in radians."""

    def __init__(self) -> None:
        self.pan = self.tilt = 0.0
        self.pan_target = self.tilt_target = 0.0

    def point(self, pan: float, tilt: float) -> None:
        if not (math.isfinite(pan) and math.isfinite(tilt)):
            raise ValueError("pan and tilt must be finite (radians)")
        self.pan_target = min(max(pan, -PAN_LIMIT), PAN_LIMIT)
        self.tilt_target = min(max(tilt, TILT_MIN), TILT_MAX)

    def update(self, dt: float) -> None:
        self.pan = _toward(self.pan, self.pan_target, PAN_RATE * dt)
        self.tilt = _toward(self.tilt, self.tilt_target, TILT_RATE * dt)


class Buttons:
    """Lights (off/on/blink per colour) and the queue of presses (t, colour)."""

    def __init__(self) -> None:
        self.lights: dict[str, str] = {c: "off" for c in b21.BUTTONS}
        self._presses: list[tuple[float, str]] = []

    def set_light(self, colour: str, mode: str) -> None:
        if colour not in self.lights:
            raise ValueError(f"unknown button {colour!r} (expected one of: {', '.join(b21.BUTTONS)})")
        if mode not in LIGHT_MODES:
            raise ValueError(f"unknown light mode {mode!r} (expected one of: {', '.join(LIGHT_MODES)})")
        self.lights[colour] = mode

    def press(self, t: float, colour: str) -> None:
        if colour not in self.lights:
            raise ValueError(f"unknown button {colour!r}")
        self._presses.append((t, colour))

    def drain(self) -> list[tuple[float, str]]:
        out, self._presses = self._presses, []
        return out
