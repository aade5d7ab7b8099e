"""Long-running actions (ROBOT-GOTO style): goal → accepted → feedback → success/failure.

Keys: `rhino/<m>/act/<name>/goal` and `/cancel` are queryables (the reply is the
acceptance), `/feedback` and `/result` are published with the goal id inside. A client that
loses the server (its liveliness token vanishes) gets a `failed` result with reason
`server-lost`, so a crash never leaves a plan waiting forever.
"""

from __future__ import annotations

import itertools
import os
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from tcx import keys
from tcx.bus import Bus
from tcx.messages import ActionCancel, ActionFeedback, ActionGoal, ActionResult


@dataclass
class GoalHandle:
    """The server's view of one goal."""

    goal_id: str
    args: dict[str, Any]
    _server: ActionServer
    done: bool = False
    cancel_requested: bool = False

    def feedback(self, **data: Any) -> None:
        if not self.done:
            self._server.bus.publish(self._server.key("feedback"), ActionFeedback(self.goal_id, data))

    def succeed(self, **data: Any) -> None:
        self._finish("succeeded", "", data)

    def fail(self, reason: str, **data: Any) -> None:
        self._finish("failed", reason, data)

    def cancelled(self) -> None:
        self._finish("cancelled", "cancelled", {})

    def _finish(self, status: str, reason: str, data: dict[str, Any]) -> None:
        if self.done:
            return
        self.done = True
        self._server.goals.pop(self.goal_id, None)
        self._server.bus.publish(self._server.key("result"), ActionResult(self.goal_id, status, reason, data))


class ActionServer:
    """Serves one action; `on_goal(handle)` and `on_cancel(handle)` run on the module loop.

    `on_goal` may raise `ValueError` to reject a goal (the reason goes back to the caller).
    """

    def __init__(
        self,
        bus: Bus,
        module: str,
        name: str,
        on_goal: Callable[[GoalHandle], Any],
        on_cancel: Callable[[GoalHandle], Any],
    ) -> None:
        self.bus, self.module, self.name = bus, module, name
        self.on_goal, self.on_cancel = on_goal, on_cancel
        self.goals: dict[str, GoalHandle] = {}
        bus.serve(self.key("goal"), self._goal, ActionGoal)
        bus.serve(self.key("cancel"), self._cancel, ActionCancel)

    def key(self, part: str) -> str:
        return keys.act(self.module, self.name, part)

    def _goal(self, goal: ActionGoal) -> dict[str, Any]:
        handle = GoalHandle(goal.goal_id, goal.args, self)
        self.goals[goal.goal_id] = handle
        try:
            self.on_goal(handle)
        except ValueError as exc:
            self.goals.pop(goal.goal_id, None)
            return {"accepted": False, "reason": str(exc)}
        return {"accepted": True}

    def _cancel(self, req: ActionCancel) -> dict[str, Any]:
        handle = self.goals.get(req.goal_id)
        if handle is None:
            return {"accepted": False, "reason": "unknown or finished goal"}
        handle.cancel_requested = True
        self.on_cancel(handle)
        return {"accepted": True}


@dataclass
class _ClientGoal:
    on_result: Callable[[ActionResult], Any]
    on_feedback: Callable[[ActionFeedback], Any] | None
    accepted: bool = False
    feedback: list[dict[str, Any]] = field(default_factory=list)


class ActionClient:
    """Sends goals to one action and routes its feedback/results to per-goal callbacks."""

    _ids = itertools.count(1)

    def __init__(self, bus: Bus, module: str, name: str) -> None:
        self.bus, self.module, self.name = bus, module, name
        self.goals: dict[str, _ClientGoal] = {}
        bus.subscribe(keys.act(module, name, "feedback"), ActionFeedback, self._on_feedback)
        bus.subscribe(keys.act(module, name, "result"), ActionResult, self._on_result)
        bus.watch_alive(self._on_alive)

    def send_goal(
        self,
        args: dict[str, Any],
        on_result: Callable[[ActionResult], Any],
        on_feedback: Callable[[ActionFeedback], Any] | None = None,
        timeout: float = 2.0,
    ) -> str:
        goal_id = f"{self.bus.name}-{os.getpid()}-{next(self._ids)}"
        self.goals[goal_id] = _ClientGoal(on_result, on_feedback)

        def on_ack(reply: Any) -> None:
            goal = self.goals.get(goal_id)
            if goal is None:
                return
            if reply is None:
                self._finish(ActionResult(goal_id, "failed", "unavailable"))
            elif not reply.ok or not (reply.data or {}).get("accepted"):
                reason = reply.error or (reply.data or {}).get("reason", "rejected")
                self._finish(ActionResult(goal_id, "failed", f"rejected: {reason}"))
            else:
                goal.accepted = True

        self.bus.call_async(
            keys.act(self.module, self.name, "goal"), ActionGoal(goal_id, args), on_ack, timeout
        )
        return goal_id

    def cancel(self, goal_id: str) -> None:
        if goal_id in self.goals:
            self.bus.call_async(
                keys.act(self.module, self.name, "cancel"), ActionCancel(goal_id), lambda _r: None
            )

    def _on_feedback(self, fb: ActionFeedback, _key: str) -> None:
        goal = self.goals.get(fb.goal_id)
        if goal is not None and goal.on_feedback is not None:
            goal.on_feedback(fb)

    def _on_result(self, res: ActionResult, _key: str) -> None:
        if res.goal_id in self.goals:
            self._finish(res)

    def _finish(self, res: ActionResult) -> None:
        goal = self.goals.pop(res.goal_id, None)
        if goal is not None:
            goal.on_result(res)

    def _on_alive(self, module: str, up: bool) -> None:
        if module == self.module and not up:
            for goal_id in list(self.goals):
                self._finish(ActionResult(goal_id, "failed", "server-lost"))
