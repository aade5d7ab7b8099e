"""Probabilistic hybrid action models (PHAMs, book §4.2–4.3): control modes, flows, jumps.

A navigation task is a hybrid process: within a control mode (the travel mode colli is in,
the target point it drives to) the robot's position changes by a constant flow (its velocity
along the current leg of the route); a jump condition (a region entered, a leg ended, the plan
setting another travel mode) ends the mode, and the successor mode is drawn from probability
ranges whose bounds are dyadic fractions i/2^n (L1633–1641: jumpSuccessor(e, cm', [i, j]),
probRange(e, 2^n)) — e.g. 12/16 of the time the office-mode speed of a fast leg, 4/16 a slower
one. Between events the state is interpolated from the mode's start and flow (stateVarVals),
so a state is only materialised where something happens.

`NavigationPham` holds the calibrated flows (speeds per travel mode as mode successors, the
turn rate of turning in place, the start-up delay of a navigation task); `FollowPath` is one
running navigation process: the route as a polyline, where the robot is on it, its current
flow, and when it reaches a given arc length.
"""

from __future__ import annotations

import math
import random
from bisect import bisect_left
from collections.abc import Hashable, Mapping, Sequence
from dataclasses import dataclass, field

Point = tuple[float, float]


@dataclass(frozen=True)
class Successor:
    """jumpSuccessor(e, value, [lo, hi]): the successor `value` for draws lo <= u < hi of 2^bits."""

    value: Hashable
    lo: int
    hi: int


@dataclass(frozen=True)
class ModeSuccessors:
    """The probabilistic successors of one jump, with dyadic probability ranges."""

    bits: int
    successors: tuple[Successor, ...]

    def __post_init__(self) -> None:
        if not 0 <= self.bits <= 16:
            raise ValueError(f"probRange 2^{self.bits}: bits must be 0..16")
        at = 0
        for s in self.successors:
            if s.lo != at or s.hi <= s.lo:
                raise ValueError(f"probability ranges must tile [0, 2^{self.bits}) in order: {self}")
            at = s.hi
        if at != 1 << self.bits:
            raise ValueError(f"probability ranges end at {at}, not at 2^{self.bits} = {1 << self.bits}")

    @classmethod
    def of(cls, probabilities: Mapping[Hashable, float], bits: int = 4) -> ModeSuccessors:
        """Quantise probabilities to ranges of 2^bits (largest remainders; a possible value keeps
        at least one slot)."""
        if not probabilities:
            raise ValueError("a jump needs at least one successor")
        total = sum(probabilities.values())
        if total <= 0 or any(p < 0 for p in probabilities.values()):
            raise ValueError(f"successor probabilities must be >= 0 and not all 0: {dict(probabilities)}")
        slots = 1 << bits
        if len(probabilities) > slots:
            raise ValueError(f"{len(probabilities)} successors do not fit 2^{bits} slots")
        exact = {v: p / total * slots for v, p in probabilities.items()}
        counts = {
            v: max(1 if p > 0 else 0, math.floor(x)) for v, x in exact.items() for p in [probabilities[v]]
        }
        by_remainder = sorted(exact, key=lambda v: exact[v] - math.floor(exact[v]), reverse=True)
        while sum(counts.values()) < slots:
            for v in by_remainder:
                if sum(counts.values()) < slots:
                    counts[v] += 1
        while sum(counts.values()) > slots:
            v = max(counts, key=lambda k: counts[k] - exact[k])
            counts[v] -= 1
        out, at = [], 0
        for v, n in counts.items():
            if n:
                out.append(Successor(v, at, at + n))
                at += n
        return cls(bits, tuple(out))

    @classmethod
    def certain(cls, value: Hashable) -> ModeSuccessors:
        return cls(0, (Successor(value, 0, 1),))

    def draw(self, rng: random.Random) -> Hashable:
        u = rng.getrandbits(self.bits) if self.bits else 0
        for s in self.successors:
            if u < s.hi:
                return s.value
        raise AssertionError("ranges tile the draws")

    def probability(self, value: Hashable) -> float:
        return sum(s.hi - s.lo for s in self.successors if s.value == value) / (1 << self.bits)

    def mean(self) -> float:
        return sum(float(s.value) * (s.hi - s.lo) for s in self.successors) / (1 << self.bits)  # type: ignore[arg-type]

    def __str__(self) -> str:
        parts = [f"jumpSuccessor(e, {s.value}, [{s.lo}, {s.hi}])" for s in self.successors]
        return " ".join(parts) + f" probRange(e, {1 << self.bits})"


@dataclass(frozen=True)
class Duration:
    """A duration distribution: a base plus mode successors of extra seconds (sampled)."""

    successors: ModeSuccessors

    @classmethod
    def fixed(cls, seconds: float) -> Duration:
        return cls(ModeSuccessors.certain(round(seconds, 2)))

    def draw(self, rng: random.Random) -> float:
        return float(self.successors.draw(rng))  # type: ignore[arg-type]

    def mean(self) -> float:
        return self.successors.mean()


@dataclass(frozen=True)
class NavigationPham:
    """The flows of navigation: speed successors per travel mode, turning, start-up delay."""

    speeds: Mapping[str, ModeSuccessors]  # travel mode -> successors of the speed (m/s)
    turn_rate: float = 0.8  # rad/s turning in place
    turn_in_place: float = math.radians(60)  # headings this far off the route are turned first
    start_delay: Duration = field(default_factory=lambda: Duration.fixed(0.5))  # planning, colli's start

    def speed(self, mode: str, rng: random.Random) -> float:
        successors = self.speeds.get(mode) or self.speeds["office"]
        return float(successors.draw(rng))  # type: ignore[arg-type]


def heading_of(a: Point, b: Point) -> float:
    return math.atan2(b[1] - a[1], b[0] - a[0])


def angle_between(a: float, b: float) -> float:
    return abs((a - b + math.pi) % (2 * math.pi) - math.pi)


class FollowPath:
    """One navigation process: a polyline route and the robot's progress along it.

    `s` is the arc length reached at `t` under the current flow `speed`; `at(t)` interpolates
    (stateVarVals), `time_to(s)` is when the current flow reaches arc length s, `jump(t, v)`
    materialises the state at t and continues with flow v.
    """

    __slots__ = ("path", "cum", "length", "t", "s", "speed")

    def __init__(self, path: Sequence[Point], t: float) -> None:
        self.path = list(path)
        self.cum = [0.0]
        for (ax, ay), (bx, by) in zip(self.path, self.path[1:]):
            self.cum.append(self.cum[-1] + math.hypot(bx - ax, by - ay))
        self.length = self.cum[-1]  # (the route never changes: read at every event of the task)
        self.t, self.s, self.speed = t, 0.0, 0.0

    def s_at(self, t: float) -> float:
        return min(self.length, self.s + max(0.0, t - self.t) * self.speed)

    def point_at(self, s: float) -> Point:
        s = min(max(s, 0.0), self.length)
        cum = self.cum
        if len(cum) < 2:
            return self.path[-1]
        i = min(bisect_left(cum, s, 1), len(cum) - 1)  # the first leg that ends at or after s
        seg = cum[i] - cum[i - 1]
        u = 0.0 if seg <= 0 else (s - cum[i - 1]) / seg
        (ax, ay), (bx, by) = self.path[i - 1], self.path[i]
        return (ax + (bx - ax) * u, ay + (by - ay) * u)

    def at(self, t: float) -> Point:
        return self.point_at(self.s_at(t))

    def jump(self, t: float, speed: float) -> None:
        self.s, self.t, self.speed = self.s_at(t), t, speed

    def time_to(self, s: float) -> float:
        if s <= self.s:
            return self.t
        if self.speed <= 0:
            return math.inf
        return self.t + (s - self.s) / self.speed
