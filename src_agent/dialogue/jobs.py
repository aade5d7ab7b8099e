"""From a resolved reading of a mail to a courier job the plans can carry out.

The language server resolves the reference objects (where the item lies, where it goes) to
map objects; the courier needs places with approach poses (furniture) and an item designator.
A room as the destination means the desk of the one person working there ("to the library" →
the librarian's desk), or the room's only desk or table (A-120, Michael's and Dieter's, needs
saying which); a person means their desk. The item is
named by its designator, `<colour>-<kind>` ("yellow-book"): the robot has no other name for a
thing it has never seen.
"""

from __future__ import annotations

from datetime import datetime, timedelta
from typing import Any

from src_agent.knowledge import MapKnowledge

COURIER_DAY = datetime(1997, 10, 24)  # the date of the book's mail (Fig. 3.3): mail times are read on it


class Calendar:
    """Sim seconds ↔ dates: what the mail's times ('before 12:30', 'for 45 minutes') mean in sim time."""

    def __init__(self, clock_seconds_at_zero: float) -> None:
        self.origin = COURIER_DAY + timedelta(seconds=clock_seconds_at_zero)

    def date(self, t: float) -> datetime:
        return self.origin + timedelta(seconds=t)

    def iso(self, t: float) -> str:
        return self.date(t).isoformat(timespec="seconds")

    def sim_time(self, iso: str) -> float:
        when = datetime.fromisoformat(iso).replace(tzinfo=None)
        return (when - self.origin).total_seconds()

    def clock(self, t: float) -> str:
        return self.date(t).strftime("%H:%M")


class JobError(ValueError):
    """The reading names no job the courier can do; the text says why (it goes to the sender)."""


def item_designator(term: Any) -> tuple[str | None, str | None]:
    """Colour and kind of an item description in term data: ['THE', 'BOOK', ['COLOR', 'YELLOW'], ...]."""
    if (
        not isinstance(term, list)
        or len(term) < 2
        or term[0] not in ("THE", "A")
        or not isinstance(term[1], str)
    ):
        return None, None
    colour = next(
        (
            p[1].lower()
            for p in term[2:]
            if isinstance(p, list) and len(p) == 2 and p[0] == "COLOR" and isinstance(p[1], str)
        ),
        None,
    )
    return colour, term[1].lower()


def item_id(colour: str | None, kind: str | None) -> str:
    return "-".join(w for w in (colour, kind) if w) or "item"


def place_of(ref: str | None, km: MapKnowledge) -> str | None:
    """A map object of the reading → a place the robot can drive to and hand things over at."""
    if ref is None:
        return None
    if ref in km.places:
        return ref
    if ref in km.people:
        return str(km.people[ref]["desk"])
    room = km.rooms.get(ref)
    if room is None:
        raise JobError(f"I cannot go to {ref}")
    desks = [
        o
        for o in km.objects
        if o.get("room") == ref and o["category"] in ("desk", "table") and o["name"] in km.places
    ]
    owned = [o for o in desks if o.get("owner") in (room.get("occupants") or [])]
    for choice in (owned, desks):
        if len(choice) == 1:
            return str(choice[0]["name"])
    raise JobError(f"please tell me where in room {ref} it should go")


def request_args(reading: dict[str, Any], km: MapKnowledge, calendar: Calendar) -> dict[str, Any]:
    """The courier request of an ACHIEVE (LOC item destination) reading; `JobError` if there is none."""
    data = reading.get("data")
    if not (
        isinstance(data, list)
        and len(data) >= 2
        and data[0] == "ACHIEVE"
        and isinstance(data[1], list)
        and len(data[1]) == 3
        and data[1][0] == "LOC"
    ):
        raise JobError("I can only deliver things: say what to bring from where to where")
    colour, kind = item_designator(data[1][1])
    if kind is None or kind == "one":
        raise JobError("please say what I should deliver (a letter, a book, ...)")
    refs = reading.get("refs") or {}
    at = place_of(refs.get("source"), km)
    to = place_of(refs.get("destination") or refs.get("person"), km)
    if to is None:
        raise JobError("please say where it should go")
    if at is None:
        raise JobError(f"please say where the {' '.join(w for w in (colour, kind) if w)} is")
    args: dict[str, Any] = {
        "item": item_id(colour, kind),
        "to": to,
        "at": at,
        "kind": kind,
        "term": reading.get("term"),
    }
    if colour:
        args["colour"] = colour
    deadline = (reading.get("times") or {}).get("deadline")
    if deadline:
        args["deadline"] = calendar.sim_time(deadline)
    return args


def matches(request: Any, designator: Any) -> bool:
    """Does the item description of a cancellation or revision ('the green book', 'it') fit the request?"""
    if designator == ["IT"]:
        return True
    colour, kind = item_designator(designator)
    return (kind in (None, "one") or request.kind == kind) and (colour is None or request.colour == colour)


ROLE_NAMES = ("librarian",)  # people the office names by their job ("the librarian's desk")


def place_text(name: str, km: MapKnowledge) -> str:
    """A place in the robot's mail: "Michael's desk", "the librarian's desk", "the meeting table"."""
    o = next((o for o in km.objects if o["name"] == name), None)
    if o is None or not o.get("owner"):
        return "the " + name.replace("-", " ")
    owner = str(o["owner"])
    return f"{'the ' + owner if owner in ROLE_NAMES else owner.capitalize()}'s {o['category']}"


def item_text(r: Any) -> str:
    return "the " + (" ".join(w for w in (r.colour, r.kind) if w) or str(r.item).replace("-", " "))


def sender_person(sender: str, km: MapKnowledge) -> str | None:
    """The person of the office a mail address belongs to ('wolfram@a-wing.local' → wolfram)."""
    name = sender.split("@", 1)[0].strip().lower()
    return name if name in km.people else None


def find_args(job: dict[str, Any], sender: str, km: MapKnowledge, calendar: Calendar) -> dict[str, Any]:
    """The courier request of a search reading's job (`kind: find`, book §6.4.3), without the
    search plan (the courier orders the places); `JobError` says why there is none.

    The robot finds letters by their colour (the Recipe letter-colour operator), so it can
    search for a letter of a colour; the found letter goes where the job says, else to the
    sender's desk ("find my red letter" — the sender wants it)."""
    colour, kind = item_designator(job.get("item"))
    if kind != "letter" or colour is None:
        what = " ".join(w for w in (colour, kind) if w and w != "one")
        raise JobError(
            "I can only search for letters of a colour (my camera tells letters by their colour), "
            + (f"not for the {what}" if what else "and you did not say which")
        )
    hints = job.get("hints")
    if not isinstance(hints, list) or not hints:
        raise JobError(f"please tell me where the {colour} letter might be")
    person = sender_person(sender, km)
    to = place_of(job.get("deliver_to"), km) or (place_of(person, km) if person else None)
    if to is None:
        raise JobError(f"please say where the {colour} letter should go when I have found it")
    args: dict[str, Any] = {
        "item": item_id(colour, kind),
        "to": to,
        "kind": kind,
        "colour": colour,
        "hints": [dict(h) for h in hints],
    }
    if job.get("deadline"):
        args["deadline"] = calendar.sim_time(str(job["deadline"]))
    return args
