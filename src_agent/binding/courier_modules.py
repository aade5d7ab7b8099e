"""The courier's process modules on the bus, as a table (Fig. 2.12 over zenoh).

    ROBOT-GOTO          colli act/goto                  :place → goal pose; NR-OF-REMAINING-DESTS
    ACTIVE-LOCALIZE     active_localization act/localize from a uniform belief, 8 moves at most
    SET-TRAVEL-MODE     colli srv/set_travel_mode       :mode
    EXECUTE-SPEECH-ACT  speech_server srv/say           :text, :act
    WAIT-BUTTON         buttons_server act/wait_press   :timeout, :since → PRESSED-BUTTON
    + the Recipe process modules (binding/vision.py)

One row a process module: its name in the plans, the module and action or service it maps
to, how the plan's parameters become the request, its feedback and result fluents. The table
is data; `courier_process_modules` binds it to a bus.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from src_agent.beliefs import NR_OF_REMAINING_DESTS, PRESSED_BUTTON
from src_agent.binding.process_modules import ActionProcessModule, ServiceProcessModule
from src_agent.binding.vision import vision_process_modules
from src_agent.knowledge import MapKnowledge
from src_agent.learning.navigation import LearnedNavigation
from src_agent.rpl import ProcessModule
from tcx import keys
from tcx.bus import Bus

Args = Callable[[dict[str, Any], MapKnowledge], dict[str, Any]]
MAX_LOCALIZE_MOVES = 8
BUTTON_TIMEOUT = 30.0  # sim s a handover waits for a press unless the plan says otherwise


def goto_args(params: dict[str, Any], km: MapKnowledge) -> dict[str, Any]:
    p = km.place(params["place"])
    return {"goal": [p.x, p.y, p.theta], "via": []}


def learned_goto_args(navigation: LearnedNavigation) -> Args:
    """ROBOT-GOTO's request with the learned SRNP of the task expanded into it (via points and
    colli's subplans), when the plan library has one (`LearnedNavigation.expansion`)."""

    def args(params: dict[str, Any], km: MapKnowledge) -> dict[str, Any]:
        return goto_args(params, km) | navigation.expansion(params["place"])

    return args


def localize_args(_params: dict[str, Any], _km: MapKnowledge) -> dict[str, Any]:
    return {"max_steps": MAX_LOCALIZE_MOVES, "global": True}


def travel_mode_args(params: dict[str, Any], _km: MapKnowledge) -> dict[str, Any]:
    return {"mode": params["mode"]}


def speech_args(params: dict[str, Any], _km: MapKnowledge) -> dict[str, Any]:
    return {"text": params["text"], "act": params.get("act")}


def wait_press_args(params: dict[str, Any], _km: MapKnowledge) -> dict[str, Any]:
    since = {"since": float(params["since"])} if params.get("since") is not None else {}
    return {"colours": [], "timeout": float(params.get("timeout", BUTTON_TIMEOUT)), **since}


@dataclass(frozen=True)
class Action:
    """A process module that is a module's action (goal, feedback, result, cancel)."""

    name: str
    module: str
    action: str
    args: Args
    feedback: dict[str, str] = field(default_factory=dict)  # feedback field -> fluent
    result: dict[str, str] = field(default_factory=dict)  # success result field -> fluent
    exclusive: bool = False  # one activation at a time (a new one supersedes)
    traced: bool = False  # its start and end are events of the trace (nav-start / nav-end)
    traced_feedback: tuple[str, ...] = ()  # feedback fields whose changes are trace events


@dataclass(frozen=True)
class Service:
    """A process module that is one request to a module's service."""

    name: str
    module: str
    service: str
    args: Args


COURIER_MODULES: tuple[Action | Service, ...] = (
    Action(
        "ROBOT-GOTO",
        "colli",
        "goto",
        goto_args,
        feedback={"remaining": NR_OF_REMAINING_DESTS},
        exclusive=True,
        traced=True,
        traced_feedback=("subplan",),
    ),
    Action("ACTIVE-LOCALIZE", "active_localization", "localize", localize_args),
    Service("SET-TRAVEL-MODE", "colli", "set_travel_mode", travel_mode_args),
    Service("EXECUTE-SPEECH-ACT", "speech_server", "say", speech_args),
    Action("WAIT-BUTTON", "buttons_server", "wait_press", wait_press_args, result={"colour": PRESSED_BUTTON}),
)


def courier_process_modules(
    bus: Bus, km: MapKnowledge, trace: Callable[..., None], navigation: LearnedNavigation | None = None
) -> list[ProcessModule]:
    """The table bound to `bus` (and the Recipe process modules): what the SRC registers.
    With `navigation`, ROBOT-GOTO runs the learned SRNPs of its plan library."""

    def nav_event(phase: str, _name: str, data: dict[str, Any]) -> None:
        if phase == "feedback":  # an SRNP's subplan became active (or none is)
            trace("subplan", name=data.get("subplan"))
        else:
            trace("nav-start" if phase == "start" else "nav-end", **data)

    def bound(args: Args) -> Callable[[dict[str, Any]], dict[str, Any]]:
        return lambda params: args(params, km)

    out: list[ProcessModule] = []
    for row in COURIER_MODULES:
        if isinstance(row, Action):
            out.append(
                ActionProcessModule(
                    row.name,
                    bus,
                    row.module,
                    row.action,
                    bound(
                        learned_goto_args(navigation) if row.args is goto_args and navigation else row.args
                    ),
                    row.feedback,
                    exclusive=row.exclusive,
                    on_event=nav_event if row.traced else None,
                    result=row.result,
                    traced_feedback=row.traced_feedback,
                )
            )
        else:
            out.append(
                ServiceProcessModule(row.name, bus, keys.srv(row.module, row.service), bound(row.args))
            )
    return [*out, *vision_process_modules(bus)]
