"""Mail as KQML speech acts (book §3.1.2, step 1; Fig. 3.3).

The performative says what a mail is for — a request, a query, information, a reply to the
robot's question, an acknowledgement — independently of its content, so the dialogue plans
can say which answers are valid and when one is due. The sender, receiver and time come
from the mail's header.

A search request is written as the book writes it (§6.4.3): the REQUEST names what to find and
by when, and each hint is a TELL of its own with the probability worked out for it —

    (REQUEST ... :CONTENT (FIND (THE LETTER (COLOR RED))) :DEADLINE (WITHIN (DURATION 10 MINUTES)))
    (TELL ... :CONTENT (PROBABILITY (NEXT-TO (THE DESK (OWNER (THE PERSON (NAME MICHAEL))))) 0.6))
"""

from __future__ import annotations

import email.utils
import re
from dataclasses import dataclass
from datetime import datetime
from typing import Any

from modules.nl_server.hints import Find, p_symbol, probabilities
from modules.nl_server.terms import Arg, Term, Text, is_designator, party

PERFORMATIVES = ("REQUEST", "QUERY", "INFORM", "REPLY", "ACKNOWLEDGE", "UNKNOWN")
_BY_HEAD = {
    "ACHIEVE": "REQUEST",
    "FIND": "REQUEST",
    "CANCEL": "REQUEST",
    "REVISE": "REQUEST",
    "TOUR": "REQUEST",
    "WHERE": "QUERY",
    "WHETHER": "QUERY",
    "STATUS": "QUERY",
    "OR": "QUERY",
    "HOLDS": "INFORM",
    "TELL": "INFORM",
    "COMMIT": "INFORM",
    "FAILED": "INFORM",
    "CHOOSE": "REPLY",
    "YES": "REPLY",
    "NO": "REPLY",
    "OK": "ACKNOWLEDGE",
}
_PRECEDENCE = ("REQUEST", "QUERY", "REPLY", "INFORM", "ACKNOWLEDGE", "UNKNOWN")


@dataclass
class SpeechAct:
    performative: str
    sender: str  # person name ('wolfram'), or the robot's
    receiver: str
    time: str  # ISO 8601 of the mail's date ('' if it had none)
    content: Term | None
    subject: str = ""
    address: str = ""  # the sender's mail address
    reply_with: str = ""  # the mail's Message-ID: what an answer names as its :IN-REPLY-TO
    in_reply_to: str = ""

    def to_term(self, robot: str = "rhino") -> Term:
        """(REQUEST :SENDER (THE PERSON (NAME WOLFRAM)) :RECEIVER (THE ROBOT (NAME RHINO))
        :TIME ... :CONTENT ...); a search's hints are its `tells`."""
        fields = self._header(robot)
        for key, value in (
            (":SUBJECT", self.subject),
            (":REPLY-WITH", self.reply_with),
            (":IN-REPLY-TO", self.in_reply_to),
        ):
            if value:
                fields += [key, Text(value)]
        if self.content is not None and self.content.head == "FIND":
            find = Find.of(self.content)
            fields += [":CONTENT", Find(find.item, find.destination).term()]
            fields += [":DEADLINE", find.deadline] if find.deadline is not None else []
        elif self.content is not None:
            fields += [":CONTENT", self.content]
        return Term(self.performative, tuple(fields))

    def tells(self, robot: str = "rhino") -> list[Term]:
        """One (TELL ... :CONTENT (PROBABILITY <place> <p>)) for each hint of a search request."""
        if self.content is None or self.content.head not in ("FIND", "TELL"):
            return []
        hints = [h for h in self.content.args if isinstance(h, Term) and h.head == "PROBABILITY"]
        shares, _ = probabilities(hints)
        return [
            Term("TELL", (*self._header(robot), ":CONTENT", Term("PROBABILITY", (h.args[0], p_symbol(p)))))
            for h, p in zip(hints, shares)
        ]

    def _header(self, robot: str) -> list[Arg]:
        return [
            ":SENDER",
            party(self.sender, robot),
            ":RECEIVER",
            party(self.receiver, robot),
            ":TIME",
            Term("THE", ("TIME-INSTANT", Term("DATE", (Text(self.time),)))),
        ]

    def to_dict(self, robot: str = "rhino") -> dict[str, Any]:
        return {
            "performative": self.performative,
            "sender": self.sender,
            "receiver": self.receiver,
            "time": self.time,
            "subject": self.subject,
            "address": self.address,
            "reply_with": self.reply_with,
            "in_reply_to": self.in_reply_to,
            "term": str(self.to_term(robot)),
            "tells": [str(t) for t in self.tells(robot)],
        }


def performative(content: Term | None, replying: bool = False) -> str:
    """What the mail does. A request that answers the robot's question (`replying`) is a REPLY."""
    if content is None:
        return "UNKNOWN"
    if content.head == "AND":
        acts = [performative(t, replying) for t in content.args if isinstance(t, Term)]
        return min(acts, key=_PRECEDENCE.index) if acts else "UNKNOWN"
    if content.head == "ACHIEVE" and replying:
        return "REPLY"
    if is_designator(content):
        return "REPLY"
    return _BY_HEAD.get(content.head, "UNKNOWN")


def person_of_address(address: str) -> str:
    """'Hanno Peters <hanno+tcx@a-wing.local>' → 'hanno' (the name the map knows people by)."""
    addr = email.utils.parseaddr(address)[1] or address
    local = addr.split("@", 1)[0].split("+", 1)[0].lower()
    return re.sub(r"[^a-z0-9._-]", "", local) or "anonymous"


def mail_date(value: str) -> datetime | None:
    if not value:
        return None
    try:
        return email.utils.parsedate_to_datetime(value)
    except (TypeError, ValueError, IndexError, OverflowError):
        try:
            return datetime.fromisoformat(value)
        except ValueError:
            return None
