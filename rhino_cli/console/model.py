"""What the console knows, as plain data: one `ConsoleModel`, fed message by message.

The live console feeds it from bus callbacks (on the bus loop's thread), a replay from a
recording's entries; either way through `take(topic, msg)`, so both show the same thing. Each
pane has a version that `take` bumps when something it draws has changed: the screen redraws a
pane only when its version moved and at most a few times a second, however fast the messages
come (at speed 20 the pose alone arrives 150 times a wall second); a new pose simply replaces
the last one, so nothing stale is ever drawn. No zenoh, no textual here: the unit tests call it.
"""

from __future__ import annotations

import math
import threading
import time
from collections import Counter, defaultdict, deque
from collections.abc import Callable, Iterable, Sequence
from dataclasses import MISSING, dataclass, field, fields
from typing import Any

from tcx import topics
from tcx.messages import Battery, Clock, DoorState, PoseEstimate, SrcEvent, Status
from tcx.schema import Message, plain

EVENTS_KEPT = 2000  # lines of the event log
TRAIL_STEP = 0.25  # m the robot moves before the path so far gets a new point
TRAIL_KEPT = 4000
RATE_WINDOW = 50  # updates a fluent's rate is measured over
RATE_STALE = 3.0  # clock s without an update: rate 0
SAME_GOAL_T = 0.05  # sim s: a `nav-end cancelled` this close to a `nav-start` ends the pre-empted goal

# the panes that have versions
PANES = MAP, MODULES, FLUENTS, PLAN, TASKS, REQUESTS, EVENTS = (
    "map",
    "modules",
    "fluents",
    "plan",
    "tasks",
    "requests",
    "events",
)
POSE_FLUENTS = ("ROBOT-X", "ROBOT-Y", "ROBOT-O", "POS-ACCURACY", "POS-AMBIGUITY")


@dataclass(frozen=True)
class Event:
    """One line of the event log: an SRC trace event, or what the operator did (kind `console`)."""

    seq: int
    t: float
    kind: str
    data: dict[str, Any]
    wall: float = 0.0


@dataclass(frozen=True)
class Goal:
    """Where ROBOT-GOTO is driving: colli's goal and via-points as the `nav-start` event gave them."""

    x: float
    y: float
    via: tuple[tuple[float, float], ...]
    t: float


@dataclass
class ConsoleModel:
    """Everything the panes draw. `clock` stamps fluent updates for their rates: the wall clock
    live, the recording's sim time in a replay."""

    clock: Callable[[], float] = time.monotonic
    lock: threading.Lock = field(default_factory=threading.Lock)
    versions: Counter[str] = field(default_factory=Counter)
    map: dict[str, Any] | None = None
    pose: PoseEstimate | None = None
    trail: deque[tuple[float, float]] = field(default_factory=lambda: deque(maxlen=TRAIL_KEPT))
    goal: Goal | None = None
    route: tuple[tuple[float, float], ...] = ()  # the planner's path to `goal`, as it was asked for
    doors: dict[str, DoorState] = field(default_factory=dict)  # the door estimator's, by room
    door_beliefs: dict[str, dict[str, Any]] = field(default_factory=dict)  # the SRC's: {state, p_open}
    modules: dict[str, dict[str, Any]] = field(default_factory=dict)  # the HLI's ModuleState, plain
    beats: dict[str, Status] = field(default_factory=dict)  # each module's last heartbeat
    plan: str = ""
    tasks: str = ""
    requests: list[dict[str, Any]] = field(default_factory=list)
    events: deque[Event] = field(default_factory=lambda: deque(maxlen=EVENTS_KEPT))
    history_loaded: int = 0  # bumped when older events were put in front: the log is redrawn whole
    fluents: dict[str, Any] = field(default_factory=dict)
    stamps: defaultdict[str, deque[float]] = field(
        default_factory=lambda: defaultdict(lambda: deque(maxlen=RATE_WINDOW))
    )
    battery: float | None = None
    sim: Clock | None = None  # the world's last clock tick (live) or the replay's position
    world_paused: bool | None = None  # the world's own pause (its srv/info; a tick's flag is also set
    held_for: list[str] = field(default_factory=list)  # while backpressure holds time for laggards)
    _seq: int = 0
    _arrived: Sequence[float] = ()  # the arrival times of the message being taken (see `take`)

    # ------------------------------------------------------------------ feeding
    def take(self, topic: topics.Topic[Any], msg: Message, arrived: Sequence[float] = ()) -> None:
        """A message of one of the `FED` topics (`topic` the family, e.g. `topics.DOOR`).
        `arrived`: when the messages of a sampled topic came since the last one taken (`clock`
        time; this one the last of them), for the update rates; none: it came now."""
        with self.lock:
            self._arrived = arrived
            try:
                _TAKE[topic](self, msg)
            finally:
                self._arrived = ()

    def clear(self) -> None:
        """Forget everything (a replay seeking backwards), keeping the versions moving so every
        pane is drawn again."""
        with self.lock:
            for f in fields(self):
                if f.name not in ("clock", "lock", "versions", "history_loaded"):
                    setattr(self, f.name, f.default if f.default_factory is MISSING else f.default_factory())
            for pane in PANES:
                self.versions[pane] += 1
            self.history_loaded += 1

    def take_clock(self, msg: Clock) -> None:
        """The clock tick: an atomic swap (called on zenoh's thread, 50 times a wall second)."""
        self.sim = msg

    def take_world(self, info: dict[str, Any]) -> None:
        """The world's srv/info (asked every two seconds): paused by an operator, or held for whom."""
        with self.lock:
            self.world_paused = bool(info.get("paused"))
            self.held_for = [str(n) for n in info.get("held_for") or []]

    def take_fluents(self, values: dict[str, Any]) -> None:
        """The SRC's fluents (asked for every two seconds): the changed ones count for the rates."""
        with self.lock:
            for name, value in values.items():
                if self.fluents.get(name) != value and name not in POSE_FLUENTS:
                    self._touch(name)
            self.fluents = dict(values)
            self.versions[FLUENTS] += 1

    def take_tasks(self, tree: str) -> None:
        with self.lock:
            if tree != self.tasks:
                self.tasks = tree
                self.versions[TASKS] += 1

    def take_history(self, records: Iterable[dict[str, Any]]) -> None:
        """The SRC's trace so far (its `srv/trace`, asked once at start): the events older than the
        first one heard live go in front, and the goal is worked out again over all of them."""
        with self.lock:
            live = list(self.events)
            first_wall = live[0].wall if live else math.inf
            older = [r for r in records if float(r.get("wall", 0.0)) < first_wall]
            self.events.clear()
            self._seq = 0
            for r in older[-EVENTS_KEPT:]:
                data = {k: v for k, v in r.items() if k not in ("t", "wall", "kind")}
                self._append(float(r.get("t", 0.0)), str(r.get("kind", "")), data, float(r.get("wall", 0.0)))
            for e in live:
                self._append(e.t, e.kind, e.data, e.wall)
            self.goal = None
            for e in self.events:
                self._navigate(e.kind, e.t, e.data)
            self.history_loaded += 1
            self.versions[EVENTS] += 1
            self.versions[MAP] += 1

    def take_route(self, goal: Goal, path: Iterable[Iterable[float]]) -> None:
        """The planner's path to `goal` (its srv/plan, asked once a goal): kept while that goal is
        ROBOT-GOTO's."""
        with self.lock:
            if goal is self.goal:
                self.route = tuple((float(x), float(y)) for x, y, *_ in path)
                self.versions[MAP] += 1

    def note(self, text: str) -> None:
        """What the operator did and what came of it, as a line of the event log."""
        with self.lock:
            self._append(self.now(), "console", {"text": text}, time.time())

    # ------------------------------------------------------------------ reading
    def now(self) -> float:
        """Sim time as far as the console knows."""
        times = [m.t for m in (self.sim, self.pose) if m is not None]
        return max(times, default=0.0)

    def paused(self) -> bool:
        """Whether sim time stands still by an operator's word (the world's, live; the replay's)."""
        if self.world_paused is not None:
            return self.world_paused
        return self.sim is not None and self.sim.paused

    def rate(self, name: str) -> float:
        """Updates per clock second of a fluent, over its last updates; 0 once it stopped."""
        s = self.stamps.get(name)
        if not s or len(s) < 2 or self.clock() - s[-1] > RATE_STALE:
            return 0.0
        return (len(s) - 1) / max(s[-1] - s[0], 1e-6)

    def fluent_values(self) -> dict[str, Any]:
        """The SRC's fluents, with the pose and battery ones as the localization and base say them now."""
        values = dict(self.fluents)
        if self.pose is not None:
            values.update(
                {
                    "ROBOT-X": round(self.pose.x, 2),
                    "ROBOT-Y": round(self.pose.y, 2),
                    "ROBOT-O": round(math.degrees(self.pose.theta)),
                    "POS-ACCURACY": round(self.pose.accuracy, 3),
                    "POS-AMBIGUITY": self.pose.ambiguity,
                }
            )
        if self.battery is not None:
            values["BATTERY-LEVEL"] = round(self.battery, 3)
        return values

    def door_state(self, room: str) -> str | None:
        """What the robot believes of a door: the SRC's belief if it holds one, else the door
        estimator's last word; None when neither has seen it."""
        belief = self.door_beliefs.get(room, {}).get("state")
        if belief:
            return str(belief)
        seen = self.doors.get(room)
        return seen.state if seen is not None else None

    # ------------------------------------------------------------------ per topic
    def _touch(self, name: str) -> None:
        if self._arrived:
            self.stamps[name].extend(self._arrived)
        else:
            self.stamps[name].append(self.clock())

    def _append(self, t: float, kind: str, data: dict[str, Any], wall: float) -> None:
        self._seq += 1
        self.events.append(Event(self._seq, t, kind, data, wall))
        self.versions[EVENTS] += 1

    def _navigate(self, kind: str, t: float, data: dict[str, Any]) -> bool:
        """ROBOT-GOTO's goal from the trace: set by `nav-start`, ended by `nav-end` — but a
        `nav-end cancelled` at the very time of a `nav-start` is the pre-empted goal's."""
        if kind == "nav-start" and isinstance(data.get("goal"), list) and len(data["goal"]) >= 2:
            via = tuple((float(p[0]), float(p[1])) for p in data.get("via") or [] if len(p) >= 2)
            self.goal, self.route = Goal(float(data["goal"][0]), float(data["goal"][1]), via, t), ()
            return True
        if kind == "nav-end" and self.goal is not None:
            if not (data.get("status") == "cancelled" and abs(t - self.goal.t) < SAME_GOAL_T):
                self.goal, self.route = None, ()
        return False

    def _on_map(self, msg: Message) -> None:
        self.map = plain(msg)
        self.versions[MAP] += 1

    def _on_pose(self, msg: PoseEstimate) -> None:
        self.pose = msg
        last = self.trail[-1] if self.trail else None
        if last is None or math.hypot(msg.x - last[0], msg.y - last[1]) >= TRAIL_STEP:
            self.trail.append((msg.x, msg.y))
        for name in POSE_FLUENTS:
            self._touch(name)
        self.versions[MAP] += 1
        self.versions[FLUENTS] += 1

    def _on_door(self, msg: DoorState) -> None:
        seen = self.doors.get(msg.door)
        if seen is not None and seen.t > msg.t:
            return  # a latched value asked for at start that is older than one heard since
        self.doors[msg.door] = msg
        self.versions[MAP] += 1

    def _on_event(self, msg: SrcEvent) -> None:
        self._append(msg.t, msg.kind, dict(msg.data), msg.wall)
        if self._navigate(msg.kind, msg.t, msg.data):
            self.trail.clear()  # the path so far is the path of this goto
            if self.pose is not None:
                self.trail.append((self.pose.x, self.pose.y))
        self.versions[MAP] += 1

    def _on_requests(self, msg: Any) -> None:
        self.requests = plain(msg.requests)
        self.door_beliefs = plain(msg.doors or {})
        self.versions[REQUESTS] += 1
        self.versions[MAP] += 1
        self.versions[FLUENTS] += 1

    def _on_plan(self, msg: Any) -> None:
        if msg.text != self.plan:
            self.plan = msg.text
            self.versions[PLAN] += 1

    def _on_modules(self, msg: Any) -> None:
        self.modules = plain(msg.modules)
        self.versions[MODULES] += 1

    def _on_status(self, msg: Status) -> None:
        self.beats[msg.name] = msg
        self.versions[MODULES] += 1

    def _on_battery(self, msg: Battery) -> None:
        self.battery = msg.level
        self._touch("BATTERY-LEVEL")
        self.versions[FLUENTS] += 1


_TAKE: dict[topics.Topic[Any], Callable[[ConsoleModel, Any], None]] = {
    topics.MAP: ConsoleModel._on_map,
    topics.POSE: ConsoleModel._on_pose,
    topics.DOOR: ConsoleModel._on_door,
    topics.SRC_TRACE: ConsoleModel._on_event,
    topics.SRC_REQUESTS: ConsoleModel._on_requests,
    topics.SRC_PLAN: ConsoleModel._on_plan,
    topics.MODULES: ConsoleModel._on_modules,
    topics.STATUS: ConsoleModel._on_status,
    topics.BATTERY: ConsoleModel._on_battery,
}
FED = tuple(_TAKE)  # the topics `take` understands (the clock aside: `take_clock`)
