"""The top-level plan of the museum tour guide (book §6.2, MINERVA).

    (top-level TourGuide
      (with-policy <stabilizers: relocalize when lost and resume the tour; when the battery is
                    low end the tour, say so, and recharge at the charger>
        (par
          (loop
            (seq
              (named-subplan PARK
                (at-location central-area (seq (PARKED) (wait-for TOUR-REQUESTED?))))
              (swap-plan (NEXT-TOUR) CURRENT-TOUR)
              (named-subplan CURRENT-TOUR <the tour>)))
          (wait-for SHUTDOWN?))))

One tour at a time: between tours the robot waits at the central area, where tours start and
end (L2661), and comes back there should a stabilizer have taken it away. NEXT-TOUR is the
guide's plan generator: it takes the oldest waiting request, composes its tour to the
request's time budget and returns the tour plan (`plans.tour`), which SWAP-PLAN installs as
CURRENT-TOUR.

The stabilizers are the courier's (`plans.top_level`), with the guide's steps around them.
Lost: the tour is interrupted (the presentation under way is suspended), the robot says why it
stops, relocalizes actively and the presentation resumes at the step it was in; should the
robot stay lost, the tour ends (`lost`). Battery low: the robot tells its visitors that the
tour ends here, the tour ends (`battery`), and it recharges at the charger; then it parks at
the central area again.
"""

from __future__ import annotations

from functools import lru_cache

from src_agent.plans.top_level import recharging, relocalization
from src_agent.plans.tour import CENTRAL_AREA, say
from src_agent.rpl import (
    Node,
    at_location,
    fcall,
    if_,
    loop,
    named,
    no_op,
    par,
    prim,
    ref,
    seq,
    swap_plan,
    wait_for,
    with_policy,
)

CHARGER = "charger"
LOST_TEXT = "Excuse me, I have to find out where I am. One moment, please."
BATTERY_TEXT = "I am sorry, my battery is low: the tour ends here. Thank you for your company!"


@lru_cache(maxsize=1)  # plans are immutable data: one tree, shared by every guide
def guide_stabilizers() -> Node:
    lost = relocalization(
        on_start=(
            prim("TOUR-INTERRUPTED", ":lost"),
            if_(fcall("TOUR-RUNNING?"), say(LOST_TEXT, {"act": "tour-interrupted", "reason": "lost"})),
        ),
        on_end=(if_(ref("LOST?"), prim("END-TOUR", ":lost")),),
    )
    battery = recharging(
        CHARGER,
        on_start=(
            prim("TOUR-INTERRUPTED", ":battery"),
            if_(
                fcall("TOUR-RUNNING?"),
                seq(
                    say(BATTERY_TEXT, {"act": "tour-end", "reason": "battery"}), prim("END-TOUR", ":battery")
                ),
            ),
        ),
    )
    return par(lost, battery)


@lru_cache(maxsize=1)
def park() -> Node:
    """Wait for a tour request at the central area: an at-location, so that a robot a stabilizer
    took away (to the charger) comes back to wait there."""
    return named("PARK", at_location(CENTRAL_AREA, seq(prim("PARKED"), wait_for(ref("TOUR-REQUESTED?")))))


@lru_cache(maxsize=1)
def tour_guide() -> Node:
    """The guide's top-level plan (see the module docstring)."""
    tours = loop(
        seq(
            park(),
            swap_plan(fcall("NEXT-TOUR"), "CURRENT-TOUR"),
            named("CURRENT-TOUR", no_op()),
        )
    )
    return with_policy(guide_stabilizers(), par(tours, wait_for(ref("SHUTDOWN?"))))
