"""The office courier's Structured Reactive Controller, independent of the bus.

`Courier` installs its beliefs (the fluent network of `beliefs.py`) in the interpreter, and owns
the plan library entries, the primitives the plans call, the execution state (what is on
board, which requests are loaded or delivered) and the plan adaptors (as revision rules over
the running plan); its requests are in a `RequestBook`, on record in the journal. The
schedule debugger P-2 consults (PPSD) is handed in by whoever composes the controller. The
process modules it needs (ROBOT-GOTO, SET-TRAVEL-MODE, EXECUTE-SPEECH-ACT, WAIT-BUTTON,
ACTIVE-LOCALIZE) are registered by whoever runs it: the bus binding in execution, simulated
ones in projection and tests — the plans are the same.
"""

from __future__ import annotations

import copy
from collections.abc import Callable
from typing import Any, Protocol

from src_agent import beliefs
from src_agent.adaptors.scheduler import Constraints, Step, generate_schedule
from src_agent.door_beliefs import DoorBeliefs, DoorEvidence
from src_agent.journal import MemoryJournal
from src_agent.knowledge import MapKnowledge
from src_agent.plans.loading import handover_key
from src_agent.plans.navigation import achieve_loc
from src_agent.plans.top_level import active_primaries, office_courier, opportunistic_primaries
from src_agent.request_book import RecordLog, RequestBook
from src_agent.requests import Request
from src_agent.rpl import (
    Failure,
    Interpreter,
    Match,
    PlanFailure,
    RevisionRule,
    Task,
    find_named,
    fl_apply,
    format_plan,
    get_at,
    revise_running,
)
from src_agent.snapshot import CourierSnapshot

Tracer = Callable[..., None]  # trace(kind, **data)


class ScheduleDebugging(Protocol):
    """Debugs the schedule P-2 just made (PPSD): `debug` is True if it revised the plan in line;
    `adopt` takes a better plan that RUNTIME-PLAN found in the background (BEST-PLAN)."""

    def debug(self, courier: Courier) -> bool: ...

    def adopt(self, courier: Courier, result: Any) -> bool: ...


class SearchPlanning(Protocol):
    """Orders the places to look at for a search request (`src_agent.search`): from the robot's
    position `start`, the places of `hints` outside the rooms `without`, best first."""

    def order(
        self, hints: list[dict[str, Any]], start: tuple[float, float], without: frozenset[str]
    ) -> list[str]: ...

    def alternatives(self, place: str) -> list[str]: ...


PATIENCE = 600.0  # sim s an opportunity waits before the robot checks its door a last time


class Courier:
    def __init__(
        self,
        ip: Interpreter,
        km: MapKnowledge,
        trace: Tracer,
        clock_of_day: Callable[[str], float] | None = None,
        adaptive: bool = True,
        journal: RecordLog | None = None,
        debugger: ScheduleDebugging | None = None,
        searcher: SearchPlanning | None = None,
    ) -> None:
        """`adaptive=False` is the baseline: first come, first served, no plan adaptation
        beyond inserting new requests (no scheduling, no CLOSED-DOOR-TACTICS, no P-3).
        `debugger`: the schedule debugger P-2 consults (PPSD, src_agent/projection/ppsd.py),
        wired in by whoever composes the controller; None schedules heuristically. `searcher`
        plans searches anew when a door closes one room off (None: the rest of the order stays)."""
        self.ip, self.km, self.trace = ip, km, trace
        self.searcher = searcher
        self.adaptive = adaptive
        self.book = RequestBook(
            journal if journal is not None else MemoryJournal(),
            lambda p: p in km.places or p in km.people,
            clock_of_day,
        )
        self._unfit = 0  # execution-state records `recover` could not take back
        self.clock_of_day = clock_of_day
        self.container: dict[
            str, str | None
        ] = {}  # request id -> letter colour (None: unknown / not a letter)
        self.schedule: list[str] = []
        self.top: Task | None = None
        self.parked = False
        self.nav_goal: str | None = None  # where the robot is driving now
        self._opportunities: tuple[tuple[str, str], ...] = ()
        self._p3_seen: tuple[frozenset[str], tuple[str, ...]] | None = None  # what P-3 last revised for
        # what schedule debugging (PPSD) added to the plan (scheduler.Constraints): request pairs
        # never on board together, requests to deliver before anything else, opportunities
        # not taken while an urgent request is undelivered
        self.exclusive: set[frozenset[str]] = set()
        self.urgent: list[str] = []
        self.postponed: set[str] = set()
        self.debugger = debugger if adaptive else None
        # further plan adaptors around the top-level plan (the NEW-EMAIL dialogue): plan -> plan
        self.adaptors: list[Callable[[Any], Any]] = []
        self._keep = beliefs.install(ip, km)  # the fluent network (Fig. 2.11)
        # what the door estimator said, forgetting toward the map's P(open) (§6.1)
        self.doors = DoorBeliefs({room: float(d.get("p_open", 0.5)) for room, d in km.doors.items()})
        self._door_resets: dict[str, Any] = {}  # room -> the timer that resets its belief
        self._register()

    # ------------------------------------------------------------------ library, primitives, functions
    def _register(self) -> None:
        ip = self.ip
        ip.library.register("achieve", ("LOC", "ROBOT", "?loc"), achieve_loc, name="ACHIEVE-LOC")
        ip.register_function("BELIEVED-CLOSED?", self._believed_closed, lifted=False)
        ip.register_function(
            "MAY-LOAD?",
            lambda rid: fl_apply(
                lambda blocked, undecided, done: rid not in blocked and (done or rid not in undecided),
                ip.fluents["LOAD-BLOCKED"],
                ip.fluents["LOAD-UNDECIDED"],
                ip.fluents["DONE?"],
                name=f"(MAY-LOAD? {rid})",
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
            "PPSD": self._ppsd,
            "SWAP-BEST-PLAN": self._swap_best_plan,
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
            "SEARCHED": self._searched,
            "FOUND": self._found,
            "SEARCH-SKIPPED": self._search_skipped,
            "EVENT": lambda ctx, kind, **data: self.trace(kind, **data),
        }
        for name, fn in prims.items():
            ip.register_primitive(name, fn)
        ip.on_adaptation_failed.append(
            lambda adaptor, method, failure: self.trace(
                "failure",
                adaptor=adaptor,
                method=method,
                reason=getattr(failure, "description", str(failure)),
            )
        )

    # ------------------------------------------------------------------ door beliefs
    def door_seen(self, room: str, state: str | None) -> None:
        """Evidence of the door estimator about the door of `room` (now): the believed state
        (DOOR-<room>-STATE; a change pulses DOOR-BELIEF-CHANGED?) and, if that state is not
        the door's usual one, the time it is forgotten."""
        if room not in self.doors.priors:
            return  # not a door of this map (the estimator's map is another one)
        self.doors.observe(room, state, self.ip.now)
        fluent = self.ip.fluents[beliefs.door_state(room)]
        if fluent.value != state:
            fluent.set(state)
            self.ip.fluents[beliefs.DOOR_BELIEF_CHANGED].pulse()
        self._schedule_reset(room)

    def door_beliefs(self) -> dict[str, dict[str, Any]]:
        """The doors seen: believed state and P(open) now (what the console shows)."""
        return {
            room: {
                "state": self.ip.fluents[beliefs.door_state(room)].value,
                "p_open": round(self.doors.p_open(room, self.ip.now), 3),
            }
            for room in sorted(self.doors.evidence)
        }

    def _schedule_reset(self, room: str) -> None:
        old = self._door_resets.pop(room, None)
        if old is not None:
            old.cancel()
        when = self.doors.expires(room)
        if when is not None:
            self._door_resets[room] = self.ip.call_at(
                max(when, self.ip.now), self._door_forgotten, room, self.doors.evidence[room]
            )

    def _door_forgotten(self, room: str, seen: DoorEvidence) -> None:
        """No news of a door for so long that what was seen is no longer the likelier state: the
        believed state is unknown (its P(open) goes on drifting to the prior)."""
        self._door_resets.pop(room, None)
        if self.doors.evidence.get(room) is not seen:
            return
        self.trace("door-belief-reset", door=room, was=seen.state, seen_at=round(seen.t, 1))
        self.ip.fluents[beliefs.door_state(room)].set(None)
        self.ip.fluents[beliefs.DOOR_BELIEF_CHANGED].pulse()

    def _believed_closed(self, place: str) -> bool:
        room = self.km.room_of_place(place) if place in self.km.places or place in self.km.people else place
        return (
            self.ip.fluents[f"DOOR-{room}-STATE"].value == "closed"
            if f"DOOR-{room}-STATE" in self.ip.fluents
            else False
        )

    # ------------------------------------------------------------ requests (called on the interpreter thread)
    @property
    def requests(self) -> dict[str, Request]:
        return self.book.requests

    @property
    def journal(self) -> RecordLog:
        """Where requests and execution states are on record (the book's journal)."""
        return self.book.journal

    @journal.setter
    def journal(self, journal: RecordLog) -> None:
        self.book.journal = journal

    @property
    def on_saved(self) -> list[Callable[[Request], None]]:
        """Told of every change of a request, after it is on record (the mail replies)."""
        return self.book.on_saved

    def add_request(self, args: dict[str, Any]) -> Request:
        """A new request (srv/request, a mail); one with `hints` and no `at` is a search, its
        places ordered here. Malformed arguments and bad hints raise ValueError with the reason."""
        if args.get("hints") is not None and args.get("at") is None and args.get("search") is None:
            args = {**args, "search": self._search_order(args["hints"])}
        r = self.book.add(args, self.ip.now)
        if r.search is not None and self.searcher is not None:
            self._add_views(r)
        self._received(r)
        if r.status == "rejected":
            self.trace("failure", request=r.id, reason=r.reason)
        else:
            self.parked = False
            self.ip.fluents["NEW-REQUEST?"].set(True)
            self._watch_search_deadline(r)
        return r

    def record_rejected(self, args: dict[str, Any], reason: str) -> Request:
        """A job that could not be understood or cannot be done: on record, never scheduled."""
        r = self.book.add_rejected(args, reason, self.ip.now)
        self._received(r, sender=False)
        self.trace("failure", request=r.id, reason=reason)
        return r

    def _received(self, r: Request, sender: bool = True) -> None:
        mail = {"from": r.sender, "mail": r.mail} if r.source == "mail" and sender else {}
        self.trace(
            "request-received",
            request=r.id,
            item=r.item,
            to=r.to,
            at=r.at,
            deadline=r.deadline,
            source=r.source,
            **mail,
            **({"search": list(r.search), "hints": r.hints} if r.search is not None else {}),
        )

    def revise_request(self, rid: str, changes: dict[str, Any]) -> Request:
        r = self.book.revise(rid, changes)
        self.trace("request-revised", request=rid, changes=changes)
        self.ip.fluents["NEW-REQUEST?"].set(True)
        return r

    def cancel_request(self, rid: str) -> Request:
        if self.book.end(rid, "cancelled", "cancelled by the sender"):
            self.trace("request-cancelled", request=rid)
            self.ip.fluents["NEW-REQUEST?"].set(True)
        return self.book.get(rid)

    def fail_request(self, rid: str, reason: str, **data: Any) -> Request:
        """A job found impossible by what the robot learned (e.g. the person is away): it ends now."""
        if self.book.end(rid, "failed", reason):
            self.trace("failure", request=rid, reason=reason, **data)
            self.ip.fluents["NEW-REQUEST?"].set(True)  # P-1 takes it out of the schedule
        return self.book.get(rid)

    def recover(self, records: list[dict[str, Any]]) -> int:
        """Take back the journal of a previous run of this controller (before `start`); a record
        that does not fit (a hand-edited or damaged journal) is counted in `dropped_records`
        and skipped."""
        self.book.recover(records)
        for rec in records:
            try:
                if rec.get("type") == "state":
                    self.ip.state.set(rec["key"], rec["value"], self.ip.now)
                elif rec.get("type") == "container":
                    self.container = dict(rec["container"])
            except (KeyError, TypeError, ValueError, AttributeError):
                self._unfit += 1
        if self.book.pending():
            self.ip.fluents["NEW-REQUEST?"].set(True)
        for r in self.book.pending():
            self._watch_search_deadline(r)
        return len(self.requests)

    @property
    def dropped_records(self) -> int:
        """Journal records `recover` could not take back."""
        return self.book.dropped_records + self._unfit

    # ------------------------------------------------------------------ the plan
    def start(self) -> Task:
        top = office_courier(active_primaries([], [], []), opportunistic_primaries([]))
        for adapted in self.adaptors:
            top = adapted(top)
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

    # ------------------------------------------------------------------ snapshots (projection)
    def snapshot(self) -> CourierSnapshot:
        """What this controller believes now (copies: the projection may change them)."""
        x, y, _ = self._robot()
        reqs = [copy.deepcopy(r) for r in self.requests.values() if not r.ended]
        return CourierSnapshot(
            now=self.ip.now,
            robot=(x, y),
            requests=reqs,
            phases={r.id: self.ip.state.get(r.id, "to-be-acquired") for r in reqs},
            container=dict(self.container),
            doors={room: self.ip.fluents[f"DOOR-{room}-STATE"].value for room in self.km.doors},
            exclusive=frozenset(self.exclusive),
            urgent=tuple(self.urgent),
            postponed=frozenset(self.postponed),
            door_evidence={room: (e.state, e.t) for room, e in self.doors.evidence.items()},
            p_open={room: self.doors.p_open(room, self.ip.now) for room in self.doors.evidence},
        )

    def restore(self, snap: CourierSnapshot) -> None:
        """Believe what `snap` says (a fresh controller, before `start`: the projected one)."""
        for r in snap.requests:
            self.requests[r.id] = copy.deepcopy(r)
            self.ip.state.set(r.id, snap.phases[r.id], snap.now)
        self.container = dict(snap.container)
        self.constrain(Constraints(snap.exclusive, snap.urgent, snap.postponed))
        self.ip.fluents["ROBOT-X"].set(snap.robot[0])
        self.ip.fluents["ROBOT-Y"].set(snap.robot[1])
        for room, state in snap.doors.items():
            self.ip.fluents[f"DOOR-{room}-STATE"].set(state)
        for room, (state, t) in snap.door_evidence.items():
            self.doors.observe(room, state, t)
            self._schedule_reset(room)

    def _steps(self) -> list[Step]:
        steps = []
        for r in self._active():
            phase = self.ip.state.get(r.id, "to-be-acquired")
            if phase == "to-be-acquired":
                at = r.at or (r.search[0] if r.search else r.to)  # a search: where it looks first
                steps.append(Step(f"PICKUP-{r.id}", r.id, "pickup", at, r.colour, r.kind))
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
            tuple(self.urgent),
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
        self.update_load_blocked()  # an urgent request may have ended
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
            and any(goal in _places(r) for r in self._active())
            and self.ip.fluents["CLOSED-DOOR"].value is None
        ):
            # the door of the room the robot is driving to was just seen closed: do not wait
            # for the navigation to fail, CLOSED-DOOR-TACTICS takes over at once
            self._report_closed_door(ctx, goal)
        affected = [
            r.id
            for r in self._active()
            if {self.km.room_of_place(p) for p in _places(r) if p != self.nav_goal} & closed
        ]
        # revise when what the schedule assumes about the doors changed (a closed door of a later
        # step seen, or gone), not at every door seen
        seen = (frozenset(closed), tuple(affected))
        before = self._p3_seen
        if seen != before and (affected or (before is not None and before[1])):
            self._p3_seen = seen
            self._revise("P-3", self._unscheduled_plan(), closed=sorted(closed), affected=affected)

    def _ppsd(self, ctx: Any) -> None:
        """The strategic method of the adaptors: the schedule debugger (PPSD) looks at the plan
        the tactical methods made; a revision it makes in line is scheduled at once (one made
        in the background comes back through `schedule_debugged`)."""
        if self.debugger is None:
            return
        self.trace("strategic-check", adaptor=ctx.adaptor, method="PPSD")
        if self.debugger.debug(self):
            self._revise("PPSD", self._unscheduled_plan(), **self._constraints_view())

    def _swap_best_plan(self, ctx: Any) -> None:
        """BETTER-PLAN? pulsed: RUNTIME-PLAN found a better plan; it is scheduled at once."""
        best = self.ip.fluents["BEST-PLAN"].value
        if self.debugger is not None and best is not None and self.debugger.adopt(self, best):
            self._revise("RUNTIME-PLAN", self._unscheduled_plan(), **self._constraints_view())

    def _report_closed_door(self, ctx: Any, place: str) -> None:
        room = self.km.room_of_place(place)
        rid = next(
            (r.id for r in self._active() if place in _places(r)),
            None,
        )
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
        if r.search is not None and r.at is None:
            self._search_without(r, room)
            return
        r.mode, r.waiting_for, r.waiting_since = "opportunity", room, self.ip.now
        self.book.save(r)
        self._revise(
            "CLOSED-DOOR-TACTICS", self._unscheduled_plan("CLOSED-DOOR-TACTICS"), request=rid, door=room
        )
        self.trace("opportunity", request=rid, trigger=f"open({room})")

    # ------------------------------------------------------------------ searches (§6.4.3)
    def _search_without(self, r: Request, room: str) -> None:
        """Fig. 6.15: the door of `room` is closed — the search goes on without that room's
        places, planned anew from where the robot is (the plan is swapped by P-2's rule)."""
        left = [p for p in (r.search or []) if self.km.room_of_place(p) != room]
        if self.searcher is not None:  # the new plan, with the room's probability mass taken out
            left = [p for p in self._search_order(r.hints, frozenset({room})) if p not in r.searched]
        r.search = left
        self._add_views(r)
        self.trace("search-replanned", request=r.id, without=room, order=list(left))
        if not left:
            self._delivery_failed(None, r.id, Failure(":not-found", {"door": room}))
            return
        self._revise("CLOSED-DOOR-TACTICS", self._unscheduled_plan("CLOSED-DOOR-TACTICS"), request=r.id)

    def _search_order(self, hints: Any, without: frozenset[str] = frozenset()) -> list[str]:
        """The search plan of `hints` from where the robot is, leaving out rooms whose doors the
        robot believes closed (and `without`)."""
        if self.searcher is None:
            raise ValueError("this controller has no search planner")
        if not isinstance(hints, list) or not all(isinstance(h, dict) for h in hints):
            raise ValueError(f"hints must be a list of {{room, relation, landmark, p}}, got {hints!r}")
        closed = frozenset(
            rm for rm in self.km.doors if self.ip.fluents[f"DOOR-{rm}-STATE"].value == "closed"
        )
        x, y, _ = self._robot()
        return self.searcher.order(hints, (x, y), closed | without)

    def _add_views(self, r: Request) -> None:
        """The alternative viewpoints of the places `r` will look at (Fig. 6.14), journaled."""
        if self.searcher is not None:
            r.views |= {p: self.searcher.alternatives(p) for p in r.search or [] if p not in r.views}
        self.book.save(r)

    def _watch_search_deadline(self, r: Request) -> None:
        """A search with a deadline ends when the deadline comes and the item is not found yet:
        the sender hears where the robot looked (a late find is no use to someone who needs it)."""
        if r.search is not None and r.deadline is not None:
            self.ip.call_at(max(r.deadline, self.ip.now), self._search_deadline, r.id)

    def _search_deadline(self, rid: str) -> None:
        r = self.requests[rid]
        if r.ended or r.search is None or self.ip.state.get(rid, "to-be-acquired") != "to-be-acquired":
            return
        looked = f"I looked at {', '.join(r.searched)}" if r.searched else "I had not looked anywhere yet"
        self.fail_request(rid, f"not found before the deadline ({looked})", searched=list(r.searched))

    def _searched(self, ctx: Any, rid: str, place: str, verdict: str | None) -> None:
        r = self.requests[rid]
        r.searched.append(place)
        if r.search is not None and place in r.search and verdict != "expected":
            r.search.remove(place)  # (a place where it was seen stays until FOUND: it is loaded there)
        self.book.save(r)
        self.trace("search-look", request=rid, place=place, verdict=verdict)

    def _found(self, ctx: Any, rid: str, place: str) -> None:
        r = self.requests[rid]
        r.at, r.search = place, None  # from now on an ordinary delivery from where it was found
        self.book.save(r)
        self.trace("found", request=rid, item=r.item, place=place, searched=list(r.searched))

    def _search_skipped(self, ctx: Any, rid: str, place: str, why: Any) -> None:
        r = self.requests[rid]
        if r.search is not None and place in r.search:
            r.search.remove(place)
            self.book.save(r)
        self.trace("search-skip", request=rid, place=place, reason=getattr(why, "description", str(why)))

    # ------------------------------------------------------------------ primitives of the plans
    def _nav_goal(self, ctx: Any, place: str) -> None:
        self.nav_goal = place

    def _nav_trouble(self, ctx: Any, place: str, failure: Any) -> None:
        self.trace("nav-retry", place=place, reason=getattr(failure, "description", str(failure)))

    def _update_container(self, ctx: Any, rid: str, colour: str | None) -> None:
        with self.book.transition():
            self._put_in_container(rid, colour)

    def _put_in_container(self, rid: str, colour: str | None) -> None:
        r = self.requests[rid]
        if colour and r.kind in (None, "letter"):
            r.colour = r.colour or colour
        same = [
            o for o, c in self.container.items() if r.kind == "letter" and c is not None and c == r.colour
        ]
        self.container[rid] = r.colour if r.kind == "letter" else None
        self.book.save(r)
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
        self, revisions: list[dict[str, Any]], constraints: Constraints, projections: int, wall_ms: float
    ) -> None:
        """Schedule debugging (PPSD) revised the plan: trace each revision and add its
        constraints, those about requests still pending (the caller schedules anew)."""
        for revision in revisions:
            self.trace(
                "plan-adaptation",
                adaptor="PPSD",
                projections=projections,
                wall_ms=round(wall_ms, 1),
                **revision,
            )
        pending = {r.id for r in self.requests.values() if not r.ended}
        self.constrain(
            Constraints(
                frozenset(self.exclusive) | {p for p in constraints.exclusive if p <= pending},
                tuple(self.urgent)
                + tuple(r for r in constraints.urgent if r in pending and r not in self.urgent),
                frozenset(self.postponed) | (constraints.postponed & pending),
            )
        )

    def constraints(self) -> Constraints:
        return Constraints(frozenset(self.exclusive), tuple(self.urgent), frozenset(self.postponed))

    def constrain(self, constraints: Constraints) -> None:
        """Schedule with these constraints from now on (the projector installs a candidate's)."""
        self.exclusive = set(constraints.exclusive)
        self.urgent = list(constraints.urgent)
        self.postponed = set(constraints.postponed)
        self.update_load_blocked()

    def _constraints_view(self) -> dict[str, Any]:
        return {
            "exclusive": sorted(map(sorted, self.exclusive)),
            "urgent": list(self.urgent),
            "postponed": sorted(self.postponed),
        }

    def update_load_blocked(self) -> None:
        """LOAD-BLOCKED: the requests whose exclusive partner is on board, and the postponed
        opportunities while an urgent request is undelivered (their opportunities wait)."""
        urgent_due = any(not self.requests[r].ended for r in self.urgent if r in self.requests)
        blocked = frozenset(
            other
            for pair in self.exclusive
            for rid in self.container
            if rid in pair
            for other in pair
            if other != rid
        ) | (frozenset(self.postponed) if urgent_due else frozenset())
        # while schedule debugging decides (DONE? false) a letter that may have the colour of
        # one on board waits for its decision: the book's tactical step that blocks until the
        # strategic one has decided (§3.4); a load that cannot mix letters up does not wait
        board = {
            self.requests[r].colour or c
            for r, c in self.container.items()
            if r in self.requests and self.requests[r].kind == "letter"
        }
        undecided = frozenset(
            r.id
            for r in self.requests.values()
            if not r.ended
            and r.kind == "letter"
            and r.id not in self.container
            and board
            and (r.colour is None or r.colour in board or None in board)
        )
        if undecided != self.ip.fluents["LOAD-UNDECIDED"].value:
            self.ip.fluents["LOAD-UNDECIDED"].set(undecided)
        if blocked != self.ip.fluents["LOAD-BLOCKED"].value:
            self.ip.fluents["LOAD-BLOCKED"].set(blocked)

    def _picked_up(self, ctx: Any, rid: str) -> None:
        self.requests[rid].picked_up_at = self.ip.now
        with self.book.transition():
            self.book.save(self.requests[rid])
            self.journal.append({"type": "state", "key": rid, "value": "loaded"})
        self.trace("pickup", request=rid, item=self.requests[rid].item)

    def _delivered(self, ctx: Any, rid: str) -> None:
        r = self.requests[rid]
        with self.book.transition():
            self.journal.append({"type": "state", "key": rid, "value": "delivered"})
            self.book.end(rid, "delivered", None, even_if_ended=True, delivered_at=self.ip.now)
        if rid in self.urgent:
            self.update_load_blocked()  # the opportunities postponed for it may be taken now
        if r.mode == "opportunity":
            self.ip.fluents["NEW-REQUEST?"].set(True)  # P-1 drops its door check from the active plan
        self.trace("deliver", request=rid, item=r.item, to=r.to)

    def _opportunity_taken(self, ctx: Any, rid: str, room: str) -> None:
        self.trace("opportunity-taken", request=rid, door=room)
        self.ip.fluents["OPPORTUNITY-TAKEN?"].pulse()  # the strategic check of Fig. 1.3

    def _give_up(self, ctx: Any, rid: str) -> None:
        r = self.requests[rid]
        if r.mode == "opportunity" and self.book.end(rid, "failed", f"door {r.waiting_for} stayed closed"):
            self.trace("failure", request=rid, reason=r.reason)
            self._revise("P-1", self._unscheduled_plan(), requests=sorted(x.id for x in self._active()))

    def _delivery_failed(self, ctx: Any, rid: str, failure: Any) -> None:
        keyword = getattr(failure, "description", str(failure))
        reason = keyword.lstrip(":")
        if keyword == ":not-found":
            looked = self.requests[rid].searched
            reason = "not found" + (f" (I looked at {', '.join(looked)})" if looked else "")
        with self.book.transition():
            ended = self.book.end(rid, "failed", reason)
            if ended:
                for act in ("load", "unload"):
                    self._handover_end(ctx, rid, act)
        if ended:
            r = self.requests[rid]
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


def _places(r: Request) -> list[str]:
    """Where a request takes the robot: its destination, where the item is or (a search) the
    places still to look at and their alternative viewpoints."""
    if r.at is not None:
        return [r.to, r.at]
    search = r.search or []
    return [r.to, *search, *(v for p in search for v in r.views.get(p, []))]
