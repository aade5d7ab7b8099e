"""The book's RPL listings written with src_agent.rpl, plus tiny simulated worlds to run them.

The worlds are event-driven simulations on the interpreter's clock (callbacks via
``call_later``), standing in for the robot; the plans never poll them.
"""

from __future__ import annotations

import math
from typing import Any

from src_agent.rpl import (
    Activation,
    Interpreter,
    Node,
    ProcessModule,
    SimulatedProcessModule,
    at_location,
    exec_state,
    fail,
    fcall,
    fl_apply,
    if_,
    loop,
    n_times,
    named,
    no_op,
    not_,
    pm_call,
    prim,
    pulse,
    ref,
    seq,
    set_fluent,
    set_state,
    swap_plan,
    try_par,
    value_of,
    wait_for,
    wait_time,
    with_cleanup,
    with_failure_handler,
    with_local_fluents,
    with_valve,
)


def angle_diff(a: float, b: float) -> float:
    return abs((a - b + 180.0) % 360.0 - 180.0)


# ---------------------------------------------------------------- TURN-BACKWARDS (3.2)


def turn_backwards() -> Node:
    """RPL procedure TURN-BACKWARDS(), the robust version with n-times / try in parallel."""
    return with_valve(
        "WHEELS",
        with_local_fluents(
            [
                (
                    "turned-far-enough?",
                    fcall("FACING-DIR?", value_of(fcall("REMAINDER", ref("ROBOT-O") + 180, 360)), 5),
                )
            ],
            seq(
                n_times(
                    3,
                    seq(
                        prim("ROBOT-START-TURN-RIGHT"),
                        try_par(
                            wait_for(ref("turned-far-enough?")),
                            wait_for(ref("robot-stopped?")),
                            wait_time(10),
                        ),
                        prim("ROBOT-STOP"),
                    ),
                    until=ref("turned-far-enough?"),
                ),
                if_(
                    not_(ref("turned-far-enough?")), fail(":uncompleted-turn", angle=value_of(ref("ROBOT-O")))
                ),
            ),
        ),
    )


class TurnWorld:
    """A robot that rotates at ``rate`` deg/s while turning; ``bump(t)`` stops it at time t."""

    def __init__(self, ip: Interpreter, orientation: float = 10.0, rate: float = 30.0, dt: float = 0.1):
        self.ip = ip
        self.rate = rate
        self.dt = dt
        self.robot_o = ip.fluent("ROBOT-O", orientation)
        self.stopped = ip.fluent("robot-stopped?", True)
        self.turn_starts: list[float] = []
        self._tick = None
        ip.register_primitive("ROBOT-START-TURN-RIGHT", self._start)
        ip.register_primitive("ROBOT-STOP", self._stop)
        ip.register_function("FACING-DIR?", self._facing_dir, lifted=False)

    def _facing_dir(self, goal: float, tolerance: float):
        return fl_apply(lambda o: angle_diff(o, goal) < tolerance, self.robot_o)

    def _start(self, ctx) -> None:
        self.turn_starts.append(self.ip.now)
        self.stopped.set(False)
        if self._tick is None:
            self._tick = self.ip.call_later(self.dt, self._step)

    def _stop(self, ctx=None) -> None:
        self.stopped.set(True)
        if self._tick is not None:
            self._tick.cancel()
            self._tick = None

    def _step(self) -> None:
        self.robot_o.set((self.robot_o.value - self.rate * self.dt) % 360.0)
        self._tick = self.ip.call_later(self.dt, self._step)

    def bump(self, when: float) -> None:
        self.ip.call_at(when, self._stop)


# ---------------------------------------------------------------- TRY-LOAD-LETTER / LOAD-LETTER (3.2.4)


def try_load_letter(desig: str) -> Node:
    return seq(
        n_times(
            2,
            seq(
                pm_call(
                    "EXECUTE-SPEECH-ACT",
                    act=("REQUEST", ":SENDER", "ROBOT", ":CONTENT", ("ACHIEVE", ("ON-BOARD", desig))),
                    channel=":SOUND",
                ),
                pm_call("ROBOT-ASK-BUTTON"),
                try_par(wait_time(15), wait_for(ref("button-pressed?"))),
            ),
            until=ref("button-pressed?"),
        ),
        if_(not_(ref("button-pressed?")), fail(":nobody-loaded-a-letter")),
    )


def load_letter(desig: str) -> Node:
    return with_valve(
        "WHEELS",
        with_valve(
            "BUTTONS",
            seq(
                try_load_letter(desig),
                prim("UPDATE-DESIG", desig, color=ref("pressed-button"), loc="CONTAINER"),
                prim("UPDATE-ROBOT-CONTAINER", add=desig),
                if_(
                    fcall("LENGTH", fcall("GET-DESIGS", value_of(ref("pressed-button")), "CONTAINER")) > 1,
                    fail("carrying two identical letters"),
                ),
            ),
        ),
    )


class LetterWorld:
    """Speech output, the four buttons, designators and the robot's container."""

    def __init__(self, ip: Interpreter):
        self.ip = ip
        self.pressed = ip.fluent("button-pressed?", False)
        self.color = ip.fluent("pressed-button", None)
        self.desigs: dict[str, dict[str, Any]] = {}
        self.container: list[str] = []
        self.speech = SimulatedProcessModule("EXECUTE-SPEECH-ACT", 1.0)
        self.ask = SimulatedProcessModule("ROBOT-ASK-BUTTON", 0.0, effect=lambda a: self.pressed.set(False))
        ip.register_process_module(self.speech)
        ip.register_process_module(self.ask)
        ip.register_primitive("UPDATE-DESIG", self._update_desig)
        ip.register_primitive("UPDATE-ROBOT-CONTAINER", self._update_container)
        ip.register_function("GET-DESIGS", self._get_desigs)

    def _update_desig(self, ctx, desig: str, color, loc: str) -> None:
        self.desigs.setdefault(desig, {}).update(color=color.value, loc=loc)

    def _update_container(self, ctx, add: str) -> None:
        self.container.append(add)

    def _get_desigs(self, color: str, loc: str) -> list[str]:
        return [d for d, v in self.desigs.items() if v.get("color") == color and v.get("loc") == loc]

    def press(self, when: float, color: str) -> None:
        def do() -> None:
            self.color.set(color)
            self.pressed.set(True)

        self.ip.call_at(when, do)


# ---------------------------------------------------------------- ACHIEVE(LOC(RHINO, <x,y>)) (3.3.2)


def achieve_loc_plan(x: float, y: float) -> Node:
    """The interruptible, embeddable high-level navigation plan."""
    return with_cleanup(
        with_valve(
            "WHEELS",
            loop(
                try_par(
                    wait_for(ref("NAVIGATION-INTERRUPTED?")),
                    seq(
                        swap_plan(
                            fcall(
                                "GENERATE-NAV-PLAN", value_of(ref("ROBOT-X")), value_of(ref("ROBOT-Y")), x, y
                            ),
                            "NAV-STEP",
                        ),
                        named("NAV-STEP", no_op()),
                    ),
                ),
                until=fcall("IS-CLOSE?", x, y),
            ),
            interrupted="NAVIGATION-INTERRUPTED?",
        ),
        prim("ABORT-NAVIGATION-PROCESS"),
    )


class RobotGoto(ProcessModule):
    """ROBOT-GOTO: drives straight to (x, y) at ``speed`` m/s; one goal at a time."""

    exclusive = True

    def __init__(self, world: MotionWorld, speed: float = 1.0, dt: float = 0.5):
        super().__init__("ROBOT-GOTO")
        self.world = world
        self.speed = speed
        self.dt = dt
        self.activations: list[tuple[float, tuple[float, float], tuple[float, float]]] = []

    def setup(self, interpreter: Interpreter) -> None:
        super().setup(interpreter)
        self.feedback_fluent("NR-OF-REMAINING-DESTS", 0)

    def activate(self, activation: Activation) -> None:
        w = self.world
        target = (activation.params["x"], activation.params["y"])
        self.activations.append((self.interpreter.now, (w.x.value, w.y.value), target))
        activation.feedback("NR-OF-REMAINING-DESTS", 1)
        activation.handle = self.interpreter.call_later(self.dt, self._tick, activation, target)

    def deactivate(self, activation: Activation) -> None:
        activation.handle.cancel()

    def _tick(self, activation: Activation, target: tuple[float, float]) -> None:
        w = self.world
        dx, dy = target[0] - w.x.value, target[1] - w.y.value
        dist = math.hypot(dx, dy)
        step = self.speed * self.dt
        if dist <= step:
            w.x.set(float(target[0]))
            w.y.set(float(target[1]))
            activation.feedback("NR-OF-REMAINING-DESTS", 0)
            activation.succeed((w.x.value, w.y.value))
            return
        w.x.set(w.x.value + dx / dist * step)
        w.y.set(w.y.value + dy / dist * step)
        activation.handle = self.interpreter.call_later(self.dt, self._tick, activation, target)


class MotionWorld:
    def __init__(self, ip: Interpreter, x: float = 0.0, y: float = 0.0):
        self.ip = ip
        self.x = ip.fluent("ROBOT-X", x)
        self.y = ip.fluent("ROBOT-Y", y)
        self.interrupted = ip.fluent("NAVIGATION-INTERRUPTED?", False)
        self.generated: list[tuple[tuple[float, float], tuple[float, float]]] = []
        self.aborts: list[float] = []
        self.goto = RobotGoto(self)
        ip.register_process_module(self.goto)
        ip.register_function("GENERATE-NAV-PLAN", self._generate)
        ip.register_function("IS-CLOSE?", self._is_close, lifted=False)
        ip.register_primitive("ABORT-NAVIGATION-PROCESS", lambda ctx: self.aborts.append(ip.now))
        ip.library.register("achieve", ("LOC", "ROBOT", ("?x", "?y")), achieve_loc_plan)

    def _generate(self, cx: float, cy: float, dx: float, dy: float) -> Node:
        self.generated.append(((cx, cy), (dx, dy)))
        return pm_call("ROBOT-GOTO", x=dx, y=dy)

    def _is_close(self, x: float, y: float):
        return fl_apply(lambda rx, ry: math.hypot(rx - x, ry - y) < 0.1, self.x, self.y)


# ---------------------------------------------------------------- delivery tours (3.3.2, 3.4.2)


def delivery(d: str, obj: str, source: str, destination: str) -> Node:
    """A restartable delivery: its execution state lives in the state store under ``d``."""
    state = exec_state(d, "to-be-acquired")
    return named(
        d,
        if_(
            state.ne("delivered"),
            seq(
                named(
                    f"PICKUP-{d}",
                    if_(
                        state.eq("to-be-acquired"),
                        at_location(source, seq(pm_call("PICK-UP", obj=obj), set_state(d, "loaded"))),
                    ),
                ),
                named(
                    f"PUTDOWN-{d}",
                    if_(
                        state.eq("loaded"),
                        at_location(
                            destination, seq(pm_call("PUT-DOWN", obj=obj), set_state(d, "delivered"))
                        ),
                    ),
                ),
            ),
        ),
    )


def goto_room_plan(room: str) -> Node:
    """ACHIEVE LOC(ROBOT, room) for the courier: drive there; a closed door is reported as a
    belief change and the plan blocks until a revision takes it away (or gives up after an hour)."""
    return with_failure_handler(
        pm_call("GOTO", room=room),
        seq(
            set_fluent("CLOSED-DOOR", room),
            pulse("CLOSED-DOOR-DETECTED?"),
            wait_time(3600),
            fail(":door-closed", room=room),
        ),
        catch=":door-closed",
    )


class Goto(SimulatedProcessModule):
    def __init__(self, world: CourierWorld, duration: float):
        super().__init__("GOTO", duration, exclusive=True)
        self.world = world

    def failure_for(self, activation: Activation) -> str | None:
        door = self.world.doors.get(activation.params["room"])
        return ":door-closed" if door is not None and not door.value else None

    def effect(self, activation: Activation) -> Any:
        self.world.loc.set(activation.params["room"])
        return activation.params["room"]


class CourierWorld:
    def __init__(
        self, ip: Interpreter, goto: float = 5.0, handling: float = 2.0, closed: tuple[str, ...] = ()
    ):
        self.ip = ip
        self.loc = ip.fluent("ROBOT-LOC", "A-100")
        ip.fluent("CLOSED-DOOR", None)
        ip.fluent("CLOSED-DOOR-DETECTED?", False)
        self.doors = {room: ip.fluent(f"DOOR-{room}-OPEN?", False) for room in closed}
        self.goto = Goto(self, goto)
        self.pick_up = SimulatedProcessModule("PICK-UP", handling)
        self.put_down = SimulatedProcessModule("PUT-DOWN", handling)
        for module in (self.goto, self.pick_up, self.put_down):
            ip.register_process_module(module)
        ip.library.register("achieve", ("LOC", "ROBOT", "?room"), goto_room_plan)
        ip.register_function("DOOR-OPEN?", lambda room: ip.fluent(f"DOOR-{room}-OPEN?", True), lifted=False)

    def open_door(self, room: str, when: float) -> None:
        self.ip.call_at(when, self.doors[room].set, True)

    def completed(self, module: SimulatedProcessModule) -> list[tuple[float, float, str]]:
        """(activation time, completion time, obj) of every completed operation."""
        started = {id(p): t for t, p in module.events("activate")}
        return [(started[id(p)], t, p["obj"]) for t, p in module.events("succeed")]
