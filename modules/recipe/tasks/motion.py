"""Watching for motion — a person approaching — as a visual event (book §3.1.4).

START-WATCHING-OUT-FOR-VISUAL-EVENTS with the class image-region-with-motion: every new frame
is differenced (`modules.recipe.operators.motion.detect_motion`) against a reference frame and
each moving region becomes an event designator: a local identifier, the event class, the
bounding box in the image, the time and the image. The reference is the last frame in which
nothing moved (at most `max_age` frames old): a person walking straight at the camera changes
little from one frame to the next — only the rim of the growing silhouette — but all of the
silhouette differs from the empty scene. The capture server's `srv/watch` runs the same steps
over the bus (grab, then the `motion` operator on a processing server).
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from modules.recipe.events import MAX_AGE, MOTION_EVENT, next_reference
from modules.recipe.operators.motion import MotionParams, detect_motion


@dataclass
class MotionWatcher:
    """Turns a sequence of frames from a still camera into motion events."""

    params: MotionParams = field(default_factory=MotionParams)
    name: str = "motion"
    max_age: int = MAX_AGE
    _reference: np.ndarray | None = None
    _age: int = 0
    _seq: int = 0

    def feed(self, frame: np.ndarray, t: float, image: int | None = None) -> list[dict[str, Any]]:
        """The events this frame shows (none for the first frame: there is nothing to compare)."""
        if self._reference is None:
            self._reference, self._age = frame, 0
            return []
        regions, _ = detect_motion(self._reference, frame, self.params)
        self._age += 1
        if next_reference(bool(regions), self._age, self.max_age):
            self._reference, self._age = frame, 0
        events = []
        for r in regions:
            self._seq += 1
            events.append(
                {
                    "id": f"{self.name}/{self._seq}",
                    "class": MOTION_EVENT,
                    "bbox": r["bbox"],
                    "area": r["area"],
                    "t": t,
                    "image": image,
                }
            )
        return events


def watch_for_motion(
    frames: Iterable[tuple[float, np.ndarray]], params: MotionParams | None = None
) -> list[dict[str, Any]]:
    """All motion events over a sequence of (t, frame) grabs."""
    watcher = MotionWatcher(params or MotionParams())
    events: list[dict[str, Any]] = []
    for i, (t, frame) in enumerate(frames):
        events += watcher.feed(frame, t, i)
    return events
