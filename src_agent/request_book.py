"""The courier's book of requests: what it was asked, what became of it, on record in the journal.

Every change of a request goes through here and into the journal (`transition`: the records
of one state transition commit together; whoever listens to request changes — the mail
replies — hears of them after the commit). A request ends in exactly one way, `end(rid,
status, reason)`: delivered, failed, cancelled or rejected, once. Ids come from the journal's
counter, so an id handed out is never handed out again, whatever became of its request.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import asdict
from typing import Any, Protocol

from src_agent.requests import Request, parse_request

Listener = Callable[[Request], None]
ENDINGS = ("delivered", "failed", "cancelled", "rejected")


class RecordLog(Protocol):
    """Where the courier keeps its records: `src_agent.journal.Journal` (durable) or `MemoryJournal`."""

    def append(self, record: dict[str, Any]) -> None: ...
    def atomic(self) -> Any: ...
    def next_value(self, counter: str) -> int: ...
    def raise_counter(self, counter: str, at_least: int) -> None: ...


class RequestBook:
    def __init__(
        self,
        journal: RecordLog,
        known_place: Callable[[str], bool],
        clock_of_day: Callable[[str], float] | None = None,
    ) -> None:
        self.journal, self.known_place, self.clock_of_day = journal, known_place, clock_of_day
        self.requests: dict[str, Request] = {}
        self.on_saved: list[Listener] = []  # told of every change of a request (mail replies)
        self.dropped_records = 0  # journal records `recover` could not take back
        self._depth = 0
        self._changed: dict[str, Request] = {}

    # ------------------------------------------------------------------ the record
    @contextmanager
    def transition(self) -> Iterator[None]:
        """One state transition: its journal records commit together or, after a crash, not at
        all ("delivered" and the request's final record); listeners hear of the changes after
        the commit, so a completion mail is never said for a delivery a crash could still undo."""
        self._depth += 1
        try:
            with self.journal.atomic():
                yield
        finally:
            self._depth -= 1
            if not self._depth:
                changed, self._changed = list(self._changed.values()), {}
                for r in changed:
                    for listener in self.on_saved:
                        listener(r)

    def save(self, r: Request) -> None:
        with self.transition():
            self.journal.append({"type": "request", "request": asdict(r)})
            self._changed[r.id] = r

    def recover(self, records: list[dict[str, Any]]) -> None:
        """Take back the requests of a journal; a record that does not fit is counted and skipped."""
        for rec in records:
            if rec.get("type") != "request":
                continue
            try:
                r = Request(**rec["request"])
                if not isinstance(r.id, str) or not isinstance(r.status, str):
                    raise TypeError("a request needs a text id and status")
                self.requests[r.id] = r
            except (KeyError, TypeError, ValueError, AttributeError):
                self.dropped_records += 1
        numbered = [int(i[1:]) for i in self.requests if i[1:].isdigit()]
        self.journal.raise_counter("request", max(numbered, default=0))

    # ------------------------------------------------------------------ the life of a request
    def new_id(self) -> str:
        """A request id never handed out before (the journal's counter outlives restarts)."""
        while (rid := f"r{self.journal.next_value('request')}") in self.requests:
            continue
        return rid

    def add(self, args: dict[str, Any], now: float) -> Request:
        """A new request from `args` (srv/request, a mail): pending, or rejected with the reason."""
        with self.transition():
            r = parse_request(args, self.new_id(), now, self.clock_of_day)
            if r.id in self.requests:
                raise ValueError(f"request id {r.id!r} exists; use revise")
            for place in (r.to, r.at, *(r.search or [])):
                if place is not None and not self.known_place(place):
                    r.status, r.reason = "rejected", f"unknown place {place!r}"
            if r.at is None and r.search is None and r.status == "pending":
                r.status, r.reason = "rejected", "where the item is was not said"
            if r.search is not None and (r.kind != "letter" or not r.colour) and r.status == "pending":
                r.status, r.reason = "rejected", "the robot can search only for letters of a known colour"
            self.requests[r.id] = r
            self.save(r)
            return r

    def add_rejected(self, args: dict[str, Any], reason: str, now: float) -> Request:
        """A job that could not be understood or cannot be done: on record, never scheduled."""
        with self.transition():
            r = parse_request({"item": "?", "to": "?", **args}, self.new_id(), now, self.clock_of_day)
            r.status, r.reason = "rejected", reason
            self.requests[r.id] = r
            self.save(r)
            return r

    def revise(self, rid: str, changes: dict[str, Any]) -> Request:
        r = self.get(rid)
        if r.ended:
            raise ValueError(f"request {rid} has ended ({r.status})")
        for key in ("to", "at"):
            if key in changes:
                if not self.known_place(changes[key]):
                    raise ValueError(f"unknown place {changes[key]!r}")
                setattr(r, key, changes[key])
        if "deadline" in changes:
            r.deadline = None if changes["deadline"] is None else float(changes["deadline"])
        if "before" in changes and self.clock_of_day is not None:
            r.deadline = self.clock_of_day(str(changes["before"]))
        self.save(r)
        return r

    def end(
        self, rid: str, status: str, reason: str | None = None, even_if_ended: bool = False, **fields: Any
    ) -> bool:
        """End request `rid` with `status` (and set `fields`, e.g. delivered_at); False if it had
        ended already (nothing changes then) — but for `even_if_ended`: a letter the person took
        is delivered, whatever was said of its request meanwhile."""
        if status not in ENDINGS:
            raise ValueError(f"a request ends {', '.join(ENDINGS)}, not {status!r}")
        r = self.get(rid)
        if r.ended and not even_if_ended:
            return False
        r.status, r.reason = status, reason
        for name, value in fields.items():
            setattr(r, name, value)
        self.save(r)
        return True

    def get(self, rid: str) -> Request:
        if rid not in self.requests:
            raise ValueError(f"no request {rid!r}")
        return self.requests[rid]

    def pending(self) -> list[Request]:
        return [r for r in self.requests.values() if not r.ended]
