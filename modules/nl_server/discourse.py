"""The sentences of one mail → the jobs it gives: what a TELL, a pronoun or a deadline belongs to.

People spread one job over several sentences:

    "Could you find my red letter? It is probably in A-120. I need it in 10 minutes."
    → (FIND (THE LETTER ...) (WITHIN (DURATION 10 MINUTES)) (PROBABILITY (IN ...) LIKELY))
    "The red letter is on the meeting table; please bring it to Michael."
    → (ACHIEVE (LOC (THE LETTER (COLOR RED) (ON (THE TABLE ...))) (THE LOC (AT ...))))
    "Where is my red letter? I think I left it on the meeting table."   → a FIND with that hint

A TELL of hints belongs to the search (or the question "where is ...?", which it turns into
one) of the same mail whose thing it can be about — "it", or a description of the same kind
and colour —, before or after it; a TELL naming one place ("is on the meeting table") says
where the item of a delivery lies when the delivery does not. A deadline said on its own ("I
need it by 3") is the deadline of the job it can be about; "find it" after a search ("I lost
my keys. Could you find them?") is that search. What fits nothing stays a sentence of its
own: the mail then has several parts, as before.
"""

from __future__ import annotations

from dataclasses import replace

from modules.nl_server.hints import TIME_LIMITS, Find, hint_parts
from modules.nl_server.semantics import LOCATION_PROPS
from modules.nl_server.terms import IT, Term, designator, kind_group, kind_of, props

JOBS = ("FIND", "ACHIEVE")


def combine(terms: list[Term]) -> list[Term]:
    """The terms of a mail's sentences (ANDs of a sentence's clauses unfolded), joined."""
    out: list[Term] = []
    for t in (x for s in terms for x in (s.args if s.head == "AND" else (s,)) if isinstance(x, Term)):
        if _is_statement(t):
            i = _taker(out, t)
            if i is None:
                out.append(t)
            else:
                out[i] = _with(out[i], t)
            continue
        searched = _last_search(out) if t.head == "FIND" and _item(t) == IT else None
        if searched is not None:
            out[searched] = _joined(out[searched], t)
            continue
        if t.head in JOBS or _is_where(t):
            told = [s for s in out if _is_statement(s) and _takes(t, s)]  # said before the job
            out = [s for s in out if not any(s is x for x in told)]
            for s in reversed(told):
                t = _with(t, s, before=True)
        out.append(t)
    return out


def _is_statement(t: Term) -> bool:
    """A TELL, or a deadline said on its own: something said of a job rather than a job."""
    return t.head == "TELL" or _revised_deadline(t)[1] is not None


def _revised_deadline(t: Term) -> tuple[Term | None, Term | None]:
    """(what, deadline) of a REVISE that only sets a deadline ("I need it by 3"), else Nones."""
    if t.head == "REVISE" and len(t.args) == 2:
        said, deadline = t.args
        if isinstance(said, Term) and isinstance(deadline, Term) and deadline.head in TIME_LIMITS:
            return said, deadline
    return None, None


def _item(job: Term) -> Term:
    """The item of a FIND, ACHIEVE or WHERE term."""
    first = job.args[0]
    assert isinstance(first, Term)
    if job.head == "ACHIEVE":
        item = first.args[0]
        assert isinstance(item, Term)
        return item
    return first


def _is_where(t: Term) -> bool:
    return t.head == "WHERE" and isinstance(t.args[0], Term) and kind_group(t.args[0]) == "item"


def _taker(out: list[Term], said: Term) -> int | None:
    """The index of the last job in `out` the statement belongs to."""
    return next((i for i in reversed(range(len(out))) if _takes(out[i], said)), None)


def _fits(item: Term, said: Term) -> bool:
    """Can `said` ('it', 'the letter') be about `item` ('my red letter')?"""
    if IT in (item, said):
        return True
    if kind_of(item) != kind_of(said):
        return False
    colours = {p for t in (item, said) for p in props(t) if p.head == "COLOR"}
    return len(colours) <= 1


def _located(item: Term) -> bool:
    return item != IT and any(p.head in LOCATION_PROPS for p in props(item))


def _one_place(tell: Term) -> Term | None:
    """The item's location property of a TELL that names one place it is in or on, else None."""
    hints = tell.args[1:]
    if len(hints) != 1 or not isinstance(hints[0], Term):
        return None
    relation, place, _ = hint_parts(hints[0])
    return Term(relation, (place,)) if relation in ("IN", "ON") else None


def _takes(job: Term, said: Term) -> bool:
    """Does the statement belong to the job (a search, a question where a thing is, a delivery)?"""
    if not (job.head in JOBS or _is_where(job)):
        return False
    subject = said.args[0]
    assert isinstance(subject, Term)
    item = _item(job)
    if not _fits(item, subject):
        return False
    if said.head == "REVISE":
        return job.head in JOBS
    if job.head == "ACHIEVE":  # (a place for "it" needs a description of it: from the job or the TELL)
        return not item == subject == IT and not _located(item) and _one_place(said) is not None
    return True


def _with(job: Term, said: Term, before: bool = False) -> Term:
    """The job with what the statement says: a deadline, hints of a search (`before` the job's
    own when said before it), where a delivery's item lies; its description for the job's 'it'."""
    subject = said.args[0]
    assert isinstance(subject, Term)
    item = _item(job)
    if item == IT and subject != IT:  # a search's item names no place: its hints do
        kept = [p for p in props(subject) if job.head == "ACHIEVE" or p.head not in LOCATION_PROPS]
        item = designator(kind_of(subject), *kept, det=subject.head)
        job = _with_item(job, item)
    if said.head == "REVISE":
        deadline = said.args[1]
        assert isinstance(deadline, Term)
        return _with_deadline(job, deadline)
    if job.head == "ACHIEVE":
        goal = job.args[0]
        assert isinstance(goal, Term)
        place = _one_place(said)
        assert place is not None
        located = designator(kind_of(item), *props(item), place, det=item.head)
        return Term("ACHIEVE", (Term("LOC", (located, *goal.args[1:])), *job.args[1:]))
    hints = tuple(h for h in said.args[1:] if isinstance(h, Term))
    if job.head == "WHERE":
        return Find(item, hints=hints).term()
    find = Find.of(job)
    return replace(find, hints=hints + find.hints if before else find.hints + hints).term()


def _last_search(out: list[Term]) -> int | None:
    return next((i for i in reversed(range(len(out))) if out[i].head == "FIND"), None)


def _joined(first: Term, again: Term) -> Term:
    """A search and a later "find it" with more to say (where to bring it, by when, hints)."""
    a, b = Find.of(first), Find.of(again)
    return Find(a.item, b.destination or a.destination, b.deadline or a.deadline, a.hints + b.hints).term()


def _with_item(job: Term, item: Term) -> Term:
    if job.head == "ACHIEVE":
        goal = job.args[0]
        assert isinstance(goal, Term)
        return Term("ACHIEVE", (Term("LOC", (item, *goal.args[1:])), *job.args[1:]))
    if job.head == "WHERE":
        return Term("WHERE", (item,))
    return replace(Find.of(job), item=item).term()


def _with_deadline(job: Term, deadline: Term) -> Term:
    if job.head == "FIND":
        return replace(Find.of(job), deadline=deadline).term()
    return Term("ACHIEVE", (job.args[0], deadline))
