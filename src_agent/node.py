"""The `src_agent` process: the Structured Reactive Controller on the bus.

Its `role` (a parameter; `RHINO_SRC_ROLE` when no `--set role=` is given) is the office courier
(`courier`, the default) or the museum's tour guide (`guide`, book §6.2: `src_agent.guide`). It
runs the RPL interpreter on its own thread, on the world's sim clock, binds the fluent table and
the process modules to the bus (the same binding for both roles), and serves requests:

    srv/request {item, to, at?, before?|deadline?, from?, id?}  → {id, status}
    srv/revise {id, to?, at?, before?|deadline?}   srv/cancel {id}
    srv/trace  → [events]     srv/fluents → {name: value}     srv/requests → [requests]
    srv/plan   → the running plan as RPL text     srv/state → {idle, parked, t, mail_waiting, role}
    srv/tours  → [{id, exhibits, duration, budget, ended, ...}]   (the guide's tours; [] for the courier)

In the guide role `srv/tour {topic?, budget_s?, exhibits?, rehearsal?}` → {id, ...} asks for a tour (an
unknown topic is refused with the known ones), `srv/cancel {id}` cancels one, a press of a
robot's button while the guide is free asks for a tour, and mail asking for one ("give us a
tour about steam engines, 10 minutes") does too; `srv/request` is refused.

Mail comes from `rhino/email_server/mail` (NEW-EMAIL?) and is answered through the
NEW-EMAIL plan adaptor (src_agent/adaptors/new_email.py) and the bus mail channel.

and publishes `rhino/src_agent/trace` (every event), latched `requests` and `plan`. The trace
is also kept in the run directory (`src_agent.trace`), so a restarted SRC still answers
`srv/trace` (and `rhino run --json`'s events) with the whole run. It
perceives the world only through modules, never through the world's ground-truth topic.
"""

from __future__ import annotations

import logging
import math
import threading
import time
from collections.abc import Callable
from typing import Any

from maps.satd import MapError, SatdMap
from src_agent.adaptors.new_email import NewEmailAdaptor
from src_agent.beliefs import ROBOT_X, ROBOT_Y
from src_agent.binding.courier_modules import courier_process_modules
from src_agent.binding.fluent_map import courier_fluent_table
from src_agent.binding.mail_channel import BusMailChannel
from src_agent.binding.services import fetch_unacked_mail, register_doors
from src_agent.courier import Courier
from src_agent.dialogue.jobs import Calendar
from src_agent.guide import Guide
from src_agent.journal import Journal
from src_agent.knowledge import MapKnowledge
from src_agent.learning.navigation import LearnedNavigation
from src_agent.learning.srnp import PlanLibrary, PlanLibraryError
from src_agent.projection.ppsd import ScheduleDebugger
from src_agent.projection.runtime_plan import PlanningWorker, RuntimePlan
from src_agent.restarts import STABLE_AFTER, RestartBackoff
from src_agent.rpl import Interpreter, RealtimeClock, format_task_tree
from src_agent.search.places import PlaceSearch
from tcx import keys, topics
from tcx.bus import Deferred, Unavailable
from tcx.config import run_dir
from tcx.messages import Bumpers, DoorState, ModuleStates, PlanText, SrcEvent, SrcRequests
from tcx.module import Module
from tcx.params import Param
from tcx.schema import plain

log = logging.getLogger(__name__)
JOURNAL = "src_agent.journal"
TRACE_LOG = "src_agent.trace"  # the event trace, kept across restarts of the process
ROLES = ("courier", "guide")


def clock_of_day_parser(start: str) -> Callable[[str], float]:
    """'HH:MM' → sim seconds, given the clock of day at sim t = 0."""

    def seconds(text: str) -> int:
        hh, _, mm = text.partition(":")
        if not (hh.isdigit() and mm.isdigit()) or int(hh) > 23 or int(mm) > 59:
            raise ValueError(f"not a time of day: {text!r} (use HH:MM)")
        return int(hh) * 3600 + int(mm) * 60

    origin = seconds(start)
    return lambda text: float(seconds(text) - origin)


class SrcAgent(Module):
    """The Structured Reactive Controller of the office courier or of the museum's tour guide."""

    NAME = "src_agent"
    PARAMS = {  # read at start
        # what clock_of_day_parser reads: H:MM or HH:MM
        "clock": Param("12:00", pattern=r"([01]?[0-9]|2[0-3]):[0-5]?[0-9]", doc="time of day at sim t = 0"),
        "map_timeout": Param(30.0, min=0.1, max=600.0, doc="wall s to wait for the map server's map"),
        "adaptive": Param(True, doc="false: the FCFS baseline (no scheduling, no plan adaptation)"),
        "strategic": Param(True, doc="false: no strategic adaptation (PPSD): situation-based scheduling"),
        "plans": Param(
            "", doc="plan library of learned navigation plans (SRNPs); empty or none: the default plans"
        ),
        "role": Param(
            "courier",
            choices=ROLES,
            env="RHINO_SRC_ROLE",
            doc="courier: the office courier; guide: the museum's tour guide (env RHINO_SRC_ROLE)",
        ),
        "tour_budget": Param(360.0, min=30.0, max=3600.0, doc="sim s a tour takes unless asked otherwise"),
    }

    def setup(self) -> None:
        description = self._map()
        self.km = MapKnowledge(description)
        self.role = str(self.params["role"])
        self.clock_rt = RealtimeClock(self.clock.now, rate_hint=max(self.clock.speed, 1e-3))
        self._clock_synced = threading.Event()  # a restarted SRC plans on the world's sim time, not from 0
        self.clock.on_tick(lambda _t: self._on_tick())
        self.ip = Interpreter(self.clock_rt)
        self.journal = Journal(run_dir() / JOURNAL)
        self.trace_log = Journal(
            run_dir() / TRACE_LOG, durable=False
        )  # a restarted SRC answers srv/trace in full
        self._events = len(self.trace_log)
        self._interpreting = False  # the interpreter thread runs the plans (and sends the heartbeat)
        self._restarts = 0  # of the top-level plan
        clock_of_day = clock_of_day_parser(self.params["clock"])
        self.mail = BusMailChannel(self.bus, self.loop, self.ip.post, self.trace)
        self.planner: PlanningWorker | None = None
        self.guide: Guide | None = None
        self.controller: Courier | Guide
        if self.role == "guide":
            self.controller = self.guide = self._guide(str(description.get("name") or ""))
            self.dialogue = NewEmailAdaptor(
                self.guide, self.mail, Calendar(-clock_of_day("00:00")), self.journal.append, tours=self.guide
            )
        else:
            self.controller = self.courier = self._courier(description, clock_of_day)
            self.dialogue = NewEmailAdaptor(
                self.courier, self.mail, Calendar(-clock_of_day("00:00")), self.journal.append
            )
        records = self.journal.replay()
        recovered = self.controller.recover(records)
        self.dialogue.restore(records)
        self._report_damage()
        if recovered:
            what = "tours" if self.guide is not None else "requests"
            log.info("recovered %d %s from the journal", recovered, what)
            self.trace("recovered", **{what: recovered})
        for pm in courier_process_modules(self.bus, self.km, self.trace, self._learned_navigation()):
            self.ip.register_process_module(pm)
        if self.planner is not None:
            self.ip.register_process_module(RuntimePlan(self.planner))
        self.table = courier_fluent_table(self.ip.fluents)
        self.bus.on(topics.POSE, self._feed, latest=True)
        self.bus.on(topics.DOOR, self._feed)
        self.bus.on(topics.BATTERY, self._feed)
        self.bus.on(topics.MODULES, self._on_modules)
        self.bus.on(topics.BUMPERS, self._on_bumpers, latest=True)
        self.bus.on(topics.MAIL, lambda msg, _k: self.ip.post(self.dialogue.receive, plain(msg)))
        self.bus.watch_alive(self._on_alive)
        self._bumped = False
        self._module_states: dict[str, str] = {}
        self._door_states: dict[str, str] = {}
        if self.guide is not None:
            self._serve_guide(self.guide)
        else:
            for name, handler in (
                ("request", self.courier.add_request),
                ("revise", self._revise),
                ("cancel", self._cancel),
            ):
                self.bus.serve(keys.srv(self.NAME, name), self._on_interpreter(handler))
            self.bus.serve(keys.srv(self.NAME, "tours"), lambda _a: [])
        self.bus.serve(keys.srv(self.NAME, "trace"), lambda _a: self.trace_log.replay())
        self.bus.serve(keys.srv(self.NAME, "fluents"), self._on_interpreter(lambda _a: self._fluent_values()))
        self.bus.serve(keys.srv(self.NAME, "requests"), self._on_interpreter(lambda _a: self._requests()))
        self.bus.serve(
            keys.srv(self.NAME, "plan"), self._on_interpreter(lambda _a: self.controller.plan_text())
        )
        self.bus.serve(
            keys.srv(self.NAME, "tasks"),
            self._on_interpreter(
                lambda _a: format_task_tree(self.controller.top) if self.controller.top else ""
            ),
        )
        self.bus.serve(keys.srv(self.NAME, "state"), self._on_interpreter(lambda _a: self._state()))
        register_doors(self.bus, self.NAME, self._door_belief)
        self._thread = threading.Thread(target=self._run_interpreter, name="rpl", daemon=True)
        self._thread.start()

    def _courier(self, description: dict[str, Any], clock_of_day: Callable[[str], float]) -> Courier:
        """The office courier, with its schedule debugger (PPSD in RUNTIME-PLAN's worker process)
        and its search planner."""
        self.planner = PlanningWorker(description)  # RUNTIME-PLAN's worker process (PPSD)
        searcher = PlaceSearch(self.km, str(description.get("name") or "a-wing"))  # §6.4.3
        threading.Thread(target=searcher.warm, name="search-warm-up", daemon=True).start()
        return Courier(
            self.ip,
            self.km,
            self.trace,
            clock_of_day,
            adaptive=bool(self.params["adaptive"]),
            journal=self.journal,
            # PPSD through RUNTIME-PLAN: the strategic method of the plan adaptors
            debugger=ScheduleDebugger(self.km, background=True) if self.params["strategic"] else None,
            searcher=searcher,
        )

    def _guide(self, name: str) -> Guide:
        """The museum's tour guide: the exhibits and their tour pairs from the map the map server
        serves (its description names it; the pairs are not in the description), the learned
        travel times in RHINO_DATA_DIR. `adaptive=false`: static tours (the baseline)."""
        try:
            satd = SatdMap.load(name)
        except MapError as exc:
            why = f"the guide needs the museum's exhibits and tour pairs: {exc}"
            raise SystemExit(f"src_agent: {why}") from None
        if not satd.exhibits:
            raise SystemExit(f"src_agent: map {name!r} has no exhibits: the guide role needs a museum map")
        return Guide(
            self.ip,
            self.km,
            satd.exhibits,
            satd.tour_pairs,
            self.trace,
            budget_s=float(self.params["tour_budget"]),
            adaptive=bool(self.params["adaptive"]),
            journal=self.journal.append,
        )

    def _serve_guide(self, guide: Guide) -> None:
        """The guide's services, and tours asked for by a press of a free button."""

        def tour(args: dict[str, Any]) -> dict[str, Any]:
            tid = guide.request_tour(
                topic=args.get("topic"),
                budget_s=args.get("budget_s"),
                source="request",
                requester=args.get("from"),
                exhibits=args.get("exhibits"),
                rehearsal=args.get("rehearsal", False),
            )
            return guide.tour(tid)

        self.bus.serve(keys.srv(self.NAME, "tour"), self._on_interpreter(tour))
        self.bus.serve(keys.srv(self.NAME, "tours"), self._on_interpreter(lambda _a: guide.tours()))
        cancel = self._on_interpreter(lambda a: guide.cancel_tour(_id(a)))
        self.bus.serve(keys.srv(self.NAME, "cancel"), cancel)
        self.bus.serve(keys.srv(self.NAME, "request"), self._on_interpreter(guide.add_request))
        self.bus.on(topics.PRESS, lambda msg, _k: self.ip.post(self._pressed, guide, msg.colour))

    def _pressed(self, guide: Guide, colour: str) -> None:
        tid = guide.button_pressed(colour)
        if tid is not None:
            self._publish_state()

    def _state(self) -> dict[str, Any]:
        state = {
            "idle": self.controller.idle() and not self._mail_waiting(),
            "parked": self.controller.parked,
            "t": self.ip.now,
            "mail_waiting": self._mail_waiting(),
            "role": self.role,
        }
        if self.guide is not None:
            state["tour"] = self.guide.current.id if self.guide.current is not None else None
        return state

    def _learned_navigation(self) -> LearnedNavigation | None:
        """The plan library's learned SRNPs for ROBOT-GOTO; a library that cannot be read is
        reported (log and trace, with its path) and the default plans run."""
        path = str(self.params["plans"])
        if path in ("", "none"):
            return None
        try:
            library = PlanLibrary.load(path)
        except PlanLibraryError as exc:
            log.error("%s: the default navigation plans run", exc)
            self.trace("plan-library-damaged", path=path, error=str(exc))
            return None
        if library.tasks():
            log.info("learned navigation plans for %s (%s)", ", ".join(library.tasks()), path)

        def robot_xy() -> tuple[float, float] | None:
            x, y = self.ip.fluents[ROBOT_X].value, self.ip.fluents[ROBOT_Y].value
            return None if x is None or y is None else (float(x), float(y))

        return LearnedNavigation(library, self.km, robot_xy)

    # ------------------------------------------------------------------ start-up
    def _map(self) -> dict[str, Any]:
        deadline = time.monotonic() + self.params["map_timeout"]
        while True:
            try:
                return plain(self.bus.last(topics.MAP, timeout=1.0))
            except Unavailable:
                if time.monotonic() > deadline:
                    raise SystemExit("src_agent: no map from the map server") from None
                time.sleep(0.2)  # start-up: waiting for the map server to come up

    def _report_damage(self) -> None:
        """What the journals could not give back is said in the log and the trace, never dropped silently."""
        for journal in (self.journal, self.trace_log):
            if journal.dropped:
                d = journal.dropped
                self.trace(
                    "journal-damaged",
                    file=journal.path.name,
                    records=d.records,
                    bytes=d.bytes,
                    quarantine=d.quarantine,
                )
        unfit = self.controller.dropped_records + self.dialogue.dropped_records
        if unfit:
            log.error("%d journal records did not fit and were skipped", unfit)
            self.trace(
                "journal-damaged",
                file=self.journal.path.name,
                records=unfit,
                reason="records that do not fit",
            )

    def heartbeat_via(self, beat: Callable[[], None]) -> None:
        """The heartbeat comes from the interpreter thread once it runs the plans: a dead or stuck
        interpreter stops it, and the HLI restarts the process."""
        if self._interpreting:
            self.ip.post(beat)
        elif self._thread.is_alive():  # still starting (waiting for the world's clock)
            beat()

    def _run_interpreter(self) -> None:
        """The plan interpreter's thread. Should it die (a bug), the process ends with an error; the
        HLI restarts it and the journal brings back what it was doing."""
        try:
            self._clock_synced.wait(10.0)
            self._interpreting = True
            self._run_top_level()
        except BaseException as exc:
            if self.state != "stopping":
                log.exception("the plan interpreter died")
                self.fail(f"the plan interpreter died: {exc!r}")
        finally:
            self._interpreting = False

    def _run_top_level(self) -> None:
        """Run the top-level plan; whenever it ends (it should not), report and start it anew after
        a back-off (requests and execution state live outside the plan, so nothing is lost)."""
        backoff = RestartBackoff(self.trace)
        top, started = self.controller.start(), self.ip.now
        while self.state != "stopping":
            stable = self.ip.call_at(
                started + STABLE_AFTER, lambda s=started: backoff.running(s, self.ip.now)
            )
            self.ip.run_until_complete(top)
            stable.cancel()
            if self.state == "stopping":
                return
            ended = f"failed: {top.failure}" if top.failure is not None else f"ended ({top.status})"
            self.ip.run_for(backoff.ended(f"top-level plan {ended}", started, self.ip.now))
            self._restarts += 1
            top, started = self.controller.start(), self.ip.now
            self.ip.fluents["NEW-REQUEST?"].set(True)
            self.ip.fluents["NEW-EMAIL?"].set(
                True
            )  # the NEW-EMAIL adaptor installs the open conversations again

    # ------------------------------------------------------------------ bus → interpreter
    def _on_tick(self) -> None:
        self._clock_synced.set()
        if abs(self.clock.speed - self.clock_rt.rate_hint) > 0.05 * self.clock_rt.rate_hint:
            self.clock_rt.set_rate(max(self.clock.speed, 1e-3))
        else:
            self.clock_rt.wake()
        t = self.clock.now()
        self.ip.post(
            self.report_progress, t
        )  # the interpreter thread's responsiveness is what the world waits for

    def _feed(self, msg: Any, key: str) -> None:
        if isinstance(msg, DoorState):
            self._door_belief(key, plain(msg))
        else:
            self.ip.post(self.table.apply, key, plain(msg))

    def _door_belief(self, key: str, data: dict[str, Any]) -> None:
        """A door's state from the door estimator (published, or its answer to the registration):
        evidence for the courier's door beliefs; its angle goes to DOOR-<room>-ANGLE."""
        self.ip.post(self._door, data["door"], data["state"], data["angle"])
        self.ip.post(self.table.apply, key, data)

    def _door(self, door: str, state: str, angle: float) -> None:
        if self._door_states.get(door) != state:
            self._door_states[door] = state
            self.trace(
                "door-detected",
                door=door,
                angle=round(math.degrees(angle), 1),
                open=state == "open",
                state=state,
            )
        self.controller.door_seen(door, state)

    def _on_modules(self, msg: ModuleStates, key: str) -> None:
        for name, info in msg.modules.items():
            state = info.state
            before = self._module_states.get(name)
            if state == before:
                continue
            self._module_states[name] = state
            if before is not None and (state == "up") != (before == "up"):
                kind = "module-up" if state == "up" else "module-down"
                self.ip.post(lambda k=kind, n=name, st=state: self.trace(k, module=n, state=st))
        self.ip.post(self.table.apply, key, plain(msg))

    def _on_alive(self, module: str, up: bool) -> None:
        """The email server (re)started: take the mail it still holds; the language server is back:
        interpret what waits."""
        if up and module == "email_server":
            fetch_unacked_mail(self.bus, lambda mail: self.ip.post(self.dialogue.receive, mail))
        elif up and module == "nl_server":
            self.ip.post(self.dialogue.retry)

    def _on_bumpers(self, msg: Bumpers, _key: str) -> None:
        bumped = any(msg.contacts)
        if bumped and not self._bumped:
            self.ip.post(lambda: self.trace("collision", t_sensor=msg.t))
        self._bumped = bumped

    def _on_interpreter(
        self, handler: Callable[[dict[str, Any]], Any]
    ) -> Callable[[dict[str, Any]], Deferred]:
        """A service whose handler runs on the interpreter thread (the courier's state lives there)."""

        def serve(args: dict[str, Any]) -> Deferred:
            pending = Deferred()

            def run() -> None:
                try:
                    result = handler(args)
                    pending.resolve(result.result() if hasattr(result, "result") else result)
                except ValueError as exc:
                    pending.reject(str(exc))
                except (KeyError, TypeError) as exc:  # every request gets an answer, a bad one says why
                    pending.reject(f"bad request: missing or ill-typed argument {exc}")
                except Exception as exc:
                    log.exception("service handler failed")
                    pending.reject(f"internal error: {exc}")
                self._publish_state()

            self.ip.post(run)
            return pending

        return serve

    def _revise(self, args: dict[str, Any]) -> Any:
        return self.courier.revise_request(_request_id(args), {k: v for k, v in args.items() if k != "id"})

    def _cancel(self, args: dict[str, Any]) -> Any:
        return self.courier.cancel_request(_request_id(args))

    # ------------------------------------------------------------------ interpreter → bus
    def trace(self, kind: str, **data: Any) -> None:
        """Record an event of the trace (runs on the interpreter thread)."""
        clean = {
            k: v for k, v in data.items() if isinstance(v, (str, int, float, bool, list, dict, type(None)))
        }
        event = {"t": round(self.ip.now, 3), "wall": time.time(), "kind": kind, **clean}
        self._events += 1
        self.trace_log.append(event)
        self.bus.send(topics.SRC_TRACE, SrcEvent(event["t"], event["wall"], kind, clean))
        if kind in (
            "plan-adaptation",
            "deliver",
            "pickup",
            "failure",
            "request-received",
            "parked",
            "request-cancelled",
            "door-detected",
            "door-belief-reset",
        ):
            self._publish_state()

    def _publish_state(self) -> None:
        c = self.controller
        views = [r.view() for r in c.requests.values()]
        self.bus.send(topics.SRC_REQUESTS, SrcRequests(views, c.idle(), c.door_beliefs()))
        self.bus.send(topics.SRC_PLAN, PlanText(c.plan_text()))

    def _mail_waiting(self) -> int:
        """Mails not yet handled, questions not yet answered, replies not yet sent: the dialogue is
        not idle."""
        d = self.dialogue
        return len(d.inbox) + sum(q.open for q in d.questions.values()) + self.mail.pending()

    def _requests(self) -> list[dict[str, Any]]:
        return [r.result() for r in self.controller.requests.values()]

    def _fluent_values(self) -> dict[str, Any]:
        return {
            name: v if isinstance(v, (str, int, float, bool, type(None))) else repr(v)
            for name, v in self.ip.fluents.snapshot().items()
        }

    def info(self) -> dict[str, Any]:
        return {
            "role": self.role,
            "requests": len(self.controller.requests),
            "idle": self.controller.idle(),
            "events": self._events,
            "top_level_restarts": self._restarts,
            "table_dropped": sum(self.table.dropped.values()),
            **({"tours": len(self.guide.tours())} if self.guide is not None else {}),
        }

    def teardown(self) -> None:
        self.ip.stop()
        self._thread.join(timeout=1.0)
        if self.planner is not None:
            self.planner.close()
        if self.guide is not None:
            self.guide.close()
        self.journal.close()
        self.trace_log.close()


def _id(args: dict[str, Any]) -> str:
    tid = args.get("id")
    if not isinstance(tid, str) or not tid:
        raise ValueError(f"needs 'id', the tour's id (a text such as 'tour-1'), got {tid!r}")
    return tid


def _request_id(args: dict[str, Any]) -> str:
    rid = args.get("id")
    if not isinstance(rid, str) or not rid:
        raise ValueError(f"needs 'id', the request's id (a text such as 'r1'), got {rid!r}")
    return rid
