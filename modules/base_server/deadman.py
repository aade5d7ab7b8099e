"""The dead-man switch: the base stops when its commander goes silent.

A controller that crashes or hangs must not leave the robot driving on its last command:
without a fresh command for `timeout` sim seconds the base is commanded to stop.
"""

from __future__ import annotations


class DeadMan:
    def __init__(self, timeout: float = 0.5) -> None:
        self.timeout = timeout
        self.last_command_t: float | None = None
        self.tripped = True
        self.trips = 0

    def command(self, t: float) -> None:
        self.last_command_t = t
        self.tripped = False

    def check(self, t: float) -> bool:
        """True exactly when the switch trips now (the caller then sends a stop)."""
        if self.tripped or self.last_command_t is None:
            return False
        if t - self.last_command_t >= self.timeout:
            self.tripped = True
            self.trips += 1
            return True
        return False
