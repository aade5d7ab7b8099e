"""The office courier's Structured Reactive Controller, independent of the bus.

`Courier` owns the interpreter's fluents, the plan library entries, the primitives the plans
call, the request table and the plan adaptors (as revision rules over the running plan). The
process modules it needs (ROBOT-GOTO, SET-TRAVEL-MODE, EXECUTE-SPEECH-ACT, WAIT-BUTTON,
ACTIVE-LOCALIZE) are registered by whoever runs it: the bus binding in execution, simulated
ones in projection and tests — the plans are the same.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import asdict
from typing import Any, Protocol

from src_agent.adaptors.ppsd import ScheduleDebugger
from src_agent.adaptors.scheduler import Step, generate_schedule
from src_agent.journal import MemoryJournal
from src_agent.knowledge import HALLWAY_Y, MapKnowledge
from src_agent.plans.loading import handover_key
from src_agent.plans.navigation import achieve_loc
from src_agent.plans.top_level import active_primaries, office_courier, opportunistic_primaries
from src_agent.requests import Request, parse_request
from src_agent.rpl import (
    Failure,
    Interpreter,
    Match,
    PlanFailure,
    RealtimeClock,
    RevisionRule,
    Task,
    find_named,
    fl_and,
    fl_apply,
    fl_or,
    format_plan,
    get_at,
    revise_running,
    with_policy,
)

Tracer = Callable[..., None]  # trace(kind, **data)


class RecordLog(Protocol):
    """Where the courier keeps its records: `src_agent.journal.Journal` (durable) or `MemoryJournal`."""

    def append(self, record: dict[str, Any]) -> None: ...
    def atomic(self) -> Any: ...
    def next_value(self, counter: str) -> int: ...
    def raise_counter(self, counter: str, at_least: int) -> None: ...


DOORWAY_RADIUS = 1.0
LOST_ACCURACY = 1.0  # m: POS-ACCURACY beyond this means the robot must relocalize
PATIENCE = 600.0  # sim s an opportunity waits before the robot checks its door a last time
NAV_MODULES = ("colli", "planner", "localization", "laser_server", "base_server")


class Courier:
    def __init__(
        self,
        ip: Interpreter,
        km: MapKnowledge,
        trace: Tracer,
        clock_of_day: Callable[[str], float] | None = None,
        adaptive: bool = True,
        journal: RecordLog | None = None,
    ) -> None:
        """`adaptive=False` is the baseline: first come, first served, no plan adaptation
        beyond inserting new requests (no scheduling, no CLOSED-DOOR-TACTICS, no P-3)."""
        self.ip, self.km, self.trace = ip, km, trace
        self.adaptive = adaptive
        self.journal: RecordLog = journal if journal is not None else MemoryJournal()
        self._in_transition = 0
        self._changed: dict[str, Request] = {}  # saved during the transition, told to listeners at its end
        self.dropped_records = 0  # journal records `restore` could not take back
        self.clock_of_day = clock_of_day
        self.requests: dict[str, Request] = {}
        self.container: dict[
            str, str | None
        ] = {}  # request id -> letter colour (None: unknown / not a letter)
        self.schedule: list[str] = []
        self.top: Task | None = None
        self.parked = False
        self.nav_goal: str | None = None  # where the robot is driving now
        self._opportunities: tuple[tuple[str, str], ...] = ()
        self.exclusive: set[frozenset[str]] = set()  # request pairs never on board together (set by PPSD)
        self.debugger: ScheduleDebugger | None = (
            ScheduleDebugger(km, background=isinstance(ip.clock, RealtimeClock)) if adaptive else None
        )
        self.policies: list[
            Any
        ] = []  # further plan adaptors around the top-level plan (the NEW-EMAIL dialogue)
        self.on_saved: list[
            Callable[[Request], None]
        ] = []  # told of every change of a request (mail replies)
        self._fluents()
        self._register()

    # ------------------------------------------------------------------ fluents
    def _fluents(self) -> None:
        ip = self.ip
        x, y = ip.fluent("ROBOT-X", None), ip.fluent("ROBOT-Y", None)
        ip.fluent("ROBOT-O", None)
        acc, amb = ip.fluent("POS-ACCURACY", None), ip.fluent("POS-AMBIGUITY", 1)
        battery = ip.fluent("BATTERY-LEVEL", 1.0)
        ip.fluent("NR-OF-REMAINING-DESTS", 0)
        ip.fluent("PRESSED-BUTTON", None)
        for name in ("NEW-REQUEST?", "DOOR-BELIEF-CHANGED?", "SHUTDOWN?"):
            ip.fluent(name, False)
        ip.fluent("CLOSED-DOOR", None)
        ip.fluent(
            "LOAD-BLOCKED", frozenset()
        )  # requests not to be loaded now (an exclusive partner is on board)
        for room in self.km.doors:
            ip.fluent(f"DOOR-{room}-STATE", None)
            ip.fluent(f"DOOR-{room}-ANGLE", None)
        for m in NAV_MODULES:
            ip.fluent(f"MODULE-STATUS-{m}", "up")
        doors = [(self.km.door_centre_x(r), d["hinge"][1]) for r, d in self.km.doors.items()]

        def near_door(px: float | None, py: float | None) -> bool:
            return (
                px is not None
                and py is not None
                and any(math.hypot(px - dx, py - dy) < DOORWAY_RADIUS for dx, dy in doors)
            )

        in_doorway = fl_apply(near_door, x, y, name="IN-DOORWAY?", none_passthrough=False)
        in_hallway = fl_and((y > HALLWAY_Y[0]), (y < HALLWAY_Y[1]), ~in_doorway)  # Fig. 2.11: 780 < y < 1330
        in_hallway.name = "IN-HALLWAY?"
        in_office = ~fl_or(in_hallway, in_doorway)
        in_office.name = "IN-OFFICE?"
        lost = fl_apply(
            lambda n, a: (n or 1) > 1 or (a is not None and a > LOST_ACCURACY),
            amb,
            acc,
            none_passthrough=False,
        )
        lost.name = "LOST?"
        low, full = battery < 0.2, battery > 0.95
        low.name, full.name = "BATTERY-LOW?", "BATTERY-FULL?"
        holder = ip.valves["BUTTONS"].holder
        buttons_free = fl_apply(lambda h: h is None, holder, name="BUTTONS-FREE?", none_passthrough=False)
        modules_up = fl_apply(
            lambda *s: all(v == "up" for v in s),
            *[ip.fluents[f"MODULE-STATUS-{m}"] for m in NAV_MODULES],
            name="NAV-MODULES-UP?",
            none_passthrough=False,
        )
        for f in (in_doorway, in_hallway, in_office, lost, low, full, buttons_free, modules_up):
            ip.fluents.add(f)
        self._keep = [in_doorway, in_hallway, in_office, lost, low, full, buttons_free, modules_up]

    # ------------------------------------------------------------------ library, primitives, functions
    def _register(self) -> None:
        ip = self.ip
        ip.library.register("achieve", ("LOC", "ROBOT", "?loc"), achieve_loc, name="ACHIEVE-LOC")
        ip.register_function("BELIEVED-CLOSED?", self._believed_closed, lifted=False)
        ip.register_function(
            "MAY-LOAD?",
            lambda rid: fl_apply(
                lambda blocked: rid not in blocked, ip.fluents["LOAD-BLOCKED"], name=f"(MAY-LOAD? {rid})"
            ),
            lifted=False,
        )
        ip.register_function(
            "DOOR-OPEN?",
            lambda room: fl_apply(
                lambda s: s == "open", ip.fluents[f"DOOR-{room}-STATE"], name=f"(DOOR-OPEN? {room})"
            ),
            lifted=False,
        )
        prims = {
            "P-1-REQUESTS": self._p1_requests,
            "P-3-ASSUMPTIONS": self._p3_assumptions,
            "CLOSED-DOOR-TACTICS": self._closed_door_tactics,
            "REPORT-CLOSED-DOOR": self._report_closed_door,
            "NAV-TROUBLE": self._nav_trouble,
            "UPDATE-CONTAINER": self._update_container,
            "EMPTY-CONTAINER": self._empty_container,
            "PICKED-UP": self._picked_up,
            "DELIVERED": self._delivered,
            "HANDOVER-BEGIN": self._handover_begin,
            "HANDOVER-END": self._handover_end,
            "OPPORTUNITY-TAKEN": self._opportunity_taken,
            "GIVE-UP-IF-WAITING": self._give_up,
            "PARKED": self._parked,
            "ADAPTOR-FAILED": lambda ctx, name, failure: self.trace(
                "failure", adaptor=name, reason=getattr(failure, "description", str(failure))
            ),
            "NAV-GOAL": self._nav_goal,
            "DELIVERY-FAILED": self._delivery_failed,
            "EVENT": lambda ctx, kind, **data: self.trace(kind, **data),
        }
        for name, fn in prims.items():
            ip.register_primitive(name, fn)

    def _believed_closed(self, place: str) -> bool:
        room = self.km.room_of_place(place) if place in self.km.places or place in self.km.people else place
        return (
            self.ip.fluents[f"DOOR-{room}-STATE"].value == "closed"
            if f"DOOR-{room}-STATE" in self.ip.fluents
            else False
        )

    # ------------------------------------------------------------ requests (called on the interpreter thread)
    @contextmanager
    def _transition(self) -> Iterator[None]:
        """One state transition: its journal records commit together or, after a crash, not at
        all ("delivered" and the request's final record); those told of request changes hear
        of them after the commit, so a completion mail is never said for a delivery that a
        crash could still undo."""
        self._in_transition += 1
        try:
            with self.journal.atomic():
                yield
        finally:
            self._in_transition -= 1
            if not self._in_transition:
                changed, self._changed = list(self._changed.values()), {}
                for r in changed:
                    for listener in self.on_saved:
                        listener(r)

    def _new_id(self) -> str:
        """A request id never handed out before (the journal's counter outlives restarts)."""
        while (rid := f"r{self.journal.next_value('request')}") in self.requests:
            continue
        return rid

    def add_request(self, args: dict[str, Any]) -> Request:
        with self._transition():
            return self._add_request(args)

    def _add_request(self, args: dict[str, Any]) -> Request:
        r = parse_request(args, self._new_id(), self.ip.now, self.clock_of_day)
        if r.id in self.requests:
            raise ValueError(f"request id {r.id!r} exists; use revise")
        for field in ("to", "at"):
            place = getattr(r, field)
            if place is not None and place not in self.km.places and place not in self.km.people:
                r.status, r.reason = "rejected", f"unknown place {place!r}"
        if r.at is None and r.status == "pending":
            r.status, r.reason = "rejected", "where the item is was not said"
        self.requests[r.id] = r
        self._save(r)
        self.trace(
            "request-received",
            request=r.id,
            item=r.item,
            to=r.to,
            at=r.at,
            deadline=r.deadline,
            source=r.source,
            **({"from": r.sender, "mail": r.mail} if r.source == "mail" else {}),
        )
        if r.status == "rejected":
            self.trace("failure", request=r.id, reason=r.reason)
        else:
            self.parked = False
            self.ip.fluents["NEW-REQUEST?"].set(True)
        return r

    def revise_request(self, rid: str, changes: dict[str, Any]) -> Request:
        r = self._get(rid)
        if r.ended:
            raise ValueError(f"request {rid} has ended ({r.status})")
        for key in ("to", "at"):
            if key in changes:
                if changes[key] not in self.km.places and changes[key] not in self.km.people:
                    raise ValueError(f"unknown place {changes[key]!r}")
                setattr(r, key, changes[key])
        if "deadline" in changes:
            r.deadline = None if changes["deadline"] is None else float(changes["deadline"])
        if "before" in changes and self.clock_of_day is not None:
            r.deadline = self.clock_of_day(str(changes["before"]))
        self._save(r)
        self.trace("request-revised", request=rid, changes=changes)
        self.ip.fluents["NEW-REQUEST?"].set(True)
        return r

    def cancel_request(self, rid: str) -> Request:
        r = self._get(rid)
        if not r.ended:
            r.status, r.reason = "cancelled", "cancelled by the sender"
            self._save(r)
            self.trace("request-cancelled", request=rid)
            self.ip.fluents["NEW-REQUEST?"].set(True)
        return r

    def fail_request(self, rid: str, reason: str, **data: Any) -> Request:
        """A job found impossible by what the robot learned (e.g. the person is away): it ends now."""
        r = self._get(rid)
        if not r.ended:
            r.status, r.reason = "failed", reason
            self._save(r)
            self.trace("failure", request=rid, reason=reason, **data)
            self.ip.fluents["NEW-REQUEST?"].set(True)  # P-1 takes it out of the schedule
        return r

    def record_rejected(self, args: dict[str, Any], reason: str) -> Request:
        """A job that could not be understood or cannot be done: on record, never scheduled."""
        r = parse_request({"item": "?", "to": "?", **args}, self._new_id(), self.ip.now, self.clock_of_day)
        r.status, r.reason = "rejected", reason
        self.requests[r.id] = r
        with self._transition():
            self._save(r)
        self.trace(
            "request-received",
            request=r.id,
            item=r.item,
            to=r.to,
            at=r.at,
            deadline=r.deadline,
            source=r.source,
        )
        self.trace("failure", request=r.id, reason=reason)
        return r

    def _save(self, r: Request) -> None:
        with self._transition():
            self.journal.append({"type": "request", "request": asdict(r)})
            self._changed[r.id] = r

    def restore(self, records: list[dict[str, Any]]) -> int:
        """Take back the journal of a previous run of this controller (before `start`); a record
        that does not fit (a hand-edited or damaged journal) is counted in `dropped_records`
        and skipped."""
        for rec in records:
            try:
                if rec.get("type") == "request":
                    r = Request(**rec["request"])
                    if not isinstance(r.id, str) or not isinstance(r.status, str):
                        raise TypeError("a request needs a text id and status")
                    self.requests[r.id] = r
                elif rec.get("type") == "state":
                    self.ip.state.set(rec["key"], rec["value"], self.ip.now)
                elif rec.get("type") == "container":
                    self.container = dict(rec["container"])
            except (KeyError, TypeError, ValueError, AttributeError):
                self.dropped_records += 1
        numbered = [int(i[1:]) for i in self.requests if i[1:].isdigit()]
        self.journal.raise_counter("request", max(numbered, default=0))
        if any(not r.ended for r in self.requests.values()):
            self.ip.fluents["NEW-REQUEST?"].set(True)
        return len(self.requests)

    def _get(self, rid: str) -> Request:
        if rid not in self.requests:
            raise ValueError(f"no request {rid!r}")
        return self.requests[rid]

    # ------------------------------------------------------------------ the plan
    def start(self) -> Task:
        top = office_courier(active_primaries([], [], []), opportunistic_primaries([]))
        for policy in self.policies:
            top = with_policy(policy, top)
        self.top = self.ip.spawn(top, "OfficeCourier")
        return self.top

    def plan_text(self) -> str:
        return format_plan(self.top.node) if self.top is not None else ""

    def idle(self) -> bool:
        """Every request ended and the robot parked."""
        return self.parked and all(r.ended for r in self.requests.values())

    def _active(self) -> list[Request]:
        return [r for r in self.requests.values() if not r.ended and r.mode == "active"]

    def _waiting(self) -> list[tuple[Request, str, float]]:
        """Opportunities: request, the door it waits for, the patience left before a last check."""
        return [
            (r, r.waiting_for, max(0.0, r.waiting_since + PATIENCE - self.ip.now))
            for r in self.requests.values()
            if not r.ended and r.mode == "opportunity"
        ]

    def _robot(self) -> tuple[float, float, str]:
        x, y = self.ip.fluents["ROBOT-X"].value, self.ip.fluents["ROBOT-Y"].value
        if x is None:
            p = self.km.place("parking")
            return (p.x, p.y, p.room)
        return (x, y, self.km.room_at(x, y) or "hallway")

    def _steps(self) -> list[Step]:
        steps = []
        for r in self._active():
            phase = self.ip.state.get(r.id, "to-be-acquired")
            if phase == "to-be-acquired":
                steps.append(Step(f"PICKUP-{r.id}", r.id, "pickup", r.at, r.colour, r.kind))
            if phase in ("to-be-acquired", "loaded"):
                steps.append(Step(f"PUTDOWN-{r.id}", r.id, "putdown", r.to, r.colour, r.kind, r.deadline))
        return steps

    def _new_schedule(self) -> list[str]:
        closed = {room for room in self.km.doors if self.ip.fluents[f"DOOR-{room}-STATE"].value == "closed"}
        if not self.adaptive:  # first come, first served: the requests in the order they came
            steps = self._steps()
            self.schedule = [s.name for s in steps]
            return self.schedule
        order, ev = generate_schedule(
            self._steps(),
            self._robot(),
            self.ip.now,
            self.km,
            self.container,
            closed,
            frozenset(self.exclusive),
        )
        if self.debugger is not None and self.debugger.debug(self):  # PPSD revised the plan: schedule it
            order, ev = generate_schedule(
                self._steps(),
                self._robot(),
                self.ip.now,
                self.km,
                self.container,
                closed,
                frozenset(self.exclusive),
            )
        self.schedule = [s.name for s in order]
        self.trace("schedule", order=self.schedule, cost=round(ev.cost, 1), violations=list(ev.violations))
        return self.schedule

    # ------------------------------------------------------------------ plan adaptors (revision rules)
    def _unscheduled_plan(self, name: str = "UNSCHEDULED-PLAN") -> RevisionRule:
        """P-2's rule UNSCHEDULED-PLAN: if the active primaries do not follow a schedule of the
        current requests, replace them by the scheduled plan (and the opportunistic primaries
        by the current opportunities, where those changed: a running opportunity is left alone)."""

        def applicable(plan: Any) -> Match | None:
            path = find_named(plan, "ACTIVE-PRIMARIES")
            return Match(path, get_at(plan, path), {}) if path is not None else None

        def transform(plan: Any, match: Match) -> list:
            schedule = self._new_schedule()
            waiting = self._waiting()
            out = [
                (match.path, match.node.with_child(0, active_primaries(schedule, self._active(), waiting)))
            ]
            if tuple((r.id, room) for r, room, _ in waiting) != self._opportunities:
                self._opportunities = tuple((r.id, room) for r, room, _ in waiting)
                opp_path = find_named(plan, "OPPORTUNISTIC-PRIMARIES")
                out.append((opp_path, get_at(plan, opp_path).with_child(0, opportunistic_primaries(waiting))))
            return out

        return RevisionRule(name, applicable, transform)

    def _revise(self, adaptor: str, rule: RevisionRule, **data: Any) -> None:
        assert self.top is not None
        revise_running(self.ip, self.top, rule)
        self.trace("plan-adaptation", adaptor=adaptor, rule=rule.name, order=self.schedule, **data)

    def _p1_requests(self, ctx: Any) -> None:
        """P-1: insert plans for new requests, revise changed ones, delete ended ones; then P-2."""
        self.ip.fluents["NEW-REQUEST?"].set(False)
        self._revise("P-2", self._unscheduled_plan(), requests=sorted(r.id for r in self._active()))

    def _p3_assumptions(self, ctx: Any) -> None:
        """P-3: the schedule assumes the doors on it open; a door of a later step seen closed →
        reschedule. (The step under way meets the door itself: CLOSED-DOOR-TACTICS handles it.)"""
        if not self.adaptive:
            return
        closed = {room for room in self.km.doors if self.ip.fluents[f"DOOR-{room}-STATE"].value == "closed"}
        goal = self.nav_goal
        if (
            goal is not None
            and self.km.room_of_place(goal) in closed
            and any(goal in (r.to, r.at) for r in self._active())
            and self.ip.fluents["CLOSED-DOOR"].value is None
        ):
            # the door of the room the robot is driving to was just seen closed: do not wait
            # for the navigation to fail, CLOSED-DOOR-TACTICS takes over at once
            self._report_closed_door(ctx, goal)
        affected = [
            r.id
            for r in self._active()
            if {self.km.room_of_place(p) for p in (r.to, r.at) if p != self.nav_goal} & closed
        ]
        if affected:
            self._revise("P-3", self._unscheduled_plan(), closed=sorted(closed), affected=affected)

    def _report_closed_door(self, ctx: Any, place: str) -> None:
        room = self.km.room_of_place(place)
        rid = next((r.id for r in self._active() if r.to == place or r.at == place), None)
        if self.ip.fluents["CLOSED-DOOR"].value == (rid, room):
            return  # already reported (by the assumption monitor or the navigation plan)
        self.trace("failure", request=rid, reason="door-closed", door=room)
        self.ip.fluents["CLOSED-DOOR"].set((rid, room))

    def _closed_door_tactics(self, ctx: Any) -> None:
        """CLOSED-DOOR-TACTICS (Fig. 3.15): a delivery that failed at a closed door becomes an
        opportunistic primary, completed as soon as the robot learns that the door is open."""
        rid, room = self.ip.fluents["CLOSED-DOOR"].value or (None, None)
        self.ip.fluents["CLOSED-DOOR"].set(None)
        if rid is None or self.requests[rid].ended:
            return
        if not self.adaptive:  # the baseline gives the delivery up at the closed door
            self._delivery_failed(ctx, rid, Failure(":door-closed", {"door": room}))
            return
        r = self.requests[rid]
        r.mode, r.waiting_for, r.waiting_since = "opportunity", room, self.ip.now
        self._save(r)
        self._revise(
            "CLOSED-DOOR-TACTICS", self._unscheduled_plan("CLOSED-DOOR-TACTICS"), request=rid, door=room
        )
        self.trace("opportunity", request=rid, trigger=f"open({room})")

    # ------------------------------------------------------------------ primitives of the plans
    def _nav_goal(self, ctx: Any, place: str) -> None:
        self.nav_goal = place

    def _nav_trouble(self, ctx: Any, place: str, failure: Any) -> None:
        self.trace("nav-retry", place=place, reason=getattr(failure, "description", str(failure)))

    def _update_container(self, ctx: Any, rid: str, colour: str | None) -> None:
        with self._transition():
            self._put_in_container(rid, colour)

    def _put_in_container(self, rid: str, colour: str | None) -> None:
        r = self.requests[rid]
        if colour and r.kind in (None, "letter"):
            r.colour = r.colour or colour
        same = [
            o for o, c in self.container.items() if r.kind == "letter" and c is not None and c == r.colour
        ]
        self.container[rid] = r.colour if r.kind == "letter" else None
        self._save(r)
        self.journal.append({"type": "container", "container": self.container})
        self.update_load_blocked()
        if same:
            raise PlanFailure(Failure("carrying two identical letters", {"requests": [rid, *same]}))

    def _handover_begin(self, ctx: Any, rid: str, act: str) -> None:
        """The time a load or unload of `rid` first asked somebody (kept, and journaled, until
        the handover ends): a press made since then answers it, even one made while this
        controller was dead and restarting."""
        if self.ip.state.get(handover_key(rid, act)) is None:
            self._set_journaled_state(handover_key(rid, act), self.ip.now)

    def _handover_end(self, ctx: Any, rid: str, act: str) -> None:
        if self.ip.state.get(handover_key(rid, act)) is not None:
            self._set_journaled_state(handover_key(rid, act), None)

    def _set_journaled_state(self, key: str, value: Any) -> None:
        """An execution state that must survive a restart of this controller (`restore` replays it)."""
        self.ip.state.set(key, value, self.ip.now)
        self.journal.append({"type": "state", "key": key, "value": value})

    def _empty_container(self, ctx: Any, rid: str) -> None:
        self.container.pop(rid, None)
        self.journal.append({"type": "container", "container": self.container})
        self.update_load_blocked()

    def schedule_debugged(
        self, revisions: list[dict[str, Any]], projections: int, wall_ms: float, reschedule: bool
    ) -> None:
        """Schedule debugging (PPSD) made request pairs exclusive: trace each revision; if it
        came from the background, have P-1/P-2 schedule anew."""
        for revision in revisions:
            self.exclusive.add(frozenset(revision["exclusive"]))
            self.trace(
                "plan-adaptation",
                adaptor="PPSD",
                projections=projections,
                wall_ms=round(wall_ms, 1),
                **revision,
            )
        self.update_load_blocked()
        if reschedule:
            self.ip.fluents["NEW-REQUEST?"].set(True)

    def update_load_blocked(self) -> None:
        """LOAD-BLOCKED: the requests whose exclusive partner is on board (their opportunities wait)."""
        blocked = frozenset(
            other
            for pair in self.exclusive
            for rid in self.container
            if rid in pair
            for other in pair
            if other != rid
        )
        if blocked != self.ip.fluents["LOAD-BLOCKED"].value:
            self.ip.fluents["LOAD-BLOCKED"].set(blocked)

    def _picked_up(self, ctx: Any, rid: str) -> None:
        self.requests[rid].picked_up_at = self.ip.now
        with self._transition():
            self._save(self.requests[rid])
            self.journal.append({"type": "state", "key": rid, "value": "loaded"})
        self.trace("pickup", request=rid, item=self.requests[rid].item)

    def _delivered(self, ctx: Any, rid: str) -> None:
        r = self.requests[rid]
        r.status, r.delivered_at, r.reason = "delivered", self.ip.now, None
        with self._transition():
            self.journal.append({"type": "state", "key": rid, "value": "delivered"})
            self._save(r)
        if r.mode == "opportunity":
            self.ip.fluents["NEW-REQUEST?"].set(True)  # P-1 drops its door check from the active plan
        self.trace("deliver", request=rid, item=r.item, to=r.to)

    def _opportunity_taken(self, ctx: Any, rid: str, room: str) -> None:
        self.trace("opportunity-taken", request=rid, door=room)

    def _give_up(self, ctx: Any, rid: str) -> None:
        r = self.requests[rid]
        if not r.ended and r.mode == "opportunity":
            r.status, r.reason = "failed", f"door {r.waiting_for} stayed closed"
            self._save(r)
            self.trace("failure", request=rid, reason=r.reason)
            self._revise("P-1", self._unscheduled_plan(), requests=sorted(x.id for x in self._active()))

    def _delivery_failed(self, ctx: Any, rid: str, failure: Any) -> None:
        r = self.requests[rid]
        if not r.ended:
            keyword = getattr(failure, "description", str(failure))
            r.status, r.reason = "failed", keyword.lstrip(":")
            with self._transition():
                self._save(r)
                for act in ("load", "unload"):
                    self._handover_end(ctx, rid, act)
            self.trace(
                "failure",
                request=rid,
                reason=r.reason,
                data={k: str(v) for k, v in (getattr(failure, "data", {}) or {}).items()},
            )
            self.ip.fluents["NEW-REQUEST?"].set(True)  # P-1 takes the ended request out of the schedule

    def _parked(self, ctx: Any) -> None:
        self.parked = True
        self.trace("parked")
