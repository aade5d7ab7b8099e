"""The base server process: relays commands to the hardware and its state to everyone."""

from __future__ import annotations

from typing import Any

from maps import b21
from modules.base_server.deadman import DeadMan
from tcx import keys, topics
from tcx.messages import Odometry, Velocity
from tcx.module import Module
from tcx.params import Param


class BaseServer(Module):
    """Velocity commands with a dead-man stop, odometry, bumpers and battery of the B21 base."""

    NAME = "base_server"
    PARAMS = {
        # read at start; colli commands every 0.1 sim s, the emulated base brakes by itself after 0.75
        "deadman_timeout": Param(0.5, min=0.1, max=1.0, doc="sim s without a command before a stop"),
        "max_speed": Param(0.95, min=0.0, max=b21.MAX_SPEED, doc="m/s: commands are clipped to this"),
        "max_turn_rate": Param(
            b21.MAX_TURN_RATE, min=0.0, max=b21.MAX_TURN_RATE, doc="rad/s: commands are clipped to this"
        ),
    }

    def setup(self) -> None:
        self.deadman = DeadMan(self.params["deadman_timeout"])
        self.commands = 0
        self.bus.on(topics.CMD_VEL, self._on_cmd)
        self.bus.on(topics.HW_ODOMETRY, self._on_odometry, latest=True)
        self.bus.on(topics.HW_BUMPERS, lambda m, _k: self.bus.send(topics.BUMPERS, m), latest=True)
        self.bus.on(topics.HW_BATTERY, lambda m, _k: self.bus.send(topics.BATTERY, m), latest=True)
        self.bus.serve(keys.srv(self.NAME, "stop"), lambda _a: self._stop())

    def _on_cmd(self, msg: Velocity, _key: str) -> None:
        v = max(-self.params["max_speed"], min(self.params["max_speed"], msg.v))
        w = max(-self.params["max_turn_rate"], min(self.params["max_turn_rate"], msg.w))
        self.deadman.command(self.clock.now())
        self.commands += 1
        self.bus.send(topics.HW_BASE_CMD, Velocity(v, w))
        self.loop.call_later(self.clock.wall_delay(self.deadman.timeout) + 0.001, self._check_deadman)

    def _check_deadman(self) -> None:
        if self.deadman.check(self.clock.now()):
            self.bus.send(topics.HW_BASE_CMD, Velocity(0.0, 0.0))

    def _stop(self) -> bool:
        self.deadman.tripped = True
        self.bus.send(topics.HW_BASE_CMD, Velocity(0.0, 0.0))
        return True

    def _on_odometry(self, msg: Odometry, _key: str) -> None:
        self.bus.send(topics.ODOMETRY, msg)
        if not self.deadman.tripped:
            self._check_deadman()

    def info(self) -> dict[str, Any]:
        return {"commands": self.commands, "deadman_trips": self.deadman.trips}
