"""The top-level plan of the office courier (Fig. 6.2).

    (top-level OfficeCourier
      (with-policy <stabilizers: relocalize when lost, reload the battery when low>
        (with-plan-adaptor P-1 NEW-REQUEST? :tactical (P-1-REQUESTS) :strategic (PPSD)
                           :when BUTTONS-FREE?
          (with-plan-adaptor P-3 DOOR-BELIEF-CHANGED? :tactical (P-3-ASSUMPTIONS) :strategic (PPSD)
            (with-plan-adaptor CLOSED-DOOR-TACTICS CLOSED-DOOR :tactical (CLOSED-DOOR-TACTICS)
                               :strategic (PPSD)
              (with-plan-adaptor OPPORTUNITY OPPORTUNITY-TAKEN? :strategic (PPSD)
                (with-plan-adaptor RUNTIME-PLAN BETTER-PLAN? :tactical (SWAP-BEST-PLAN)
                  (in-parallel
                    (named ACTIVE-PRIMARIES (plan <deliveries> <checks> PARK :order <schedule>))
                    (named OPPORTUNISTIC-PRIMARIES (in-parallel <opportunities>))
                    (wait-for SHUTDOWN?)))))))))

P-1's tactical method installs plans for the current requests, scheduled by P-2's rule
UNSCHEDULED-PLAN (a fast heuristic schedule); the strategic method PPSD debugs that schedule by
projection and may overwrite it (book §3.4, §6.1.2). P-3 monitors the doors the schedule
assumes open; CLOSED-DOOR-TACTICS turns a delivery that met a closed door into an opportunity
(Fig. 3.15); a taken opportunity calls for the strategic check of Fig. 1.3. PPSD in the
background is the process module RUNTIME-PLAN (§3.1.3); the better plan it finds is swapped in
when it pulses BETTER-PLAN?.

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

from functools import lru_cache

from src_agent.plans.delivery import check_door, delivery, opportunity
from src_agent.requests import Request
from src_agent.rpl import (
    Node,
    at_location,
    derived_plan,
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
    with_plan_adaptor,
    with_policy,
    with_valve,
)

RELOCALIZE_PRIORITY = 50
RECHARGE_PRIORITY = 40
LOST_CONFIRM = 1.0  # sim s that LOST? must hold before the robot relocalizes


@lru_cache(maxsize=1)  # plans are immutable data: one tree, shared by every controller
def stabilizers() -> Node:
    return par(relocalization(), recharging("parking"))


def relocalization(on_start: tuple[Node, ...] = (), on_end: tuple[Node, ...] = ()) -> Node:
    """Relocalize when lost (for LOST_CONFIRM s, nobody handing an item over): take WHEELS,
    localize actively. `on_start`/`on_end`: steps of a controller of its own around it (the tour
    guide tells its visitors and notes the interruption); none for the courier."""
    lost = ref("LOST?") & ref("BUTTONS-FREE?")
    return whenever(
        lost,
        seq(
            pursue(wait_time(LOST_CONFIRM), wait_for(~lost)),
            if_(
                lost,
                with_valve(
                    "WHEELS",
                    seq(
                        prim("EVENT", "relocalize-start"),
                        *on_start,
                        _guarded("RELOCALIZE", pm_call("ACTIVE-LOCALIZE")),
                        prim("EVENT", "relocalize-end"),
                        *on_end,
                    ),
                    priority=RELOCALIZE_PRIORITY,
                ),
            ),
        ),
    )


def recharging(place: str, on_start: tuple[Node, ...] = ()) -> Node:
    """Reload the battery when it is low: take WHEELS, wait at `place` (the courier's parking
    position, the museum's charger) until it is full. `on_start`: as for `relocalization`."""
    return whenever(
        ref("BATTERY-LOW?") & ref("BUTTONS-FREE?"),
        with_valve(
            "WHEELS",
            seq(
                prim("EVENT", "battery-reload"),
                *on_start,
                at_location(place, wait_for(ref("BATTERY-FULL?"))),
                prim("EVENT", "battery-full"),
            ),
            priority=RECHARGE_PRIORITY,
        ),
    )


def _guarded(adaptor: str, body: Node) -> Node:
    """A plan adaptor that fails is reported; it never takes the controller down."""
    return with_failure_handler(body, prim("ADAPTOR-FAILED", adaptor, value_of(ref("FAILURE"))))


def with_courier_adaptors(primaries: Node) -> Node:
    """The courier's static plan adaptors around its primaries (innermost first)."""
    plan_ = with_plan_adaptor("RUNTIME-PLAN", ref("BETTER-PLAN?"), primaries, tactical=["SWAP-BEST-PLAN"])
    plan_ = with_plan_adaptor("OPPORTUNITY", ref("OPPORTUNITY-TAKEN?"), plan_, strategic=["PPSD"])
    plan_ = with_plan_adaptor(
        "CLOSED-DOOR-TACTICS",
        ref("CLOSED-DOOR"),
        plan_,
        tactical=["CLOSED-DOOR-TACTICS"],
        strategic=["PPSD"],
    )
    plan_ = with_plan_adaptor(
        "P-3", ref("DOOR-BELIEF-CHANGED?"), plan_, tactical=["P-3-ASSUMPTIONS"], strategic=["PPSD"]
    )
    return with_plan_adaptor(
        "P-1",
        ref("NEW-REQUEST?"),
        plan_,
        tactical=["P-1-REQUESTS"],
        strategic=["PPSD"],
        when=ref("BUTTONS-FREE?"),
    )


def active_primaries(
    schedule: list[str], requests: list[Request], waiting: list[tuple[Request, str, float]]
) -> Node:
    """The deliveries, the final door checks of waiting opportunities (after their remaining
    patience) and parking, ordered."""
    if not (schedule or requests or waiting):
        return _idle_primaries()  # every controller starts with it
    steps = [delivery(r) for r in requests] + [check_door(r, room, wait) for r, room, wait in waiting]
    chain = schedule + [f"CHECK-{r.id}" for r, _, _ in waiting] + ["PARK"]
    return plan(*steps, _park(), order=list(zip(chain, chain[1:])))


@lru_cache(maxsize=1)  # plans are immutable data: one tree per arguments, shared
def _park() -> Node:
    return named("PARK", at_location("parking", prim("PARKED")))


@lru_cache(maxsize=1)
def _idle_primaries() -> Node:
    return plan(_park(), order=[])


def opportunistic_primaries(waiting: list[tuple[Request, str, float]]) -> Node:
    if not waiting:
        return _no_opportunities()
    return par(*[opportunity(r, room) for r, room, _ in waiting])


@lru_cache(maxsize=1)
def _no_opportunities() -> Node:
    return par()


def office_courier(active: Node, opportunistic: Node) -> Node:
    """Built once per primaries (`derived_plan`): every controller starts with the same."""
    return derived_plan(
        "office-courier", (active, opportunistic), lambda: _office_courier(active, opportunistic)
    )


def _office_courier(active: Node, opportunistic: Node) -> Node:
    return with_policy(
        stabilizers(),
        with_courier_adaptors(
            par(
                named("ACTIVE-PRIMARIES", active),
                named("OPPORTUNISTIC-PRIMARIES", opportunistic),
                wait_for(ref("SHUTDOWN?")),
            )
        ),
    )
