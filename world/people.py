"""The people of the office: where they sit, when they are there, what they hear and do.

Everyone of the map sits at their desk unless the scenario says otherwise; visitors sit at
the desk the scenario gives them. A present person hears the robot's utterances while the
robot is in their room, or in the hallway within HEARING_RANGE of them. Asked to load or
unload an item, the nearest person who heard answers after their response time — provided
the robot is still there then (the world checks that when the act falls due).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from maps.satd import SatdMap
from world.geometry import seat_for
from world.scenario import PersonSetup

HEARING_RANGE = 4.0  # m, robot in the hallway


@dataclass
class Person:
    name: str
    desk: str
    room: str
    x: float
    y: float
    setup: PersonSetup


@dataclass(frozen=True)
class PendingAct:
    """A speech act a person will carry out at `due`, if the robot is still close then."""

    due: float
    person: str
    act: str  # load | unload
    item: str
    furniture: str  # where the item lies (load) or goes (unload)


class People:
    def __init__(self, satd: SatdMap, overrides: tuple[PersonSetup, ...]) -> None:
        self.satd = satd
        by_name = {p.name: p for p in overrides}
        setups = [by_name.get(p.name, PersonSetup(p.name, p.desk)) for p in satd.people.values()]
        setups += [p for p in overrides if p.visitor]
        taken: list[tuple[float, float]] = []
        self.people: dict[str, Person] = {}
        for s in setups:
            x, y = seat_for(satd, s.desk, taken)
            taken.append((x, y))
            self.people[s.name] = Person(s.name, s.desk, satd.furniture[s.desk].room, x, y, s)
        self.pending: list[PendingAct] = []

    def present(self, clock_seconds: float) -> dict[str, tuple[float, float]]:
        """Name -> position of everyone present at this time of day."""
        return {p.name: (p.x, p.y) for p in self.people.values() if p.setup.present_at(clock_seconds)}

    def hearers(self, clock_seconds: float, x: float, y: float) -> list[Person]:
        room = self.satd.room_of(x, y)
        hallway = room == self.satd.hallway.name
        out = []
        for name in self.present(clock_seconds):
            p = self.people[name]
            if p.room == room or (hallway and math.hypot(p.x - x, p.y - y) <= HEARING_RANGE):
                out.append(p)
        return out

    def ask(
        self, t: float, hearers: list[Person], act: dict[str, Any], item_place: str | None
    ) -> PendingAct | None:
        """Schedule the answer to a load/unload act; the nearest hearer to the furniture acts."""
        kind = act.get("act")
        item = act.get("item")
        if kind not in ("load", "unload") or not isinstance(item, str) or not hearers:
            return None
        target = item_place if kind == "load" else act.get("to")
        if not isinstance(target, str) or target not in self.satd.furniture:
            return None
        fx, fy, _ = self.satd.furniture[target].pose
        person = min(hearers, key=lambda p: math.hypot(p.x - fx, p.y - fy))
        pending = PendingAct(t + person.setup.response, person.name, kind, item, target)
        self.pending.append(pending)
        return pending

    def due(self, t: float) -> list[PendingAct]:
        ready = [p for p in self.pending if p.due <= t]
        if ready:
            self.pending = [p for p in self.pending if p.due > t]
        return ready
