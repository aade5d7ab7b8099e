"""Projection of the courier's current plan from its current belief (ch. 4, §6.1.3).

`Courier.snapshot()` copies what the controller believes now: the requests, their execution
states, what is on board, the robot's position, the door beliefs and the scheduling
constraints. `project` runs the very plans and plan adaptors of the courier from that
snapshot on a virtual clock against the probabilistic hybrid models of `models.py`, in a
world where the random variables of a belief `Sample` have their sampled values (the colour
of a letter, the doors the robot has not seen drawn from the map's P(open)) and the exogenous
p→e rules draw doors closing and opening. The projected controller reschedules and takes
opportunities just as the executed one would, so flaws the reactive rescheduling introduces
show in the projection. Everything that happens is asserted on the scenario's timeline, and
flaws are queries over it (`flaws.detect`).

The loop is the book's (L1947): run the plan to its next endogenous event; before that, draw
whether an exogenous event comes first.
"""

from __future__ import annotations

import gc
import random
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from typing import Any

from src_agent.adaptors.scheduler import Constraints
from src_agent.courier import Courier
from src_agent.knowledge import MapKnowledge
from src_agent.projection.belief import Sample, door_p_open
from src_agent.projection.calibration import Calibration, default_calibration
from src_agent.projection.exogenous import ExogenousEvents
from src_agent.projection.flaws import Flaw, detect
from src_agent.projection.models import ProjectedWorld, install
from src_agent.projection.timeline import Timeline
from src_agent.rpl import Interpreter, VirtualClock
from src_agent.snapshot import CourierSnapshot

HORIZON = 1800.0  # sim s projected at most

__all__ = ["HORIZON", "ExecutionScenario", "Flaw", "collected_per_scenario", "project", "run"]


@dataclass
class ExecutionScenario:
    sample: Sample
    finish: float
    flaws: list[Flaw]
    timeline: Timeline
    world: ProjectedWorld | None = None
    reschedulings: int = 0
    stats: dict[str, Any] = field(default_factory=dict)
    interpreter: Interpreter | None = field(default=None, repr=False, compare=False)  # that projected

    @property
    def events(self) -> list[dict[str, Any]]:
        return [{"t": e.t, "kind": e.kind, **e.data} for e in self.timeline.events]

    def discard(self) -> None:
        """Nobody looks at this scenario again: evaporate its projected controller's plan now.

        That is what the garbage collector does with a dropped scenario (every suspended
        generator of the plan is closed, its ``finally`` clauses run); done here in one pass
        down the task tree, before the scenario is dropped, it costs a fraction of one finalizer
        per generator, and what is left for the collector is a third of the objects. The
        timeline may get the events of the evaporation (a navigation cancelled at the horizon).
        """
        ip, self.interpreter = self.interpreter, None
        if ip is not None:
            for task in list(ip.top_tasks):
                ip.evaporate(task)


@contextmanager
def collected_per_scenario() -> Iterator[Callable[[], None]]:
    """Collect the cyclic garbage of a batch of projections once per scenario: ``with
    collected_per_scenario() as collect:`` project, `ExecutionScenario.discard` and drop the
    scenario (or keep it), ``collect()``.

    Why: a projected controller is one cluster of reference cycles (tasks and their threads,
    generators, fluents and their waiters, the plan adaptors' closures) that lives exactly as
    long as its scenario. Left to the automatic collector, which runs every 700 allocations,
    those objects survive the collections made while the scenario runs, are promoted to the
    oldest generation and are found dead only by full collections of the whole heap: a third
    of the projection's time. In a batch the automatic collector is paused and ``collect()``
    collects the youngest generation, which then holds the whole dead scenario: one pass over
    its objects. What the caller keeps moves on to the next generation as usual; when the
    batch ends the collector runs as before (it is paused only if it was running). Nothing
    projected depends on when garbage is collected.
    """
    if not gc.isenabled():  # someone else decides (a batch inside a batch, a test)
        yield _collect_young
        return
    gc.disable()
    try:
        yield _collect_young
    finally:
        gc.enable()


def _collect_young() -> None:
    gc.collect(0)


def run(ip: Interpreter, courier: Courier, exogenous: ExogenousEvents, end: float) -> None:
    """Project until the courier is idle or `end`: endogenous events from the interpreter's
    timers, exogenous ones drawn in between."""
    while ip.now < end and not courier.idle():
        if ip.pending(ip.now):  # (after a step run to its bound nothing is left, but at first)
            ip.run_until(ip.now)  # what is due now (threads woken, plans revised) sets the next timers
            if courier.idle():
                break
        due = ip.next_due()
        bound = end if due is None or due > end else due
        hit = exogenous.next_between(ip.now, bound)
        if hit is not None:
            t, rule = hit
            exogenous.drawn += 1
            ip.call_at(t, rule.fire, t)
            bound = t
        ip.run_until(bound)


def project(
    snap: CourierSnapshot,
    km: MapKnowledge,
    sample: Sample,
    constraints: Constraints | None = None,
    horizon: float = HORIZON,
    calibration: Calibration | None = None,
    doors_move: bool = True,
) -> ExecutionScenario:
    """One projected execution scenario of the courier's plan under schedule `constraints`
    (default: the snapshot's)."""
    rng = random.Random(sample.seed)
    timeline = Timeline(snap.now)
    ip = Interpreter(VirtualClock(snap.now), seed=0, check_plans=False)

    def trace(kind: str, **data: Any) -> None:
        timeline.event(ip.now, kind, **data)

    # no debugger: the projected controller schedules heuristically (no projection inside projection)
    courier = Courier(ip, km, trace)
    courier.restore(snap)
    if constraints is not None:
        courier.constrain(constraints)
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
    doors = {  # the true doors now, drawn from the belief (a door seen long ago may have moved)
        room: "open" if p >= 1.0 or (p > 0.0 and rng.random() < p) else "closed"
        for room, p in door_p_open(snap, km).items()
    }
    world = ProjectedWorld(
        doors=doors,
        items=items,
        colours=colours,
        staffed=staffed,
        letters=letters,
        calibration=calibration or default_calibration(),
        rng=rng,
        timeline=timeline,
    )
    room = km.room_at(*snap.robot)
    if room is not None:
        timeline.assert_(("robot-in", room), snap.now)
    for item, at in items.items():
        if at == "robot":
            timeline.assert_(("on-board", item), snap.now)
    world.on_door_seen.append(courier.door_seen)
    models = install(ip, km, world, doors_move=doors_move)
    courier.update_load_blocked()
    courier.start()
    ip.fluents["NEW-REQUEST?"].set(True)
    run(ip, courier, models.exogenous, snap.now + horizon)
    flaws = detect(timeline, snap.requests, colours)
    return ExecutionScenario(
        sample,
        ip.now,
        flaws,
        timeline,
        world,
        models.goto.reschedulings,
        {"exogenous": models.exogenous.drawn},
        ip,
    )
