"""Behaviour traces and their stretches: what XFRMLEARN learns from (book §5.4.1).

A behaviour trace is what the robot observably did on one navigation task: its estimated pose
and its translational and rotational speed, sampled at 10 Hz or more, and colli's travel mode —
never ground truth. A subtrace is a stretch of it with a feature: a behaviour feature (driving
slowly, stopping, turning in place, driving slower than possible) or an environment feature
(traversing a narrow passage, passing close to an obstacle, crossing free space). A behaviour
flaw is a behaviour subtrace that an environment subtrace explains (Fig. 5.8).

Plain data with JSON forms; no middleware.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field
from typing import Any

# Behaviour features (what the robot did) and environment features (where it was).
LOW_T_VEL = "low-t-vel"
STOPPING = "stopping"
TURNING_IN_PLACE = "turning-in-place"
SLOWER_THAN_POSSIBLE = "slower-than-possible"
NARROW_PASSAGE = "narrow-passage"
CLOSE_OBSTACLE = "close-obstacle"
FREE_SPACE = "free-space"
BEHAVIOUR_FEATURES = (LOW_T_VEL, STOPPING, TURNING_IN_PLACE, SLOWER_THAN_POSSIBLE)
ENVIRONMENT_FEATURES = (NARROW_PASSAGE, CLOSE_OBSTACLE, FREE_SPACE)


@dataclass(frozen=True)
class TraceSample:
    """One observation: sim time, estimated pose (m, rad), speeds (m/s, rad/s), colli's mode."""

    t: float
    x: float
    y: float
    theta: float
    v: float
    w: float
    mode: str = ""


@dataclass
class BehaviourTrace:
    """The samples of one navigation task, in time order."""

    task: str  # e.g. "nobody-desk->michael-desk"
    samples: list[TraceSample] = field(default_factory=list)
    plan: str = ""  # name of the navigation plan that produced it

    @property
    def duration(self) -> float:
        return self.samples[-1].t - self.samples[0].t if len(self.samples) > 1 else 0.0

    def length(self, start: int = 0, end: int | None = None) -> float:
        """Metres driven between samples `start` and `end` (exclusive)."""
        s = self.samples[start : len(self.samples) if end is None else end]
        return sum(math.hypot(b.x - a.x, b.y - a.y) for a, b in zip(s, s[1:]))

    def time_in(self, region: Region) -> float:
        """Sim seconds spent inside `region` (the test step's measure, §5.4.3)."""
        s = self.samples
        return sum(b.t - a.t for a, b in zip(s, s[1:]) if region.contains(a.x, a.y))

    def to_json(self) -> dict[str, Any]:
        return {
            "task": self.task,
            "plan": self.plan,
            "samples": [[s.t, s.x, s.y, s.theta, s.v, s.w, s.mode] for s in self.samples],
        }

    @classmethod
    def from_json(cls, d: dict[str, Any]) -> BehaviourTrace:
        """Raises ValueError on a malformed trace."""
        try:
            samples = [_sample(row) for row in d["samples"]]
            return cls(str(d["task"]), samples, str(d.get("plan", "")))
        except (KeyError, TypeError, ValueError, IndexError) as exc:
            raise ValueError(f"malformed behaviour trace: {exc}") from None


def _sample(row: Any) -> TraceSample:
    t, x, y, theta, v, w = (float(c) for c in row[:6])
    return TraceSample(t, x, y, theta, v, w, str(row[6]) if len(row) > 6 else "")


@dataclass(frozen=True)
class Region:
    """An axis-aligned rectangle of the map (m): where a subplan is active, where a test measures."""

    x0: float
    y0: float
    x1: float
    y1: float

    def contains(self, x: float, y: float) -> bool:
        return self.x0 <= x <= self.x1 and self.y0 <= y <= self.y1

    def envelope(self, margin: float) -> Region:
        """The region grown by `margin` m on every side (the test region: 1 m, §5.5.3)."""
        return Region(self.x0 - margin, self.y0 - margin, self.x1 + margin, self.y1 + margin)

    def union(self, other: Region) -> Region:
        return Region(
            min(self.x0, other.x0), min(self.y0, other.y0), max(self.x1, other.x1), max(self.y1, other.y1)
        )

    @classmethod
    def around(cls, points: list[tuple[float, float]], margin: float = 0.0) -> Region:
        xs, ys = [p[0] for p in points], [p[1] for p in points]
        return cls(min(xs) - margin, min(ys) - margin, max(xs) + margin, max(ys) + margin)

    def to_json(self) -> list[float]:
        return [self.x0, self.y0, self.x1, self.y1]

    @classmethod
    def from_json(cls, v: Any) -> Region:
        if not isinstance(v, (list, tuple)) or len(v) != 4:
            raise ValueError(f"a region is [x0, y0, x1, y1], not {v!r:.40}")
        x0, y0, x1, y1 = (float(c) for c in v)
        if not all(math.isfinite(c) for c in (x0, y0, x1, y1)) or x0 > x1 or y0 > y1:
            raise ValueError(f"a region needs finite x0 <= x1 and y0 <= y1, not {v!r:.40}")
        return cls(x0, y0, x1, y1)


@dataclass(frozen=True)
class Subtrace:
    """Samples [start, end) of a trace that show `feature`; `severity`: sim s that would be
    gained if the behaviour were as good as possible (behaviour features only)."""

    feature: str
    start: int
    end: int
    severity: float = 0.0

    def overlap(self, other: Subtrace) -> float:
        """The share of this subtrace's samples that lie in `other` (Fig. 5.8's degree)."""
        n = self.end - self.start
        if n <= 0:
            return 0.0
        return max(0, min(self.end, other.end) - max(self.start, other.start)) / n

    def region(self, trace: BehaviourTrace, margin: float = 0.0) -> Region:
        return Region.around([(s.x, s.y) for s in trace.samples[self.start : self.end]], margin)


@dataclass(frozen=True)
class BehaviourFlaw:
    """A diagnosed flaw (Fig. 5.8): the behaviour subtrace, the environment subtrace that
    explains it, the diagnosis D-1..D-5 and CausedBy(behaviour, environment)."""

    diagnosis: str  # D-1 .. D-5
    behaviour: Subtrace
    explanation: Subtrace
    severity: float  # sim s
    explainability: float  # overlap degree, 0..1

    @property
    def category(self) -> str:
        return f"CausedBy({self.behaviour.feature}, {self.explanation.feature})"

    def to_json(self) -> dict[str, Any]:
        return {
            "diagnosis": self.diagnosis,
            "category": self.category,
            "behaviour": asdict(self.behaviour),
            "explanation": asdict(self.explanation),
            "severity": round(self.severity, 2),
            "explainability": round(self.explainability, 3),
        }
