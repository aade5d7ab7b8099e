"""The SRC's journal: accepted requests and their execution state, durable across crashes.

Append-only JSON lines, each flushed and fsynced before the controller goes on, so a
`src_agent` killed at any moment and restarted resumes without losing, duplicating or
re-delivering a request: requests, the execution state of their restartable plans
(to-be-acquired / loaded / delivered) and what is in the container are replayed, and the
scheduler plans the rest.
"""

from __future__ import annotations

import json
import os
from collections.abc import Iterator
from pathlib import Path
from typing import Any


class Journal:
    """`durable=False` (the event trace): each record is flushed to the OS, which keeps it when the
    process is killed, but not fsynced — a record lost in a power cut costs nothing to redo."""

    def __init__(self, path: Path, durable: bool = True) -> None:
        self.path, self.durable = path, durable
        path.parent.mkdir(parents=True, exist_ok=True)
        self._fh = open(path, "a", encoding="utf-8")

    def append(self, record: dict[str, Any]) -> None:
        self._fh.write(json.dumps(record, separators=(",", ":")) + "\n")
        self._fh.flush()
        if self.durable:
            os.fsync(self._fh.fileno())

    def replay(self) -> Iterator[dict[str, Any]]:
        """Every complete record (a torn last line from a crash mid-write is skipped)."""
        with open(self.path, encoding="utf-8") as fh:
            for line in fh:
                try:
                    yield json.loads(line)
                except json.JSONDecodeError:
                    continue

    def close(self) -> None:
        self._fh.close()
