"""The live console's side of the bus: it only listens, so it never slows the system down.

At speed 20 the console's topics bring some 300 messages a wall second (the pose 150, the
clock 50, the heartbeats, the battery, the SRC's plan and requests each time they change), and
the screen draws four frames a second. So most topics are sampled: they wait in ring channels
of zenoh's own (no Python runs on zenoh's threads per sample, nothing wakes the console's loop),
and a timer of the loop drains each a few times a second, decodes the newest sample of each key
and counts the rest (the fluents' update rates) — the pose twenty times a second, for the path
drawn behind the robot. The SRC's trace, the doors and the map are taken message by message
(every event counts; the others are rare). Latched values (a console that joins late) are
asked for once each, again on the next round while a module is restarting, and only taken if
nothing newer came meanwhile; the door estimator's doors with one query on its wildcard; the
SRC's trace so far once. The SRC's fluents and task tree, and the world's pause and
backpressure (its srv/info), are asked for every two seconds; the planner for its path to each
new goal of ROBOT-GOTO (from its cache: colli asked for that plan first).
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable, Sequence
from typing import Any

import zenoh

from rhino_cli.client import BusClient
from rhino_cli.console.model import FED, RATE_WINDOW, ConsoleModel, Goal
from tcx import keys, topics
from tcx.bus import MAX_PAYLOAD, Bus, Unavailable
from tcx.codec import DecodeError, decode

POLL = 2.0  # wall s between asking the SRC for its fluents and task tree
ASK_TIMEOUT = 1.0
ROUTE_TIMEOUT = 3.0  # wall s the planner has to answer for a goal's route
CLOSE_WAIT = 0.3  # wall s `close` waits for the questions' thread (SIGTERM: out within 2 s)
RING = 1024  # samples zenoh keeps of a sampled topic between two looks (the pose: 150 a second)
SAMPLED: dict[topics.Topic[Any], float] = {  # wall s between looks at the newest sample
    topics.POSE: 0.05,
    topics.CLOCK: 0.1,
    topics.SRC_REQUESTS: 0.25,
    topics.MODULES: 0.25,
    topics.SRC_PLAN: 0.5,
    topics.BATTERY: 0.5,
    topics.STATUS: 1.0,
}


class _Sampled:
    """A topic in a ring channel of zenoh's own: no Python runs per sample. `take`, on the
    console's loop, drains it, decodes the newest sample of each key and tells how many came
    (for the update rates: their arrival times spread over the time since the last look)."""

    def __init__(self, topic: topics.Topic[Any], deliver: Any, bus: Bus) -> None:
        self.topic, self.deliver, self.bus = topic, deliver, bus
        self.sub = bus.session.declare_subscriber(topic.key, zenoh.handlers.RingChannel(RING))
        self._looked = time.monotonic()

    def take(self) -> None:
        newest: dict[str, Any] = {}
        n = 0
        while (sample := self.sub.try_recv()) is not None:
            newest[str(sample.key_expr)] = sample.payload
            n += 1
        now, since = time.monotonic(), self._looked
        self._looked = now
        arrived = [since + (now - since) * (i + 1) / n for i in range(max(0, n - RATE_WINDOW), n)]
        for key, payload in newest.items():
            if len(payload) > MAX_PAYLOAD:
                continue
            try:
                msg = decode(payload.to_bytes(), self.topic.schema)
            except DecodeError as exc:
                self.bus.count_malformed(key, exc)
                continue
            self.deliver(self.topic, msg, arrived)


class LiveFeed:
    """The bus connection of the console, feeding `model` until `close`."""

    def __init__(self, model: ConsoleModel) -> None:
        self.model = model
        self.client = BusClient("rhino-console")
        self._heard: set[topics.Topic[Any]] = set()
        self._routed: Goal | None = None  # the goal whose route was asked for
        self._stop = threading.Event()
        for topic in FED:
            if topic not in SAMPLED:
                latest = topic is not topics.SRC_TRACE
                self.bus.on(topic, self._taker(topic), latest=latest)
        for topic, period in SAMPLED.items():
            self.bus.loop.call_every(period, _Sampled(topic, self._take, self.bus).take)
        self.bus.get_raw_async(topics.DOOR.key, self._latched_door, timeout=2.0)
        self._thread = threading.Thread(target=self._poll, name="console-poll", daemon=True)
        self._thread.start()

    @property
    def bus(self) -> Bus:
        return self.client.bus

    def _taker(self, topic: topics.Topic[Any]) -> Callable[[Any, str], None]:
        return lambda msg, _key: self._take(topic, msg)

    def _take(self, topic: topics.Topic[Any], msg: Any, arrived: Sequence[float] = ()) -> None:
        self._heard.add(topic)
        if topic is topics.CLOCK:
            self.model.take_clock(msg)
            return
        self.model.take(topic, msg, arrived)
        if topic in (topics.SRC_TRACE, topics.POSE):
            self._ask_route()

    def _ask_route(self) -> None:
        """The planner's path from the robot to a new goal of ROBOT-GOTO: colli asked for that
        goal's plan already, so the planner answers from its cache (one question a goal)."""
        goal, pose = self.model.goal, self.model.pose
        if goal is None or goal is self._routed or pose is None:
            return
        self._routed = goal
        ask = {"start": [pose.x, pose.y], "goal": [goal.x, goal.y], "via": [list(v) for v in goal.via]}

        def answered(reply: Any) -> None:
            if reply is not None and reply.ok:
                self.model.take_route(goal, (reply.data or {}).get("path") or [])

        self.bus.call_async(keys.srv("planner", "plan"), ask, answered, timeout=ROUTE_TIMEOUT)

    def _latched_door(self, data: bytes, _key: str) -> None:
        try:
            self.model.take(topics.DOOR, decode(data, topics.DOOR.schema))
        except DecodeError:
            pass  # a malformed latched value: the next change of that door brings a good one

    def _poll(self) -> None:
        try:
            self._polling()
        except Exception:  # the bus closed under a question in flight: the console is closing
            if not self._stop.is_set():
                raise

    def _polling(self) -> None:
        missing = [t for t in FED if t.latched and t is not topics.DOOR]  # the clock is not latched
        history = False
        while not self._stop.is_set():
            for topic in list(missing):
                try:
                    msg = self.bus.last(topic, timeout=ASK_TIMEOUT)
                except Unavailable:
                    continue
                if topic not in self._heard:
                    self.model.take(topic, msg)
                missing.remove(topic)
                if self._stop.is_set():
                    return
            try:
                self.model.take_world(self._ask("info", module="world") or {})
            except Unavailable:
                pass  # the world is starting or gone: the clock's ticks say what they can
            try:
                if not history:
                    self.model.take_history(self._ask("trace", 3.0) or [])
                    history = True
                self.model.take_fluents(self._ask("fluents") or {})
                self.model.take_tasks(self._ask("tasks") or "")
            except Unavailable:
                pass  # the SRC is restarting: next round
            self._stop.wait(POLL)

    def _ask(self, service: str, timeout: float = ASK_TIMEOUT, module: str = "src_agent") -> Any:
        reply = self.bus.call(keys.srv(module, service), {}, timeout=timeout)
        if not reply.ok:
            raise Unavailable(reply.error)
        return reply.data

    def close(self) -> None:
        self._stop.set()
        self._thread.join(timeout=CLOSE_WAIT)  # a question in flight ends with the bus closed
        self.client.close()
