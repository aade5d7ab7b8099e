"""The museum tour guide's Structured Reactive Controller, independent of the bus (book §6.2).

`Guide` is the counterpart of `Courier`: it installs the beliefs (the same fluent network,
`beliefs.py`) in the interpreter and owns the plan library entries (ACHIEVE(LOC ...) — the
courier's navigation plan — and ACHIEVE(PRESENTED ...)), the primitives and functions the tour
plans call (`plans/tour.py`, `plans/guide_top_level.py`), the execution state of the
presentations and the tour composition adaptor. It holds the exhibits and their tour pairs, the
default budget (six minutes, L2620) and the end threshold, and the learned travel-time table
(`src_agent.tours.travel_times.TravelTimes`): after every uninterrupted move from one exhibit to
the next the time is recorded and the pair's maximum-likelihood estimate updated (L2659).

Tours are requested (`request_tour`: a button press, a mail, `srv/tour`), run one at a time,
and end `completed` (back at the central area), `battery`, `lost` or `cancelled`; `tours()`
lists them (the presented exhibits in order, the duration, the budget, how it ended). The
process modules the plans need (ROBOT-GOTO, SET-TRAVEL-MODE, EXECUTE-SPEECH-ACT,
ACTIVE-LOCALIZE) are registered by whoever runs it: the bus binding in execution, models in
the tests — the plans are the same. Everything here runs on the interpreter thread.
"""

from __future__ import annotations

import dataclasses
import logging
import math
import sqlite3
from collections.abc import Callable, Collection, Iterable, Mapping, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, Protocol

from maps.satd import Exhibit
from src_agent import beliefs
from src_agent.knowledge import MapKnowledge
from src_agent.plans.guide_top_level import tour_guide
from src_agent.plans.navigation import achieve_loc_relocalizing
from src_agent.plans.tour import (
    CENTRAL_AREA,
    FACING_TOLERANCE,
    SKIPPED,
    TO_BE_PRESENTED,
    achieve_presented,
    tour_plan,
    tour_steps,
)
from src_agent.requests import Request
from src_agent.rpl import (
    Failure,
    Interpreter,
    Match,
    Node,
    PlanFailure,
    RevisionRule,
    Task,
    find_named,
    format_plan,
    get_at,
    no_op,
    revise_running,
)
from src_agent.tours.compose import END_THRESHOLD_S, Tour, compose_tour, predicted_duration, should_end
from src_agent.tours.topics import exhibits_about, topics
from src_agent.tours.travel_times import Estimate, NotLearning, PriorTimes, TravelTimes

log = logging.getLogger(__name__)
Tracer = Callable[..., None]  # trace(kind, **data)

DEFAULT_BUDGET_S = 360.0  # "tours took about six minutes" (L2620)
MAX_BUDGET_S = 3600.0
SOURCES = ("button", "mail", "request")
ENDINGS = ("completed", "battery", "lost", "cancelled")
STEPS = (":announced", ":arrived", ":faced", ":presented")


class TravelLog(Protocol):
    """What the guide needs of the travel-time table: estimates, and recording a trip."""

    def estimate(self, a: str, b: str) -> Estimate: ...

    def record(self, a: str, b: str, seconds: float, at: float | None = None) -> Estimate: ...


@dataclass
class TourRecord:
    """One tour: what was asked, what it presented, how it ended."""

    id: str
    budget_s: float
    source: str = "request"
    topic: str | None = None
    requester: str | None = None
    among: tuple[str, ...] | None = None  # the exhibits of its topic (None: all)
    fixed: tuple[str, ...] | None = None  # a static tour's exhibits (no composition on the way)
    requested_at: float = 0.0
    status: str = "waiting"  # waiting | running | ended
    started_at: float | None = None
    ended_at: float | None = None
    ended: str | None = None  # completed | battery | lost | cancelled
    presented: list[str] = field(default_factory=list)
    skipped: list[str] = field(default_factory=list)
    done: list[str] = field(default_factory=list)  # presented or skipped, in order
    planned: list[str] = field(default_factory=list)  # the tour as it stands: done + the rest
    predicted_s: float | None = None  # at its start
    compositions: int = 0
    rehearsal: bool = False  # driven without the talks (a training tour: its trips are learned)

    @property
    def duration(self) -> float | None:
        """Sim s from its start to its end (None while it runs, or when either is unknown)."""
        if self.started_at is None or self.ended_at is None:
            return None
        return round(self.ended_at - self.started_at, 1)

    def result(self) -> dict[str, Any]:
        return {
            "id": self.id,
            "exhibits": list(self.presented),
            "duration": self.duration,
            "budget": self.budget_s,
            "ended": self.ended,
            "status": self.status,
            "topic": self.topic,
            "source": self.source,
            "requester": self.requester,
            "requested": round(float(self.requested_at), 1),
            "started": None if self.started_at is None else round(float(self.started_at), 1),
            "skipped": list(self.skipped),
            "planned": list(self.planned),
            "predicted": None if self.predicted_s is None else round(self.predicted_s, 1),
            "static": self.fixed is not None,
            "rehearsal": self.rehearsal,
        }


class Guide:
    def __init__(
        self,
        ip: Interpreter,
        km: MapKnowledge,
        exhibits: Mapping[str, Exhibit],
        pairs: Iterable[Collection[str]],
        trace: Tracer,
        times: TravelLog | None = None,
        *,
        budget_s: float = DEFAULT_BUDGET_S,
        threshold_s: float = END_THRESHOLD_S,
        adaptive: bool = True,
        times_path: Path | str | None = None,
        journal: Callable[[dict[str, Any]], None] | None = None,
    ) -> None:
        """`times`: the travel-time table (None: `TravelTimes` at `times_path`, by default
        `travel-times.sqlite` in RHINO_DATA_DIR; a table that cannot be opened at all leaves
        the prior, with a warning). `adaptive=False`: the static baseline — each tour is composed
        once, at its start, and never revised (no TOUR-COMPOSITION adaptor). `journal`: where
        every change of a tour is put on record (`recover` takes it back after a restart)."""
        if not exhibits:
            raise ValueError(f"map {km.name} has no exhibits: the tour guide needs a museum")
        for name in (CENTRAL_AREA, "charger"):
            if name not in km.places:
                raise ValueError(f"map {km.name} has no place {name!r}: the tour guide needs it")
        self.ip, self.km, self.trace = ip, km, trace
        self.journal = journal
        self.exhibits = dict(exhibits)
        self.pairs = [frozenset(p) for p in pairs]
        self.budget_s, self.threshold_s, self.adaptive = float(budget_s), float(threshold_s), adaptive
        self.positions = {name: (p.x, p.y) for name, p in km.places.items()}
        self.times = times if times is not None else self._open_times(times_path)
        self.top: Task | None = None
        self.parked = False
        self.at: str | None = None  # where the robot last arrived (an exhibit, a place)
        self.nav_goal: str | None = None
        self.epoch = 0  # interruptions so far (a stabilizer took the wheels)
        self._round: dict[str, int] = {}  # exhibit -> the epoch its presentation's round began in
        self._departure: tuple[str, float, int] | None = None  # (exhibit, t, epoch) the robot left
        self._tours: dict[str, TourRecord] = {}
        self._queue: list[str] = []
        self.current: TourRecord | None = None
        self.learned = 0  # trips recorded
        self.dropped_records = 0  # journaled tours `recover` could not take back
        # what the NEW-EMAIL adaptor needs of a controller (src_agent.adaptors.new_email)
        self.adaptors: list[Callable[[Node], Node]] = []
        self._requests: dict[str, Request] = {}  # no deliveries: the mails it could not take
        self._on_saved: list[Callable[[Request], None]] = []
        self._keep = beliefs.install(ip, km)  # the fluent network (Fig. 2.11)
        for name in ("TOUR-REQUESTED?", "TOUR-ABORTED?", "PRESENTATION-DONE?"):
            ip.fluent(name, False)
        self._register()

    def _open_times(self, path: Path | str | None) -> TravelLog:
        try:
            return TravelTimes(path, self.positions)
        except (OSError, sqlite3.Error) as exc:  # (a corrupt file TravelTimes rebuilds itself)
            log.warning("travel-time table unavailable (%s): tours are composed with the prior", exc)
            self.trace("travel-times-unavailable", error=str(exc))
            return NotLearning(PriorTimes(self.positions))

    # ------------------------------------------------------------------ library, primitives, functions
    def _register(self) -> None:
        ip = self.ip
        ip.library.register(  # in a museum every place is reachable: "unreachable" means lost
            "achieve",
            ("LOC", "ROBOT", "?loc"),
            achieve_loc_relocalizing,
            name="ACHIEVE-LOC",
        )
        ip.library.register(
            "achieve", ("PRESENTED", "?exh"), self._presentation_plan, name="ACHIEVE-PRESENTED"
        )
        functions: dict[str, Callable[..., Any]] = {
            "BELIEVED-CLOSED?": self._believed_closed,
            "STEP-NEEDED?": self._step_needed,
            "FACING?": self._facing,
            "TALK-UNCUT?": self._talk_uncut,
            "TOUR-RUNNING?": lambda: self.current is not None and self.current.status == "running",
            "NEXT-TOUR": self._next_tour,
        }
        for name, fn in functions.items():
            ip.register_function(name, fn, lifted=False)
        prims: dict[str, Callable[..., Any]] = {
            "NAV-GOAL": self._nav_goal,
            "NAV-TROUBLE": lambda ctx, place, failure: self.trace(
                "nav-retry", place=place, reason=_reason(failure)
            ),
            "REPORT-CLOSED-DOOR": self._report_closed_door,
            "SPEECH-TROUBLE": lambda ctx, failure: self.trace("speech-failed", reason=_reason(failure)),
            "EVENT": lambda ctx, kind, **data: self.trace(kind, **data),
            "ADAPTOR-FAILED": lambda ctx, name, failure: self.trace(
                "failure", adaptor=name, reason=_reason(failure)
            ),
            "PARKED": self._parked,
            "PRESENTATION-ROUND": self._presentation_round,
            "STEP-DONE": self._step_done,
            "NOTE-ARRIVED": self._note_arrived,
            "TALK-BEGIN": self._talk_begin,
            "PRESENTED": self._presented,
            "PRESENTATION-FAILED": self._presentation_failed,
            "TOUR-BEGIN": self._tour_begin,
            "TOUR-ENDED": self._tour_ended,
            "END-TOUR": self._end_tour,
            "TOUR-INTERRUPTED": self._interrupted,
            "COMPOSE-REST-OF-TOUR": self._compose_rest,
        }
        for name, fn in prims.items():
            ip.register_primitive(name, fn)
        ip.on_adaptation_failed.append(
            lambda adaptor, method, failure: self.trace(
                "failure", adaptor=adaptor, method=method, reason=_reason(failure)
            )
        )

    def _presentation_plan(self, exh: str) -> Node:
        if exh not in self.exhibits:
            raise _failure(":unknown-exhibit", exhibit=exh)
        if self.current is not None and self.current.rehearsal:
            return achieve_presented(dataclasses.replace(self.exhibits[exh], talk_s=0.0))
        return achieve_presented(self.exhibits[exh])

    # ------------------------------------------------------------------ the plan
    def start(self) -> Task:
        """Spawn the top-level plan TourGuide (again, should it have ended: a tour it ran is over)."""
        if self.current is not None:
            self._finish(self.current, "cancelled")
        top = tour_guide()
        for adapted in self.adaptors:
            top = adapted(top)
        self.top = self.ip.spawn(top, "TourGuide")
        return self.top

    def plan_text(self) -> str:
        return format_plan(self.top.node) if self.top is not None else ""

    def idle(self) -> bool:
        """No tour running or waiting, the robot parked at the central area."""
        return self.parked and self.current is None and not self._queue

    def close(self) -> None:
        close = getattr(self.times, "close", None)
        if close is not None:
            close()

    # ------------------------------------------------------------------ door beliefs
    def door_seen(self, room: str, state: str | None) -> None:
        """The door estimator's word on a door: DOOR-<room>-STATE. A doorway the map says always
        stands open (P(open) 1: the museum's galleries) is never believed closed — among visitors
        standing in it the estimator has read one "closed", and the guide skipped the exhibits
        behind it; such a reading is noted (`door-misread`) and the belief left as it was."""
        name = beliefs.door_state(room)
        if state == "closed" and float(self.km.doors.get(room, {}).get("p_open", 0.5)) >= 1.0:
            self.trace("door-misread", door=room, state=state)
            return
        if name in self.ip.fluents and self.ip.fluents[name].value != state:
            self.ip.fluents[name].set(state)

    def door_beliefs(self) -> dict[str, dict[str, Any]]:
        return {
            room: {"state": self.ip.fluents[beliefs.door_state(room)].value}
            for room in sorted(self.km.doors)
            if self.ip.fluents[beliefs.door_state(room)].value is not None
        }

    # ------------------------------------------------------------------ tour requests (interpreter thread)
    def topics(self) -> list[str]:
        return topics(self.exhibits)

    def request_tour(
        self,
        topic: str | None = None,
        budget_s: float | None = None,
        source: str = "button",
        requester: str | None = None,
        exhibits: Sequence[str] | None = None,
        rehearsal: bool = False,
    ) -> str:
        """A tour request; its id. `topic`: only exhibits about it (an unknown one raises
        UnknownTopic, a ValueError naming the known topics); `budget_s`: the time it should take
        (default six minutes); `exhibits`: a static tour of these exhibits, in this order;
        `rehearsal`: drive it naming each exhibit but without its talk — the training day of
        `bench/tours.py`, whose trips between exhibits are what the travel-time table learns."""
        budget = self.budget_s if budget_s is None else budget_s
        if isinstance(budget, bool) or not isinstance(budget, (int, float)) or not math.isfinite(budget):
            raise ValueError(f"budget_s must be a number of seconds, got {budget!r}")
        if not 0 < budget <= MAX_BUDGET_S:
            raise ValueError(f"budget_s must be in (0, {MAX_BUDGET_S:g}] s, got {budget:g}")
        if source not in SOURCES:
            raise ValueError(f"source must be one of {', '.join(SOURCES)}, got {source!r}")
        among: tuple[str, ...] | None = None
        if topic is not None:
            if not isinstance(topic, str):
                raise ValueError(f"topic must be a text, got {topic!r}")
            topic = topic.strip().lower().replace(" ", "-")
            among = tuple(exhibits_about(topic, self.exhibits))
        fixed = None
        if exhibits is not None:
            unknown = [e for e in exhibits if e not in self.exhibits]
            if unknown or not exhibits:
                raise ValueError(f"a static tour needs exhibits of the museum, not {unknown or 'none'}")
            fixed = tuple(exhibits)
        if not isinstance(rehearsal, bool):
            raise ValueError(f"rehearsal must be true or false, got {rehearsal!r}")
        tid = f"tour-{len(self._tours) + 1}"
        tour = TourRecord(
            tid,
            float(budget),
            source,
            topic,
            requester,
            among,
            fixed,
            requested_at=self.ip.now,
            rehearsal=rehearsal,
        )
        self._tours[tid] = tour
        self._queue.append(tid)
        self._save(tour)
        self.parked = False
        self.trace(
            "tour-requested",
            tour=tid,
            topic=topic,
            budget=tour.budget_s,
            source=source,
            requester=requester,
            **({"exhibits": list(fixed)} if fixed else {}),
            **({"rehearsal": True} if rehearsal else {}),
        )
        self.ip.fluents["TOUR-REQUESTED?"].set(True)
        return tid

    def button_pressed(self, colour: str) -> str | None:
        """A press of one of the robot's buttons: while the guide is free (no tour running or
        waiting, nobody holding the buttons) it asks for a tour; the tour's id, or None."""
        if not self.ip.fluents[beliefs.BUTTONS_FREE].value or self.current is not None or self._queue:
            return None
        return self.request_tour(source="button", requester=colour)

    def cancel_tour(self, tid: str) -> dict[str, Any]:
        tour = self._tour(tid)
        if tour.status == "waiting":
            self._queue.remove(tid)
            self.ip.fluents["TOUR-REQUESTED?"].set(bool(self._queue))
            self._finish(tour, "cancelled")
        elif tour.status == "running":
            self._end_tour(None, ":cancelled")
        return tour.result()

    def tours(self) -> list[dict[str, Any]]:
        """Every tour (issue #19 item 7): id, the exhibits presented in order, duration, budget,
        how it ended; and what it was asked for."""
        return [t.result() for t in self._tours.values()]

    def tour(self, tid: str) -> dict[str, Any]:
        return self._tour(tid).result()

    # ------------------------------------------------------------------ the journal
    def _save(self, tour: TourRecord) -> None:
        if self.journal is not None:
            self.journal({"type": "tour", "tour": asdict(tour)})

    def recover(self, records: list[dict[str, Any]]) -> int:
        """Take back the tours a previous run of this controller journaled (before `start`): the
        waiting ones wait again; one that was running when the controller died is over
        (`cancelled`, its duration unknown: the robot parks and the next one starts). A record
        that does not fit is counted in `dropped_records`."""
        for rec in records:
            if rec.get("type") != "tour":
                continue
            try:
                data = dict(rec["tour"])
                tour = TourRecord(
                    **{**data, "among": _tuple(data.get("among")), "fixed": _tuple(data.get("fixed"))}
                )
            except (KeyError, TypeError, ValueError):
                self.dropped_records += 1
                continue
            self._tours[tour.id] = tour
        self._queue = [t.id for t in self._tours.values() if t.status == "waiting"]
        for tour in self._tours.values():
            if tour.status == "running":  # (when it ended is not known: its duration neither)
                tour.status, tour.ended = "ended", "cancelled"
                self._save(tour)
                self.trace("tour-ended", tour=tour.id, ended="cancelled", exhibits=list(tour.presented))
        self.ip.fluents["TOUR-REQUESTED?"].set(bool(self._queue))
        return len(self._tours)

    def _tour(self, tid: str) -> TourRecord:
        if tid not in self._tours:
            raise ValueError(f"no tour {tid!r} (tours: {', '.join(self._tours) or 'none'})")
        return self._tours[tid]

    # ------------------------------------------------------------------ what the NEW-EMAIL adaptor needs
    @property
    def requests(self) -> dict[str, Request]:
        return self._requests

    @property
    def on_saved(self) -> list[Callable[[Request], None]]:
        return self._on_saved

    def add_request(self, args: dict[str, Any]) -> Request:
        raise ValueError(
            "I am the museum's tour guide: I give tours, I do not deliver things "
            f"(ask me for a tour, e.g. about {self.topics()[0]})"
        )

    def record_rejected(self, args: dict[str, Any], reason: str) -> Request:
        """A mail that asked for something the guide cannot do: on record, with the reason."""
        r = Request(
            f"m{len(self._requests) + 1}",
            "?",
            "?",
            sender=args.get("from"),
            source=str(args.get("source") or "mail"),
            text=args.get("text"),
            mail=args.get("mail"),
            address=args.get("address"),
            status="rejected",
            reason=reason,
            received_at=self.ip.now,
        )
        self._requests[r.id] = r
        self.trace("failure", request=r.id, reason=reason)
        return r

    def cancel_request(self, rid: str) -> Request:
        raise ValueError(f"no request {rid!r}: I give tours")

    def revise_request(self, rid: str, changes: dict[str, Any]) -> Request:
        raise ValueError(f"no request {rid!r}: I give tours")

    def fail_request(self, rid: str, reason: str, **data: Any) -> Request:
        raise ValueError(f"no request {rid!r}: I give tours")

    # ------------------------------------------------------------------ starting and ending tours
    def _next_tour(self) -> Node:
        """NEXT-TOUR (the plan generator SWAP-PLAN calls): the oldest waiting tour, composed to its
        budget from the central area; a no-op if none waits (it was cancelled)."""
        self.ip.fluents["TOUR-ABORTED?"].set(False)
        tour = None
        while self._queue and tour is None:
            tour = self._tours[self._queue.pop(0)]
        self.ip.fluents["TOUR-REQUESTED?"].set(bool(self._queue))
        if tour is None:
            return no_op()
        self.current, tour.status = tour, "running"
        if tour.fixed is not None:
            planned = list(tour.fixed)
            predicted = predicted_duration(planned, CENTRAL_AREA, self.exhibits, self.times)
        else:
            composed = self._compose(tour, CENTRAL_AREA, tour.budget_s)
            planned, predicted = list(composed.exhibits), composed.predicted_s
        tour.planned, tour.predicted_s = planned, predicted
        self._save(tour)
        self.trace(
            "tour-composed",
            tour=tour.id,
            exhibits=planned,
            predicted=round(predicted, 1),
            budget=tour.budget_s,
            static=tour.fixed is not None or not self.adaptive,
        )
        return tour_plan(tour.id, planned, adaptive=self.adaptive and tour.fixed is None)

    def _compose(self, tour: TourRecord, at: str, time_left: float) -> Tour:
        visited = set(tour.done)
        if should_end(time_left, self.threshold_s):
            return Tour((), 0.0, time_left)
        return compose_tour(
            at, visited, time_left, self.exhibits, self.pairs, self.times, end=CENTRAL_AREA, among=tour.among
        )

    def _tour_begin(self, ctx: Any, tid: str) -> None:
        """TOUR-BEGIN: the tour's clock starts; no exhibit is presented yet (execution state)."""
        tour = self._tours[tid]
        tour.started_at = self.ip.now
        self._save(tour)
        self.parked = False
        # the leg from the central area, where a tour starts, is learned like any other trip
        self._departure = (CENTRAL_AREA, self.ip.now, self.epoch) if self.at == CENTRAL_AREA else None
        state = self.ip.state
        for name in self.exhibits:
            if state.get(name, TO_BE_PRESENTED) != TO_BE_PRESENTED:
                state.set(name, TO_BE_PRESENTED, self.ip.now)
            for step in (*STEPS, ":talk"):
                if state.get(_key(name, step)) is not None:
                    state.set(_key(name, step), None, self.ip.now)
        self.trace("tour-start", tour=tid, exhibits=list(tour.planned), budget=tour.budget_s)

    def _tour_ended(self, ctx: Any, tid: str, reason: str) -> None:
        """TOUR-ENDED: the tour is over, the robot back at the central area."""
        tour = self._tours.get(tid)
        if tour is not None and tour.status == "running":
            dep, self._departure = self._departure, None
            if dep is not None and dep[2] == self.epoch and dep[0] != CENTRAL_AREA:
                self._record_trip(dep[0], CENTRAL_AREA, self.ip.now - dep[1])  # the leg back
            self._finish(tour, reason.lstrip(":"))

    def _end_tour(self, ctx: Any, reason: str) -> None:
        """END-TOUR (a stabilizer, a cancellation): the running tour ends now, wherever the robot
        is (TOUR-ABORTED? ends the tour's plan)."""
        tour = self.current
        if tour is None or tour.status != "running":
            return
        self._finish(tour, reason.lstrip(":"))
        self.ip.fluents["TOUR-ABORTED?"].set(True)

    def _finish(self, tour: TourRecord, reason: str) -> None:
        tour.status, tour.ended, tour.ended_at = "ended", reason, self.ip.now
        self._save(tour)
        if self.current is tour:
            self.current = None
        self._departure = None
        self.trace(
            "tour-ended",
            tour=tour.id,
            ended=reason,
            exhibits=list(tour.presented),
            duration=tour.duration,
            budget=tour.budget_s,
        )

    def _interrupted(self, ctx: Any, why: str) -> None:
        """TOUR-INTERRUPTED: a stabilizer took the wheels. What the presentation under way did in
        this round no longer holds (the robot is taken away); the trip under way is not learned."""
        self.epoch += 1
        self._departure = None
        self.parked = False
        if self.current is not None:
            self.trace("tour-interrupted", tour=self.current.id, reason=why.lstrip(":"))

    # ------------------------------------------------------------------ the presentation's execution state
    def _presentation_round(self, ctx: Any, exh: str) -> None:
        self._round[exh] = self.epoch

    def _step_needed(self, exh: str, step: str) -> bool:
        """STEP-NEEDED?: the round is not cut by an interruption, and the step is not done: the
        announcement ever in this tour, arriving and facing since the robot was last taken
        away, the presentation not given."""
        if self._round.get(exh) != self.epoch:
            return False
        if step == ":presented":
            return bool(self.ip.state.get(exh, TO_BE_PRESENTED) == TO_BE_PRESENTED)
        done = self.ip.state.get(_key(exh, step))
        if step == ":announced":
            return done is None
        return done != self.epoch

    def _step_done(self, ctx: Any, exh: str, step: str) -> None:
        """STEP-DONE: recorded with the epoch its round began in (a step that ends in a round an
        interruption cut does not count)."""
        self.ip.state.set(_key(exh, step), self._round.get(exh, -1), self.ip.now)

    def _facing(self, exh: str) -> bool:
        theta = self.ip.fluents[beliefs.ROBOT_O].value
        if theta is None:
            return False
        off = (float(theta) - self.exhibits[exh].presentation[2] + math.pi) % (2 * math.pi) - math.pi
        return abs(off) <= FACING_TOLERANCE

    def _talk_begin(self, ctx: Any, exh: str) -> None:
        self.ip.state.set(_key(exh, ":talk"), self._round.get(exh, -1), self.ip.now)
        if self.current is not None:
            self.trace("presentation-start", tour=self.current.id, exhibit=exh)

    def _talk_uncut(self, exh: str) -> bool:
        return bool(self.ip.state.get(_key(exh, ":talk")) == self.epoch)

    def _note_arrived(self, ctx: Any, exh: str) -> None:
        """NOTE-ARRIVED: at the exhibit. A move from the exhibit presented before that nothing
        interrupted is an example of its travel time: recorded, the pair's MLE updated."""
        self._step_done(ctx, exh, ":arrived")
        self.at = exh
        dep, self._departure = self._departure, None
        if (
            dep is None
            or dep[0] == exh
            or dep[2] != self.epoch
            or self._round.get(exh) != self.epoch
            or (dep[0] not in self.exhibits and dep[0] != CENTRAL_AREA)
        ):
            return
        self._record_trip(dep[0], exh, self.ip.now - dep[1])

    def _record_trip(self, a: str, b: str, seconds: float) -> None:
        """One example of the travel time from `a` to `b`: stored, the pair's MLE updated."""
        try:
            est = self.times.record(a, b, seconds, at=self.ip.now)
        except (ValueError, sqlite3.Error) as exc:
            log.warning("travel time %s -> %s not recorded: %s", a, b, exc)
            self.trace("failure", reason=f"travel time not recorded: {exc}")
            return
        self.learned += 1
        self.trace(
            "travel-time",
            **{"from": a},
            to=b,
            seconds=round(seconds, 1),
            mean=round(est.mean, 1),
            std=round(est.std, 1),
            n=est.n,
        )

    def _presented(self, ctx: Any, exh: str) -> None:
        """PRESENTED: the talk ran to its end; the robot sets out from here next (PRESENTATION-DONE?
        triggers the tour composition adaptor)."""
        tour = self.current
        if tour is not None:
            tour.presented.append(exh)
            tour.done.append(exh)
            self._save(tour)
            self.trace("presented", tour=tour.id, exhibit=exh)
        self._departure = (exh, self.ip.now, self.epoch)
        self.ip.fluents["PRESENTATION-DONE?"].pulse()

    def _presentation_failed(self, ctx: Any, exh: str, failure: Any) -> None:
        self.ip.state.set(exh, SKIPPED, self.ip.now)
        self._departure = None
        tour = self.current
        if tour is not None:
            tour.skipped.append(exh)
            tour.done.append(exh)
        self.trace(
            "failure",
            tour=tour.id if tour else None,
            exhibit=exh,
            reason=f"not presented: {_reason(failure)}",
        )
        self.ip.fluents["PRESENTATION-DONE?"].pulse()

    # ------------------------------------------------------------------ the tour composition adaptor
    def _compose_rest(self, ctx: Any) -> None:
        """COMPOSE-REST-OF-TOUR (the tactical method of TOUR-COMPOSITION, after each presentation):
        the rest of the tour that best fits the time left of its budget, from the exhibit just
        presented, over the exhibits not yet visited, with the learned travel times; the rest of
        the running tour is replaced by it (TOUR-STEPS swapped). Below the threshold the rest is
        empty: the tour ends and the robot returns to the central area."""
        tour = self.current
        if tour is None or tour.status != "running" or tour.started_at is None or tour.fixed is not None:
            return
        time_left = tour.budget_s - (self.ip.now - tour.started_at)
        at = tour.presented[-1] if tour.presented else (self.at or CENTRAL_AREA)
        rest = self._compose(tour, at, time_left)
        planned = [*tour.done, *rest.exhibits]
        tour.compositions += 1
        changed = planned != tour.planned
        self.trace(
            "plan-adaptation",
            adaptor="TOUR-COMPOSITION",
            rule="COMPOSE-REST-OF-TOUR",
            tour=tour.id,
            time_left=round(time_left, 1),
            rest=list(rest.exhibits),
            predicted=round(rest.predicted_s, 1),
            end=should_end(time_left, self.threshold_s),
            revised=changed,
        )
        if changed and self.top is not None:
            tour.planned = planned
            revise_running(self.ip, self.top, _rest_of_tour(planned))

    # ------------------------------------------------------------------ navigation's primitives
    def _nav_goal(self, ctx: Any, place: str) -> None:
        self.nav_goal = place

    def _believed_closed(self, place: str) -> bool:
        room = self.km.room_of_place(place) if place in self.km.places else place
        fluent = beliefs.door_state(room)
        return fluent in self.ip.fluents and self.ip.fluents[fluent].value == "closed"

    def _report_closed_door(self, ctx: Any, place: str) -> None:
        """A presentation pose behind a door believed closed: the presentation cannot be given (it
        is skipped; the tour goes on), rather than waiting for the door."""
        room = self.km.room_of_place(place)
        self.trace("failure", reason="door-closed", door=room, place=place)
        raise _failure(":door-closed", place=place, door=room)

    def _parked(self, ctx: Any) -> None:
        self.parked = True
        self.at = CENTRAL_AREA
        self.trace("parked")


def _rest_of_tour(planned: list[str]) -> RevisionRule:
    """The revision rule of COMPOSE-REST-OF-TOUR: TOUR-STEPS holds the presentations of `planned`
    (those already given are no-ops of their restartable plans)."""

    def applicable(plan: Node) -> Match | None:
        path = find_named(plan, "TOUR-STEPS")
        return Match(path, get_at(plan, path), {}) if path is not None else None

    def transform(plan: Node, match: Match) -> Node:
        return match.node.with_child(0, tour_steps(planned))

    return RevisionRule("COMPOSE-REST-OF-TOUR", applicable, transform)


def _tuple(names: Any) -> tuple[str, ...] | None:
    return None if names is None else tuple(str(n) for n in names)


def _key(exh: str, step: str) -> str:
    return f"{exh}/{step.lstrip(':')}"


def _reason(failure: Any) -> str:
    return str(getattr(failure, "description", failure))


def _failure(keyword: str, **data: Any) -> PlanFailure:
    return PlanFailure(Failure(keyword, data))
