"""The courier's declarative table of bus keys → fluents (the book's fluent names).

    rhino/localization/pose        → ROBOT-X, ROBOT-Y, ROBOT-O, POS-ACCURACY, POS-AMBIGUITY
    rhino/door_estimator/door/ROOM → DOOR-ROOM-STATE, DOOR-ROOM-ANGLE
    rhino/base_server/battery      → BATTERY-LEVEL
    rhino/hli/modules              → MODULE-STATUS-<module>
NR-OF-REMAINING-DESTS and PRESSED-BUTTON are feedback fluents of the process modules.
"""

from __future__ import annotations

from src_agent.beliefs import NAV_MODULES
from src_agent.rpl import FluentRegistry, FluentTable

POSE = "rhino/localization/pose"


def module_status_rows(modules: tuple[str, ...] = NAV_MODULES) -> list[tuple[str, str, str]]:
    return [("rhino/hli/modules", f"data.{m}.state", f"MODULE-STATUS-{m}") for m in modules]


def courier_fluent_table(fluents: FluentRegistry) -> FluentTable:
    rows = [
        (POSE, "x", "ROBOT-X"),
        (POSE, "y", "ROBOT-Y"),
        (POSE, "theta", "ROBOT-O"),
        (POSE, "accuracy", "POS-ACCURACY"),
        (POSE, "ambiguity", "POS-AMBIGUITY"),
        ("rhino/door_estimator/door/*", "state", "DOOR-{0}-STATE"),
        ("rhino/door_estimator/door/*", "angle", "DOOR-{0}-ANGLE"),
        ("rhino/base_server/battery", "level", "BATTERY-LEVEL"),
        *module_status_rows(),
    ]
    return FluentTable.from_rows(rows, fluents)
