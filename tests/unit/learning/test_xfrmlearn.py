"""XFRMLEARN's learning cycle (`XfrmLearn.learn`) on a model robot, called directly.

The model: the two rooms of `test_analysis` joined by a doorway; the robot drives from room A
through the doorway into room B. In the doorway it stops for 3 s (sonar crosstalk makes the
doorway look blocked) unless the plan's parameterization there switches the sonars off — the
flaw of the book's first session (R-1/2 on both doors, Fig. 5.12). Run durations vary with a
seeded noise. A model robot, not the system: the session on the real one is `rhino learn nav`.
"""

from __future__ import annotations

import random

import pytest

from src_agent.learning.rules import RuleStats
from src_agent.learning.skeleton import Skeleton
from src_agent.learning.srnp import Srnp
from src_agent.learning.trace import BehaviourTrace, TraceSample
from src_agent.learning.xfrmlearn import XfrmLearn
from tests.unit.learning.test_analysis import RES, _two_rooms

DOOR_Y = (3.2, 4.2)


class ModelRobot:
    """Executes a plan's parameterizations on the model: stops in the doorway while sonars are on."""

    def __init__(self, seed: int = 1) -> None:
        self.rng = random.Random(seed)
        self.runs = 0
        self.crosstalk = True  # the sonars see the doorway blocked
        self.door_speed = 0.3  # m/s whatever the plan says

    def run(self, plan: Srnp, label: str) -> BehaviourTrace | None:
        self.runs += 1
        samples: list[TraceSample] = []
        t, x, y, dt = 0.0, 3.0, 1.0, 0.1
        stopped = 0.0
        stop_for = 3.0 + self.rng.uniform(-0.5, 0.5)
        while y < 6.5:
            params = plan.parameters_at(x, y, {"sonar": True})
            in_door = DOOR_Y[0] - 0.3 <= y <= DOOR_Y[1]
            v = self.door_speed if in_door else 0.6 * self.rng.uniform(0.9, 1.1)
            if self.crosstalk and in_door and params["sonar"] and stopped < stop_for and y > DOOR_Y[0]:
                v, stopped = 0.0, stopped + dt
            samples.append(TraceSample(round(t, 3), x, y, 1.5708, v, 0.0, "doorway" if in_door else "office"))
            y += v * dt
            t += dt
        samples.append(TraceSample(round(t, 3), x, y, 1.5708, 0.0, 0.0, "office"))
        return BehaviourTrace("a->b", samples)


@pytest.fixture(scope="module")
def sk() -> Skeleton:
    return Skeleton(_two_rooms(), (0.0, 0.0), RES)


def test_a_session_learns_to_switch_the_sonars_off_in_the_doorway(sk, tmp_path) -> None:
    robot, stats = ModelRobot(), RuleStats()
    session = XfrmLearn(robot, sk, stats, runs=5, revisions=3, seed=2).learn(Srnp("a", "b"))
    accepted = [r for r in session.revisions if r.accepted]
    assert accepted and all(r.rule in ("R-2", "R-6") for r in accepted), [
        (r.rule, r.accepted, r.p_value) for r in session.revisions
    ]
    assert any(dict(sp.parameters).get("sonar") is False for sp in session.learned.subplans)
    assert session.learned.version == len(accepted)
    # the global test: the learned plan is faster on the whole task, significantly
    assert session.improvement > 0.1 and session.p_value < 0.05
    assert len(session.original_durations) == len(session.learned_durations) == 5
    # every revision tested was counted in the rules' statistics (eq. 5.1), and they persist
    for r in session.revisions:
        hp, hm = stats.counts(r.rule, r.diagnosis)
        assert (hp > 1) == r.accepted or hm > 1
    stats.save(tmp_path / "stats.json")
    assert RuleStats.load(tmp_path / "stats.json").counts(*_first(session)) == stats.counts(*_first(session))
    out = session.to_json()
    assert set(out) == {"original", "learned", "improvement", "p_value", "variance_p", "revisions"}
    assert set(out["original"]) == {"n", "mean", "std", "min", "max", "median", "var"}


def _first(session) -> tuple[str, str]:
    return session.revisions[0].rule, session.revisions[0].diagnosis


def test_revisions_that_do_not_help_are_rejected_and_not_proposed_again(sk) -> None:
    """Without sonar trouble the model is merely slow in the doorway (D-1), and no parameterization
    changes that: every revision is tested, found no faster and rejected; none is tried twice at
    the same place, and the plan stays the original."""
    robot = ModelRobot()
    robot.crosstalk, robot.door_speed = False, 0.2
    session = XfrmLearn(robot, sk, RuleStats(), runs=4, revisions=3, seed=5).learn(Srnp("a", "b"))
    assert session.revisions and not any(r.accepted for r in session.revisions)
    tried = [(r.rule, r.region) for r in session.revisions]
    assert len(tried) == len(set(tried))
    assert session.learned is session.original and session.improvement == 0.0
    assert robot.runs == 4 + 2 * 4 * len(session.revisions)  # detect, then alternating tests; no global test
