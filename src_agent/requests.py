"""Delivery requests and their life: what the courier was asked, and what became of it.

A request names an item (a designator: an id and what is known of its colour and kind), where
it lies (`at`, furniture; for a search, the places to look at instead), where it should go
(`to`), an optional deadline (sim seconds) and the sender. Its status follows SCENARIOS.md:
pending → delivered | failed | rejected (and cancelled); `phase` says where the courier is with
it (to-be-acquired, loaded, delivered — the execution state of its restartable plan) and
`mode` whether it is an active or an opportunistic primary.
"""

from __future__ import annotations

import re
from dataclasses import asdict, dataclass, field
from typing import Any

from tcx.messages import RequestView

COLOURS = ("red", "yellow", "green", "blue")
KINDS = ("letter", "book", "parcel", "folder")


@dataclass
class Request:
    id: str
    item: str
    to: str
    at: str | None = None
    deadline: float | None = None
    sender: str | None = None
    source: str = "request"  # request | mail
    text: str | None = None  # the mail's words, for a request given by mail
    mail: str | None = None  # the id of that mail (what makes a re-announced mail no second request)
    address: str | None = None  # where replies about the request go
    term: str | None = None  # the reading accepted (Lisp text): what the robot's replies quote
    colour: str | None = None
    kind: str | None = None
    status: str = "pending"  # pending | delivered | failed | rejected | cancelled
    mode: str = "active"  # active | opportunity
    waiting_for: str | None = None  # the door an opportunity waits for
    waiting_since: float = 0.0
    reason: str | None = None
    received_at: float = 0.0
    picked_up_at: float | None = None
    delivered_at: float | None = None
    attempts: dict[str, int] = field(default_factory=dict)
    # A search (§6.4.3: "find my red letter"): `at` is unknown; `search` lists the places still
    # to look at, in the search plan's order, `hints` what the sender said, `searched` where
    # the robot has looked, `views` the alternative viewpoints of each place (Fig. 6.14). None:
    # an ordinary delivery.
    search: list[str] | None = None
    hints: list[dict[str, Any]] = field(default_factory=list)
    searched: list[str] = field(default_factory=list)
    views: dict[str, list[str]] = field(default_factory=dict)  # a place → where else to look at it from

    @property
    def ended(self) -> bool:
        return self.status != "pending"

    def view(self) -> RequestView:
        """The request as the SRC publishes it (`rhino/src_agent/requests`)."""
        return RequestView(
            id=self.id,
            item=self.item,
            to=self.to,
            status=self.status,
            source=self.source,
            at=self.at,
            sender=self.sender,
            text=self.text,
            deadline=self.deadline,
            reason=self.reason,
            picked_up_at=self.picked_up_at,
            delivered_at=self.delivered_at,
        )

    def result(self) -> dict[str, Any]:
        """The request as `rhino run --json` reports it."""
        d = asdict(self)
        return {
            k: d[k]
            for k in ("id", "source", "item", "to", "status", "reason", "picked_up_at", "delivered_at")
        } | {"from": self.sender, "text": self.text, "deadline": self.deadline, "at": self.at}


def designator(
    item: str, colour: str | None = None, kind: str | None = None
) -> tuple[str | None, str | None]:
    """Colour and kind of an item id like 'red-letter' when they are not given explicitly."""
    words = re.split(r"[-_ ]", item.lower())
    colour = colour or next((w for w in words if w in COLOURS), None)
    kind = kind or next((w for w in words if w in KINDS), None)
    return colour, kind


def parse_request(
    args: dict[str, Any], rid: str, now: float, clock_of_day: callable | None = None
) -> Request:
    """Validate a request from the bus (`srv/request`); errors name the argument."""
    for key in ("item", "to"):
        if not isinstance(args.get(key), str) or not args[key]:
            raise ValueError(f"request needs '{key}' (a name), got {args.get(key)!r}")
    unknown = set(args) - {
        "item",
        "to",
        "at",
        "before",
        "deadline",
        "from",
        "id",
        "colour",
        "color",
        "kind",
        "text",
        "source",
        "mail",
        "address",
        "term",
        "search",
        "hints",
    }
    if unknown:
        raise ValueError(f"unknown request fields {sorted(unknown)}")
    deadline = args.get("deadline")
    if deadline is not None and not isinstance(deadline, (int, float)):
        raise ValueError("deadline must be sim seconds (a number); use 'before' for a time of day")
    if args.get("before") is not None:
        if clock_of_day is None:
            raise ValueError("'before' needs the scenario clock; give 'deadline' in sim seconds")
        deadline = clock_of_day(str(args["before"]))
    colour, kind = designator(args["item"], args.get("colour") or args.get("color"), args.get("kind"))
    return Request(
        id=str(args.get("id") or rid),
        item=args["item"],
        to=args["to"],
        at=args.get("at"),
        deadline=None if deadline is None else float(deadline),
        sender=args.get("from"),
        source=str(args.get("source", "request")),
        text=args.get("text"),
        mail=args.get("mail"),
        address=args.get("address"),
        term=args.get("term"),
        colour=colour,
        kind=kind,
        received_at=now,
        search=_places(args.get("search"), "search"),
        hints=list(args.get("hints") or []),
    )


def _places(value: Any, what: str) -> list[str] | None:
    if value is None:
        return None
    if not isinstance(value, list) or not all(isinstance(p, str) and p for p in value):
        raise ValueError(f"{what} must be a list of place names, got {value!r}")
    return list(value)
