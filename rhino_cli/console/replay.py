"""A recording as the console sees it: the messages of its topics in sim-time order, and a
cursor that moves a `ConsoleModel` to any time of it.

The recording is read once (its raw channels: the exact bytes the bus carried, decoded with
their schemas); what a console asks of the SRC live (fluents, task tree) is not on the bus and
so not in a recording. Moving forward applies the messages in between; moving back starts the
model afresh and applies them from the beginning (the console's topics are a few thousand
messages a sim hour, the pose the most of them, so this takes milliseconds).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

from modules.recorder.recording import Recording
from rhino_cli.console.model import FED, ConsoleModel
from tcx import keys, topics
from tcx.codec import DecodeError, decode
from tcx.messages import Clock
from tcx.schema import Message


@dataclass(frozen=True)
class Timeline:
    """The console's messages of a recording, by sim time."""

    entries: list[tuple[float, topics.Topic[Any], Message]]
    start: float
    end: float
    notes: list[str]  # what was wrong with the file: parts cut off, messages that did not decode

    @classmethod
    def read(cls, path: str | Path) -> Timeline:
        recording = Recording(path)
        family: dict[str, topics.Topic[Any] | None] = {}
        entries: list[tuple[float, topics.Topic[Any], Message]] = []
        bad = 0
        for e in recording.entries(raw_only=True):
            if e.topic not in family:
                family[e.topic] = next((t for t in FED if keys.matches(t.key, e.topic)), None)
            topic = family[e.topic]
            if topic is None:
                continue
            try:
                entries.append((e.log_time, topic, decode(e.data, topic.schema)))
            except DecodeError:
                bad += 1
        entries.sort(key=lambda entry: entry[0])  # stable: same-time messages stay in recorded order
        notes = list(recording.truncated) + ([f"{bad} messages did not decode"] if bad else [])
        start = entries[0][0] if entries else 0.0
        return cls(entries, start, entries[-1][0] if entries else start, notes)


class Cursor:
    """A model at a time of a timeline."""

    def __init__(self, timeline: Timeline) -> None:
        self.timeline = timeline
        self.at = timeline.start
        self.model = ConsoleModel(clock=lambda: self.at)
        self._next = 0
        self.seek(timeline.start)

    def seek(self, t: float, speed: float = 0.0) -> None:
        """Move to sim time `t` (clamped to the recording); `speed` is what the map's title says
        of the playback (0: paused)."""
        t = min(max(t, self.timeline.start), self.timeline.end)
        if t < self.at:
            self.model.clear()
            self._next = 0
        entries = self.timeline.entries
        while self._next < len(entries) and entries[self._next][0] <= t:
            self.at, topic, msg = entries[self._next]
            self.model.take(topic, msg)
            self._next += 1
        self.at = t
        self.model.take_clock(Clock(t, speed, speed, 0.0, paused=speed == 0.0))
