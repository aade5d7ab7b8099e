"""Simple process-module models of the museum for the guide's plans on a virtual clock.

ROBOT-GOTO drives in a straight line at a speed (the travel-time prior's 0.35 m/s by default,
times a factor per trip: the visitors), ends at the goal's pose, and stops where it is when it
is cancelled or superseded. EXECUTE-SPEECH-ACT logs what is said. ACTIVE-LOCALIZE takes a few
seconds and leaves the robot localized. SET-TRAVEL-MODE does nothing. No bus, no world.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

from maps.satd import SatdMap
from src_agent.guide import Guide
from src_agent.knowledge import MapKnowledge
from src_agent.rpl import Interpreter, VirtualClock
from src_agent.rpl.process_modules import Activation, ProcessModule
from src_agent.tours.travel_times import NOMINAL_SPEED, TravelTimes

SATD = SatdMap.load("museum")
KM = MapKnowledge(SATD.to_dict())


class Goto(ProcessModule):
    exclusive = True

    def __init__(self, km: MapKnowledge, speed: float = NOMINAL_SPEED) -> None:
        super().__init__("ROBOT-GOTO")
        self.km, self.speed = km, speed
        self.factor: Callable[[str], float] = lambda _place: 1.0  # the visitors on the way
        self.on_arrive: list[Callable[[str], None]] = []
        self.log: list[tuple[float, str, str]] = []  # (t, start|arrived|stopped, place)
        self.unreachable: set[str] = set()  # the planner finds no path to these (a wrong belief)

    def _xy(self) -> tuple[float, float]:
        f = self._kernel().fluents
        return float(f["ROBOT-X"].value), float(f["ROBOT-Y"].value)

    def activate(self, activation: Activation) -> None:
        ip = self._kernel()
        goal = self.km.place(activation.params["place"])
        if goal.name in self.unreachable:
            self.log.append((ip.now, "unreachable", goal.name))
            activation.handle = (
                ip.call_later(0.2, lambda: activation.fail(":unreachable")),
                0,
                0,
                (0, 0),
                goal,
            )
            return
        x0, y0 = self._xy()
        dist = math.hypot(goal.x - x0, goal.y - y0)
        duration = dist / self.speed * self.factor(goal.name) if dist > 1e-6 else 0.5  # a turn in place
        start = ip.now
        self.log.append((ip.now, "start", goal.name))

        def arrive() -> None:
            f = ip.fluents
            f["ROBOT-X"].set(goal.x)
            f["ROBOT-Y"].set(goal.y)
            f["ROBOT-O"].set(goal.theta)
            self.log.append((ip.now, "arrived", goal.name))
            for fn in self.on_arrive:
                fn(goal.name)
            activation.succeed({"x": goal.x, "y": goal.y})

        activation.handle = (ip.call_later(duration, arrive), start, duration, (x0, y0), goal)

    def deactivate(self, activation: Activation) -> None:
        timer, start, duration, (x0, y0), goal = activation.handle
        timer.cancel()
        ip = self._kernel()
        s = min(1.0, (ip.now - start) / duration) if duration > 0 else 1.0
        ip.fluents["ROBOT-X"].set(x0 + s * (goal.x - x0))
        ip.fluents["ROBOT-Y"].set(y0 + s * (goal.y - y0))
        self.log.append((ip.now, "stopped", goal.name))


class Speech(ProcessModule):
    def __init__(self) -> None:
        super().__init__("EXECUTE-SPEECH-ACT")
        self.said: list[tuple[float, str, dict[str, Any]]] = []

    def activate(self, activation: Activation) -> None:
        act = activation.params.get("act") or {}
        self.said.append((self._kernel().now, activation.params["text"], dict(act)))
        activation.succeed({"seq": len(self.said)})


class Localize(ProcessModule):
    def __init__(self, duration: float = 5.0) -> None:
        super().__init__("ACTIVE-LOCALIZE")
        self.duration = duration
        self.calls = 0
        self.fails = False  # the robot stays lost
        self.on_found: list[Callable[[], None]] = []

    def activate(self, activation: Activation) -> None:
        ip = self._kernel()
        self.calls += 1

        def found() -> None:
            if self.fails:
                activation.fail(":still-lost")
                return
            ip.fluents["POS-AMBIGUITY"].set(1)
            ip.fluents["POS-ACCURACY"].set(0.1)
            for fn in self.on_found:
                fn()
            activation.succeed(True)

        activation.handle = ip.call_later(self.duration, found)

    def deactivate(self, activation: Activation) -> None:
        activation.handle.cancel()


class TravelMode(ProcessModule):
    def __init__(self) -> None:
        super().__init__("SET-TRAVEL-MODE")

    def activate(self, activation: Activation) -> None:
        activation.succeed({"mode": activation.params["mode"]})


class Museum:
    """A guide on a virtual clock in the museum, its models and its trace."""

    def __init__(
        self, db: Any, *, adaptive: bool = True, times: Any = None, at: str = "central-area"
    ) -> None:
        self.ip = Interpreter(VirtualClock(), seed=0)
        self.events: list[dict[str, Any]] = []
        self.times = times if times is not None else TravelTimes.for_map(SATD, db)
        self.guide = Guide(
            self.ip,
            KM,
            SATD.exhibits,
            SATD.tour_pairs,
            lambda kind, **data: self.events.append({"t": self.ip.now, "kind": kind, **data}),
            self.times,
            adaptive=adaptive,
        )
        self.goto, self.speech, self.localize = Goto(KM), Speech(), Localize()
        for pm in (self.goto, self.speech, self.localize, TravelMode()):
            self.ip.register_process_module(pm)
        p = KM.place(at)
        f = self.ip.fluents
        f["ROBOT-X"].set(p.x)
        f["ROBOT-Y"].set(p.y)
        f["ROBOT-O"].set(p.theta)
        f["POS-ACCURACY"].set(0.1)
        self.charging = False
        self.goto.on_arrive.append(self._charge)

    def _charge(self, place: str) -> None:
        """At the charger the battery is full 60 s later."""
        if place == "charger" and not self.charging:
            self.charging = True

            def full() -> None:
                self.charging = False
                self.ip.fluents["BATTERY-LEVEL"].set(1.0)

            self.ip.call_later(60.0, full)

    def start(self) -> Museum:
        self.guide.start()
        return self

    def kinds(self, kind: str) -> list[dict[str, Any]]:
        return [e for e in self.events if e["kind"] == kind]

    def run_until_ended(self, tid: str, limit: float = 3000.0) -> dict[str, Any]:
        while self.ip.now < limit:
            self.ip.run_until(self.ip.now + 5.0)
            tour = self.guide.tour(tid)
            if tour["status"] == "ended" and self.guide.parked:
                return tour
        raise AssertionError(f"tour {tid} did not end by t={limit}: {self.guide.tour(tid)}")

    def robot(self) -> tuple[float, float]:
        f = self.ip.fluents
        return float(f["ROBOT-X"].value), float(f["ROBOT-Y"].value)

    def presentations(self) -> list[str]:
        """The exhibits whose talk was started (said), in order."""
        return [act["exhibit"] for _t, _text, act in self.speech.said if act.get("act") == "present"]

    def announcements(self) -> list[str]:
        return [act["exhibit"] for _t, _text, act in self.speech.said if act.get("act") == "announce"]
