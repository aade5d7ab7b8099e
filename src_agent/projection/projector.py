"""Projection of the courier's current plan from its current belief (ch. 4, §6.1.3).

`Courier.snapshot()` copies what the controller believes now: the requests, their execution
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

from dataclasses import dataclass, field
from typing import Any

from src_agent.courier import Courier
from src_agent.knowledge import MapKnowledge
from src_agent.projection.belief import Sample
from src_agent.projection.models import ProjectedWorld, door_event, install
from src_agent.rpl import Interpreter, VirtualClock
from src_agent.snapshot import CourierSnapshot

HORIZON = 1800.0  # sim s projected at most


@dataclass(frozen=True)
class Flaw:
    """Two letters of one colour on board: `loaded` was put in while `carried` was there."""

    kind: str
    requests: tuple[str, str]  # (loaded, carried)

    def describe(self) -> str:
        return f"{self.kind} ({self.requests[0]} loaded while {self.requests[1]} on board)"


@dataclass
class ExecutionScenario:
    sample: Sample
    finish: float
    flaws: list[Flaw] = field(default_factory=list)
    events: list[dict[str, Any]] = field(default_factory=list)


def project(
    snap: CourierSnapshot,
    km: MapKnowledge,
    sample: Sample,
    exclusive: frozenset[frozenset[str]] | None = None,
    horizon: float = HORIZON,
) -> ExecutionScenario:
    """One projected execution scenario of the courier's plan under `exclusive` (default: the snapshot's)."""
    ip = Interpreter(VirtualClock(snap.now), seed=0)
    events: list[dict[str, Any]] = []
    # no debugger: the projected controller schedules heuristically (no projection inside projection)
    courier = Courier(ip, km, lambda kind, **d: events.append({"t": ip.now, "kind": kind, **d}))
    courier.restore(snap)
    if exclusive is not None:
        courier.exclusive = set(exclusive)
    items: dict[str, str] = {}
    colours: dict[str, str] = {}
    for r in snap.requests:
        items[r.item] = "robot" if snap.phases[r.id] == "loaded" else (r.at or "")
        colour = r.colour or snap.container.get(r.id) or sample.colours.get(r.id)
        if colour:
            colours[r.item] = colour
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
