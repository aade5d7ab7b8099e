"""Projection of the courier's current plan from its current belief (ch. 4, §6.1.3).

`Snapshot.of(courier)` copies what the controller believes now: the requests, their execution
states, what is on board, the robot's position, the door beliefs and the scheduling
constraints. `project` runs the very plans and plan adaptors of the courier from that
snapshot on a virtual clock against the causal models of `models.py`, in a world where the
random variables of a belief `Sample` have their sampled values (the colour of a letter, the
time a closed door opens). The projected controller reschedules and takes opportunities just
as the executed one would, so flaws the reactive rescheduling introduces show in the
projection. Flaws are read off the execution scenario: the causal model of loading records
every time a letter is put in while one of its colour is on board.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass, field
from typing import Any

from src_agent.knowledge import MapKnowledge
from src_agent.projection.belief import Sample
from src_agent.projection.models import ProjectedWorld, door_event, install
from src_agent.requests import Request
from src_agent.rpl import Interpreter, VirtualClock

HORIZON = 1800.0  # sim s projected at most


@dataclass(frozen=True)
class Flaw:
    """Two letters of one colour on board: `loaded` was put in while `carried` was there."""

    kind: str
    requests: tuple[str, str]  # (loaded, carried)

    def describe(self) -> str:
        return f"{self.kind} ({self.requests[0]} loaded while {self.requests[1]} on board)"


@dataclass
class Snapshot:
    now: float
    robot: tuple[float, float]
    requests: list[Request]
    phases: dict[str, str]
    container: dict[str, str | None]
    doors: dict[str, str | None]  # room -> believed state
    exclusive: frozenset[frozenset[str]] = frozenset()

    @classmethod
    def of(cls, courier: Any) -> Snapshot:
        ip = courier.ip
        x, y, _ = courier._robot()
        reqs = [copy.deepcopy(r) for r in courier.requests.values() if not r.ended]
        return cls(
            now=ip.now,
            robot=(x, y),
            requests=reqs,
            phases={r.id: ip.state.get(r.id, "to-be-acquired") for r in reqs},
            container=dict(courier.container),
            doors={room: ip.fluents[f"DOOR-{room}-STATE"].value for room in courier.km.doors},
            exclusive=frozenset(courier.exclusive),
        )

    def closed(self) -> set[str]:
        return {room for room, state in self.doors.items() if state == "closed"}


@dataclass
class ExecutionScenario:
    sample: Sample
    finish: float
    flaws: list[Flaw] = field(default_factory=list)
    events: list[dict[str, Any]] = field(default_factory=list)


def project(
    snap: Snapshot,
    km: MapKnowledge,
    sample: Sample,
    exclusive: frozenset[frozenset[str]] | None = None,
    horizon: float = HORIZON,
) -> ExecutionScenario:
    """One projected execution scenario of the courier's plan under `exclusive` (default: the snapshot's)."""
    from src_agent.courier import Courier  # the courier uses the schedule debugger, which projects it

    ip = Interpreter(VirtualClock(snap.now), seed=0)
    events: list[dict[str, Any]] = []
    courier = Courier(ip, km, lambda kind, **d: events.append({"t": ip.now, "kind": kind, **d}))
    courier.debugger = (
        None  # the projected controller schedules heuristically: no projection inside projection
    )
    courier.exclusive = set(snap.exclusive if exclusive is None else exclusive)
    items: dict[str, str] = {}
    colours: dict[str, str] = {}
    for r in snap.requests:
        courier.requests[r.id] = copy.deepcopy(r)
        ip.state.set(r.id, snap.phases[r.id], snap.now)
        items[r.item] = "robot" if snap.phases[r.id] == "loaded" else (r.at or "")
        colour = r.colour or snap.container.get(r.id) or sample.colours.get(r.id)
        if colour:
            colours[r.item] = colour
    courier.container = dict(snap.container)
    letters = {r.item for r in snap.requests if r.kind == "letter"}
    staffed = {
        km.room_of_place(p) for r in snap.requests for p in (r.at, r.to) if p
    }  # the sender said somebody is there
    world = ProjectedWorld(
        doors={room: "closed" if state == "closed" else "open" for room, state in snap.doors.items()},
        items=items,
        colours=colours,
        staffed=staffed,
        letters=letters,
    )
    install(ip, km, world)
    ip.fluents["ROBOT-X"].set(snap.robot[0])
    ip.fluents["ROBOT-Y"].set(snap.robot[1])
    for room, state in snap.doors.items():
        ip.fluents[f"DOOR-{room}-STATE"].set(state)
    for room, when in sample.door_opens.items():
        if when is not None:
            door_event(ip, km, world, room, "open", when)
    courier.update_load_blocked()
    courier.start()
    ip.fluents["NEW-REQUEST?"].set(True)
    end = snap.now + horizon
    while ip.now < end and not courier.idle():
        ip.run_until(min(end, ip.now + 60.0))
    request_of = {r.item: r.id for r in snap.requests}
    flaws = [
        Flaw("two-same-colour-letters", (request_of[pair[0]], request_of[pair[1]]))
        for _, kind, pair in world.log
        if kind == "same-colour-on-board"
    ]
    return ExecutionScenario(sample, ip.now, flaws, events)
