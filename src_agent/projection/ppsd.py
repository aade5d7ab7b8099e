"""Probabilistic prediction-based schedule debugging (PPSD, book §6.1.3, Fig. 6.3, and §6.1.5).

The heuristic schedule generator of P-2 knows only what it has been told: a letter of unknown
colour looks harmless, the opportunity mechanism loads whatever it finds when a door opens, and
its time estimates know no doors closing or opportunities interrupting the tour. PPSD looks
ahead: it projects the courier's plan — schedule, opportunities, reactive rescheduling and all
— in N execution scenarios sampled from the belief state, asks each projected timeline for the
flaws of every class it knows (`flaws.detect`), classifies each flaw from its count with the
class's θ and τ (`detectors.classify_flaw`: the detector Det(f, N, k) whose false-alarm risk at
τ is at most 5 %), and revises the plan with a rule of the class; it keeps the revision that
projects best, and only if it projects better than the plan, and repeats until no flaw is to be
eliminated (hill-climbing, Fig. 6.3):

    repeat
      ES    <- RANDOMLY-PROJECT(plan, belief, N)
      FLAWS <- flaws of ES classified "eliminate"
      plan  <- the best of APPLY(rule, flaw) for the rules of the most probable flaw's class,
               kept only if it projects better (less flaw probability, then an earlier finish)
    until FLAWS = {} or no rule helps

The table of flaw classes and their revision rules (`FLAW_CLASSES`, `RULES`):

* two-same-colour-letters (θ 20 %, τ 0.1 %: a mix-up is a wrong delivery) → SEPARATE-LETTERS:
  the pair never on board together — the scheduler never plans it, an opportunity does not load
  one while the other is carried (the book's option 3, L2583);
* deadline-missed (θ 50 %, τ 5 %, the book's values) → MOVE-EARLIER: the request delivered
  before anything else; POSTPONE-OPPORTUNITIES: the waiting opportunities are not taken until
  it is delivered (an opportunity that would break a deadline, L1483).

A rule that raises, or returns constraints about requests that are not pending, is logged,
counted (`Debugging.rule_errors`) and skipped: the plan is never revised by it. Each round is
reported (projections, wall time, the flaws found and their verdicts).

The debugger is the strategic method of the courier's plan adaptors: it runs only when a flaw is
possible at all (two pending letters whose colours may be equal, or a deadline), and remembers
the situation it last debugged, so the projections are not repeated on every door seen while
nothing changed. On the realtime clock it hands the snapshot to the process module
RUNTIME-PLAN (`runtime_plan.py`: a worker process; the book: PPSD is too slow to be a plan
adaptation tactic): the heuristic schedule is installed at once, the plan loop keeps reacting,
and the better plan found later comes back through BEST-PLAN / BETTER-PLAN?, which the courier
swaps in (`adopt`). On the virtual clock (projection, tests) it projects in line, so runs stay
deterministic.
"""

from __future__ import annotations

import dataclasses
import logging
import random
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from src_agent.adaptors.scheduler import Constraints
from src_agent.courier import Courier
from src_agent.knowledge import MapKnowledge
from src_agent.projection.belief import BeliefState, Sample
from src_agent.projection.detectors import Det, binomial_tail, classify_flaw
from src_agent.projection.projector import HORIZON, Flaw, collected_per_scenario, project
from src_agent.requests import Request
from src_agent.snapshot import CourierSnapshot

log = logging.getLogger(__name__)

# execution scenarios per projected plan: telling the mix-up class's θ = 20 % from τ = 0.1 % with
# 95 % accuracy takes 14 (samples_needed(0.2, 0.001, criterion="exact") = Det(f,14,1)); a flaw
# between τ and θ "does not matter much either way" (§4.4.4) and may go unseen
SAMPLES = 16
ROUNDS = 3
BETA = 0.95  # the detectors' accuracy


@dataclass(frozen=True)
class FlawClass:
    theta: float  # a flaw at least this probable is to be eliminated
    tau: float  # one at most this probable is hallucinated
    rules: tuple[str, ...]  # the revision rules that may eliminate it, tried in turn


FLAW_CLASSES = {
    "two-same-colour-letters": FlawClass(0.2, 0.001, ("SEPARATE-LETTERS",)),
    "deadline-missed": FlawClass(0.5, 0.05, ("MOVE-EARLIER", "POSTPONE-OPPORTUNITIES")),
}

Rule = Callable[[Constraints, Flaw, CourierSnapshot], Constraints | None]


def _separate_letters(c: Constraints, flaw: Flaw, snap: CourierSnapshot) -> Constraints | None:
    return dataclasses.replace(c, exclusive=c.exclusive | {frozenset(flaw.requests)})


def _move_earlier(c: Constraints, flaw: Flaw, snap: CourierSnapshot) -> Constraints | None:
    rid = flaw.requests[0]
    return None if rid in c.urgent else dataclasses.replace(c, urgent=(*c.urgent, rid))


def _postpone_opportunities(c: Constraints, flaw: Flaw, snap: CourierSnapshot) -> Constraints | None:
    rid = flaw.requests[0]
    waiting = {r.id for r in snap.requests if r.mode == "opportunity" and r.id != rid} - c.postponed
    if not waiting:
        return None
    urgent = c.urgent if rid in c.urgent else (*c.urgent, rid)
    return dataclasses.replace(c, urgent=urgent, postponed=c.postponed | waiting)


RULES: dict[str, Rule] = {
    "SEPARATE-LETTERS": _separate_letters,
    "MOVE-EARLIER": _move_earlier,
    "POSTPONE-OPPORTUNITIES": _postpone_opportunities,
}


@dataclass
class Diagnosis:
    """The flaws of a plan over the sampled scenarios: in how many each occurred, its
    probability (by the samples' weights), the verdict of its class's detector, the expected
    finish."""

    probability: dict[Flaw, float]
    occurrences: dict[Flaw, int]
    n: int
    finish: float

    def verdict(self, flaw: Flaw) -> str:
        fc = FLAW_CLASSES[flaw.kind]
        return classify_flaw(self.occurrences[flaw], self.n, fc.theta, fc.tau, BETA)

    def to_eliminate(self) -> list[tuple[Flaw, float]]:
        found = [(f, p) for f, p in self.probability.items() if self.verdict(f) == "eliminate"]
        return sorted(found, key=lambda fp: (-fp[1], fp[0].kind, fp[0].requests))

    def total(self) -> float:
        return sum(self.probability.values())

    def key(self) -> tuple[float, float]:
        return (round(self.total(), 9), self.finish)

    def detector(self, flaw: Flaw) -> Det:
        """The Det(f, n, k) the verdict amounts to: k the fewest occurrences whose false-alarm
        risk at the class's τ is at most 1 − β."""
        tau = FLAW_CLASSES[flaw.kind].tau
        k = next((k for k in range(1, self.n + 1) if binomial_tail(self.n, k, tau) <= 1.0 - BETA), self.n)
        return Det(self.n, k)

    def report(self) -> list[dict[str, Any]]:
        return [
            {
                "flaw": f.describe(),
                "occurrences": self.occurrences[f],
                "of": self.n,
                "probability": round(p, 3),
                "detector": str(self.detector(f)),
                "verdict": self.verdict(f),
            }
            for f, p in sorted(self.probability.items(), key=lambda fp: -fp[1])
        ]


@dataclass
class Debugging:
    """What one run of the debugger found and did."""

    constraints: Constraints
    revisions: list[dict[str, Any]] = field(default_factory=list)
    diagnosis: Diagnosis | None = None
    projections: int = 0
    wall_ms: float = 0.0
    rounds: list[dict[str, Any]] = field(default_factory=list)  # per round: projections, ms, flaws
    rule_errors: int = 0  # revision rules that raised or made invalid constraints

    @property
    def exclusive(self) -> frozenset[frozenset[str]]:
        return self.constraints.exclusive


def flaw_possible(requests: list[Request], container: dict[str, str | None]) -> bool:
    """A flaw PPSD knows is possible at all: two pending letters whose colours may be equal (one
    unknown, or both the same), or a pending request with a deadline."""
    pending = [r for r in requests if not r.ended]
    if any(r.deadline is not None for r in pending):
        return True
    letters = [r.colour or container.get(r.id) for r in pending if r.kind == "letter"]
    known = [c for c in letters if c is not None]
    return len(letters) >= 2 and (len(known) < len(letters) or len(set(known)) < len(known))


def diagnose(
    snap: CourierSnapshot,
    km: MapKnowledge,
    constraints: Constraints,
    samples: list[Sample],
    horizon: float = HORIZON,
) -> Diagnosis:
    probability: dict[Flaw, float] = {}
    occurrences: dict[Flaw, int] = {}
    finish = 0.0
    with collected_per_scenario() as collect:
        for sample in samples:
            es = project(snap, km, sample, constraints, horizon)
            finish += sample.weight * es.finish
            for flaw in {f for f in es.flaws if f.kind in FLAW_CLASSES}:
                probability[flaw] = probability.get(flaw, 0.0) + sample.weight
                occurrences[flaw] = occurrences.get(flaw, 0) + 1
            es.discard()
            del es
            collect()
    weight = sum(s.weight for s in samples) or 1.0
    return Diagnosis(
        {f: p / weight for f, p in probability.items()}, occurrences, len(samples), finish / weight
    )


def _valid(c: Constraints, snap: CourierSnapshot) -> bool:
    """Constraints about pending requests only, pairs of two, no request urgent twice."""
    pending = {r.id for r in snap.requests if not r.ended}
    return (
        c.requests() <= pending
        and all(len(p) == 2 for p in c.exclusive)
        and len(set(c.urgent)) == len(c.urgent)
    )


def _revision(
    rule: str,
    flaw: Flaw,
    p: float,
    diagnosis: Diagnosis,
    before: Constraints,
    after: Constraints,
    revised: Diagnosis,
) -> dict[str, Any]:
    out: dict[str, Any] = {
        "rule": rule,
        "flaw": flaw.describe(),
        "probability": round(p, 3),
        "occurrences": diagnosis.occurrences[flaw],
        "of": diagnosis.n,
        "detector": str(diagnosis.detector(flaw)),
        "requests": sorted(after.requests() - before.requests() or set(flaw.requests)),
        "finish_before": round(diagnosis.finish, 1),
        "finish_after": round(revised.finish, 1),
        "flaw_probability_after": round(revised.total(), 3),
    }
    if after.exclusive != before.exclusive:
        out["exclusive"] = sorted(next(iter(after.exclusive - before.exclusive)))
    if after.urgent != before.urgent:
        out["urgent"] = [r for r in after.urgent if r not in before.urgent]
    if after.postponed != before.postponed:
        out["postponed"] = sorted(after.postponed - before.postponed)
    return out


def ppsd(
    snap: CourierSnapshot,
    km: MapKnowledge,
    rng: random.Random,
    samples: int = SAMPLES,
    horizon: float = HORIZON,
    rules: dict[str, Rule] | None = None,
) -> Debugging:
    """Debug the plan of `snap`: the constraints to schedule with, and the revisions made.
    `rules`: the revision rules by name (default `RULES`)."""
    table = RULES if rules is None else rules
    t0 = time.perf_counter()
    scenarios = BeliefState.of(snap, km).scenarios(samples, rng)
    current = Constraints(snap.exclusive, snap.urgent, snap.postponed)
    diagnosis = diagnose(snap, km, current, scenarios, horizon)
    out = Debugging(current, projections=len(scenarios))
    for _ in range(ROUNDS):
        t_round, projections = time.perf_counter(), out.projections
        probable = diagnosis.to_eliminate()
        round_report: dict[str, Any] = {"flaws": diagnosis.report()}
        best: tuple[Diagnosis, Constraints, dict[str, Any]] | None = None
        for flaw, p in probable[:1]:  # the most probable flaw: the rules of its class
            for name in FLAW_CLASSES[flaw.kind].rules:
                try:
                    candidate = table[name](current, flaw, snap)
                except Exception as error:  # a broken rule never breaks the debugger
                    out.rule_errors += 1
                    log.warning("PPSD: revision rule %s raised on %s: %r", name, flaw.describe(), error)
                    continue
                if candidate is None or candidate == current:
                    continue
                if not _valid(candidate, snap):
                    out.rule_errors += 1
                    log.warning("PPSD: revision rule %s made invalid constraints %s", name, candidate)
                    continue
                revised = diagnose(snap, km, candidate, scenarios, horizon)
                out.projections += len(scenarios)
                if revised.key() < diagnosis.key() and (best is None or revised.key() < best[0].key()):
                    best = (
                        revised,
                        candidate,
                        _revision(name, flaw, p, diagnosis, current, candidate, revised),
                    )
        round_report["projections"] = out.projections - projections
        round_report["wall_ms"] = round((time.perf_counter() - t_round) * 1000.0, 1)
        out.rounds.append(round_report)
        if best is None:
            break  # no flaw to eliminate, or no rule helps: keep the plan as it is
        diagnosis, current = best[0], best[1]
        out.revisions.append(best[2])
    out.constraints, out.diagnosis = current, diagnosis
    out.wall_ms = (time.perf_counter() - t0) * 1000.0
    return out


class ScheduleDebugger:
    """PPSD as the strategic method of the courier's plan adaptors."""

    def __init__(
        self, km: MapKnowledge, seed: int = 0, samples: int = SAMPLES, background: bool = False
    ) -> None:
        """`background`: debug through the courier interpreter's RUNTIME-PLAN process module."""
        self.km, self.rng, self.samples = km, random.Random(seed), samples
        self.background = background
        self._last: tuple | None = None

    def situation(self, snap: CourierSnapshot) -> tuple:
        """What the debugging depends on, short of the robot's exact position."""
        return (
            tuple((r.id, r.mode, r.colour, snap.phases[r.id], r.at, r.to, r.deadline) for r in snap.requests),
            tuple(sorted(snap.closed())),
            (snap.exclusive, snap.urgent, snap.postponed),
            tuple(sorted(snap.container.items())),
        )

    def debug(self, courier: Courier) -> bool:
        """Run PPSD on the courier's plan if a flaw is possible and the situation is new; True if
        it revised the plan in line (the courier then schedules anew). In the background the
        task goes to RUNTIME-PLAN and False is returned."""
        if not flaw_possible(list(courier.requests.values()), courier.container):
            return False
        snap = courier.snapshot()
        key = self.situation(snap)
        if key == self._last:
            return False  # debugged already
        self._last = key
        if not self.background:
            return self.adopt(courier, ppsd(snap, self.km, self.rng, self.samples))
        courier.ip.process_modules.get("RUNTIME-PLAN").start({"task": snap, "seed": self.rng.getrandbits(32)})
        return False

    def adopt(self, courier: Courier, result: Debugging) -> bool:
        """Take the revisions of `result` that are still about pending requests; True if any."""
        pending = {r.id for r in courier.requests.values() if not r.ended}
        revisions = [rev for rev in result.revisions if set(rev["requests"]) <= pending]
        if not revisions:
            return False
        courier.schedule_debugged(revisions, result.constraints, result.projections, result.wall_ms)
        self._last = self.situation(courier.snapshot())
        return True
