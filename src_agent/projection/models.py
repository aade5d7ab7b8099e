"""Causal models of the courier's process modules, for projection on a virtual clock (ch. 4).

The same plans that run against the bus run here against these models: ROBOT-GOTO moves the
believed robot position along the hallway in steps (so passing a door reveals its state to
the door fluents, as the door estimator would), fails `:unreachable` when the destination's
door is closed; EXECUTE-SPEECH-ACT and WAIT-BUTTON model people who load and unload items
after their response time, or do not answer when absent. Exogenous door events are scheduled
on the interpreter's clock. Everything is deterministic for a seed.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

from src_agent.knowledge import HALLWAY_Y, MapKnowledge
from src_agent.rpl import Activation, Interpreter, ProcessModule

SPEED = 0.6  # m/s
STEP = 0.5  # sim s between position updates
SEE_DOORS = 3.0  # m: doors closer than this are observed


@dataclass
class ProjectedWorld:
    """What the models know that the controller does not: true doors, items, people."""

    doors: dict[str, str]  # room -> open | closed
    items: dict[str, str]  # item -> furniture | "robot"
    colours: dict[str, str]  # item -> colour
    absent: set[str] = field(default_factory=set)
    response: float = 5.0
    log: list[tuple[float, str, Any]] = field(default_factory=list)
    staffed: set[str] = field(
        default_factory=set
    )  # rooms where somebody hands items over, besides the map's people
    letters: set[str] = field(default_factory=set)  # the items that are letters (told apart by colour only)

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


def _waypoints(
    km: MapKnowledge, here: tuple[float, float, str], there: tuple[float, float, str]
) -> list[tuple[float, float]]:
    (_, _, ar), (bx, by, br) = here, there
    mid = sum(HALLWAY_Y) / 2
    pts: list[tuple[float, float]] = []
    if ar != br:
        if ar in km.doors:
            pts.append((km.door_centre_x(ar), mid))
        if br in km.doors:
            pts.append((km.door_centre_x(br), mid))
    return pts + [(bx, by)]


class Goto(ProcessModule):
    exclusive = True

    def __init__(self, km: MapKnowledge, world: ProjectedWorld) -> None:
        super().__init__("ROBOT-GOTO")
        self.km, self.world = km, world

    def activate(self, activation: Activation) -> None:
        ip = self.interpreter
        target = self.km.place(activation.params["place"])
        here = (ip.fluents["ROBOT-X"].value, ip.fluents["ROBOT-Y"].value)
        room = self.km.room_at(*here) or "hallway"
        path = _waypoints(self.km, (here[0], here[1], room), (target.x, target.y, target.room))
        self.world.log.append((ip.now, "goto", activation.params["place"]))
        activation.handle = ip.call_later(STEP, self._tick, activation, path, target)

    def deactivate(self, activation: Activation) -> None:
        activation.handle.cancel()

    def _tick(self, activation: Activation, path: list[tuple[float, float]], target: Any) -> None:
        ip = self.interpreter
        x, y = ip.fluents["ROBOT-X"].value, ip.fluents["ROBOT-Y"].value
        self._observe_doors(x, y)
        if (
            target.room in self.km.doors
            and self.world.doors[target.room] == "closed"
            and math.hypot(x - self.km.door_centre_x(target.room), y - self.km.doors[target.room]["hinge"][1])
            < SEE_DOORS
        ):
            activation.fail(":unreachable", place=target.name)
            return
        budget = SPEED * STEP
        while path and budget > 0:
            px, py = path[0]
            d = math.hypot(px - x, py - y)
            if d <= budget:
                x, y, budget = px, py, budget - d
                path = path[1:]
            else:
                x, y, budget = x + (px - x) * budget / d, y + (py - y) * budget / d, 0.0
        ip.fluents["ROBOT-X"].set(x)
        ip.fluents["ROBOT-Y"].set(y)
        if not path:
            ip.fluents["ROBOT-O"].set(target.theta)
            activation.succeed({"x": x, "y": y})
            return
        activation.handle = ip.call_later(STEP, self._tick, activation, path, target)

    def _observe_doors(self, x: float, y: float) -> None:
        for room, state in self.world.doors.items():
            door_y = self.km.doors[room]["hinge"][1]
            if math.hypot(x - self.km.door_centre_x(room), y - door_y) < SEE_DOORS:
                fluent = self.interpreter.fluents[f"DOOR-{room}-STATE"]
                if fluent.value != state:
                    fluent.set(state)
                    self.interpreter.fluents["DOOR-BELIEF-CHANGED?"].pulse()


class Instant(ProcessModule):
    def __init__(self, name: str, duration: float = 0.0) -> None:
        super().__init__(name)
        self.duration = duration
        self.calls: list[dict[str, Any]] = []

    def activate(self, activation: Activation) -> None:
        self.calls.append(dict(activation.params))
        activation.handle = self.interpreter.call_later(self.duration, activation.succeed, None)

    def deactivate(self, activation: Activation) -> None:
        activation.handle.cancel()


class People(ProcessModule):
    """EXECUTE-SPEECH-ACT: a person near the robot hears the request and acts on it."""

    def __init__(self, km: MapKnowledge, world: ProjectedWorld, buttons: Buttons) -> None:
        super().__init__("EXECUTE-SPEECH-ACT")
        self.km, self.world, self.buttons = km, world, buttons

    def activate(self, activation: Activation) -> None:
        ip = self.interpreter
        act = activation.params.get("act") or {}
        x, y = ip.fluents["ROBOT-X"].value, ip.fluents["ROBOT-Y"].value
        room = self.km.room_at(x, y)
        occupants = [p for p, o in self.km.people.items() if o["room"] == room and p not in self.world.absent]
        item = act.get("item")
        if (occupants or room in self.world.staffed) and item is not None:

            def act_now() -> None:
                if act["act"] == "load" and self.world.items.get(item) not in (None, "robot"):
                    for other in self.world.clashes(item):
                        self.world.log.append((ip.now, "same-colour-on-board", (item, other)))
                    self.world.items[item] = "robot"
                    self.buttons.press(self.world.colours.get(item, "red"))
                elif act["act"] == "unload" and self.world.items.get(item) == "robot":
                    self.world.items[item] = act["to"]
                    self.buttons.press(self.world.colours.get(item, "red"))

            ip.call_later(self.world.response, act_now)
        self.world.log.append((ip.now, "say", activation.params.get("text")))
        activation.handle = ip.call_later(1.0, activation.succeed, None)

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


def install(ip: Interpreter, km: MapKnowledge, world: ProjectedWorld) -> dict[str, ProcessModule]:
    """Register the causal models as the courier's process modules."""
    buttons = Buttons()
    modules = {
        "ROBOT-GOTO": Goto(km, world),
        "WAIT-BUTTON": buttons,
        "EXECUTE-SPEECH-ACT": People(km, world, buttons),
        "SET-TRAVEL-MODE": Instant("SET-TRAVEL-MODE"),
        "ACTIVE-LOCALIZE": Instant("ACTIVE-LOCALIZE", 5.0),
    }
    for pm in modules.values():
        ip.register_process_module(pm)
    return modules


def door_event(
    ip: Interpreter, km: MapKnowledge, world: ProjectedWorld, room: str, state: str, when: float | str
) -> None:
    """An exogenous event: at sim time `when` (a number) — or, if `when` is a room name, as soon
    as the robot is in that room — a person sets the door of `room` to `state`."""

    def set_now() -> None:
        world.doors[room] = state
        world.log.append((ip.now, "door", (room, state)))

    if isinstance(when, (int, float)):
        ip.call_at(float(when), set_now)
        return

    def check() -> None:  # the model's time step: the robot's position changes every STEP
        x, y = ip.fluents["ROBOT-X"].value, ip.fluents["ROBOT-Y"].value
        if x is not None and km.room_at(x, y) == when:
            set_now()
        else:
            ip.call_later(STEP, check)

    ip.call_later(STEP, check)
