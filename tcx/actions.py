"""Long-running actions (ROBOT-GOTO style): goal → accepted → feedback → success/failure.

Keys: `rhino/<m>/act/<name>/goal` and `/cancel` are queryables (the reply is the
acceptance), `/feedback` and `/result` are published with the goal id inside. A client that
loses the server (its liveliness token vanishes) gets a `failed` result with reason
`server-lost`, so a crash never leaves a plan waiting forever.

A publication reaches only the subscriptions zenoh has routed at that moment, so a result can
be lost (a client whose subscriptions are new, a goal that ends within its acceptance). The
server therefore keeps the results of its last `KEPT_RESULTS` goals and answers
`act/<name>/get_result {goal_id}` with the result, or status "running" or "unknown". The
client asks once right after the acceptance when its result subscription may not have been
routed when it sent the goal (the server had no result subscriber then, or the client's
subscriptions are younger than `SETTLE`), and then every `POLL` wall s while a goal is
accepted and its result unheard; a result heard either way is delivered once.
"""

from __future__ import annotations

import itertools
import os
import time
from collections import OrderedDict
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from tcx import keys
from tcx.bus import Bus
from tcx.loop import Timer
from tcx.messages import ActionCancel, ActionFeedback, ActionGoal, ActionResult, Reply

KEPT_RESULTS = 64  # finished goals whose results the server still answers to get_result
POLL = 2.0  # wall s between get_result questions for a goal accepted but unanswered
SETTLE = 1.0  # wall s after which a client's subscriptions are taken to be routed everywhere
FINAL = ("succeeded", "failed", "cancelled")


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
        result = ActionResult(self.goal_id, status, reason, data)
        self._server.goals.pop(self.goal_id, None)
        self._server._keep(result)
        self._server.bus.publish(self._server.key("result"), result)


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
        self.results: OrderedDict[str, ActionResult] = OrderedDict()  # the last KEPT_RESULTS
        bus.serve(self.key("goal"), self._goal, ActionGoal)
        bus.serve(self.key("cancel"), self._cancel, ActionCancel)
        bus.serve(self.key("get_result"), self._get_result)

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
        # `routed`: some subscriber of results was known when the goal was accepted (if none
        # was, the client's was not, and it asks for the result at once).
        return {"accepted": True, "routed": self.bus.routable(self.key("result"), queryable=False)}

    def _keep(self, result: ActionResult) -> None:
        self.results[result.goal_id] = result
        self.results.move_to_end(result.goal_id)
        while len(self.results) > KEPT_RESULTS:
            self.results.popitem(last=False)

    def _get_result(self, args: dict[str, Any]) -> dict[str, Any]:
        """`get_result {goal_id}`: the goal's result (goal_id, status, reason, data), or status
        "running" (not finished) or "unknown" (never seen here, or finished too long ago)."""
        goal_id = args.get("goal_id") if isinstance(args, dict) else None
        if not isinstance(goal_id, str):
            raise ValueError(f"goal_id must be a string, got {goal_id!r:.60}")
        result = self.results.get(goal_id)
        if result is not None:
            return {"goal_id": goal_id, "status": result.status, "reason": result.reason, "data": result.data}
        return {"goal_id": goal_id, "status": "running" if goal_id in self.goals else "unknown"}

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
    poll: Timer | None = None  # asks get_result every POLL s while accepted and unanswered


class ActionClient:
    """Sends goals to one action and routes its feedback/results to per-goal callbacks."""

    _ids = itertools.count(1)

    def __init__(self, bus: Bus, module: str, name: str) -> None:
        self.bus, self.module, self.name = bus, module, name
        self.goals: dict[str, _ClientGoal] = {}
        bus.subscribe(keys.act(module, name, "feedback"), ActionFeedback, self._on_feedback)
        bus.subscribe(keys.act(module, name, "result"), ActionResult, self._on_result)
        self._subscribed = time.monotonic()
        bus.watch_alive(self._on_alive)

    def wait_server(self, timeout: float) -> bool:
        """Block until zenoh routes goals to the server (False after `timeout` s); not on the loop."""
        return self.bus.wait_routable(keys.act(self.module, self.name, "goal"), timeout, queryable=True)

    def send_goal(
        self,
        args: dict[str, Any],
        on_result: Callable[[ActionResult], Any],
        on_feedback: Callable[[ActionFeedback], Any] | None = None,
        timeout: float = 2.0,
    ) -> str:
        goal_id = f"{self.bus.name}-{os.getpid()}-{next(self._ids)}"
        self.goals[goal_id] = _ClientGoal(on_result, on_feedback)
        young = time.monotonic() - self._subscribed < SETTLE

        def on_ack(reply: Any) -> None:
            goal = self.goals.get(goal_id)
            if goal is None:
                return
            if reply is None:
                self._finish(ActionResult(goal_id, "failed", "unavailable"))
            elif not reply.ok or not isinstance(reply.data, dict) or not reply.data.get("accepted"):
                data = reply.data if isinstance(reply.data, dict) else {}
                reason = reply.error or data.get("reason", "rejected")
                self._finish(ActionResult(goal_id, "failed", f"rejected: {reason}"))
            else:
                goal.accepted = True
                if young or not reply.data.get("routed", False):
                    self._ask_result(goal_id)  # its result may have gone out before we were routed
                if goal_id in self.goals:
                    goal.poll = self.bus.loop.call_every(POLL, lambda: self._ask_result(goal_id))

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

    def _ask_result(self, goal_id: str) -> None:
        """Ask the server for a goal's result (on the loop); a final answer finishes the goal."""
        if goal_id not in self.goals:
            return

        def on_reply(reply: Reply | None) -> None:
            data = reply.data if reply is not None and reply.ok and isinstance(reply.data, dict) else {}
            status = data.get("status")
            if status in FINAL:
                reason, extra = data.get("reason", ""), data.get("data")
                self._finish(
                    ActionResult(
                        goal_id,
                        status,
                        reason if isinstance(reason, str) else "",
                        extra if isinstance(extra, dict) else None,
                    )
                )
            elif status == "unknown":  # the server restarted or forgot: the result will never come
                self._finish(ActionResult(goal_id, "failed", "server-lost"))
            # "running", or no answer (a busy or restarting server): ask again in POLL s

        self.bus.call_async(
            keys.act(self.module, self.name, "get_result"), {"goal_id": goal_id}, on_reply, POLL
        )

    def _finish(self, res: ActionResult) -> None:
        goal = self.goals.pop(res.goal_id, None)
        if goal is not None:
            if goal.poll is not None:
                goal.poll.cancel()
            goal.on_result(res)

    def _on_alive(self, module: str, up: bool) -> None:
        if module == self.module and not up:
            for goal_id in list(self.goals):
                self._finish(ActionResult(goal_id, "failed", "server-lost"))
