"""SEARCH-FOR(item): the robot looks for a letter at the places of a search plan (book §6.4.3).

The search plan (an order of places — desks and tables a letter can lie on — made from the
sender's hints by `src_agent.search`) becomes a sequence of looks: drive to the place, look at
its top with the camera (CHECK-LETTER-COLOUR through Recipe: the robot sees the letter, it is
never told where it is), and if a letter of the colour is there, found: it is loaded there and
the request goes on as a delivery. Each look is guarded:

* a place whose door the robot believes closed is not driven to (the search goes on elsewhere);
  when the robot meets the closed door on its way, CLOSED-DOOR-TACTICS takes the room out of the
  search and plans the rest anew (Fig. 6.15) — the plan is swapped, not patched;
* a place it cannot reach (blocked, unreachable) is looked at from its alternative viewpoints
  (beside or behind the piece), and skipped and noted when none can be reached (Fig. 6.14);
* every look is reported (SEARCHED), so a plan swapped in after a revision skips the places
  already looked at: the execution state is the request's `searched` list.

When no place is left and nothing was found, the search fails with :not-found and the sender is
told where the robot looked.
"""

from __future__ import annotations

from functools import lru_cache

from src_agent.plans.loading import load_item
from src_agent.rpl import (
    Node,
    at_location,
    exec_state,
    fail,
    fcall,
    if_,
    named,
    no_op,
    not_,
    prim,
    ref,
    seq,
    set_state,
    value_of,
    with_failure_handler,
    with_local_fluents,
)
from src_agent.vision.plans import check_letter

BLOCKED = (":unreachable", ":navigation-failed", ":blocked")  # another viewpoint may do
SKIPPED = (":door-closed", *BLOCKED)


def look_at(rid: str, item: str, what: str, colour: str, place: str, views: tuple[str, ...] = ()) -> Node:
    """One step of the search: look at `place` for the `colour` letter — from its approach, or
    when that cannot be reached from the alternative viewpoints `views` (Fig. 6.14) —; load it
    there if seen."""
    verdict = "search-verdict"
    state = exec_state(rid, "to-be-acquired")
    look = with_local_fluents(
        [(verdict, None)],
        seq(
            with_failure_handler(check_letter(place, colour, verdict), no_op()),
            prim("SEARCHED", rid, place, value_of(ref(verdict))),
            if_(
                ref(verdict).eq("expected"),
                seq(
                    prim("FOUND", rid, place),
                    load_item(rid, item, what, None, place),
                    set_state(rid, "loaded"),
                    prim("PICKED-UP", rid),
                ),
            ),
        ),
    )
    return if_(
        state.eq("to-be-acquired"),
        if_(
            not_(fcall("BELIEVED-CLOSED?", place)),
            with_failure_handler(
                _from_viewpoints(rid, place, (place, *views), look),
                prim("SEARCH-SKIPPED", rid, place, value_of(ref("FAILURE"))),
                catch=SKIPPED,
            ),
            prim("SEARCH-SKIPPED", rid, place, "door believed closed"),
        ),
    )


def _from_viewpoints(rid: str, place: str, points: tuple[str, ...], look: Node) -> Node:
    """`look` at the first of `points` that can be reached; the failure of the last goes on."""
    node = at_location(points[-1], look)
    for point in reversed(points[:-1]):
        node = with_failure_handler(
            at_location(point, look),
            seq(prim("EVENT", "search-viewpoint-blocked", request=rid, place=place, viewpoint=point), node),
            catch=BLOCKED,
        )
    return node


@lru_cache(maxsize=512)  # plans are immutable data: one tree per arguments, shared
def search_for(
    rid: str, item: str, what: str, colour: str, places: tuple[tuple[str, tuple[str, ...]], ...]
) -> Node:
    """PICKUP of a request whose item must be found first: the looks in order (each place with
    its alternative viewpoints), then :not-found."""
    state = exec_state(rid, "to-be-acquired")
    return named(
        f"SEARCH-FOR-{rid}",
        seq(
            *(look_at(rid, item, what, colour, p, views) for p, views in places),
            if_(state.eq("to-be-acquired"), fail(":not-found", request=rid)),
        ),
    )
