"""XFRMLEARN's revise step (book §5.4.2): transformation rules R-1..R-6 and their expected utility.

A transformation rule is indexed by the diagnoses of the behaviour flaws it may eliminate. Its
condition part checks its applicability in the world the flaw happened in (the main axes Voronoi
skeleton and the clearance of the map around the robot's trace); its action part inserts one
subplan into the SRNP whose justification names the flaw.

Because the rules are heuristic, what they are worth is learned: h+(r, d) and h−(r, d) count
the accepted and the rejected revisions of rule r for diagnosis d (both start at 1, eq. 5.1), and
the expected utility of a revision is P(success) × severity × explainability × applicability
(Fig. 5.9: ?severity * ?degree * ?applicability, with eq. 5.1's estimate of the probability).
XFRMLEARN picks a revision with a probability proportional to that expected utility, and the
expected utility of the second most promising revision says how interesting the task remains.
"""

from __future__ import annotations

import json
import math
import os
import random
from abc import ABC, abstractmethod
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Protocol

from maps import b21
from src_agent.learning.srnp import Point, Srnp, Subplan, atomic_write_json
from src_agent.learning.trace import (
    CLOSE_OBSTACLE,
    FREE_SPACE,
    NARROW_PASSAGE,
    BehaviourFlaw,
    BehaviourTrace,
    Region,
    Subtrace,
    TraceSample,
)

MIN_PASSAGE = 0.2  # m between entry and exit points: shorter is no passage to traverse orthogonally
PASSAGE_MARGIN = 0.3  # m the activation region extends beyond the traversal of a narrow passage
OBSTACLE_MARGIN = 0.3  # m around a close-obstacle stretch
FREE_SPACE_MARGIN = 0.2  # m around a free-space stretch
TARGET_CLEARANCE = b21.RADIUS + 0.4  # m: what R-3 moves the path towards
MAX_SHIFT = 1.0  # m R-3 moves a path point at most
SHIFT_STEP = 0.1  # m per probe of the clearance gradient
MIN_GAIN = 0.05  # m of clearance a shifted point must gain to be worth a path constraint
SPEED_FACTOR = 1.3  # R-4's new target speed: this times the speed observed in the stretch ...
SPEED_FLOOR = 0.8  # ... but at least what free space allows the B21 (m/s) ...
SPEED_STEP = 0.05  # ... rounded to this (m/s)
MAX_HEADING_CHANGE = math.radians(60.0)  # a heading change beyond this is abrupt
SLOW_DOORWAY_SPEED = 0.3  # m/s: R-6's speed in the passage

_DIRECTIONS = tuple((math.cos(k * math.pi / 4), math.sin(k * math.pi / 4)) for k in range(8))


class Skeleton(Protocol):
    """What the rules need to know about the map: its main axes Voronoi skeleton and clearance."""

    def nearest(self, x: float, y: float) -> tuple[float, float, float]:
        """The skeleton point nearest (x, y) and its clearance: (sx, sy, clearance)."""
        ...

    def clearance(self, x: float, y: float) -> float:
        """Distance (m) from (x, y) to the nearest obstacle."""
        ...

    def narrowness(self, x: float, y: float) -> float:
        """How narrow the free space at (x, y) is."""
        ...


# (trace, flaw) -> (p1, p2): the skeleton points where the explanation enters and leaves the passage.
PassageFinder = Callable[[BehaviourTrace, BehaviourFlaw], tuple[Point, Point]]


@dataclass
class RuleContext:
    """What the rules know about the world the flaw happened in."""

    trace: BehaviourTrace
    skeleton: Skeleton
    passage: PassageFinder | None = None

    def samples(self, st: Subtrace) -> list[TraceSample]:
        return self.trace.samples[max(0, st.start) : max(0, st.end)]

    def passage_points(self, flaw: BehaviourFlaw) -> tuple[Point, Point] | None:
        """NavigationStep(?subtrace, traverseNarrowPassage(?p1, ?p2)): the skeleton points next to
        the first and the last sample of the explanation; None if there is no such stretch."""
        if self.passage is not None:
            try:
                return self.passage(self.trace, flaw)
            except ValueError:
                return None
        s = self.samples(flaw.explanation)
        if not s:
            return None
        a = self.skeleton.nearest(s[0].x, s[0].y)
        b = self.skeleton.nearest(s[-1].x, s[-1].y)
        return (a[0], a[1]), (b[0], b[1])


@dataclass(frozen=True)
class Proposal:
    """The subplan a rule would insert and how well its condition part holds (0..1)."""

    subplan: Subplan
    applicability: float


def justification(flaw: BehaviourFlaw) -> str:
    """The flaw a subplan is to eliminate, as its justification reads."""
    return f"{flaw.diagnosis} {flaw.category} severity {flaw.severity:.1f} s"


def _overlaps(a: Region, b: Region) -> bool:
    return a.x0 < b.x1 and b.x0 < a.x1 and a.y0 < b.y1 and b.y0 < a.y1


class Rule(ABC):
    """A transformation rule: indexed by diagnoses, checks its applicability, inserts a subplan.
    Each rule's condition and action part is its `propose`."""

    name = ""
    subplan = ""  # the name of the subplan it inserts
    indexed_by: tuple[str, ...] = ()
    explained_by = ""  # the environment feature the flaw's explanation must show
    # Rules whose subplan at the same place means the plan has already been revised there.
    revised_by: tuple[str, ...] = ()

    @abstractmethod
    def propose(self, flaw: BehaviourFlaw, ctx: RuleContext) -> Proposal | None:
        """The subplan this rule would insert for `flaw`, or None where its condition fails."""

    def applicable(self, flaw: BehaviourFlaw, ctx: RuleContext, srnp: Srnp | None = None) -> float:
        """Applicability 0..1 of this rule to `flaw` (0: not applicable, or — given the plan — the
        plan has already been revised by this rule at that place)."""
        p = self._proposal(flaw, ctx, srnp)
        return p.applicability if p else 0.0

    def apply(self, srnp: Srnp, flaw: BehaviourFlaw, ctx: RuleContext) -> Srnp:
        """The revised plan: `srnp` with the new subplan. ValueError if the rule does not apply."""
        p = self._proposal(flaw, ctx, srnp)
        if p is None:
            raise ValueError(f"{self.name} is not applicable to {flaw.diagnosis} {flaw.category} here")
        return srnp.with_subplan(p.subplan)

    def already_revised(self, srnp: Srnp, region: Region) -> bool:
        rules = self.revised_by or (self.name,)
        return any(sp.rule in rules and _overlaps(sp.region, region) for sp in srnp.subplans)

    def _proposal(self, flaw: BehaviourFlaw, ctx: RuleContext, srnp: Srnp | None) -> Proposal | None:
        if flaw.diagnosis not in self.indexed_by or flaw.explanation.feature != self.explained_by:
            return None
        p = self.propose(flaw, ctx)
        if p is None or p.applicability <= 0.0:
            return None
        if srnp is not None and self.already_revised(srnp, p.subplan.region):
            return None
        return p

    def _subplan(
        self,
        flaw: BehaviourFlaw,
        region: Region,
        constraints: Sequence[Point] = (),
        parameters: Sequence[tuple[str, Any]] = (),
    ) -> Subplan:
        return Subplan(
            self.subplan, region, tuple(constraints), tuple(parameters), justification(flaw), self.name
        )

    def __repr__(self) -> str:
        return f"<{self.name} {self.subplan}>"


class _NarrowPassageRule(Rule):
    """R-1, R-2 and R-6 share the condition: the explanation traverses a narrow passage from p1 to p2."""

    subplan = "TRAVERSE-NARROW-PASSAGE"
    explained_by = NARROW_PASSAGE
    constrain = False  # add (p1, p2) as path constraints
    parameters: tuple[tuple[str, Any], ...] = ()

    def propose(self, flaw: BehaviourFlaw, ctx: RuleContext) -> Proposal | None:
        pts = ctx.passage_points(flaw)
        samples = ctx.samples(flaw.explanation)
        if pts is None or not samples or math.dist(*pts) < MIN_PASSAGE:
            return None
        # The activation region covers the traversal and the path constraints: the robot that
        # follows the new constraints must still be inside the subplan's region.
        region = Region.around([(s.x, s.y) for s in samples] + list(pts), PASSAGE_MARGIN)
        constraints = pts if self.constrain else ()
        return Proposal(self._subplan(flaw, region, constraints, self.parameters), 1.0)


class TraverseNarrowPassage(_NarrowPassageRule):
    """R-1: traverse the passage orthogonally with maximal clearance — path constraints on the
    skeleton at its entry and exit — in colli's doorway mode (D-1: low speed in a narrow passage)."""

    name = "R-1"
    indexed_by = ("D-1",)
    revised_by = ("R-1", "R-6")
    constrain = True
    parameters = (("travel-mode", "doorway"),)


class SonarOffInPassage(_NarrowPassageRule):
    """R-2: switch the sonars off in the narrow passage where the robot stops (D-2): sonar
    crosstalk in doorways makes colli see obstacles that are not there."""

    name = "R-2"
    indexed_by = ("D-2",)
    revised_by = ("R-2", "R-6")
    parameters = (("sonar", False),)


class TraverseNarrowPassageSlowly(_NarrowPassageRule):
    """R-6, the macro rule: R-1's path constraints and R-2's sonar off, plus a low speed, in one
    subplan. Tested one at a time, R-1 and R-2 rarely improved a doorway significantly; together
    they did (§5.4.3)."""

    name = "R-6"
    indexed_by = ("D-1", "D-2")
    revised_by = ("R-1", "R-2", "R-6")
    constrain = True
    parameters = (("sonar", False), ("max-speed", SLOW_DOORWAY_SPEED))


def shift_away(skeleton: Skeleton, x: float, y: float) -> tuple[float, float, float]:
    """Follow the clearance gradient from (x, y) — probing 8 directions, SHIFT_STEP apart — until
    the clearance reaches TARGET_CLEARANCE, MAX_SHIFT has been moved or no probe gains clearance.
    Returns the point reached and its clearance."""
    c = skeleton.clearance(x, y)
    moved = 0.0
    while c < TARGET_CLEARANCE and moved + SHIFT_STEP <= MAX_SHIFT + 1e-9:
        probes = [(x + SHIFT_STEP * dx, y + SHIFT_STEP * dy) for dx, dy in _DIRECTIONS]
        cs = [skeleton.clearance(px, py) for px, py in probes]
        best = max(range(len(probes)), key=cs.__getitem__)
        if cs[best] <= c + 1e-9:
            break  # a local maximum of clearance
        (x, y), c = probes[best], cs[best]
        moved += SHIFT_STEP
    return x, y, c


class PassObstacle(Rule):
    """R-3: an extra path constraint that passes the close obstacle with more clearance (D-3, D-4)."""

    name = "R-3"
    subplan = "PASS-OBSTACLE"
    indexed_by = ("D-3", "D-4")
    explained_by = CLOSE_OBSTACLE

    def propose(self, flaw: BehaviourFlaw, ctx: RuleContext) -> Proposal | None:
        samples = ctx.samples(flaw.behaviour)
        if not samples:
            return None
        mid = samples[len(samples) // 2]
        c0 = ctx.skeleton.clearance(mid.x, mid.y)
        if c0 >= TARGET_CLEARANCE:
            return None  # the robot passed with enough clearance already
        x, y, c = shift_away(ctx.skeleton, mid.x, mid.y)
        if c - c0 < MIN_GAIN:
            return None
        applicability = min(1.0, (c - c0) / (TARGET_CLEARANCE - c0))
        region = Region.around([(s.x, s.y) for s in samples] + [(x, y)], OBSTACLE_MARGIN)
        return Proposal(self._subplan(flaw, region, [(x, y)]), applicability)


def faster_speed(observed: float) -> float:
    """R-4's new target speed for a stretch where the robot reached `observed` m/s."""
    v = round(round(observed * SPEED_FACTOR / SPEED_STEP) * SPEED_STEP, 2)
    return min(b21.MAX_SPEED, max(SPEED_FLOOR, v))


class TraverseFreeSpace(Rule):
    """R-4: a higher target speed where the robot crosses free space and its measured speed
    almost reaches the current target (D-5: driving slower than possible)."""

    name = "R-4"
    subplan = "TRAVERSE-FREE-SPACE"
    indexed_by = ("D-5",)
    explained_by = FREE_SPACE

    def propose(self, flaw: BehaviourFlaw, ctx: RuleContext) -> Proposal | None:
        samples = ctx.samples(flaw.behaviour)
        if not samples:
            return None
        observed = max(s.v for s in samples)
        speed = faster_speed(observed)
        if speed < observed + SPEED_STEP - 1e-9:
            return None  # already as fast as the robot may go
        # the whole stretch of free space the slow driving lay in: the robot accelerates there
        region = flaw.behaviour.region(ctx.trace, FREE_SPACE_MARGIN).union(
            flaw.explanation.region(ctx.trace, FREE_SPACE_MARGIN)
        )
        params = (("travel-mode", "hallway"), ("max-speed", speed))
        return Proposal(self._subplan(flaw, region, (), params), 1.0)


def heading_change(samples: Sequence[TraceSample]) -> tuple[float, int]:
    """The heading swing (rad) within the samples — the spread of the unwrapped heading — and
    the index of the sample where the heading changes fastest."""
    if len(samples) < 2:
        return 0.0, 0
    unwrapped = [samples[0].theta]
    for a, b in zip(samples, samples[1:]):
        d = math.remainder(b.theta - a.theta, math.tau)
        unwrapped.append(unwrapped[-1] + d)
    swing = max(unwrapped) - min(unwrapped)
    rates = []
    for i in range(len(samples)):
        lo, hi = max(0, i - 1), min(len(samples) - 1, i + 1)
        dt = samples[hi].t - samples[lo].t
        rates.append(abs(unwrapped[hi] - unwrapped[lo]) / dt if dt > 0 else 0.0)
    return swing, max(range(len(rates)), key=rates.__getitem__)


class SmoothHeading(Rule):
    """R-5: an extra path constraint against an abrupt change of heading (D-2): the skeleton point
    nearest the place where the heading changes most, so the MDP path bends there gradually."""

    name = "R-5"
    subplan = "SMOOTH-HEADING"
    indexed_by = ("D-2",)
    explained_by = NARROW_PASSAGE

    def propose(self, flaw: BehaviourFlaw, ctx: RuleContext) -> Proposal | None:
        samples = ctx.samples(flaw.behaviour)
        swing, i = heading_change(samples)
        if swing <= MAX_HEADING_CHANGE:
            return None
        sx, sy, _ = ctx.skeleton.nearest(samples[i].x, samples[i].y)
        region = Region.around([(s.x, s.y) for s in samples] + [(sx, sy)], PASSAGE_MARGIN)
        return Proposal(self._subplan(flaw, region, [(sx, sy)]), min(1.0, swing / math.pi))


RULES: tuple[Rule, ...] = (
    TraverseNarrowPassage(),
    SonarOffInPassage(),
    PassObstacle(),
    TraverseFreeSpace(),
    SmoothHeading(),
    TraverseNarrowPassageSlowly(),
)


def rule_named(name: str, rules: Iterable[Rule] = RULES) -> Rule:
    for r in rules:
        if r.name == name:
            return r
    raise KeyError(f"no transformation rule {name}")


class RuleStats:
    """h+(r, d) and h−(r, d): accepted and rejected revisions per rule and diagnosis (eq. 5.1)."""

    def __init__(self, counts: dict[tuple[str, str], tuple[int, int]] | None = None) -> None:
        self._counts: dict[tuple[str, str], tuple[int, int]] = dict(counts or {})

    def counts(self, rule: str | Rule, diagnosis: str) -> tuple[int, int]:
        """(h+, h−), both initialised to 1."""
        return self._counts.get((_rule_name(rule), diagnosis), (1, 1))

    def p_success(self, rule: str | Rule, diagnosis: str) -> float:
        """h+ / (h+ + h−): the crude estimate of P(success(r) | correct(b))."""
        hp, hm = self.counts(rule, diagnosis)
        return hp / (hp + hm)

    def record(self, rule: str | Rule, diagnosis: str, success: bool) -> None:
        """Count the outcome of one tested revision."""
        hp, hm = self.counts(rule, diagnosis)
        self._counts[_rule_name(rule), diagnosis] = (hp + 1, hm) if success else (hp, hm + 1)

    def to_json(self) -> list[dict[str, Any]]:
        return [
            {"rule": r, "diagnosis": d, "h+": hp, "h-": hm}
            for (r, d), (hp, hm) in sorted(self._counts.items())
        ]

    @classmethod
    def from_json(cls, data: Any) -> RuleStats:
        if not isinstance(data, list):
            raise ValueError("rule statistics are a list of {rule, diagnosis, h+, h-}")
        counts: dict[tuple[str, str], tuple[int, int]] = {}
        for e in data:
            if (
                not isinstance(e, dict)
                or not isinstance(e.get("rule"), str)
                or not isinstance(e.get("diagnosis"), str)
            ):
                raise ValueError(f"a rule statistic needs a rule and a diagnosis, not {e!r:.60}")
            hp, hm = e.get("h+"), e.get("h-")
            if not (_is_count(hp) and _is_count(hm)):
                raise ValueError(f"{e['rule']} {e['diagnosis']}: h+ and h- are counts from 1, not {hp}, {hm}")
            counts[e["rule"], e["diagnosis"]] = (int(hp), int(hm))  # type: ignore[arg-type]  # _is_count
        return cls(counts)

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> RuleStats:
        """No file yet: fresh statistics. A corrupt file: ValueError naming it."""
        p = Path(path)
        try:
            text = p.read_text(encoding="utf-8")
        except FileNotFoundError:
            return cls()
        except OSError as exc:
            raise ValueError(f"rule statistics {p}: cannot read: {exc.strerror or exc}") from None
        try:
            return cls.from_json(json.loads(text))
        except ValueError as exc:  # json.JSONDecodeError is one
            raise ValueError(f"rule statistics {p}: {exc}") from None

    def save(self, path: str | os.PathLike[str]) -> None:
        atomic_write_json(Path(path), self.to_json())


def _is_count(h: Any) -> bool:
    return isinstance(h, int) and not isinstance(h, bool) and h >= 1


def _rule_name(rule: str | Rule) -> str:
    return rule if isinstance(rule, str) else rule.name


@dataclass(frozen=True)
class Candidate:
    """A possible revision: `rule` applied to `flaw`, with its applicability and expected utility."""

    rule: Rule
    flaw: BehaviourFlaw
    applicability: float
    eu: float

    def apply(self, srnp: Srnp, ctx: RuleContext) -> Srnp:
        return self.rule.apply(srnp, self.flaw, ctx)


def candidates(
    flaws: Iterable[BehaviourFlaw],
    srnp: Srnp,
    ctx: RuleContext,
    stats: RuleStats,
    rules: Sequence[Rule] = RULES,
) -> list[Candidate]:
    """Every applicable (rule, flaw) pair with EU = P(success) × severity × explainability ×
    applicability, the most promising first. Revisions with no expected utility are left out."""
    out = []
    for flaw in flaws:
        for rule in rules:
            if flaw.diagnosis not in rule.indexed_by:
                continue
            a = rule.applicable(flaw, ctx, srnp)
            eu = stats.p_success(rule.name, flaw.diagnosis) * flaw.severity * flaw.explainability * a
            if a > 0.0 and eu > 0.0:
                out.append(Candidate(rule, flaw, a, eu))
    out.sort(key=lambda c: (-c.eu, c.rule.name))
    return out


def choose(cands: Sequence[Candidate], rng: random.Random) -> Candidate | None:
    """A revision drawn with a probability proportional to its expected utility, so that rules
    that look less promising are still tried now and then and their statistics can improve."""
    pool = [c for c in cands if c.eu > 0.0]
    if not pool:
        return None
    r = rng.random() * sum(c.eu for c in pool)
    acc = 0.0
    for c in pool:
        acc += c.eu
        if r < acc:
            return c
    return pool[-1]


def interest(cands: Sequence[Candidate]) -> float:
    """How interesting the task remains for XFRMLEARN: the expected utility of the second most
    promising revision (the best is about to be tried); 0 with fewer than two."""
    eus = sorted((c.eu for c in cands), reverse=True)
    return eus[1] if len(eus) > 1 else 0.0
