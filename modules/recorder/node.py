"""The recorder process: everything on `rhino/**` into MCAP (`rhino up --record FILE`).

It subscribes to every key of the bus (the clock, heartbeats, ground truth and the hardware
keys included) and to the liveliness tokens, and asks the latched topics for their current
value at start and again a second after each module appears (the map, the pose, door beliefs
may have been published before it came up, or before zenoh routed them to it). Zenoh's
threads only copy each sample's bytes into a queue, stamped with sim and wall time; the loop
writes the queue to `McapRecorder` ten times a wall second — one wake-up per batch, not one
per sample, which is most of what recording costs — and finishes a chunk at least every two
wall seconds, so a recorder killed with SIGKILL loses at most that much. On SIGTERM the queue
is written and the current part finished with its index, so it opens at once in `mcap` tools
and Foxglove.
"""

from __future__ import annotations

import logging
import time
from collections import deque
from pathlib import Path
from typing import Any

from modules.recorder.writer import McapRecorder
from tcx import keys, topics
from tcx.config import run_dir
from tcx.module import Module
from tcx.params import Param

log = logging.getLogger(__name__)
MIB = 1024 * 1024
RECORD_LIMIT = 64 * MIB  # the largest sample recorded (the map is ~100 KB, a mail at most 4 MiB)
DRAIN_PERIOD = 0.1  # wall s between writes of the queue
FLUSH_PERIOD = 2.0  # wall s between finished chunks at least: what a SIGKILL can lose
LATCH_DELAY = 1.0  # wall s after a module appears before asking for its latched values
MAX_KEYS = 10_000  # keys whose latched-ness is remembered (a flood of made-up keys is not)
QUEUE_LIMIT = 200_000  # samples waiting (a minute of the bus at speed 20): beyond, dropped and counted


class Recorder(Module):
    """Writes the bus to an MCAP recording (see `modules.recorder.writer` for the layout)."""

    NAME = "recorder"
    PARAMS = {
        "file": Param("", doc="the recording (first part); empty: recording.mcap in the run directory"),
        "rotate_mb": Param(512, min=1, max=1_000_000, doc="MiB after which the next part begins"),
        "views": Param(True, doc="also write JSON views of the topics people look at"),
    }

    def setup(self) -> None:
        path = Path(self.params["file"] or run_dir() / "recording.mcap")
        self.recorder = McapRecorder(
            path, rotate_bytes=self.params["rotate_mb"] * MIB, views_on=self.params["views"]
        )
        log.info("recording the bus into %s", self.recorder.path)
        self.queue: deque[tuple[str, bytes, float, float]] = deque()
        self.dropped = 0
        self.bus.tap_raw(f"{keys.ROOT}/**", self._on_sample, max_payload=RECORD_LIMIT)
        self.latest: dict[str, bytes] = {}  # the last sample recorded of each latched key
        self._latched: dict[str, bool] = {}
        self.bus.watch_alive(self._on_alive)
        self._fetch_latched(None)  # their last value, published before this process started
        self.loop.call_every(DRAIN_PERIOD, self._drain)
        self.loop.call_every(FLUSH_PERIOD, self._flush)

    def _on_sample(self, data: bytes, key: str, wall: float) -> None:
        """On zenoh's thread: queue the sample (deque appends are atomic)."""
        if len(self.queue) < QUEUE_LIMIT:
            self.queue.append((key, data, self.clock.now(), wall))
        else:
            self.dropped += 1

    def _fetch_latched(self, module: str | None) -> None:
        """Ask for the current value of the latched topics (of `module`, or of everybody)."""
        for topic in topics.ALL:
            if not topic.latched:
                continue
            owner = keys.module_of(topic.key)
            if module is None:
                self.bus.get_raw_async(topic.key, self._on_latched)
            elif owner in (module, "*"):
                key = topic.key if owner == module else topic.of(module).key
                self.bus.get_raw_async(key, self._on_latched)

    def _on_latched(self, data: bytes, key: str) -> None:
        """A latched value asked for: recorded unless it is what was recorded last on its key."""
        self._drain()
        if self.latest.get(key) != data:
            self._on_sample(data, key, time.time())

    def _is_latched(self, key: str) -> bool:
        latched = self._latched.get(key)
        if latched is None:
            latched = any(t.latched and keys.matches(t.key, key) for t in topics.ALL)
            if len(self._latched) < MAX_KEYS:
                self._latched[key] = latched
        return latched

    def _drain(self) -> None:
        queue, write, latest = self.queue, self.recorder.write, self.latest
        for _ in range(len(queue)):
            key, data, t, wall = queue.popleft()
            write(key, data, t, wall)
            if self._is_latched(key):
                latest[key] = data

    def _flush(self) -> None:
        self._drain()
        self.recorder.flush()

    def _on_alive(self, module: str, up: bool) -> None:
        self._drain()  # the token's change after the samples that came before it
        self.recorder.alive(module, up, self.clock.now(), time.time())
        if up:  # a module that (re)started after us: its first publications may not have reached us
            self.loop.call_later(LATCH_DELAY, lambda: self._fetch_latched(module))

    def info(self) -> dict[str, Any]:
        return {
            "file": str(self.recorder.path),
            "parts": len(self.recorder.files),
            "messages": self.recorder.messages,
            "views": self.recorder.views_written,
            "dropped": self.dropped,
        }

    def teardown(self) -> None:
        self._drain()
        self.recorder.finish()
        log.info("recording finished: %d messages in %s", self.recorder.messages, self.recorder.files[-1])
