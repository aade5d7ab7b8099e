"""XFRMLEARN's "detect, diagnose, revise, and test" cycle (book §5.2, Fig. 5.3; §5.4).

Starting from a navigation task's plan (the default plan: the MDP navigation alone, or a plan
learned before), each cycle

1. *detects*: takes the behaviour trace of a typical run of the current plan (the run of median
   duration among the latest runs of the plan);
2. *diagnoses* its conspicuous stretches (`diagnosis.diagnose`: D-1..D-5, Fig. 5.8);
3. *revises*: draws one applicable transformation rule with probability proportional to its
   expected utility (`rules.candidates` / `rules.choose`, eq. 5.1) and applies it;
4. *tests*: runs the current and the revised plan alternately, `runs` times each, and measures
   the time spent in the region the revision affects plus a 1 m envelope; the revision is
   accepted when a one-sided Welch t-test gives 95 % confidence that it is faster there. The
   rule's success counts h⁺/h⁻ are updated either way.

A revision that was tested and rejected is not proposed again in the session. At the end the
learned plan is tested globally against the original on the whole task (alternately, `runs`
each): durations, one-sided p, the bootstrap probability that the variance dropped.

The runs are real: a `Runner` executes a plan on the robot and returns its behaviour trace.
Plain class; the command line (`rhino learn nav`) supplies the runner on the bus.
"""

from __future__ import annotations

import random
import statistics as pystats
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, Protocol

from src_agent.learning.diagnosis import AnalysisParams, diagnose, passage_points
from src_agent.learning.rules import Candidate, RuleContext, RuleStats, candidates, choose
from src_agent.learning.skeleton import Skeleton
from src_agent.learning.srnp import Srnp
from src_agent.learning.statistics import describe, faster, improvement, variance_dropped
from src_agent.learning.trace import BehaviourFlaw, BehaviourTrace, Region

TEST_ENVELOPE = 1.0  # m around the affected region that the local test measures (§5.5.3)


class Runner(Protocol):
    """Executes the task once under a plan on the robot; None when the run failed."""

    def run(self, plan: Srnp, label: str) -> BehaviourTrace | None: ...


@dataclass
class Revision:
    """One learning cycle's revision and its test (a row of Fig. 5.12)."""

    cycle: int
    diagnosis: str
    rule: str
    subplan: str
    region: Region
    accepted: bool
    p_value: float
    local_gain_s: float  # mean time saved in the test region
    original: list[float]  # times in the test region, current plan
    revised: list[float]  # the same, revised plan
    eu: float
    flaw: dict[str, Any]

    def to_json(self) -> dict[str, Any]:
        return {
            "diagnosis": self.diagnosis,
            "rule": self.rule,
            "region": [round(c, 2) for c in self.region.to_json()],
            "accepted": self.accepted,
            "p_value": round(self.p_value, 4),
            "local_gain_s": round(self.local_gain_s, 2),
        }


@dataclass
class Session:
    """What a learning session did and found."""

    original: Srnp
    learned: Srnp
    revisions: list[Revision] = field(default_factory=list)
    original_durations: list[float] = field(default_factory=list)
    learned_durations: list[float] = field(default_factory=list)
    p_value: float = 1.0
    variance_p: float = 0.0
    failed_runs: int = 0
    first_trace: BehaviourTrace | None = None  # a run of the original plan (for the figure)
    last_trace: BehaviourTrace | None = None  # a run of the learned plan
    flaws: list[BehaviourFlaw] = field(default_factory=list)  # the first cycle's diagnoses

    @property
    def improvement(self) -> float:
        if not self.original_durations or not self.learned_durations:
            return 0.0
        return improvement(self.original_durations, self.learned_durations)

    def to_json(self) -> dict[str, Any]:
        return {
            "original": _stats(self.original_durations),
            "learned": _stats(self.learned_durations),
            "improvement": round(self.improvement, 4),
            "p_value": round(self.p_value, 4),
            "variance_p": round(self.variance_p, 4),
            "revisions": [r.to_json() for r in self.revisions],
        }


def _stats(durations: list[float]) -> dict[str, Any]:
    if not durations:
        return {k: None for k in ("n", "mean", "std", "min", "max", "median", "var")} | {"n": 0}
    d = describe(durations)
    return {
        k: (d[k] if k == "n" else round(float(d[k]), 2))
        for k in ("n", "mean", "std", "min", "max", "median", "var")
    }


Progress = Callable[[str, dict[str, Any]], None]


class XfrmLearn:
    """One learning session on one navigation task."""

    def __init__(
        self,
        runner: Runner,
        skeleton: Skeleton,
        stats: RuleStats,
        runs: int = 7,
        revisions: int = 4,
        seed: int = 0,
        params: AnalysisParams | None = None,
        progress: Progress | None = None,
    ) -> None:
        if runs < 2:
            raise ValueError("a test needs at least 2 runs of each plan")
        self.runner, self.skeleton, self.stats = runner, skeleton, stats
        self.runs, self.max_revisions, self.params = runs, revisions, params or AnalysisParams()
        self.rng = random.Random(seed)
        self.progress = progress or (lambda _kind, _data: None)
        self.failed = 0

    # ------------------------------------------------------------------ runs
    def _run(self, plan: Srnp, label: str) -> BehaviourTrace | None:
        trace = self.runner.run(plan, label)
        if trace is None or len(trace.samples) < 2:
            self.failed += 1
            self.progress("run-failed", {"label": label})
            return None
        self.progress("run", {"label": label, "duration": trace.duration})
        return trace

    def _alternately(self, a: Srnp, b: Srnp, label: str) -> tuple[list[BehaviourTrace], list[BehaviourTrace]]:
        """`runs` runs of each plan, alternating a, b, a, b, … (variance-producing factors that
        drift during the test hit both plans alike, §5.5.3)."""
        ta: list[BehaviourTrace] = []
        tb: list[BehaviourTrace] = []
        for i in range(self.runs):
            for plan, out, which in ((a, ta, "current"), (b, tb, "revised")):
                t = self._run(plan, f"{label} {which} {i + 1}/{self.runs}")
                if t is not None:
                    out.append(t)
        return ta, tb

    # ------------------------------------------------------------------ the cycle
    def learn(self, plan: Srnp) -> Session:
        session = Session(plan, plan)
        current = plan
        traces = [t for t in (self._run(plan, f"detect {i + 1}/{self.runs}") for i in range(self.runs)) if t]
        rejected: set[tuple[str, Region]] = set()
        for cycle in range(1, self.max_revisions + 1):
            if not traces:
                break
            typical = sorted(traces, key=lambda t: t.duration)[len(traces) // 2]
            session.first_trace = session.first_trace or typical
            flaws = diagnose(typical, self.skeleton, self.params)
            if cycle == 1:
                session.flaws = flaws
            ctx = RuleContext(typical, self.skeleton, lambda tr, f: passage_points(tr, f, self.skeleton))
            cands = [
                c
                for c in candidates(flaws, current, ctx, self.stats)
                if (c.rule.name, self._region(c, current, ctx)) not in rejected
            ]
            cand = choose(cands, self.rng)
            self.progress("diagnosis", {"cycle": cycle, "flaws": [f.to_json() for f in flaws[:5]]})
            if cand is None:
                self.progress("no-revision", {"cycle": cycle})
                break
            revised = cand.apply(current, ctx)
            sp = revised.subplans[-1]
            self.progress(
                "revise",
                {
                    "cycle": cycle,
                    "rule": cand.rule.name,
                    "diagnosis": cand.flaw.diagnosis,
                    "subplan": sp.rpl(),
                },
            )
            region = sp.region.envelope(TEST_ENVELOPE)
            cur_traces, rev_traces = self._alternately(current, revised, f"cycle {cycle}")
            cur_t = [t.time_in(region) for t in cur_traces]
            rev_t = [t.time_in(region) for t in rev_traces]
            accepted, p = faster(cur_t, rev_t) if len(cur_t) >= 2 and len(rev_t) >= 2 else (False, 1.0)
            gain = pystats.fmean(cur_t) - pystats.fmean(rev_t) if cur_t and rev_t else 0.0
            self.stats.record(cand.rule.name, cand.flaw.diagnosis, accepted)
            rev = Revision(
                cycle,
                cand.flaw.diagnosis,
                cand.rule.name,
                sp.name,
                sp.region,
                accepted,
                p,
                gain,
                cur_t,
                rev_t,
                cand.eu,
                cand.flaw.to_json(),
            )
            session.revisions.append(rev)
            self.progress("tested", {"cycle": cycle, **rev.to_json()})
            if accepted:
                current, traces = revised, rev_traces
            else:
                rejected.add((cand.rule.name, sp.region))
                traces = cur_traces or traces
        session.learned = current
        if current is not plan:
            orig, learned = self._alternately(plan, current, "global test")
            session.original_durations = [t.duration for t in orig]
            session.learned_durations = [t.duration for t in learned]
            if len(orig) >= 2 and len(learned) >= 2:
                _ok, session.p_value = faster(session.original_durations, session.learned_durations)
                session.variance_p = variance_dropped(session.original_durations, session.learned_durations)
            session.last_trace = learned[len(learned) // 2] if learned else None
        else:
            session.original_durations = [t.duration for t in traces]
        session.failed_runs = self.failed
        return session

    @staticmethod
    def _region(c: Candidate, plan: Srnp, ctx: RuleContext) -> Region:
        """The region a candidate revision would affect (to recognise one already rejected)."""
        return c.apply(plan, ctx).subplans[-1].region
