"""The restartable delivery plan (§3.3.2): pick-up and put-down as at-location subplans.

Its execution state (to-be-acquired → loaded → delivered) lives in the interpreter's state
store under the request id, not in the interpreter's stack, so a delivery plan swapped in
after a revision, or re-activated after an interruption, skips what is already done.
"""

from __future__ import annotations

from functools import lru_cache

from src_agent.plans.loading import load_item, unload_item
from src_agent.plans.search import search_for
from src_agent.requests import Request
from src_agent.rpl import (
    Node,
    at_location,
    exec_state,
    fcall,
    if_,
    named,
    prim,
    ref,
    seq,
    set_state,
    value_of,
    wait_for,
    wait_time,
    with_failure_handler,
    with_valve,
)


def describe(r: Request) -> str:
    words = [w for w in (r.colour, r.kind) if w]
    return "the " + (" ".join(words) if words else r.item.replace("-", " "))


def delivery(r: Request) -> Node:
    """The delivery of one request; its failure fails the request, never the whole tour.
    A plan is data made only from these fields of the request: the scheduler rebuilds the
    tour at every revision (and a projection at every projected one), so one tree per
    request is built and shared."""
    search = (
        tuple((p, tuple(r.views.get(p, ()))) for p in r.search)
        if r.at is None and r.search is not None
        else None
    )
    return _delivery(r.id, r.item, r.at, r.to, r.colour, r.kind, describe(r), search)


@lru_cache(maxsize=1024)
def _delivery(
    d: str,
    item: str,
    at: str | None,
    to: str,
    colour: str | None,
    kind: str | None,
    what: str,
    search: tuple[tuple[str, tuple[str, ...]], ...] | None = None,
) -> Node:
    """A search request (`search`: the places still to look at, each with its alternative
    viewpoints) finds the item first: its pick-up is the search (`src_agent.plans.search`)."""
    state = exec_state(d, "to-be-acquired")
    if search is not None:
        acquire = search_for(d, item, what, colour or "", search)
    else:
        acquire = at_location(
            at,
            seq(
                load_item(d, item, what, colour if kind == "letter" else None, at),
                set_state(d, "loaded"),
                prim("PICKED-UP", d),
            ),
        )
    pickup = named(f"PICKUP-{d}", if_(state.eq("to-be-acquired"), acquire))
    putdown = named(
        f"PUTDOWN-{d}",
        if_(
            state.eq("loaded"),
            at_location(
                to,
                seq(unload_item(d, item, what, to), set_state(d, "delivered"), prim("DELIVERED", d)),
            ),
        ),
    )
    return named(
        d,
        with_failure_handler(
            if_(state.ne("delivered"), seq(pickup, putdown)),
            prim("DELIVERY-FAILED", d, value_of(ref("FAILURE"))),
        ),
    )


def check_door(r: Request, room: str, wait: float) -> Node:
    """When nothing else is left: wait out `wait` more seconds of patience at the parking
    position (driving there passes doors: an opportunity may be taken on the way), then pass by
    the door the opportunity waits for once more, and give the delivery up if it stays closed."""
    return named(
        f"CHECK-{r.id}",
        seq(
            at_location("parking", wait_time(wait)),
            at_location(f"door-{room}", wait_time(3.0)),
            prim("GIVE-UP-IF-WAITING", r.id),
        ),
    )


def opportunity(r: Request, room: str) -> Node:
    """The opportunistic primary CLOSED-DOOR-TACTICS installs: wait for open(room) — and for
    MAY-LOAD?: not while an exclusive partner is on board, nor, for a letter that may have the
    colour of one on board, while schedule debugging decides — then take WHEELS."""
    return named(
        f"OPPORTUNITY-{r.id}",
        seq(
            wait_for(fcall("DOOR-OPEN?", room) & ref("BUTTONS-FREE?") & fcall("MAY-LOAD?", r.id)),
            prim("OPPORTUNITY-TAKEN", r.id, room),
            with_valve("WHEELS", delivery(r), priority=10),
        ),
    )
