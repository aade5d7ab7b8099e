"""Search requests and what people know about where a thing is (book §6.4.3).

    "Could you find my red letter? It is probably in A-120, next to Michael's desk, or in A-111."
    (FIND (THE LETTER (COLOR RED) (OWNER (THE PERSON (NAME WOLFRAM))))
          (PROBABILITY (NEXT-TO (THE DESK (OWNER (THE PERSON (NAME MICHAEL))) (IN (THE ROOM (NUMBER A-120)))))
                       LIKELY)
          (PROBABILITY (IN (THE ROOM (NUMBER A-111)))))

A hint is `(PROBABILITY (<relation> <place>) [<strength>])`: the relation IN, ON, NEXT-TO or
IN-FRONT-OF, the place a room or a piece of furniture, and the strength what the writer said —
a hedge word's class (CERTAIN, LIKELY, POSSIBLE), a percentage they gave (80), or nothing.
The term keeps the words' meaning, not numbers, so that the robot's acknowledgement says what
the sender said and parses back into the same term; `probabilities` turns the strengths of all
hints of a mail into the book's numbers at once, because what an unhedged "or in A-111" is
worth depends on what the other hints leave.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from modules.nl_server.terms import Arg, Term, TermError

# How sure a hedge word makes a place (docs/mail.md has the table of words).
HEDGES = {"CERTAIN": 0.9, "LIKELY": 0.6, "POSSIBLE": 0.3}
# A place said without a hedge ("it is on my desk", "in A-120 or A-111"): together such places
# get this share of the probability the other hints leave (the rest: somewhere else).
UNHEDGED_SHARE = 0.8
RELATIONS = ("IN", "ON", "NEXT-TO", "IN-FRONT-OF")
TIME_LIMITS = ("BEFORE", "WITHIN")


def hint(relation: str, place: Term, strength: Arg | None = None) -> Term:
    return Term("PROBABILITY", (Term(relation, (place,)), *(() if strength is None else (strength,))))


def hint_parts(h: Term) -> tuple[str, Term, Arg | None]:
    """(relation, place, strength) of a PROBABILITY term."""
    where = h.args[0] if h.args else None
    if not isinstance(where, Term) or not where.args or not isinstance(where.args[0], Term):
        raise TermError(f"a hint is (PROBABILITY (<relation> <place>) [<strength>]), not {h}")
    return where.head, where.args[0], h.args[1] if len(h.args) > 1 else None


@dataclass(frozen=True)
class Find:
    """The parts of a FIND term: what to look for, where to bring it, by when, where to look."""

    item: Term
    destination: Term | None = None  # (THE LOC ...): "... and bring it to me"
    deadline: Term | None = None  # (BEFORE (TIME ...)) or (WITHIN (DURATION ...))
    hints: tuple[Term, ...] = ()

    def term(self) -> Term:
        """`(FIND item [(DESTINATION loc)] [deadline] hint...)`: one canonical order, so equal
        requests are equal terms however the sentence ordered them."""
        dest = (Term("DESTINATION", (self.destination,)),) if self.destination is not None else ()
        deadline = (self.deadline,) if self.deadline is not None else ()
        return Term("FIND", (self.item, *dest, *deadline, *self.hints))

    @staticmethod
    def of(t: Term) -> Find:
        args = [a for a in t.args if isinstance(a, Term)]
        dest = next((a.args[0] for a in args if a.head == "DESTINATION"), None)
        return Find(
            args[0],
            dest if isinstance(dest, Term) else None,
            next((a for a in args if a.head in TIME_LIMITS), None),
            tuple(a for a in args if a.head == "PROBABILITY"),
        )


def tell(subject: Term, hints: Sequence[Term]) -> Term:
    """`(TELL subject hint...)`: a sentence about where a thing (or 'it') may be."""
    return Term("TELL", (subject, *hints))


def probabilities(hints: Sequence[Term]) -> tuple[list[float], str]:
    """The probability of each hint, and why the hints contradict each other ('' if they do not).

    Percentages are taken as given; they must not add up to more than 100 %. Hedged places get
    their hedge's value, scaled down together when they would not fit beside the percentages;
    unhedged places share UNHEDGED_SHARE of what is left: "in A-120 or A-111" is 0.4 each (the
    book's example), "probably in A-120 or in A-111" 0.6 and 0.32."""
    strengths = [hint_parts(h)[2] for h in hints]
    stated = sum(s / 100 for s in strengths if isinstance(s, int))
    hedged = sum(HEDGES.get(str(s), 0.0) for s in strengths)
    unhedged = sum(1 for s in strengths if not isinstance(s, int) and str(s) not in HEDGES)
    room = max(0.0, 1.0 - stated)
    scale = min(1.0, room / hedged) if hedged else 1.0
    rest = max(0.0, room - hedged * scale) * UNHEDGED_SHARE / max(1, unhedged)
    values = [
        s / 100 if isinstance(s, int) else HEDGES[str(s)] * scale if str(s) in HEDGES else rest
        for s in strengths
    ]
    error = ""
    if stated > 1.0 + 1e-9:
        error = f"the probabilities you gave add up to {round(stated * 100)} %"
    return [round(v, 3) for v in values], error


def p_symbol(p: float) -> str:
    """0.6 → '0.6', the way the book writes a probability in a term."""
    return f"{p:.3f}".rstrip("0").rstrip(".") if p else "0"
