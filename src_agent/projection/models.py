"""Causal models of the courier's process modules, for projection on a virtual clock (ch. 4).

The same plans that run against the bus run here against these models:

* **ROBOT-GOTO** is a hybrid process (`pham.FollowPath`) along the route the planner would
  plan. Its endogenous event scheduler (§4.4.2) overlays the route with the regions of the
  position-dependent conditions (`POSITION-REGIONS`: the doorway, hallway and office networks
  the travel-mode policy waits on, every door's viewing range, every room) and asserts an
  event at each crossing — the only instants at which ROBOT-X/-Y change, so the plan's
  `whenever`s fire exactly there. When the plan comes to wait on a position condition it did
  not wait on before, the rest of the route is scheduled anew ("reschedule", Fig. 4.8).
  SET-TRAVEL-MODE is a jump: the flow changes to a speed drawn from that mode's successors.
* **Passive sensors** (§4.4.3): entering a door's viewing range, or a door moving while the
  robot is in range, updates DOOR-<room>-STATE (missed with the door estimator's miss rate); a
  closed door on the rest of the route fails navigation `:unreachable`, as colli would.
* **EXECUTE-SPEECH-ACT / WAIT-BUTTON** model people who load and unload after a sampled
  response time, or do not answer when absent; speaking and looking (image processing) take
  sampled durations; the look leaves the verdict unknown (images are not projected).
* **Exogenous events** are p→e rules (`exogenous.py`): doors close and open with rates that
  give the map's P(open) and a mean dwell time; timed door events (`door_event`).

Everything is recorded on the scenario's `Timeline`, and everything random is drawn from the
world's `rng`, so a projection is reproducible for a seed.
"""

from __future__ import annotations

import random
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from modules.door_estimator.templates import DoorParams
from src_agent.beliefs import DOORWAY_RADIUS, IN_DOORWAY, IN_HALLWAY, IN_OFFICE, LOST_ACCURACY
from src_agent.knowledge import HALLWAY_Y, MapKnowledge
from src_agent.projection.calibration import Calibration, default_calibration
from src_agent.projection.exogenous import EffectRule, ExogenousEvents, PoissonRule, StateIs
from src_agent.projection.pham import FollowPath, Point, angle_between, heading_of
from src_agent.projection.regions import Box, Crossing, Disc, HalfPlane, Region, Union, crossings
from src_agent.projection.routes import Unreachable, routes_for
from src_agent.projection.timeline import Timeline
from src_agent.rpl import Activation, Interpreter, ProcessModule

LOCALIZED = 0.05  # m: POS-ACCURACY of a localized robot
PAST = 1e-6  # m: a crossing puts the robot this far past the boundary it crossed
SEE_DOORS = DoorParams().max_distance  # m: the door estimator judges doors this close (and in sight)


@dataclass
class ProjectedWorld:
    """What the models know that the controller does not: true doors, items, people."""

    doors: dict[str, str]  # room -> open | closed
    items: dict[str, str]  # item -> furniture | "robot"
    colours: dict[str, str]  # item -> colour
    absent: set[str] = field(default_factory=set)
    log: list[tuple[float, str, Any]] = field(default_factory=list)
    staffed: set[str] = field(
        default_factory=set
    )  # rooms where somebody hands items over, besides the map's people
    letters: set[str] = field(default_factory=set)  # the items that are letters (told apart by colour only)
    calibration: Calibration = field(default_factory=default_calibration)
    rng: random.Random = field(default_factory=lambda: random.Random(0))
    timeline: Timeline = field(default_factory=Timeline)
    travel_mode: str = "office"
    on_room: list[Callable[[str], None]] = field(default_factory=list)  # told of every room entered
    # the controller's belief update the door estimator's judgements go to (Courier.door_seen)
    on_door_seen: list[Callable[[str, str], None]] = field(default_factory=list)

    def clashes(self, item: str) -> list[str]:
        """Letters on board of the colour of `item` (a letter): the mix-up a load would cause."""
        if item not in self.letters:
            return []
        return [
            i
            for i, at in self.items.items()
            if at == "robot"
            and i != item
            and i in self.letters
            and self.colours.get(i) == self.colours.get(item)
        ]


class Geometry:
    """The regions of the A-wing the scheduler overlays routes with."""

    def __init__(self, km: MapKnowledge) -> None:
        self.door_xy = {r: (km.door_centre_x(r), d["hinge"][1]) for r, d in km.doors.items()}
        doorway = Union(tuple(Disc(x, y, DOORWAY_RADIUS) for x, y in self.door_xy.values()))
        hallway = HalfPlane("y", ">", HALLWAY_Y[0]) & HalfPlane("y", "<", HALLWAY_Y[1]) & ~doorway
        self.conditions: dict[str, Region] = {
            IN_DOORWAY: doorway,
            IN_HALLWAY: hallway,
            IN_OFFICE: ~(hallway | doorway),
        }
        # in sight: from the hallway (doorway strips included) or from the doorway itself
        corridor = HalfPlane("y", ">", HALLWAY_Y[0] - 0.2) & HalfPlane("y", "<", HALLWAY_Y[1] + 0.2)
        self.views = {
            f"view:{r}": Disc(x, y, SEE_DOORS) & (corridor | Disc(x, y, DOORWAY_RADIUS))
            for r, (x, y) in self.door_xy.items()
        }
        self.rooms = {
            f"room:{r['name']}": Box(*_rect(r["rect"]))
            for r in km.regions.values()
            if r["kind"] in ("room", "hallway")
        }
        self._schedules: dict[tuple[tuple[Point, ...], frozenset[str]], list[Crossing]] = {}
        self._km = km
        self._rooms: dict[tuple[float, float], str | None] = {}

    def room_at(self, x: float, y: float) -> str | None:
        """`MapKnowledge.room_at`, kept per point: most navigation tasks start where one ended."""
        key = (x, y)
        if key in self._rooms:
            return self._rooms[key]
        room = self._km.room_at(x, y)
        if len(self._rooms) > 4096:
            self._rooms.clear()
        self._rooms[key] = room
        return room

    def schedule(self, nav: FollowPath, watching: frozenset[str]) -> list[tuple[float, Crossing]]:
        """The crossings of the rest of `nav`'s route with the regions (kept per route: the
        scenarios of a projection drive the same routes)."""
        rest = [nav.point_at(nav.s), *[p for p, s in zip(nav.path, nav.cum) if s > nav.s + 1e-9]]
        key = (tuple(rest), watching)
        found = self._schedules.get(key)
        if found is None:
            regions = {n: self.conditions[n] for n in watching} | self.views | self.rooms
            found = self._schedules[key] = crossings(rest, regions)
            if len(self._schedules) > 4096:
                self._schedules.clear()
        return [(nav.s + c.s, c) for c in found]


def _rect(rect: list[float]) -> tuple[float, float, float, float]:
    x0, y0, x1, y1 = rect
    return (x0, x1, y0, y1)


class Goto(ProcessModule):
    """ROBOT-GOTO as a hybrid process with an endogenous event schedule."""

    exclusive = True

    def __init__(self, km: MapKnowledge, world: ProjectedWorld, geometry: Geometry) -> None:
        super().__init__("ROBOT-GOTO")
        self.km, self.world, self.geo = km, world, geometry
        self.routes = routes_for(km.name)
        self.nav: FollowPath | None = None
        self.current: Activation | None = None
        self.reschedulings = 0
        self.crossings: deque[tuple[float, Crossing]] = deque()  # the endogenous event schedule
        self.watching: frozenset[str] = frozenset()  # the position conditions it was made for
        self._handle: Any = None
        # e→p rule DOOR-SEEN: a door coming into view is judged, unless the estimator misses it
        self.door_seen = EffectRule("DOOR-SEEN", 1.0 - world.calibration.door_miss)

    # ---------------------------------------------------------------- control inputs
    def activate(self, activation: Activation) -> None:
        ip, w = self.interpreter, self.world
        target = self.km.place(activation.params["place"])
        here = (ip.fluents["ROBOT-X"].value, ip.fluents["ROBOT-Y"].value)
        rooms = {self.geo.room_at(*here), target.room}
        closed = frozenset(
            r
            for r in rooms
            if r
            and ip.fluents.get(f"DOOR-{r}-STATE") is not None
            and ip.fluents[f"DOOR-{r}-STATE"].value == "closed"
        )
        try:
            route = self.routes.route(here, (target.x, target.y), closed)
        except Unreachable:
            w.timeline.event(ip.now, "nav-failure", place=target.name, reason="unreachable")
            activation.fail(":unreachable", place=target.name)
            return
        nav = FollowPath(route, ip.now)
        cal = w.calibration
        turn = (
            angle_between(ip.fluents["ROBOT-O"].value or 0.0, heading_of(route[0], route[1]))
            if len(route) > 1
            else 0.0
        )
        start = ip.now + cal.navigation.start_delay.draw(w.rng)
        if turn > cal.navigation.turn_in_place:
            start += turn / cal.navigation.turn_rate
        nav.t = start
        self.nav, self.current = nav, activation
        self.target, self.route_doors = target, {r for r in rooms if r in self.km.doors}
        w.timeline.event(
            ip.now, "nav-start", place=target.name, length=round(nav.length, 2), legs=len(route) - 1
        )
        self._schedule(start, self._move, nav)

    def deactivate(self, activation: Activation) -> None:
        if activation is not self.current:
            return
        ip = self.interpreter
        self._cancel()
        if self.nav is not None and ip.now > self.nav.t:
            x, y = self.nav.at(ip.now)  # the robot stops where it is
            ip.fluents["ROBOT-X"].set(x)
            ip.fluents["ROBOT-Y"].set(y)
        tl = self.world.timeline  # (also called when a finished projection's plan is collected)
        tl.event(max(ip.now, tl.end), "nav-end", status="cancelled")
        self.nav = self.current = None

    def set_flow(self, mode: str) -> None:
        """A jump: the travel mode changed, the flow continues with a speed drawn for it."""
        nav, ip = self.nav, self.interpreter
        if nav is None or ip.now < nav.t:
            return
        nav.jump(ip.now, self.world.calibration.navigation.speed(mode, self.world.rng))
        self._schedule_next(nav)

    # ---------------------------------------------------------------- the schedule
    def _schedule(self, when: float, fn: Callable[..., None], *args: Any) -> None:
        if self._handle is not None:  # (_cancel inlined: at every event of a navigation task)
            self._handle.cancel()
        self._handle = self.interpreter.call_at(when, fn, *args)

    def _cancel(self) -> None:
        if self._handle is not None:
            self._handle.cancel()
            self._handle = None

    def _watched(self) -> frozenset[str]:
        """The position conditions something waits on or reads now (asked at every crossing)."""
        fl = self.interpreter.fluents
        watched = []
        for name in self.geo.conditions:
            f = fl.get(name)
            if f is not None and (f.n_waiters or f.n_dependents):
                watched.append(name)
        return frozenset(watched)

    def _watches_more(self) -> bool:
        """Whether something waits on or reads a position condition the schedule was not made
        for (`_watched() - watching`, without looking at those it was made for: usually all)."""
        fl = self._kernel().fluents
        for name in self.geo.conditions:
            if name not in self.watching:
                f = fl.get(name)
                if f is not None and (f.n_waiters or f.n_dependents):
                    return True
        return False

    def _move(self, nav: FollowPath) -> None:
        ip = self.interpreter
        nav.jump(ip.now, self.world.calibration.navigation.speed(self.world.travel_mode, self.world.rng))
        self.watching = frozenset()
        self._plan_crossings(nav)
        self._schedule_next(nav)

    def _plan_crossings(self, nav: FollowPath) -> None:
        """The endogenous event schedule of the rest of the route (the conditions watched so
        far stay in it: a schedule only grows while a task runs)."""
        self.watching = self.watching | self._watched()
        self.crossings = deque(self.geo.schedule(nav, self.watching))

    def _schedule_next(self, nav: FollowPath) -> None:
        pending = self.crossings
        while pending and pending[0][0] <= nav.s:
            pending.popleft()
        if pending:
            s, c = pending[0]
            self._schedule(nav.time_to(s), self._cross, nav, s, c)
        else:
            self._schedule(nav.time_to(nav.length), self._arrive, nav)

    def _cross(self, nav: FollowPath, s: float, _first: Any) -> None:
        """Every crossing at arc length s: the robot is put just past them (so the networks see
        it inside what it entered), then their events are asserted."""
        ip, w = self.interpreter, self.world
        nav.jump(ip.now, nav.speed)
        nav.s = min(s + PAST, nav.length)  # exactly at the crossing (not the rounding of t)
        now = []
        pending, upto = self.crossings, s + PAST
        while pending and pending[0][0] <= upto:
            now.append(pending.popleft()[1])
        for c in now:
            if not c.region.startswith("view:"):
                self._materialise()  # a condition's region or a room: the fluents must see it
                break
        for c in now:
            if self._assert_crossing(c) or self.current is None:
                return  # navigation failed on what it saw
        if self._watches_more():  # the plan waits on a new position condition
            self.reschedulings += 1
            w.timeline.event(ip.now, "reschedule", watching=sorted(self._watched()))
            self._plan_crossings(nav)
        self._schedule_next(nav)

    def _assert_crossing(self, c: Any) -> bool:
        ip, w = self.interpreter, self.world
        kind, _, name = c.region.partition(":")
        tl = w.timeline
        if kind == "room":
            if c.entering:
                tl.event(
                    ip.now,
                    "enter-room",
                    causes=[("robot-in", name)],
                    room=name,
                    x=round(c.x, 2),
                    y=round(c.y, 2),
                )
                for hook in list(w.on_room):
                    hook(name)
            else:
                tl.event(ip.now, "leave-room", clips=[("robot-in", name)], room=name)
        elif kind == "view":
            tl.event(ip.now, "door-in-view" if c.entering else "door-out-of-view", door=name)
            return c.entering and self._observe(name)
        else:
            prop = ("in-region", c.region)
            tl.event(
                ip.now,
                "enter-region" if c.entering else "leave-region",
                region=c.region,
                causes=[prop] if c.entering else [],
                clips=[] if c.entering else [prop],
            )
        return False

    def _arrive(self, nav: FollowPath) -> None:
        ip, w = self.interpreter, self.world
        x, y = nav.path[-1]
        ip.fluents["ROBOT-X"].set(x)
        ip.fluents["ROBOT-Y"].set(y)
        heading = heading_of(nav.path[-2], nav.path[-1]) if len(nav.path) > 1 else self.target.theta
        turn = angle_between(heading, self.target.theta) / w.calibration.navigation.turn_rate
        self._schedule(ip.now + turn, self._arrived, x, y)

    def _arrived(self, x: float, y: float) -> None:
        ip, activation = self.interpreter, self.current
        ip.fluents["ROBOT-O"].set(self.target.theta)
        self.world.timeline.event(ip.now, "nav-end", status="succeeded", place=self.target.name)
        self.nav = self.current = None
        if activation is not None:
            activation.succeed({"x": x, "y": y})

    def _materialise(self) -> None:
        """Set ROBOT-X/-Y to where the robot is now (stateVarVals): only where something
        happens that the plan can see, not at every event of the schedule."""
        ip = self.interpreter
        x, y = self.robot_xy()
        ip.fluents["ROBOT-X"].set(x)
        ip.fluents["ROBOT-Y"].set(y)

    # ---------------------------------------------------------------- passive sensing
    def robot_xy(self) -> tuple[float, float]:
        ip = self.interpreter
        if self.nav is not None and ip.now >= self.nav.t:
            return self.nav.at(ip.now)
        return (ip.fluents["ROBOT-X"].value, ip.fluents["ROBOT-Y"].value)

    def in_view(self, room: str) -> bool:
        return self.geo.views[f"view:{room}"].contains(*self.robot_xy())

    def _observe(self, room: str) -> bool:
        """The door estimator judges the door of `room`; True if navigation failed on it."""
        ip, w = self.interpreter, self.world
        if not self.door_seen.applies(w.rng):
            w.timeline.event(ip.now, "door-missed", door=room)
            return False
        state = w.doors[room]
        fluent = ip.fluents[f"DOOR-{room}-STATE"]
        w.timeline.event(ip.now, "door-detected", door=room, state=state)
        if fluent.value != state:
            self._materialise()  # the plan adaptors that react replan from where the robot is
        for hook in w.on_door_seen:
            hook(room, state)
        if state == "closed" and self.current is not None and room == self.target.room:
            self._fail_unreachable()
            return True
        return False

    def _fail_unreachable(self) -> None:
        activation = self.current
        self._stop("failed", "unreachable")
        if activation is not None:
            activation.fail(":unreachable", place=self.target.name)

    def _stop(self, status: str, reason: str) -> None:
        ip = self.interpreter
        self._cancel()
        if self.nav is not None and ip.now > self.nav.t:
            x, y = self.nav.at(ip.now)
            ip.fluents["ROBOT-X"].set(x)
            ip.fluents["ROBOT-Y"].set(y)
        self.world.timeline.event(ip.now, "nav-end", status=status, reason=reason, place=self.target.name)
        self.nav = self.current = None

    def driving(self) -> bool:
        return self.current is not None and self.nav is not None and self.interpreter.now >= self.nav.t

    def trouble(self) -> None:
        """A transient failure (a module restarting, a service unavailable): the robot stops,
        navigation fails `:unavailable`, and the plan waits and drives on."""
        activation = self.current
        if activation is None:
            return
        self._stop("failed", "unavailable")
        activation.fail(":unavailable")

    def door_moved(self, room: str) -> None:
        if self.in_view(room):
            self._observe(room)


class Sampled(ProcessModule):
    """A process module that takes a sampled time and succeeds (or fails with `failure`)."""

    def __init__(self, name: str, world: ProjectedWorld, duration: str, failure: str | None = None) -> None:
        super().__init__(name)
        self.world, self.duration, self.failure = world, duration, failure

    def activate(self, activation: Activation) -> None:
        d = self.world.calibration.duration(self.duration).draw(self.world.rng)
        done = (
            activation.succeed if self.failure is None else (lambda _r: activation.fail(self.failure or ""))
        )
        activation.handle = self.interpreter.call_later(d, done, None)

    def deactivate(self, activation: Activation) -> None:
        activation.handle.cancel()


class Relocalize(Sampled):
    """ACTIVE-LOCALIZE: after a sampled time the robot knows where it is again."""

    def __init__(self, world: ProjectedWorld) -> None:
        super().__init__("ACTIVE-LOCALIZE", world, "relocalize")

    def activate(self, activation: Activation) -> None:
        d = self.world.calibration.duration(self.duration).draw(self.world.rng)
        activation.handle = self.interpreter.call_later(d, self._found, activation)

    def _found(self, activation: Activation) -> None:
        ip = self.interpreter
        ip.fluents["POS-ACCURACY"].set(LOCALIZED)
        self.world.timeline.event(ip.now, "localized", clips=[("lost",)])
        activation.succeed(None)


class TravelMode(ProcessModule):
    """SET-TRAVEL-MODE: the e→p rule SET-…-MODE clips the old travel mode, causes the new one."""

    def __init__(self, world: ProjectedWorld, goto: Goto) -> None:
        super().__init__("SET-TRAVEL-MODE")
        self.world, self.goto = world, goto

    def activate(self, activation: Activation) -> None:
        w, mode = self.world, str(activation.params.get("mode"))
        if mode != w.travel_mode:
            w.timeline.event(
                self.interpreter.now,
                "set-travel-mode",
                causes=[("travel-mode", mode)],
                clips=[("travel-mode", w.travel_mode)],
                mode=mode,
            )
            w.travel_mode = mode
            self.goto.set_flow(mode)
        activation.handle = self.interpreter.call_later(0.0, activation.succeed, None)

    def deactivate(self, activation: Activation) -> None:
        activation.handle.cancel()


class People(ProcessModule):
    """EXECUTE-SPEECH-ACT: a person near the robot hears the request and acts on it."""

    def __init__(self, km: MapKnowledge, world: ProjectedWorld, buttons: Buttons) -> None:
        super().__init__("EXECUTE-SPEECH-ACT")
        self.km, self.world, self.buttons = km, world, buttons

    def activate(self, activation: Activation) -> None:
        ip, w = self.interpreter, self.world
        act = activation.params.get("act") or {}
        x, y = ip.fluents["ROBOT-X"].value, ip.fluents["ROBOT-Y"].value
        room = self.km.room_at(x, y)
        occupants = [p for p, o in self.km.people.items() if o["room"] == room and p not in w.absent]
        item = act.get("item")
        if (occupants or room in w.staffed) and item is not None:

            def act_now() -> None:
                tl = w.timeline
                if act["act"] == "load" and w.items.get(item) not in (None, "robot"):
                    for other in w.clashes(item):
                        w.log.append((ip.now, "same-colour-on-board", (item, other)))
                    tl.event(ip.now, "item-moved", causes=[("on-board", item)], item=item, to="robot")
                    w.items[item] = "robot"
                    self.buttons.press(w.colours.get(item, "red"))
                elif act["act"] == "unload" and w.items.get(item) == "robot":
                    tl.event(ip.now, "item-moved", clips=[("on-board", item)], item=item, to=act["to"])
                    w.items[item] = act["to"]
                    self.buttons.press(w.colours.get(item, "red"))

            ip.call_later(w.calibration.duration("response").draw(w.rng), act_now)
        w.log.append((ip.now, "say", activation.params.get("text")))
        w.timeline.event(ip.now, "say", room=room)
        activation.handle = ip.call_later(
            w.calibration.duration("speech").draw(w.rng), activation.succeed, None
        )

    def deactivate(self, activation: Activation) -> None:
        activation.handle.cancel()


class Buttons(ProcessModule):
    """WAIT-BUTTON: succeeds with the colour pressed, fails `:timeout`."""

    def __init__(self) -> None:
        super().__init__("WAIT-BUTTON")
        self.waiting: list[Activation] = []

    def activate(self, activation: Activation) -> None:
        self.waiting.append(activation)
        activation.handle = self.interpreter.call_later(
            float(activation.params.get("timeout", 30.0)), self._timeout, activation
        )

    def _timeout(self, activation: Activation) -> None:
        if activation in self.waiting:
            self.waiting.remove(activation)
            activation.fail(":timeout")

    def deactivate(self, activation: Activation) -> None:
        activation.handle.cancel()
        if activation in self.waiting:
            self.waiting.remove(activation)

    def press(self, colour: str) -> None:
        for activation in list(self.waiting):
            self.waiting.remove(activation)
            activation.handle.cancel()
            self.interpreter.fluents["PRESSED-BUTTON"].set(colour)
            activation.succeed({"colour": colour})


@dataclass
class Models:
    """The installed models of one projected world, and its exogenous events."""

    goto: Goto
    exogenous: ExogenousEvents
    modules: dict[str, ProcessModule]


def install(ip: Interpreter, km: MapKnowledge, world: ProjectedWorld, doors_move: bool = False) -> Models:
    """Register the causal models as the courier's process modules; with `doors_move`, the p→e
    rules of doors closing and opening (the caller drives `exogenous`, see `projector.run`)."""
    geo = _geometry(km)
    goto = Goto(km, world, geo)
    buttons = Buttons()
    modules: dict[str, ProcessModule] = {
        "ROBOT-GOTO": goto,
        "WAIT-BUTTON": buttons,
        "EXECUTE-SPEECH-ACT": People(km, world, buttons),
        "SET-TRAVEL-MODE": TravelMode(world, goto),
        "ACTIVE-LOCALIZE": Relocalize(world),
        # the look at a letter takes its time; image contents are not projected (verdict unknown)
        "LOAD-RECIPE-MODULE": Sampled("LOAD-RECIPE-MODULE", world, "look", failure=":not-projected"),
    }
    for pm in modules.values():
        ip.register_process_module(pm)
    exogenous = ExogenousEvents(world.rng)
    for room, state in world.doors.items():
        world.timeline.assert_((f"door-{state}", room), ip.now)
    ip.fluents["POS-ACCURACY"].set(LOCALIZED)
    if world.calibration.localization_loss > 0:
        exogenous.add(
            PoissonRule(
                "LOCALIZATION-LOST",
                world.calibration.localization_loss,
                lambda: goto.driving() and (ip.fluents["POS-ACCURACY"].value or 0.0) <= LOST_ACCURACY,
                lambda _t: _lose_localization(ip, world),
            )
        )
    if world.calibration.nav_trouble > 0:
        exogenous.add(
            PoissonRule("NAV-TROUBLE", world.calibration.nav_trouble, goto.driving, lambda _t: goto.trouble())
        )
    if doors_move:
        for room in km.doors:
            p_open = float(km.doors[room].get("p_open", 0.5))
            dwell = world.calibration.door_dwell
            if p_open < 1.0:
                exogenous.add(
                    PoissonRule(
                        f"DOOR-CLOSES {room}",
                        dwell / (1.0 - p_open),
                        _while(world, room, "open"),
                        _door_to(ip, world, goto, room, "closed"),
                    )
                )
            if p_open > 0.0:
                exogenous.add(
                    PoissonRule(
                        f"DOOR-OPENS {room}",
                        dwell / p_open,
                        _while(world, room, "closed"),
                        _door_to(ip, world, goto, room, "open"),
                    )
                )
    return Models(goto, exogenous, modules)


_GEOMETRY: dict[str, Geometry] = {}


def _geometry(km: MapKnowledge) -> Geometry:
    if km.name not in _GEOMETRY:
        _GEOMETRY[km.name] = Geometry(km)
    return _GEOMETRY[km.name]


def _lose_localization(ip: Interpreter, world: ProjectedWorld) -> None:
    """The estimate's uncertainty grows beyond LOST-ACCURACY: the relocalize stabilizer takes over."""
    ip.fluents["POS-ACCURACY"].set(2 * LOST_ACCURACY)
    world.timeline.event(ip.now, "localization-lost", causes=[("lost",)])


def _while(world: ProjectedWorld, room: str, state: str) -> StateIs:
    return StateIs(world.doors, room, state)


def _door_to(
    ip: Interpreter, world: ProjectedWorld, goto: Goto, room: str, state: str
) -> Callable[[float], None]:
    def fire(_t: float) -> None:
        set_door(ip, world, goto, room, state)

    return fire


def set_door(ip: Interpreter, world: ProjectedWorld, goto: Goto | None, room: str, state: str) -> None:
    """A person sets the door of `room` to `state`; a robot in range sees it."""
    old = world.doors[room]
    if old == state:
        return
    world.doors[room] = state
    world.log.append((ip.now, "door", (room, state)))
    world.timeline.event(
        ip.now,
        f"door-{'closes' if state == 'closed' else 'opens'}",
        door=room,
        causes=[(f"door-{state}", room)],
        clips=[(f"door-{old}", room)],
    )
    if goto is not None:
        goto.door_moved(room)


def door_event(
    ip: Interpreter, km: MapKnowledge, world: ProjectedWorld, room: str, state: str, when: float | str
) -> None:
    """A timed exogenous event: at sim time `when` (a number) — or, if `when` is a room name, as
    soon as the robot enters that room — a person sets the door of `room` to `state`."""
    goto = ip.process_modules.get("ROBOT-GOTO") if "ROBOT-GOTO" in ip.process_modules else None
    model = goto if isinstance(goto, Goto) else None
    if isinstance(when, (int, float)):
        ip.call_at(float(when), set_door, ip, world, model, room, state)
        return

    def hook(entered: str) -> None:
        if entered == when:
            world.on_room.remove(hook)
            set_door(ip, world, model, room, state)

    world.on_room.append(hook)
