"""Visual event classes and the reference-frame rule of motion watching (book §3.1.4).

Shared by the plain motion task (`tasks.motion`) and the capture server's watchers (`Watch`),
which run it over the bus; kept apart so the capture server need not import OpenCV.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from tcx.loop import Timer

MOTION_EVENT = "image-region-with-motion"
MAX_AGE = 20  # frames: a reference older than this is replaced even while something moves


def next_reference(moved: bool, age: int, max_age: int = MAX_AGE) -> bool:
    """Whether the current frame becomes the reference for the next ones: when nothing moved
    in it (the scene as it is now), or when the reference has grown too old."""
    return not moved or age >= max_age


@dataclass
class Watch:
    """START-WATCHING-OUT-FOR-VISUAL-EVENTS: one watcher's settings and state."""

    id: int
    kind: str
    server: str
    period: float
    width: int
    height: int
    params: dict[str, Any]
    timer: Timer | None = None
    reference: int | None = None  # image index of the frame differenced against (tasks.motion)
    age: int = 0  # frames since the reference was taken
    busy: bool = False
    frames: int = 0
    events: int = 0
    skipped: int = 0
    errors: int = 0
    last_error: str = ""

    def describe(self) -> dict[str, Any]:
        return {
            "watch": self.id,
            "class": self.kind,
            "server": self.server,
            "period": self.period,
            "frames": self.frames,
            "events": self.events,
            "skipped": self.skipped,
            "errors": self.errors,
            "last_error": self.last_error,
        }
