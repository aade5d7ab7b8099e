"""The tour guide's plans (book §6.2.1, MINERVA): ACHIEVE(PRESENTED(EXH)) and the tour around it.

The book's listing (L2626):

    RPL procedure ACHIEVE(PRESENTED(EXH))
      with local vars EXH-LOC <- IN-FRONT-OF(EXH)
      do if EXECUTION-STATE(EXH, TO-BE-PRESENTED)
         then with valve WHEELS
              sequentially
                do in parallel do ANNOUNCE-EXHIBIT(EXH)
                                  ACHIEVE(LOC(RHINO, EXH-LOC))
                FACE-EXHIBIT(EXH)
                GIVE-PRESENTATION(EXH)

`achieve_presented(exh)` is that plan as data. The place in front of the exhibit is its
presentation pose: the navigation plan (`achieve_loc`, the courier's) drives to the exhibit's
name, which the map resolves to that pose. ROBOT-GOTO (colli's goto) ends with a turn in place to
the goal's heading, within 10 degrees; FACE-EXHIBIT checks the heading (FACING?) and, should the
turn have been cut short, asks colli once more for the pose (a turn in place). GIVE-PRESENTATION
says the exhibit's text through the speech server and lasts its known duration (`talk_s`).

Restartable through its execution state (§3.3.2): the plan runs under the WHEELS valve in a loop
that starts again whenever a stabilizer took the wheels (`presentation-interrupted?`, the
valve's flag), and every step first asks whether it is done. The steps' records live in the
interpreter's state store, kept by the guide (`src_agent.guide`): the announcement once said
stays said; arriving and facing hold only as long as nothing took the robot away since (the
guide counts the interruptions: STEP-DONE? compares); the talk counts only if it ran to its end
without an interruption (TALK-UNCUT?), otherwise it starts again from its beginning; and once
EXECUTION-STATE(EXH) is PRESENTED the whole plan is a no-op — an exhibit is presented at most
once, also when a revised tour names it again.

A tour (`tour_plan`) is a sequence of ACHIEVE(PRESENTED(EXH)) goals — the plan library reduces
each to `achieve_presented` — under the tour composition plan adaptor, then the way back to the
central area:

    (named-subplan TOUR-t1
      (pursue
        (wait-for TOUR-ABORTED?)
        (seq
          (TOUR-BEGIN t1)
          (with-plan-adaptor TOUR-COMPOSITION PRESENTATION-DONE?
            :tactical (COMPOSE-REST-OF-TOUR)
            (named-subplan TOUR-STEPS
              (seq (achieve (PRESENTED watt-engine)) (achieve (PRESENTED model-t)) ...)))
          (at-location central-area (TOUR-ENDED t1 :completed)))))

After each presentation the adaptor composes the rest of the tour anew from the time left of
its budget, the exhibits presented and the learned travel times, and swaps TOUR-STEPS (the
guide's COMPOSE-REST-OF-TOUR); when too little time is left the rest is empty and the robot
returns to the central area. The static variant (the baseline of Fig. 6.10's first row) has no
adaptor. A stabilizer that ends the tour (the battery) pulses TOUR-ABORTED? through the guide.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from functools import lru_cache
from typing import Any

from maps.satd import Exhibit
from src_agent.rpl import (
    Node,
    achieve,
    at_location,
    exec_state,
    fcall,
    if_,
    loop,
    named,
    not_,
    par,
    pm_call,
    prim,
    pursue,
    ref,
    seq,
    set_state,
    value_of,
    wait_for,
    wait_time,
    with_failure_handler,
    with_local_fluents,
    with_plan_adaptor,
    with_valve,
)

TO_BE_PRESENTED, PRESENTED, SKIPPED = "to-be-presented", "presented", "skipped"
CENTRAL_AREA = "central-area"
INTERRUPTED = "presentation-interrupted?"
FACING_TOLERANCE = math.radians(15.0)  # colli aligns within 10 degrees


def title(name: str) -> str:
    """How the robot says an exhibit's name: 'watt-engine' -> 'Watt engine'."""
    words = name.replace("-", " ")
    return words[:1].upper() + words[1:]


def say(text: str, act: dict[str, Any]) -> Node:
    """A speech act on the sound channel (the speech server); one that fails (the server is
    restarting) is noted, and the plan goes on: visitors lose a sentence, not the tour."""
    return with_failure_handler(
        pm_call("EXECUTE-SPEECH-ACT", channel=":SOUND", text=text, act=act),
        prim("SPEECH-TROUBLE", value_of(ref("FAILURE"))),
    )


def _step(exh: Exhibit, step: str, body: Node) -> Node:
    """A restartable step: carried out when it is needed (STEP-NEEDED?: not done since the robot
    was last taken away, and no stabilizer took the wheels in this round of the plan)."""
    return if_(fcall("STEP-NEEDED?", exh.name, step), body)


def announce_exhibit(exh: Exhibit) -> Node:
    """ANNOUNCE-EXHIBIT(EXH): once per tour (a resumed presentation does not announce again)."""
    return named(
        "ANNOUNCE-EXHIBIT",
        _step(
            exh,
            ":announced",
            seq(
                say(f"Please follow me to the {title(exh.name)}.", {"act": "announce", "exhibit": exh.name}),
                prim("STEP-DONE", exh.name, ":announced"),
            ),
        ),
    )


def go_to_exhibit(exh: Exhibit) -> Node:
    """ACHIEVE(LOC(ROBOT, EXH-LOC)): the courier's navigation plan to the presentation pose; the
    arrival is noted (NOTE-ARRIVED: the travel time from the exhibit before is learned)."""
    return named(
        "GO-TO-EXHIBIT",
        _step(exh, ":arrived", seq(achieve(("LOC", "ROBOT", exh.name)), prim("NOTE-ARRIVED", exh.name))),
    )


def face_exhibit(exh: Exhibit) -> Node:
    """FACE-EXHIBIT(EXH): the presentation pose's heading; colli's goto turns to it, and once more
    (a turn in place at the pose) if the robot does not face the exhibit."""
    turn = with_failure_handler(
        pm_call("ROBOT-GOTO", place=exh.name), prim("NAV-TROUBLE", exh.name, value_of(ref("FAILURE")))
    )
    return named(
        "FACE-EXHIBIT",
        _step(
            exh,
            ":faced",
            seq(if_(not_(fcall("FACING?", exh.name)), turn), prim("STEP-DONE", exh.name, ":faced")),
        ),
    )


def give_presentation(exh: Exhibit) -> Node:
    """GIVE-PRESENTATION(EXH): the exhibit's talk, its known duration long. It counts only when it
    ran to its end without an interruption (TALK-UNCUT?); then EXECUTION-STATE(EXH) is PRESENTED."""
    talk = {"act": "present", "exhibit": exh.name, "topic": exh.topic, "talk_s": exh.talk_s}
    return named(
        "GIVE-PRESENTATION",
        _step(
            exh,
            ":presented",
            seq(
                prim("TALK-BEGIN", exh.name),
                say(f"This is the {title(exh.name)}.", talk),
                wait_time(exh.talk_s),
                if_(
                    fcall("TALK-UNCUT?", exh.name),
                    seq(set_state(exh.name, PRESENTED), prim("PRESENTED", exh.name)),
                ),
            ),
        ),
    )


@lru_cache(maxsize=256)  # plans are immutable data: one tree per exhibit, shared
def achieve_presented(exh: Exhibit) -> Node:
    """ACHIEVE(PRESENTED(EXH)) of the book's listing (see the module docstring). Each round of
    the loop (PRESENTATION-ROUND) starts after an interruption; a round a stabilizer cut does
    nothing more (STEP-NEEDED? is false in it), and the next one resumes where the plan was."""
    state = exec_state(exh.name, TO_BE_PRESENTED)
    steps = seq(par(announce_exhibit(exh), go_to_exhibit(exh)), face_exhibit(exh), give_presentation(exh))
    return if_(
        state.eq(TO_BE_PRESENTED),
        with_local_fluents(
            [(INTERRUPTED, False)],
            with_valve(
                "WHEELS",
                loop(
                    seq(prim("PRESENTATION-ROUND", exh.name), pursue(wait_for(ref(INTERRUPTED)), steps)),
                    until=state.ne(TO_BE_PRESENTED),
                ),
                interrupted=INTERRUPTED,
            ),
        ),
    )


@lru_cache(maxsize=1024)
def present_step(name: str) -> Node:
    """One step of a tour: the goal, reduced by the plan library; a presentation that cannot be
    given (the exhibit cannot be reached) is skipped, the tour goes on."""
    return with_failure_handler(
        achieve(("PRESENTED", name)), prim("PRESENTATION-FAILED", name, value_of(ref("FAILURE")))
    )


def tour_steps(exhibits: Sequence[str]) -> Node:
    """TOUR-STEPS' body: the presentations in order (those already given are no-ops)."""
    return seq(*(present_step(name) for name in exhibits))


def tour_plan(tour_id: str, exhibits: Sequence[str], adaptive: bool = True) -> Node:
    """A tour of `exhibits` (the composition at its start); `adaptive=False`: the static tour."""
    steps: Node = named("TOUR-STEPS", tour_steps(exhibits))
    if adaptive:
        steps = with_plan_adaptor(
            "TOUR-COMPOSITION", ref("PRESENTATION-DONE?"), steps, tactical=["COMPOSE-REST-OF-TOUR"]
        )
    return named(
        f"TOUR-{tour_id}",
        pursue(
            wait_for(ref("TOUR-ABORTED?")),
            seq(
                prim("TOUR-BEGIN", tour_id),
                steps,
                at_location(CENTRAL_AREA, prim("TOUR-ENDED", tour_id, ":completed")),
            ),
        ),
    )
