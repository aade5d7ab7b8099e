"""`rhino run SCENARIO [--speed K] [--json]`: run a scenario headless to its end, report.

The harness plays the people and the operator of the scenario: it starts the system with the
scenario's world, hands the SRC the `request:` events when the world fires them (saying where
the item lies, as the person asking would), sends the `mail:` events as real mail through the
SMTP stub (a `reply: true` mail answers the robot's last mail to its sender, quoting it, as a
mail client's reply does), injects `kill:` faults, waits for the end
condition (the SRC idle — every request ended, robot parked — with no request still to come;
or `max_time`), collects the SRC's requests and trace, the world's ground truth and the HLI's
restart counts, stops everything, and prints the result of SCENARIOS.md (JSON with `--json`,
otherwise a table). Progress goes to stderr.
"""

from __future__ import annotations

import json
import signal
import sys
import threading
import time
from typing import Any

from rhino_cli import launch
from rhino_cli.client import BusClient
from tcx import keys, topics
from tcx.bus import Unavailable
from tcx.messages import Clock, Reply, SrcEvent, Truth, WorldEvent
from tcx.schema import plain

POLL = 0.5  # wall s between end-condition checks (the harness, not the robot)
UP_TIMEOUT = 60.0  # wall s for every module to come up: a loaded machine starts slowly
WORLD_LOG_KINDS = (
    "heard",
    "item-moved",
    "collision",
    "kidnap",
)  # world events the report keeps, with the true pose
HAND_OVER_TRIES = (
    60  # a request the SRC did not answer (killed, restarting) is offered again each wall second
)


def _say(msg: str) -> None:
    print(msg, file=sys.stderr, flush=True)


class Harness:
    def __init__(self, scenario: Any, client: BusClient) -> None:
        self.scenario, self.bus = scenario, client.bus
        self.items_at = {i.id: i.at for i in scenario.items}
        self.pending_inputs = sum(
            1
            for e in scenario.events
            if e.kind in ("request", "mail", "tour") and type(e.trigger).__name__ == "AtTime"
        )
        self.truth: dict[str, Any] = {}
        self.truth_log: list[dict[str, Any]] = []
        self.clock: Clock | None = None
        self.errors: list[str] = []
        self.mail_seen: list[dict[str, Any]] = []  # the robot's mail as it goes out (for replies)
        self.world_log: list[
            dict[str, Any]
        ] = []  # ground truth of what happened to the robot (for the report)
        self.lock = threading.Lock()
        self.bus.on(topics.WORLD_EVENTS, self._on_world_event)
        self.bus.on(topics.WORLD_TRUTH, self._on_truth)
        self.bus.on(topics.CLOCK, lambda m, _k: setattr(self, "clock", m), latest=True)
        self.bus.on(topics.SRC_TRACE, self._on_trace)
        self.seen: set[int] = set()
        fired = self.bus.call(
            keys.srv("world", "external_events"), {}, timeout=3.0
        )  # those fired before we listened
        for entry in fired.data or []:
            self.bus.loop.post(
                lambda e=entry: self._on_world_event(WorldEvent(e["t"], f"scenario-{e['kind']}", e), "")
            )

    def _on_truth(self, msg: Truth, _key: str) -> None:
        with self.lock:
            self.truth = msg.data
            self.truth_log.append({"t": msg.t, "items": dict(msg.data.get("items", {}))})

    def _on_trace(self, ev: SrcEvent, _key: str) -> None:
        if ev.kind == "mail-sent":
            with self.lock:
                self.mail_seen.append(dict(ev.data))
            _say(f"  t={ev.t:7.1f}  mail to {ev.data.get('to')}: {str(ev.data.get('body'))[:140]}")
        if ev.kind in (
            "pickup",
            "deliver",
            "failure",
            "opportunity",
            "opportunity-taken",
            "plan-adaptation",
            "door-detected",
            "module-down",
            "module-up",
            "relocalize-start",
        ):
            _say(
                f"  t={ev.t:7.1f}"
                f"  {ev.kind:18s} {json.dumps({k: v for k, v in ev.data.items() if k != 'order'})[:110]}"
            )

    def _on_world_event(self, ev: WorldEvent, _key: str) -> None:
        d = ev.data
        if ev.kind in WORLD_LOG_KINDS:
            with self.lock:
                where = {"robot_pose": self.truth.get("pose"), "robot_room": self.truth.get("room")}
                self.world_log.append(
                    {
                        "t": round(ev.t, 2),
                        "kind": ev.kind,
                        **where,
                        **{k: v for k, v in d.items() if k not in ("t", "kind")},
                    }
                )
        if not ev.kind.startswith("scenario-") or d.get("index") in self.seen:
            return
        self.seen.add(d.get("index"))
        if ev.kind == "scenario-request":
            args = {
                "item": d["item"],
                "to": d["to"],
                "at": self.items_at.get(d["item"]),
                "from": d.get("sender"),
                "deadline": d.get("deadline"),
            }
            self._hand_over({k: v for k, v in args.items() if v is not None})
        elif ev.kind == "scenario-tour":
            args = {k: d[k] for k in ("topic", "budget_s", "exhibits") if d.get(k) is not None}
            if d.get("rehearsal"):
                args["rehearsal"] = True
            self.bus.call_async(
                keys.srv("src_agent", "tour"), args, lambda r: self._toured(args, r), timeout=5.0
            )
        elif ev.kind == "scenario-kill":
            _say(f"  t={ev.t:7.1f}  fault injection: kill {d['module']}")
            threading.Thread(target=launch.kill, args=(d["module"],), daemon=True).start()
        elif ev.kind == "scenario-mail":
            counted = d.get("trigger", {}).get("type") == "AtTime"
            threading.Thread(
                target=self._mail, args=(ev.t, d, counted), daemon=True
            ).start()  # SMTP off the bus loop

    def _mail(self, t: float, d: dict[str, Any], counted: bool) -> None:
        from maildrop import SendError, compose, send, smtp_port

        subject, body, in_reply_to = d.get("subject") or "", d["body"], ""
        if d.get("reply"):
            last = self._last_mail_to(d["sender"])
            if last is not None:
                subject = subject or (
                    last["subject"] if last["subject"].lower().startswith("re:") else f"Re: {last['subject']}"
                )
                in_reply_to = last["message_id"]
                body += "\n\n> " + "\n> ".join(last["body"].splitlines())
        try:
            send(compose(d["sender"], d["to"], subject, body, in_reply_to), "127.0.0.1", smtp_port())
            _say(f"  t={t:7.1f}  mail from {d['sender']}: {d['body'][:90]}")
        except (SendError, ValueError) as exc:
            self.errors.append(f"mail from {d['sender']} not delivered: {exc}")
        if counted:
            self.pending_inputs = max(0, self.pending_inputs - 1)

    def _last_mail_to(self, address: str, wait: float = 10.0) -> dict[str, Any] | None:
        """The robot's newest mail to `address`; the event that triggers a reply may come just
        before the mail leaves."""
        t0 = time.monotonic()
        while True:
            with self.lock:
                last = next(
                    (m for m in reversed(self.mail_seen) if str(m.get("to", "")).lower() == address.lower()),
                    None,
                )
            if last is not None or time.monotonic() - t0 > wait:
                return last
            time.sleep(0.2)  # the harness thread of one scenario mail, not the robot

    def _hand_over(self, args: dict[str, Any], tries: int = 0) -> None:
        self.bus.call_async(
            keys.srv("src_agent", "request"), args, lambda r: self._requested(args, r, tries), timeout=5.0
        )

    def _taken(self, args: dict[str, Any], listing: Reply | None, tries: int) -> None:
        """After no answer: the SRC may have journaled the request just before it died; ask it
        again only if its request list (once it is back) does not hold it."""
        if listing is None or not listing.ok:
            self._requested(args, None, tries)
        elif any(r["item"] == args["item"] and r["to"] == args["to"] for r in listing.data):
            self.pending_inputs = max(0, self.pending_inputs - 1)
        else:
            self._hand_over(args, tries + 1)

    def _requested(self, args: dict[str, Any], reply: Reply | None, tries: int = 0) -> None:
        if (
            reply is None and tries < HAND_OVER_TRIES
        ):  # the SRC is down (a fault): the person asks again when it is back
            self.bus.loop.call_later(
                1.0,
                lambda: self.bus.call_async(
                    keys.srv("src_agent", "requests"),
                    {},
                    lambda r: self._taken(args, r, tries + 1),
                    timeout=3.0,
                ),
            )
            return
        self.pending_inputs = max(0, self.pending_inputs - 1)
        if reply is None or not reply.ok:
            self.errors.append(
                f"request {args} not accepted: {reply.error if reply else 'src_agent unavailable'}"
            )
        else:
            _say(f"  request {reply.data['id']}: {args['item']} from {args.get('at')} to {args['to']}")

    def _toured(self, args: dict[str, Any], reply: Reply | None) -> None:
        self.pending_inputs = max(0, self.pending_inputs - 1)
        if reply is None or not reply.ok:
            self.errors.append(
                f"tour {args} not accepted: {reply.error if reply else 'src_agent unavailable'}"
            )
        else:
            _say(f"  tour {reply.data['id']}: {args or 'any topic'}")

    def sim_time(self) -> float:
        return self.clock.t if self.clock else 0.0

    def src(self, name: str, default: Any = None) -> Any:
        try:
            reply = self.bus.call(keys.srv("src_agent", name), {}, timeout=3.0)
            return reply.data if reply.ok else default
        except Unavailable:
            return default

    def wait_for_end(self, wall_limit: float) -> str:
        end = self.scenario.end
        t0 = time.monotonic()
        while time.monotonic() - t0 < wall_limit:
            t = self.sim_time()
            if t >= end.max_time:
                return "max-time"
            if end.when == "idle" and t > 1.0 and self.pending_inputs == 0:
                state = self.src("state", {})
                if state.get("idle"):
                    return "idle"
            time.sleep(POLL)
        return "wall-timeout"


def _stop_on_sigterm() -> None:
    """SIGTERM (a campaign's worker stopping the run) ends the run like Ctrl-C: its system is
    taken down by the `finally` below, not left to the keeper."""

    def stop(_sig: int, _frame: Any) -> None:
        raise SystemExit(128 + signal.SIGTERM)

    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGTERM, stop)


def run(
    path: str,
    speed: float | None,
    as_json: bool,
    seed: int | None,
    inproc: bool,
    result: dict[str, Any] | None = None,
    secure: bool = False,
) -> int:
    """Run the scenario and print its result; `result`, if given, is filled with it too (for a
    caller that goes on with it once the system is down: `--report`); `secure`: on the secure
    bus (`rhino up --secure`)."""
    from world.scenario import ScenarioError, load_scenario

    try:
        scenario = load_scenario(path)  # on its own map: `launch.up` starts the system on it too
    except (ScenarioError, OSError) as exc:
        _say(f"rhino run: {exc}")
        return 2
    speed = speed or scenario.speed
    _stop_on_sigterm()
    wall0 = time.monotonic()
    result = {} if result is None else result
    result.update(
        {
            "scenario": scenario.name,
            "ok": False,
            "error": None,
            "speed": speed,
            "seed": seed or scenario.seed,
        }
    )
    try:
        started = launch.up(speed, path, seed, inproc, timeout=UP_TIMEOUT, secure=secure)
    except BaseException:  # SIGTERM or Ctrl-C while it starts: nothing is left running
        launch.down()
        raise
    if started == 2:  # refused before anything started (its reason is on stderr)
        result["error"] = "the system was not started (see above)"
        return _finish(result, as_json, 2)
    if started != 0:
        launch.down()
        result["error"] = "the system did not start (see the run directory's logs)"
        return _finish(result, as_json, 1)
    try:
        with BusClient("rhino-run") as client:
            h = Harness(scenario, client)
            reason = h.wait_for_end(wall_limit=scenario.end.max_time / max(speed * 0.2, 0.5) + 120.0)
            _say(f"end: {reason} at t={h.sim_time():.1f}")
            requests = h.src("requests", None)
            events = h.src("trace", None)
            tours = h.src("tours", [])  # the tour guide's (book §6.2); [] for the courier
            modules = (
                plain(client.bus.last(topics.MODULES).modules)
                if "hli" in client.bus.alive_modules(0.3)
                else {}
            )
            world = client.bus.call(keys.srv("world", "info"), {}).data
            truth = h.truth
            truth_log = h.truth_log
            world_log = list(h.world_log)
    finally:
        launch.down()
    wall = time.monotonic() - wall0
    if requests is None:
        result["error"] = "the SRC did not answer at the end"
        return _finish(result, as_json, 1)
    result.update(
        {
            "ok": reason != "wall-timeout",
            "error": None if reason != "wall-timeout" else "the run did not end in time",
            "end": reason,
            "sim_time": round(world["t"], 1),
            "wall_time": round(wall, 1),
            "achieved_speed": round(world["t"] / max(wall, 1e-6), 2),
            "requests": requests,
            "events": events,
            "tours": tours,
            "mail_out": [
                {k: e.get(k) for k in ("t", "to", "subject", "body")}
                for e in events or []
                if e["kind"] == "mail-sent"
            ],
            "harness_errors": h.errors,
            "world_log": world_log,
            "robot": {
                "distance": truth.get("distance"),
                "collisions": truth.get("collisions"),
                "final_pose": truth.get("pose"),
            },
            "modules": {
                "restarts": {n: m["restarts"] for n, m in modules.items() if m.get("restarts")},
                "down_seconds": {n: m["down_seconds"] for n, m in modules.items() if m.get("down_seconds")},
            },
            "items": truth.get("items", {}),
            "same_colour_letters_on_board": _same_colour_on_board(truth_log, scenario),
        }
    )
    return _finish(result, as_json, 0 if result["ok"] else 1)


def _same_colour_on_board(log: list[dict[str, Any]], scenario: Any) -> int:
    """Ground-truth snapshots in which two letters of one colour were in the robot together."""
    colour = {i.id: i.color for i in scenario.items if i.kind == "letter"}
    bad = 0
    for snap in log:
        on = [colour[i] for i, at in snap["items"].items() if at == "robot" and i in colour]
        bad += len(on) != len(set(on))
    return bad


def _t(value: float | None) -> str:
    return "-" if value is None else f"{value:.1f}"


def _finish(result: dict[str, Any], as_json: bool, code: int) -> int:
    if as_json:
        print(json.dumps(result, indent=2))
        return code
    from rich.console import Console
    from rich.table import Table

    console = Console()
    if result.get("error"):
        console.print(f"[red]{result['error']}[/red]")
    table = Table(
        title=f"{result['scenario']}: {result.get('end', '?')} after {result.get('sim_time', 0)} sim s "
        f"({result.get('wall_time', 0)} s wall, x{result.get('achieved_speed', 0)})"
    )
    for col in ("request", "item", "from", "to", "status", "picked up", "delivered", "reason"):
        table.add_column(col)
    for r in result.get("requests") or []:
        table.add_row(
            r["id"],
            r["item"],
            str(r.get("at")),
            r["to"],
            r["status"],
            _t(r["picked_up_at"]),
            _t(r["delivered_at"]),
            r["reason"] or "",
        )
    console.print(table)
    for r in result.get("requests") or []:
        if r.get("source") == "mail":
            console.print(f'  {r["id"]} by mail from {r.get("from")}: "{r.get("text")}"', markup=False)
    key = [
        e
        for e in result.get("events") or []
        if e["kind"] in ("pickup", "deliver", "failure", "opportunity", "opportunity-taken")
    ]
    timeline = [(e["t"], f"{e['kind']:17s} {e.get('request') or ''} {e.get('reason') or ''}") for e in key]
    timeline += [
        (m["t"], f"{'mail to ' + m['to']:17s} ({m['subject']}): {m['body']}")
        for m in result.get("mail_out") or []
    ]
    for t, line in sorted(timeline, key=lambda x: x[0]):
        console.print(f"  t={t:7.1f}  {line}", markup=False)
    robot = result.get("robot", {})
    console.print(
        f"robot: {robot.get('distance')} m driven, "
        f"{robot.get('collisions')} collisions; items: {result.get('items')}"
    )
    return code
