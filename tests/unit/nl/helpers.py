"""Shared by the language tests: the A-wing's map objects, one interpreter, term shorthands."""

from __future__ import annotations

from maps.satd import SatdMap
from modules.nl_server.interpreter import Interpreter, Mail
from modules.nl_server.terms import Term

OBJECTS = list(SatdMap.load().objects())
INTERP = Interpreter(OBJECTS)
MORNING = "Fri, 24 Oct 1997 10:03:57"  # deadlines like "before 12:30" are still ahead
BOOK_DATE = "Fri, 24 Oct 1997 12:03:57"  # the date of the book's mail (Fig. 3.3)


def P(name: str) -> str:
    return f"(THE PERSON (NAME {name.upper()}))"


def ROOM(number: str) -> str:
    return f"(THE ROOM (NUMBER {number}))"


def FN(function: str) -> str:
    return f"(THE ROOM (FUNCTION {function}))"


LIBRARY = FN("LIBRARY")
ROBOT = "(THE ROBOT (NAME RHINO))"


def mail(sender: str, body: str, date: str = MORNING, in_reply_to: str = "") -> Mail:
    return Mail(f"{sender}@a-wing.local", "Delivery", body, date, "<m@a-wing.local>", in_reply_to)


def T(text: str) -> Term:
    return Term.read(text)
