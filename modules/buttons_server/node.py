"""The buttons server process.

`srv/light` {colour, mode: off|on|blink}; presses are published on `press`; the action
`act/wait_press` {colours, timeout, since} succeeds with the colour pressed, or fails with
`timeout` after `timeout` sim seconds. With `since` (sim time) a press already made after it
counts: a controller that restarted while somebody answered it asks with the time it first
asked, and learns that the press it missed was made. A goal with unknown arguments, a
`timeout` that is not a number in [0, MAX_TIMEOUT] (a NaN one never expired) or a `since` that
is not a finite number is refused with the reason.
"""

from __future__ import annotations

import math
from collections import deque
from typing import Any

from maps.b21 import BUTTONS
from tcx import keys, topics
from tcx.actions import ActionServer, GoalHandle
from tcx.messages import ButtonLight, ButtonPress
from tcx.module import Module

MODES = ("off", "on", "blink")
HISTORY = 32  # presses remembered for `since`
MAX_TIMEOUT = 3600.0  # sim s a wait_press goal may wait (the SRC waits 30 s for an answer)
GOAL_ARGS = frozenset({"colours", "timeout", "since"})


def _number(value: Any) -> bool:
    return not isinstance(value, bool) and isinstance(value, (int, float)) and math.isfinite(value)


class ButtonsServer(Module):
    """Lights the robot's buttons and reports presses, also as a wait-for-press action."""

    NAME = "buttons_server"

    def setup(self) -> None:
        self.lights = {c: "off" for c in BUTTONS}
        self.presses = 0
        self.history: deque[tuple[float, str]] = deque(maxlen=HISTORY)
        self.waiting: dict[str, tuple[GoalHandle, set[str]]] = {}
        self.bus.serve(keys.srv(self.NAME, "light"), self._light)
        self.bus.on(topics.HW_BUTTON_PRESS, self._on_press)
        self.actions = ActionServer(self.bus, self.NAME, "wait_press", self._on_goal, self._on_cancel)

    def _light(self, args: dict[str, Any]) -> dict[str, str]:
        colour, mode = args["colour"], args.get("mode", "on")
        if colour not in BUTTONS:
            raise ValueError(f"unknown button {colour!r:.40}; the buttons are {', '.join(BUTTONS)}")
        if mode not in MODES:
            raise ValueError(f"unknown light mode {mode!r:.40}; use {', '.join(MODES)}")
        self.lights[colour] = mode
        self.bus.send(topics.HW_BUTTON_LIGHT, ButtonLight(colour, mode))
        return dict(self.lights)

    def _on_press(self, msg: ButtonPress, _key: str) -> None:
        if msg.colour not in BUTTONS:
            self.bus.count_malformed(topics.HW_BUTTON_PRESS.key, ValueError(f"unknown button {msg.colour!r}"))
            return
        self.presses += 1
        self.history.append((float(msg.t), msg.colour))
        self.bus.send(topics.PRESS, msg)
        for goal_id, (handle, colours) in list(self.waiting.items()):
            if not colours or msg.colour in colours:
                del self.waiting[goal_id]
                handle.succeed(colour=msg.colour, t=msg.t)

    def _on_goal(self, handle: GoalHandle) -> None:
        unknown = set(handle.args) - GOAL_ARGS
        if unknown:
            raise ValueError(
                f"unknown arguments {sorted(map(str, unknown))[:5]} (known: {sorted(GOAL_ARGS)})"
            )
        given = handle.args.get("colours") or []
        if not isinstance(given, list) or not all(isinstance(c, str) for c in given):
            raise ValueError("colours must be a list of button colours")
        colours = set(given)
        if colours - set(BUTTONS):
            raise ValueError(f"unknown buttons {sorted(colours - set(BUTTONS))[:5]}")
        timeout = handle.args.get("timeout", 60.0)
        if not _number(timeout) or not 0.0 <= timeout <= MAX_TIMEOUT:
            raise ValueError(
                f"timeout must be a number of sim seconds in [0, {MAX_TIMEOUT:g}], not {timeout!r:.20}"
            )
        timeout = float(timeout)
        since = handle.args.get("since")
        if since is not None:
            if not _number(since):
                raise ValueError(f"since must be a finite sim time in seconds, not {since!r:.20}")
            made = next(
                ((t, c) for t, c in self.history if t > since and (not colours or c in colours)), None
            )
            if made is not None:
                handle.succeed(colour=made[1], t=made[0])
                return
        self.waiting[handle.goal_id] = (handle, colours)
        deadline = self.clock.now() + timeout
        self._arm_timeout(handle, deadline)

    def _arm_timeout(self, handle: GoalHandle, deadline: float) -> None:
        def check() -> None:
            if handle.done:
                return
            if self.clock.now() >= deadline:
                self.waiting.pop(handle.goal_id, None)
                handle.fail("timeout")
            else:
                self._arm_timeout(handle, deadline)

        self.loop.call_later(self.clock.wall_delay(deadline - self.clock.now()) + 0.005, check)

    def _on_cancel(self, handle: GoalHandle) -> None:
        self.waiting.pop(handle.goal_id, None)
        handle.cancelled()

    def info(self) -> dict[str, Any]:
        return {"presses": self.presses, "lights": self.lights, "waiting": len(self.waiting)}
