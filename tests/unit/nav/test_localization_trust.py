"""The localization's trust in its belief (`TrustMonitor`) and its update budget (`BudgetGovernor`),
called directly with made-up estimates and costs."""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass, field

import pytest

from modules.localization.trust import LEVELS, BudgetGovernor, TrustMonitor, TrustParams

PARAMS = TrustParams(localized_accuracy=0.5, lost_accuracy=1.0, lost_ratio=0.9, retest_move=0.5)


@dataclass
class Est:
    """An estimate as `Mcl.estimate` gives it (the fields the monitor reads)."""

    accuracy: float = 0.1
    ambiguity: int = 1
    likelihood_ratio: float = 1.0
    x: float = 20.0
    y: float = 10.6
    theta: float = math.pi


@dataclass
class Belief:
    """The particle filter as the monitor sees it: look-alike places a global search held."""

    rivals: list[int] = field(default_factory=list)
    resets: int = 0
    rechecks: int = 0

    def recheck_rivals(self) -> int:
        self.rechecks += 1
        return self.rivals.pop(0) if self.rivals else 0


def at(x: float, theta: float = 0.0) -> tuple[float, float, float]:
    """An odometry pose x m along odometry's x axis."""
    return (x, 0.0, theta)


def monitor(belief: Belief | None = None, mode: str = "global") -> TrustMonitor:
    return TrustMonitor(PARAMS, belief if belief is not None else Belief(), mode)


# ---------------------------------------------------------------------- trust
def test_a_pose_told_is_trusted_at_once() -> None:
    m = monitor()
    m.track()
    assert m.mode == "tracking" and not m.trusted
    m.told()
    assert m.assess(Est(), at(0.0)) is True


def test_a_belief_that_narrowed_is_trusted_only_after_the_retest_move(caplog) -> None:
    m = monitor()
    caplog.set_level(logging.INFO)
    assert m.assess(Est(), at(0.0)) is False  # narrowed here: not yet tested from elsewhere
    assert m.regained_at == at(0.0)
    assert m.assess(Est(), at(0.0, theta=2.0)) is False  # turning is no other standpoint
    assert m.assess(Est(), at(0.3)) is False
    assert m.mode == "global"
    assert m.assess(Est(), at(0.5)) is True
    assert m.trusted and m.mode == "tracking"
    assert "localized at (20.00, 10.60, 180 deg); sensor resets so far 0" in caplog.messages
    assert m.assess(Est(), at(0.6)) is True


def test_a_belief_that_widens_again_before_the_retest_starts_the_retest_anew() -> None:
    m = monitor()
    assert m.assess(Est(), at(0.0)) is False
    assert m.assess(Est(accuracy=0.7), at(0.4)) is False  # too wide to count: the retest is void
    assert m.regained_at is None
    assert m.assess(Est(), at(0.6)) is False  # narrowed again here
    assert m.assess(Est(), at(1.1)) is True


@pytest.mark.parametrize(
    ("lost", "why"),
    [
        (Est(ambiguity=2), "several maxima"),
        (Est(accuracy=1.0), "one maximum as wide as lost_accuracy"),
        (Est(likelihood_ratio=0.8), "scans suddenly fit worse (a kidnap)"),
    ],
)
def test_lost_takes_the_trust_and_it_comes_back_only_after_a_retest(lost: Est, why: str, caplog) -> None:
    m = monitor()
    m.told()
    assert m.assess(Est(), at(0.0))
    caplog.set_level(logging.INFO)
    assert m.assess(lost, at(0.1)) is False, why
    assert not m.trusted
    assert any(msg.startswith("lost: ambiguity") for msg in caplog.messages)
    fit = lost.likelihood_ratio  # a fit that stays low does not count as a new drop
    assert m.assess(Est(likelihood_ratio=fit), at(0.2)) is False
    assert m.assess(Est(likelihood_ratio=fit), at(0.8)) is True


def test_a_fit_that_stays_low_is_no_new_loss() -> None:
    m = monitor()
    m.told()
    assert m.assess(Est(likelihood_ratio=0.8), at(0.0)) is False  # the drop
    assert m.assess(Est(likelihood_ratio=0.8), at(0.0)) is False
    assert m.assess(Est(likelihood_ratio=0.8), at(0.5)) is True  # retested: trusted despite the low fit
    assert m.assess(Est(likelihood_ratio=0.85), at(0.6)) is True  # still low: no drop
    assert m.assess(Est(likelihood_ratio=1.0), at(0.7)) is True
    assert m.assess(Est(likelihood_ratio=0.85), at(0.8)) is False  # a new drop


def test_among_crowds_a_fit_drop_alone_keeps_the_trust_but_a_second_maximum_does_not() -> None:
    """With the distance filter on (a museum) visitors make the scans fit worse for seconds on
    end while the belief is right: only the belief's shape can take the trust there."""
    m = TrustMonitor(PARAMS, Belief(), mode="tracking", fit_tells_lost=False)
    m.told()
    assert m.assess(Est(likelihood_ratio=0.8), at(0.0)) is True
    assert m.assess(Est(likelihood_ratio=0.6), at(0.1)) is True
    assert m.assess(Est(likelihood_ratio=0.8, ambiguity=2), at(0.2)) is False
    assert not m.trusted


def test_among_crowds_a_belief_that_widens_while_the_robot_stands_still_keeps_the_trust() -> None:
    """Visitors crowding a parked robot scatter its particles' weights (two maxima, a wide one):
    a robot that has not moved cannot have got lost, so the trust stays until it moves."""
    m = TrustMonitor(PARAMS, Belief(), mode="tracking", fit_tells_lost=False)
    m.told()
    assert m.assess(Est(), at(3.0)) is True
    assert m.assess(Est(ambiguity=2), at(3.01)) is True  # the crowd; odometry still
    assert m.assess(Est(accuracy=2.0), at(3.02)) is True
    assert m.kept_still == 2
    assert m.assess(Est(ambiguity=2), at(3.3)) is False  # moving with a widened belief: lost
    assert not m.trusted
    office = monitor()  # without the distance filter (the A-wing) a widening is lost as before
    office.told()
    assert office.assess(Est(), at(0.0)) is True
    assert office.assess(Est(ambiguity=2), at(0.0)) is False


def test_a_belief_a_little_too_wide_is_not_localized_but_keeps_the_trust() -> None:
    m = monitor()
    m.told()
    assert m.assess(Est(accuracy=0.7), at(0.0)) is False  # wider than localized_accuracy, not lost
    assert m.trusted
    assert m.assess(Est(), at(0.0)) is True  # narrow again: no retest needed


def test_a_global_search_rechecks_its_look_alikes_before_trusting(caplog) -> None:
    belief = Belief(rivals=[3])
    m = monitor(belief)
    caplog.set_level(logging.INFO)
    assert m.assess(Est(), at(0.0)) is False
    assert m.assess(Est(), at(0.5)) is False  # retested, but look-alikes were put back
    assert m.rivals == 3 and not m.trusted and m.regained_at is None and m.mode == "global"
    assert "narrowed to (20.00, 10.60, 180 deg): rechecking 3 look-alike places the global search held" in (
        caplog.messages
    )
    assert m.assess(Est(), at(0.6)) is False and m.rivals == 0  # narrowed again: a new retest
    assert m.assess(Est(), at(1.1)) is True
    assert belief.rechecks == 2


def test_a_global_search_takes_the_trust() -> None:
    m = monitor(mode="tracking")
    m.told()
    assert m.assess(Est(), at(0.0))
    m.search()
    assert m.mode == "global" and not m.trusted
    assert m.assess(Est(), at(0.0)) is False


def test_parameters_changed_at_run_time_apply_to_the_next_assessment() -> None:
    m = monitor()
    m.params = TrustParams(localized_accuracy=0.5, lost_accuracy=1.0, lost_ratio=0.9, retest_move=0.0)
    assert m.assess(Est(), at(0.0)) is True  # no retest move asked


def test_params_from_the_modules_mapping() -> None:
    values = {
        "localized_accuracy": 0.4,
        "lost_accuracy": 0.9,
        "lost_ratio": 0.8,
        "retest_move": 1.0,
        "seed": 3,
    }
    assert TrustParams.from_params(values) == TrustParams(0.4, 0.9, 0.8, 1.0)


# ---------------------------------------------------------------------- budget
def test_levels_get_cheaper() -> None:
    assert [s for s, _ in LEVELS] == sorted(s for s, _ in LEVELS)
    assert [n for _, n in LEVELS] == sorted((n for _, n in LEVELS), reverse=True)
    g = BudgetGovernor(0.6)
    assert (g.level, g.beam_step, g.n_max) == (0, *LEVELS[0])


def test_an_update_over_the_budget_steps_down_a_level(caplog) -> None:
    g = BudgetGovernor(0.6)  # 60 % of a scan period: 6 ms at --speed 10
    caplog.set_level(logging.INFO)
    assert g.account(0.012, 1000, speed=10.0) == 1
    assert (g.level, g.beam_step, g.n_max) == (1, *LEVELS[1])
    assert g.cost_ema == pytest.approx(0.003)  # judged afresh at the new level: half the budget
    assert caplog.messages == [
        "sensor update 12.0 ms for a 6.0 ms budget: level 0 -> 1 (beam step 6, at most 3000 particles)"
    ]


def test_updates_within_the_budget_keep_the_level() -> None:
    g = BudgetGovernor(0.6, level=1)
    assert all(g.account(0.004, 1000, speed=10.0) is None for _ in range(50))
    assert g.level == 1


def test_cheap_updates_step_back_up_and_the_level_stays_in_range() -> None:
    g = BudgetGovernor(0.6, level=len(LEVELS) - 1)
    changes = [g.account(0.0005, 1000, speed=10.0) for _ in range(200)]
    assert [c for c in changes if c is not None] == [2, 1, 0]
    assert g.level == 0
    g = BudgetGovernor(0.6)
    changes = [g.account(0.5, 1000, speed=10.0) for _ in range(200)]
    assert [c for c in changes if c is not None] == [1, 2, 3]
    assert g.level == len(LEVELS) - 1


def test_the_budget_scales_with_the_speed() -> None:
    slow, fast = BudgetGovernor(0.6), BudgetGovernor(0.6)
    assert slow.account(0.012, 1000, speed=1.0) is None  # 60 ms at real time
    assert fast.account(0.012, 1000, speed=10.0) == 1


def test_a_global_belief_costs_what_it_costs() -> None:
    g = BudgetGovernor(0.6)
    assert g.account(0.5, 2 * LEVELS[0][1] + 1, speed=10.0) is None
    assert g.level == 0 and g.cost_ema == 0.0
    assert list(g.costs) == [0.5]  # still counted for the status
