"""The courier's beliefs: the names of its fluents and the fluent network built on them.

The book's fluents (Fig. 2.11, §3.2): what the bus feeds (ROBOT-X/-Y/-O, POS-ACCURACY,
POS-AMBIGUITY, the door estimator's DOOR-<room>-STATE/-ANGLE, BATTERY-LEVEL,
MODULE-STATUS-<module>), the process modules' feedback (NR-OF-REMAINING-DESTS,
PRESSED-BUTTON), the signals of plan adaptors (NEW-REQUEST?, DOOR-BELIEF-CHANGED?,
CLOSED-DOOR, OPPORTUNITY-TAKEN?, LOAD-BLOCKED, LOAD-UNDECIDED, SHUTDOWN?, and RUNTIME-PLAN's BEST-PLAN,
BETTER-PLAN?, DONE?) and the networks derived from them (IN-DOORWAY?,
IN-HALLWAY?, IN-OFFICE?, LOST?, BATTERY-LOW?/-FULL?, BUTTONS-FREE?, NAV-MODULES-UP?).
Plans name them as the book does ("ROBOT-X"); code names them by these constants. The
interpreter refuses at spawn a plan that names a fluent not declared here.
"""

from __future__ import annotations

import math
from typing import Any

from src_agent.knowledge import MapKnowledge
from src_agent.rpl import Fluent, Interpreter, fl_and, fl_apply, fl_or

ROBOT_X, ROBOT_Y, ROBOT_O = "ROBOT-X", "ROBOT-Y", "ROBOT-O"
POS_ACCURACY, POS_AMBIGUITY = "POS-ACCURACY", "POS-AMBIGUITY"
POS_LOCALIZED = "POS-LOCALIZED"  # the localization's own verdict (its `localized` flag), None if not told
BATTERY_LEVEL = "BATTERY-LEVEL"
NR_OF_REMAINING_DESTS, PRESSED_BUTTON = "NR-OF-REMAINING-DESTS", "PRESSED-BUTTON"
NEW_REQUEST, DOOR_BELIEF_CHANGED, SHUTDOWN = "NEW-REQUEST?", "DOOR-BELIEF-CHANGED?", "SHUTDOWN?"
CLOSED_DOOR = "CLOSED-DOOR"  # (request, room) whose delivery met a closed door
OPPORTUNITY_TAKEN = "OPPORTUNITY-TAKEN?"  # pulsed when an opportunity interrupts the tour
# RUNTIME-PLAN's (§3.1.3): the best plan so far, pulsed when it is better, the planner finished
BEST_PLAN, BETTER_PLAN, PLANNING_DONE = "BEST-PLAN", "BETTER-PLAN?", "DONE?"
LOAD_BLOCKED = "LOAD-BLOCKED"  # requests not to be loaded now (an exclusive partner is on board)
LOAD_UNDECIDED = "LOAD-UNDECIDED"  # letters not to be loaded while schedule debugging decides
IN_DOORWAY, IN_HALLWAY, IN_OFFICE = "IN-DOORWAY?", "IN-HALLWAY?", "IN-OFFICE?"
LOST, BATTERY_LOW, BATTERY_FULL = "LOST?", "BATTERY-LOW?", "BATTERY-FULL?"
BUTTONS_FREE, NAV_MODULES_UP = "BUTTONS-FREE?", "NAV-MODULES-UP?"

NAV_MODULES = ("colli", "planner", "localization", "laser_server", "base_server")
DOORWAY_RADIUS = 1.0  # m around a door's centre that count as its doorway
LOST_ACCURACY = 1.0  # m: POS-ACCURACY beyond this means the robot must relocalize


def door_state(room: str) -> str:
    return f"DOOR-{room}-STATE"


def door_angle(room: str) -> str:
    return f"DOOR-{room}-ANGLE"


def module_status(module: str) -> str:
    return f"MODULE-STATUS-{module}"


def install(ip: Interpreter, km: MapKnowledge) -> list[Fluent]:
    """Declare the courier's fluents in `ip` and build the derived networks; returns the networks
    (the caller keeps them alive: the registry holds fluents weakly where they are derived)."""
    x, y = ip.fluent(ROBOT_X, None), ip.fluent(ROBOT_Y, None)
    ip.fluent(ROBOT_O, None)
    acc, amb = ip.fluent(POS_ACCURACY, None), ip.fluent(POS_AMBIGUITY, 1)
    trusted = ip.fluent(POS_LOCALIZED, None)
    battery = ip.fluent(BATTERY_LEVEL, 1.0)
    ip.fluent(NR_OF_REMAINING_DESTS, 0)
    ip.fluent(PRESSED_BUTTON, None)
    for name in (NEW_REQUEST, DOOR_BELIEF_CHANGED, OPPORTUNITY_TAKEN, SHUTDOWN):
        ip.fluent(name, False)
    ip.fluent(CLOSED_DOOR, None)
    ip.fluent(BEST_PLAN, None)
    ip.fluent(BETTER_PLAN, False)
    ip.fluent(PLANNING_DONE, True)
    ip.fluent(LOAD_BLOCKED, frozenset())
    ip.fluent(LOAD_UNDECIDED, frozenset())
    for room in km.doors:
        ip.fluent(door_state(room), None)
        ip.fluent(door_angle(room), None)
    for m in NAV_MODULES:
        ip.fluent(module_status(m), "up")
    doors = [(km.door_centre_x(r), d["hinge"][1]) for r, d in km.doors.items()]

    def near_door(px: float | None, py: float | None) -> bool:
        return (
            px is not None
            and py is not None
            and any(math.hypot(px - dx, py - dy) < DOORWAY_RADIUS for dx, dy in doors)
        )

    def lost(n: Any, a: Any, localized: Any) -> bool:
        """Several maxima or a wide one (§3.1.1), unless the localization still trusts its belief
        (it does so for a belief that widened among visitors while the robot stood still)."""
        return ((n or 1) > 1 or (a is not None and a > LOST_ACCURACY)) and localized is not True

    in_doorway = fl_apply(near_door, x, y, name=IN_DOORWAY, none_passthrough=False)
    hy0, hy1 = km.hallway_y  # the A-wing's HALLWAY_Y
    in_hallway = fl_and((y > hy0), (y < hy1), ~in_doorway)  # Fig. 2.11: 780 < y < 1330
    in_hallway.name = IN_HALLWAY
    in_office = ~fl_or(in_hallway, in_doorway)
    in_office.name = IN_OFFICE
    is_lost = fl_apply(lost, amb, acc, trusted, name=LOST, none_passthrough=False)
    low, full = battery < 0.2, battery > 0.95
    low.name, full.name = BATTERY_LOW, BATTERY_FULL
    holder = ip.valves["BUTTONS"].holder
    buttons_free = fl_apply(lambda h: h is None, holder, name=BUTTONS_FREE, none_passthrough=False)
    modules_up = fl_apply(
        lambda *s: all(v == "up" for v in s),
        *[ip.fluents[module_status(m)] for m in NAV_MODULES],
        name=NAV_MODULES_UP,
        none_passthrough=False,
    )
    networks = [in_doorway, in_hallway, in_office, is_lost, low, full, buttons_free, modules_up]
    for f in networks:
        ip.fluents.add(f)
    return networks
