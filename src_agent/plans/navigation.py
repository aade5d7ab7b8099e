"""ACHIEVE(LOC(ROBOT, place)): the courier's interruptible, embeddable navigation plan.

It drives with the ROBOT-GOTO process module (colli's goto action) under a policy that switches
the travel mode whenever the robot's estimated position enters a doorway, the hallway or an
office (the fluent networks of Fig. 2.11/3.9). Navigation survives the restart of a module it
needs (colli, planner, localization, a sensor server): the failure is caught, the plan waits
until the modules are back and drives on. A destination that cannot be reached because its
door is believed closed is reported (CLOSED-DOOR) and the plan blocks until a plan adaptor
revises it away — the failure is not propagated blindly (CLOSED-DOOR-TACTICS, §3.4.2).
"""

from __future__ import annotations

from functools import lru_cache

from src_agent.rpl import (
    Node,
    fail,
    fcall,
    if_,
    n_times,
    not_,
    par,
    pm_call,
    prim,
    ref,
    seq,
    set_fluent,
    value_of,
    wait_for,
    wait_time,
    whenever,
    with_failure_handler,
    with_local_fluents,
    with_policy,
)

TRANSIENT = (
    ":server-lost",
    ":module-down",
    ":unavailable",
    ":superseded",
    ":bumper",
    ":blocked",
    ":localization-lost",
)
MAX_TRIES = 12
BLOCKED_WAIT = 24 * 3600.0  # the plan waits this long for a revision before it fails


def _set_mode(mode: str) -> Node:
    # colli may be restarting: a mode it missed does not stop the robot (its own default is
    # the mode by position), so a refused or unanswered request is only noted
    return with_failure_handler(
        pm_call("SET-TRAVEL-MODE", mode=mode), prim("NAV-TROUBLE", mode, value_of(ref("FAILURE")))
    )


@lru_cache(maxsize=512)  # plans are immutable data: one tree per arguments, shared
def travel_mode_policy() -> Node:
    return par(
        whenever(ref("IN-DOORWAY?"), _set_mode("doorway")),
        whenever(ref("IN-HALLWAY?"), _set_mode("hallway")),
        whenever(ref("IN-OFFICE?"), _set_mode("office")),
    )


@lru_cache(maxsize=512)  # plans are immutable data: one tree per arguments, shared
def achieve_loc(loc: str, relocalize_first: bool = False) -> Node:
    """`relocalize_first`: a destination the planner finds unreachable though no door to it is
    believed closed makes the robot relocalize (globally) once and try again before the plan
    fails — for a map whose places are all reachable by construction (the museum: the tour
    guide), where that verdict means the robot is not where it believes (a relocalization among
    visitors that converged on a wrong pose left the guide retrying an "unreachable" central
    area for ever). The courier's offices close their doors, so it keeps failing at once."""
    done, relocalized = "arrived?", "relocalized?"
    drive = seq(pm_call("ROBOT-GOTO", place=loc), set_fluent(done, True))
    retry = seq(
        prim("NAV-TROUBLE", loc, value_of(ref("FAILURE"))), wait_for(ref("NAV-MODULES-UP?")), wait_time(1.0)
    )
    unreachable = fail(":unreachable", place=loc)
    if relocalize_first:
        unreachable = if_(
            ref(relocalized),
            unreachable,
            seq(
                set_fluent(relocalized, True),
                prim("EVENT", "relocalize-start", reason="unreachable", place=loc),
                with_failure_handler(
                    pm_call("ACTIVE-LOCALIZE"), prim("NAV-TROUBLE", loc, value_of(ref("FAILURE")))
                ),
                prim("EVENT", "relocalize-end"),
            ),
        )
    closed = if_(
        fcall("BELIEVED-CLOSED?", loc),
        seq(prim("REPORT-CLOSED-DOOR", loc), wait_time(BLOCKED_WAIT), fail(":door-closed", place=loc)),
        unreachable,
    )
    return with_local_fluents(
        [(done, False), (relocalized, False)] if relocalize_first else [(done, False)],
        with_policy(
            travel_mode_policy(),
            seq(
                prim("NAV-GOAL", loc),
                n_times(
                    MAX_TRIES,
                    with_failure_handler(
                        with_failure_handler(drive, retry, catch=TRANSIENT), closed, catch=":unreachable"
                    ),
                    until=ref(done),
                ),
                if_(not_(ref(done)), fail(":navigation-failed", place=loc)),
            ),
        ),
    )


def achieve_loc_relocalizing(loc: str) -> Node:
    """ACHIEVE-LOC on a map whose places are all reachable: `achieve_loc(loc, relocalize_first=True)`."""
    return achieve_loc(loc, relocalize_first=True)
