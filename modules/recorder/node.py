"""The recorder process: everything on `rhino/**` into MCAP (`rhino up --record FILE`).

It subscribes to every key of the bus (the clock, heartbeats, ground truth and the hardware
keys included) and to the liveliness tokens, and asks the latched topics for their current
value at start (the map, the pose, door beliefs were published before it came up). Zenoh's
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
        self.bus.watch_alive(self._on_alive)
        for topic in topics.ALL:  # their last value, published before this process started
            if topic.latched:
                self.bus.get_raw_async(topic.key, self._on_latched)
        self.loop.call_every(DRAIN_PERIOD, self._drain)
        self.loop.call_every(FLUSH_PERIOD, self._flush)

    def _on_sample(self, data: bytes, key: str, wall: float) -> None:
        """On zenoh's thread: queue the sample (deque appends are atomic)."""
        if len(self.queue) < QUEUE_LIMIT:
            self.queue.append((key, data, self.clock.now(), wall))
        else:
            self.dropped += 1

    def _on_latched(self, data: bytes, key: str) -> None:
        self._on_sample(data, key, time.time())

    def _drain(self) -> None:
        queue, write = self.queue, self.recorder.write
        for _ in range(len(queue)):
            key, data, t, wall = queue.popleft()
            write(key, data, t, wall)

    def _flush(self) -> None:
        self._drain()
        self.recorder.flush()

    def _on_alive(self, module: str, up: bool) -> None:
        self._drain()  # the token's change after the samples that came before it
        self.recorder.alive(module, up, self.clock.now(), time.time())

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
