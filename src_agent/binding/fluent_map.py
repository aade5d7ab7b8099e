"""The courier's declarative table of bus keys → fluents (the book's fluent names).

    rhino/localization/pose        → ROBOT-X, ROBOT-Y, ROBOT-O, POS-ACCURACY, POS-AMBIGUITY, POS-LOCALIZED
    rhino/door_estimator/door/ROOM → DOOR-ROOM-ANGLE (DOOR-ROOM-STATE is the courier's door belief,
                                     `Courier.door_seen`, fed by the same messages)
    rhino/base_server/battery      → BATTERY-LEVEL
    rhino/hli/modules              → MODULE-STATUS-<module>
NR-OF-REMAINING-DESTS and PRESSED-BUTTON are feedback fluents of the process modules.
"""

from __future__ import annotations

from src_agent.beliefs import NAV_MODULES
from src_agent.rpl import FluentRegistry, FluentTable
from tcx import topics


def module_status_rows(modules: tuple[str, ...] = NAV_MODULES) -> list[tuple[str, str, str]]:
    return [(topics.MODULES.key, f"modules.{m}.state", f"MODULE-STATUS-{m}") for m in modules]


def courier_fluent_table(fluents: FluentRegistry) -> FluentTable:
    rows = [
        (topics.POSE.key, "x", "ROBOT-X"),
        (topics.POSE.key, "y", "ROBOT-Y"),
        (topics.POSE.key, "theta", "ROBOT-O"),
        (topics.POSE.key, "accuracy", "POS-ACCURACY"),
        (topics.POSE.key, "ambiguity", "POS-AMBIGUITY"),
        (topics.POSE.key, "localized", "POS-LOCALIZED"),
        (topics.DOOR.key, "angle", "DOOR-{0}-ANGLE"),
        (topics.BATTERY.key, "level", "BATTERY-LEVEL"),
        *module_status_rows(),
    ]
    return FluentTable.from_rows(rows, fluents)
