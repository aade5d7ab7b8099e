"""Merging the front and rear laser into one 360-degree scan in the robot frame.

The two SICK lasers each cover 180 degrees; the world (hardware) delivers them separately,
each with its own timestamp. A merged scan is emitted when both halves of one sweep (same
timestamp) are present; a half whose partner never comes is dropped, not merged with a stale
one, so a merged scan never mixes two robot poses.
"""

from __future__ import annotations

import numpy as np


class ScanMerger:
    def __init__(self) -> None:
        self._halves: dict[str, tuple[float, np.ndarray, list[float]]] = {}
        self.merged = 0
        self.dropped = 0

    def add(
        self, side: str, t: float, ranges: np.ndarray, odom: list[float]
    ) -> tuple[float, np.ndarray, list[float]] | None:
        if side not in ("front", "rear"):
            raise ValueError(f"unknown laser {side!r}")
        other = "rear" if side == "front" else "front"
        mate = self._halves.get(other)
        if mate is not None and abs(mate[0] - t) < 1e-6:
            del self._halves[other]
            front, rear = (ranges, mate[1]) if side == "front" else (mate[1], ranges)
            self.merged += 1
            # front covers robot angles -90..89 deg, rear 90..269: merged scan starts at -180.
            merged = np.concatenate([rear[90:], front, rear[:90]])
            return t, merged, odom
        if side in self._halves:
            self.dropped += 1
        self._halves[side] = (t, ranges, odom)
        return None
