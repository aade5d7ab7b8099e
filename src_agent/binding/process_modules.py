"""Process modules backed by the bus (Fig. 2.12 over zenoh).

An `ActionProcessModule` maps activate/deactivate onto a module's action (goal / cancel),
feedback onto feedback fluents and the action's result onto success or failure (the reason
becomes the failure keyword, e.g. ":unreachable", ":server-lost"). A `ServiceProcessModule`
is a request/reply: it succeeds with the reply's data or fails with its error. Callbacks come
from the bus loop; `Activation.succeed/fail/feedback` hand them to the interpreter thread.
"""

from __future__ import annotations

from typing import Any, Callable

from src_agent.rpl import Activation, ProcessModule
from tcx.actions import ActionClient
from tcx.bus import Bus
from tcx.messages import ActionFeedback, ActionResult, Reply

Args = Callable[[dict[str, Any]], dict[str, Any]]
Events = Callable[..., None]


def _keyword(reason: str) -> str:
    return reason if reason.startswith(":") else ":" + (reason.split(":")[0].strip().replace(" ", "-") or "failed")


class ActionProcessModule(ProcessModule):
    def __init__(self, name: str, bus: Bus, module: str, action: str, args: Args,
                 feedback: dict[str, str] | None = None, exclusive: bool = False,
                 on_event: Events | None = None, result: dict[str, str] | None = None) -> None:
        """`feedback` maps action feedback fields to fluents, `result` success-result fields."""
        super().__init__(name)
        self.exclusive = exclusive
        self.client = ActionClient(bus, module, action)
        self.args, self.feedback_map, self.result_map = args, feedback or {}, result or {}
        self.on_event = on_event or (lambda *a, **k: None)

    def setup(self, interpreter: Any) -> None:
        super().setup(interpreter)
        for fluent in (*self.feedback_map.values(), *self.result_map.values()):
            if fluent in interpreter.fluents:  # the controller declared it: share it
                self.feedback[fluent] = interpreter.fluents[fluent]
            else:
                self.feedback_fluent(fluent)

    def activate(self, activation: Activation) -> None:
        try:
            goal = self.args(activation.params)
        except (KeyError, ValueError) as exc:
            activation.fail(":bad-parameters", error=str(exc))
            return
        self.on_event("start", self.name, goal)

        def on_feedback(fb: ActionFeedback) -> None:
            for field, fluent in self.feedback_map.items():
                if field in fb.data:
                    activation.feedback(fluent, fb.data[field])

        def on_result(res: ActionResult) -> None:
            self.on_event("end", self.name, {"status": res.status, "reason": res.reason})
            if res.status == "succeeded":
                for field, fluent in self.result_map.items():
                    if field in (res.data or {}):
                        activation.feedback(fluent, res.data[field])
                activation.succeed(res.data)
            else:
                activation.fail(_keyword(res.reason or res.status), **(res.data or {}))

        activation.handle = self.client.send_goal(goal, on_result, on_feedback)

    def deactivate(self, activation: Activation) -> None:
        if activation.handle is not None:
            self.client.cancel(activation.handle)


class ServiceProcessModule(ProcessModule):
    def __init__(self, name: str, bus: Bus, key: str, args: Args, on_reply: Callable[[Any], None] | None = None,
                 timeout: float = 3.0) -> None:
        super().__init__(name)
        self.bus, self.key, self.args, self.timeout = bus, key, args, timeout
        self.on_reply = on_reply

    def activate(self, activation: Activation) -> None:
        try:
            request = self.args(activation.params)
        except (KeyError, ValueError) as exc:
            activation.fail(":bad-parameters", error=str(exc))
            return

        def done(reply: Reply | None) -> None:
            if reply is None:
                activation.fail(":unavailable", service=self.key)
            elif not reply.ok:
                activation.fail(":request-refused", error=reply.error)
            else:
                if self.on_reply is not None:
                    self.on_reply(reply.data)
                activation.succeed(reply.data)

        self.bus.call_async(self.key, request, done, self.timeout)
