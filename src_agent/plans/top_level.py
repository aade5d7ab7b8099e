"""The top-level plan of the office courier (Fig. 6.2).

    (top-level OfficeCourier
      (with-policy <stabilizers: relocalize when lost, reload the battery when low>
        (with-policy <plan adaptors: P-1 requests + P-2 scheduler, P-3 assumptions, CLOSED-DOOR-TACTICS>
          (in-parallel
            (named ACTIVE-PRIMARIES (plan <deliveries> <checks> PARK :order <schedule>))
            (named OPPORTUNISTIC-PRIMARIES (in-parallel <opportunities>))
            (wait-for SHUTDOWN?)))))

The stabilizers take WHEELS with a high priority: the active primary is interrupted, the
robot relocalizes or recharges, and the primary resumes. The robot is lost only when LOST?
holds for LOST_CONFIRM sim seconds: a single estimate with a second maximum (a person next to
the robot fits a look-alike pose for one scan) would otherwise cost a relocalization of
15-50 s; colli brakes on such an estimate anyway, and a kidnap keeps LOST? up.

The stabilizers wait while somebody hands an item over (BUTTONS held): a standing robot loses
nothing by being lost for a minute, but driving off would evaporate the wait for the button
press, and the person's answer would be lost while the item is already in the container. The
adaptors are primitives that revise the running plan (`revise_running` / `swap_named`): every
revision is in the trace.
"""

from __future__ import annotations

from src_agent.plans.delivery import check_door, delivery, opportunity
from src_agent.requests import Request
from src_agent.rpl import (
    Node,
    at_location,
    if_,
    named,
    par,
    plan,
    pm_call,
    prim,
    pursue,
    ref,
    seq,
    value_of,
    wait_for,
    wait_time,
    whenever,
    with_failure_handler,
    with_policy,
    with_valve,
)

RELOCALIZE_PRIORITY = 50
RECHARGE_PRIORITY = 40
LOST_CONFIRM = 1.0  # sim s that LOST? must hold before the robot relocalizes


def stabilizers() -> Node:
    lost = ref("LOST?") & ref("BUTTONS-FREE?")
    relocalize = whenever(
        lost,
        seq(
            pursue(wait_time(LOST_CONFIRM), wait_for(~lost)),
            if_(
                lost,
                with_valve(
                    "WHEELS",
                    seq(
                        prim("EVENT", "relocalize-start"),
                        _guarded("RELOCALIZE", pm_call("ACTIVE-LOCALIZE")),
                        prim("EVENT", "relocalize-end"),
                    ),
                    priority=RELOCALIZE_PRIORITY,
                ),
            ),
        ),
    )
    recharge = whenever(
        ref("BATTERY-LOW?") & ref("BUTTONS-FREE?"),
        with_valve(
            "WHEELS",
            seq(
                prim("EVENT", "battery-reload"),
                at_location("parking", wait_for(ref("BATTERY-FULL?"))),
                prim("EVENT", "battery-full"),
            ),
            priority=RECHARGE_PRIORITY,
        ),
    )
    return par(relocalize, recharge)


def _guarded(adaptor: str, body: Node) -> Node:
    """A plan adaptor that fails is reported; it never takes the controller down."""
    return with_failure_handler(body, prim("ADAPTOR-FAILED", adaptor, value_of(ref("FAILURE"))))


def adaptors() -> Node:
    return par(
        whenever(
            ref("NEW-REQUEST?"), _guarded("P-1", seq(wait_for(ref("BUTTONS-FREE?")), prim("P-1-REQUESTS")))
        ),
        whenever(ref("DOOR-BELIEF-CHANGED?"), _guarded("P-3", prim("P-3-ASSUMPTIONS"))),
        whenever(ref("CLOSED-DOOR"), _guarded("CLOSED-DOOR-TACTICS", prim("CLOSED-DOOR-TACTICS"))),
    )


def active_primaries(
    schedule: list[str], requests: list[Request], waiting: list[tuple[Request, str, float]]
) -> Node:
    """The deliveries, the final door checks of waiting opportunities (after their remaining
    patience) and parking, ordered."""
    steps = [delivery(r) for r in requests] + [check_door(r, room, wait) for r, room, wait in waiting]
    park = named("PARK", at_location("parking", prim("PARKED")))
    chain = schedule + [f"CHECK-{r.id}" for r, _, _ in waiting] + ["PARK"]
    return plan(*steps, park, order=list(zip(chain, chain[1:])))


def opportunistic_primaries(waiting: list[tuple[Request, str, float]]) -> Node:
    return par(*[opportunity(r, room) for r, room, _ in waiting])


def office_courier(active: Node, opportunistic: Node) -> Node:
    return with_policy(
        stabilizers(),
        with_policy(
            adaptors(),
            par(
                named("ACTIVE-PRIMARIES", active),
                named("OPPORTUNISTIC-PRIMARIES", opportunistic),
                wait_for(ref("SHUTDOWN?")),
            ),
        ),
    )
