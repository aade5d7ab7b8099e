"""Process modules backed by the bus (Fig. 2.12 over zenoh).

An `ActionProcessModule` maps activate/deactivate onto a module's action (goal / cancel),
feedback onto feedback fluents and the action's result onto success or failure (the reason
becomes the failure keyword, e.g. ":unreachable", ":server-lost"). A `ServiceProcessModule`
is a request/reply: it succeeds with the reply's data or fails with its error; the fluents a
plan passes as parameters (its locally created fluents, Fig. 2.13) are set from the reply and
its `done` fluent is pulsed. A `VisualEventProcessModule` starts a visual event watcher and
routes the watcher's events into the three fluents its caller passed. Callbacks come from the
bus loop; they reach the interpreter thread through `Interpreter.post`.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from src_agent.rpl import Activation, Fluent, ProcessModule
from tcx import keys, topics
from tcx.actions import ActionClient
from tcx.bus import Bus
from tcx.messages import ActionFeedback, ActionResult, Reply, VisualEvent

Args = Callable[[dict[str, Any]], dict[str, Any]]
Events = Callable[..., None]


def _keyword(reason: str) -> str:
    return (
        reason
        if reason.startswith(":")
        else ":" + (reason.split(":")[0].strip().replace(" ", "-") or "failed")
    )


class ActionProcessModule(ProcessModule):
    def __init__(
        self,
        name: str,
        bus: Bus,
        module: str,
        action: str,
        args: Args,
        feedback: dict[str, str] | None = None,
        exclusive: bool = False,
        on_event: Events | None = None,
        result: dict[str, str] | None = None,
        traced_feedback: tuple[str, ...] = (),
    ) -> None:
        """`feedback` maps action feedback fields to fluents, `result` success-result fields;
        a change of a `traced_feedback` field is an event ("feedback", {field: value})."""
        super().__init__(name)
        self.traced_feedback = traced_feedback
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

        seen: dict[str, Any] = {}

        def on_feedback(fb: ActionFeedback) -> None:
            for field, fluent in self.feedback_map.items():
                if field in fb.data:
                    activation.feedback(fluent, fb.data[field])
            for field in self.traced_feedback:
                if field in fb.data and fb.data[field] != seen.get(field):
                    seen[field] = fb.data[field]
                    self.on_event("feedback", self.name, {field: fb.data[field]})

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


def reply_port(data: Any, port: str) -> Any:
    """An output port of a reply: its field `port` (hyphens read as _), else the field of its `result`."""
    key = port.replace("-", "_")
    if isinstance(data, dict):
        if key in data:
            return data[key]
        result = data.get("result")
        if isinstance(result, dict):
            return result.get(key)
    return None


class ServiceProcessModule(ProcessModule):
    """A request/reply process module.

    Fluent-valued parameters are the caller's output ports: `outputs` maps a parameter name to
    the reply field it receives; any other fluent parameter `<port>-out` receives the reply's
    `<port>` (or its result's). They are set before `done` is pulsed and the activation succeeds,
    so a plan that waits for `done` reads them complete.
    """

    def __init__(
        self,
        name: str,
        bus: Bus,
        key: str,
        args: Args,
        on_reply: Callable[[Any], None] | None = None,
        timeout: float = 3.0,
        outputs: dict[str, str] | None = None,
    ) -> None:
        super().__init__(name)
        self.bus, self.key, self.args, self.timeout = bus, key, args, timeout
        self.on_reply = on_reply
        self.outputs = outputs or {}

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
                self.interpreter.post(self._deliver, activation, reply.data)

        self.bus.call_async(self.key, request, done, self.timeout)

    def _deliver(self, activation: Activation, data: Any) -> None:
        """On the interpreter thread: output fluents, then DONE, then success."""
        if not activation.active:
            return  # the calling plan evaporated meanwhile
        for param, value in activation.params.items():
            if isinstance(value, Fluent) and param != "done":
                field = self.outputs.get(param, param[:-4] if param.endswith("-out") else None)
                if field is not None:
                    value.set(reply_port(data, field))
        done = activation.params.get("done")
        if isinstance(done, Fluent):
            done.pulse()
        activation.succeed(data)


class VisualEventProcessModule(ServiceProcessModule):
    """START-WATCHING-OUT-FOR-VISUAL-EVENTS (§3.1.4): start a watcher of an event class; then,
    for as long as it runs, its events reach the caller's three fluents — `status` (ready,
    active, interrupted, terminated), `new-event` (pulsed on each event) and `event` (the last
    event's designator: id, class, bounding box, time, image). The activation succeeds once the
    watcher runs, with its id (STOP-WATCHING-OUT-FOR-VISUAL-EVENTS stops it). Watchers live in
    `module` (Recipe's capture server): when it goes down, they are interrupted."""

    def __init__(self, name: str, bus: Bus, module: str, args: Args, timeout: float = 3.0) -> None:
        super().__init__(name, bus, keys.srv(module, "watch"), args, timeout=timeout)
        self.module = module
        self.watchers: dict[int, dict[str, Fluent]] = {}

    def setup(self, interpreter: Any) -> None:
        super().setup(interpreter)
        self.bus.on(topics.VISUAL_EVENT, lambda msg, _key: interpreter.post(self._event, msg))
        self.bus.watch_alive(
            lambda module, up: (
                interpreter.post(self._interrupted) if module == self.module and not up else None
            )
        )

    def _interrupted(self) -> None:
        """The watchers died with their module (a restarted one starts without them)."""
        for fluents in self.watchers.values():
            if "status" in fluents:
                fluents["status"].set("interrupted")
        self.watchers.clear()

    def activate(self, activation: Activation) -> None:
        status = activation.params.get("status")
        if isinstance(status, Fluent):
            status.set("ready")
        super().activate(activation)

    def _deliver(self, activation: Activation, data: Any) -> None:
        if activation.active and isinstance(data, dict) and isinstance(data.get("watch"), int):
            fluents = {k: v for k, v in activation.params.items() if isinstance(v, Fluent)}
            self.watchers[data["watch"]] = fluents
            if "status" in fluents:
                fluents["status"].set("active")
        super()._deliver(activation, data)

    def _event(self, msg: VisualEvent) -> None:
        fluents = self.watchers.get(msg.watch)
        if fluents is None:
            return  # not one of this controller's watchers
        if "event" in fluents:
            fluents["event"].set(
                {"id": msg.id, "class": msg.kind, "bbox": list(msg.bbox), "t": msg.t, "image": msg.image}
            )
        if "new-event" in fluents:
            fluents["new-event"].pulse()

    def stopped(self, watch: Any) -> None:
        """STOP-WATCHING-OUT-FOR-VISUAL-EVENTS took watcher `watch` down (interpreter thread)."""
        fluents = self.watchers.pop(watch, None) if isinstance(watch, int) else None
        if fluents and "status" in fluents:
            fluents["status"].set("terminated")
