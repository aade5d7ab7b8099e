"""When the localization's belief is a pose to act on, and what its sensor update may cost.

`TrustMonitor` is the state machine behind the estimate's `localized` flag (book §3.1.1: the
robot acts on ROBOT-X/Y/O only when POS-AMBIGUITY is 1 and POS-ACCURACY is good). Its `mode`
is `global` (a global search from a uniform belief) or `tracking` (a pose was given, or the
belief narrowed); `trusted` says whether the belief is a pose to act on:

* told a pose (`told`: set_pose, a restored pose): trusted at once;
* lost (several maxima, one wider than `lost_accuracy`, or scans that suddenly fit much worse
  than they used to — the fit ratio w_fast / w_slow falling below `lost_ratio`, as after a
  kidnap): not trusted. Among crowds (`fit_tells_lost` false: the distance filter is on) the
  fit is no sign of a wrong pose: in the museum's hall it stays 10-15 % below its average for up
  to 13 s at a time while the belief is narrow and within centimetres of the truth (visitors
  next to plinths and walls, few returns in the open hall), so only the shape of the belief
  counts there, and a belief that widens while the robot stands still (odometry unchanged
  since it was last trusted: a parked or presenting robot among visitors) keeps the trust;
  the filter's own recovery still follows the fit;
* narrow again (ambiguity 1, accuracy below `localized_accuracy`): trusted only once tested
  from another standpoint, `retest_move` m driven since it narrowed — a belief that collapsed
  while standing in a look-alike place is not yet a pose to act on; and a belief that
  narrowed in a global search is first tested once more against the look-alike places the
  search held on the way (`Belief.recheck_rivals`, `Mcl.recheck_rivals`).

`BudgetGovernor` keeps the sensor update within the wall time one scan period has at the
current speed: when its cost (an average) exceeds `budget` of the period the filter steps down
a level of `LEVELS` (fewer beams, fewer particles), when it is far below it steps back up.

Plain classes; no middleware.
"""

from __future__ import annotations

import dataclasses
import logging
import math
from collections import deque
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, Protocol

from maps.poses import Pose, relative

log = logging.getLogger(__name__)

# (beam_step, n_max): the cost levels of the sensor update, cheapest last.
LEVELS = ((4, 5000), (6, 3000), (9, 2000), (12, 1500))


class BeliefEstimate(Protocol):
    """What the monitor reads of an estimate (`modules.localization.mcl.Estimate`)."""

    x: float
    y: float
    theta: float
    accuracy: float
    ambiguity: int
    likelihood_ratio: float


class Belief(Protocol):
    """What the monitor asks of the particle filter (`modules.localization.mcl.Mcl`)."""

    resets: int  # sensor resets so far

    def recheck_rivals(self) -> int: ...


@dataclass(frozen=True)
class TrustParams:
    """The localization's parameters of trust (see `Localization.PARAMS`)."""

    localized_accuracy: float  # m: narrower than this (and one maximum) is localized
    lost_accuracy: float  # m: a maximum this wide (or several) means lost
    lost_ratio: float  # w_fast / w_slow below this means lost too
    retest_move: float  # m driven that confirm a regained belief

    @classmethod
    def from_params(cls, params: Mapping[str, Any]) -> TrustParams:
        return cls(**{f.name: params[f.name] for f in dataclasses.fields(cls)})


STILL_MOVE = 0.05  # m of odometry since the last trusted assessment: the robot has not moved
STILL_TURN = math.radians(3.0)


class TrustMonitor:
    """Whether the belief is trusted (`localized`), and whether it is a global search or tracking."""

    def __init__(
        self, params: TrustParams, belief: Belief, mode: str = "global", fit_tells_lost: bool = True
    ) -> None:
        self.params = params
        self.belief = belief
        self.fit_tells_lost = fit_tells_lost  # a fit drop means lost (not among crowds)
        self.mode = mode  # global | tracking
        self.trusted = False  # the belief is a pose to act on
        self.regained_at: Pose | None = None  # odometry where the belief narrowed again
        self.low_fit = False  # the last estimate fitted worse than lost_ratio
        self.rivals = 0  # look-alike places the last assessment put back (its estimate is stale then)
        self.trusted_at: Pose | None = None  # odometry at the last assessment that trusted the belief
        self.kept_still = 0  # widenings while standing still that did not take the trust (crowds)

    def track(self) -> None:
        """A pose was given (set_pose, restore, initial_pose): tracking from there."""
        self.mode = "tracking"

    def told(self) -> None:
        """The given pose is in the filter: told, not guessed, so trusted."""
        self.trusted = True

    def search(self) -> None:
        """A global search from a uniform belief starts: nothing to trust yet."""
        self.mode = "global"
        self.trusted, self.trusted_at = False, None

    def assess(self, e: BeliefEstimate, odom: Pose) -> bool:
        """Is the estimate `e` (at odometry `odom`) localized: one narrow maximum that is trusted?

        The belief loses the trust when it is really lost and regains it only once it has been
        tested from another standpoint; a global search's look-alikes are ruled out once more
        first (then `rivals` > 0 and the filter's estimate has changed).
        """
        p = self.params
        self.rivals = 0
        dropped = e.likelihood_ratio < p.lost_ratio and not self.low_fit  # the fit just got worse
        self.low_fit = e.likelihood_ratio < p.lost_ratio
        dropped = dropped and self.fit_tells_lost
        widened = e.ambiguity != 1 or e.accuracy >= p.lost_accuracy
        if widened and not dropped and self._standing_still(odom):
            self.kept_still += 1  # among crowds a robot that has not moved cannot have got lost
            return True
        if widened or dropped:
            if self.trusted:
                log.info(
                    "lost: ambiguity %d, accuracy %.2f m, fit ratio %.2f",
                    e.ambiguity,
                    e.accuracy,
                    e.likelihood_ratio,
                )
            self.trusted, self.regained_at = False, None
        narrow = e.ambiguity == 1 and e.accuracy < p.localized_accuracy
        if not narrow:
            self.regained_at = None
            return False
        if not self.trusted:
            if self.regained_at is None:
                self.regained_at = odom
            d = relative(self.regained_at, odom)
            self.trusted = math.hypot(d[0], d[1]) >= p.retest_move
            rivals = self.belief.recheck_rivals() if self.trusted else 0
            if rivals:  # a global spell's look-alikes must be ruled out once more (see Mcl.recheck_rivals)
                log.info(
                    "narrowed to (%.2f, %.2f, %.0f deg): "
                    "rechecking %d look-alike places the global search held",
                    e.x,
                    e.y,
                    math.degrees(e.theta),
                    rivals,
                )
                self.trusted, self.regained_at = False, None
                self.rivals = rivals
                return False
            if self.trusted:
                log.info(
                    "localized at (%.2f, %.2f, %.0f deg); sensor resets so far %d",
                    e.x,
                    e.y,
                    math.degrees(e.theta),
                    self.belief.resets,
                )
        if self.trusted:
            self.mode = "tracking"
            self.trusted_at = odom
        return self.trusted

    def _standing_still(self, odom: Pose) -> bool:
        """Among crowds (`fit_tells_lost` false), a trusted belief that widens while the odometry
        has not moved since it was last trusted keeps the trust: visitors crowding a parked or
        presenting robot scatter the particles' weights, but the robot is where it was; acting
        on that widening (a global relocalization among the crowd) is what lost it. Elsewhere,
        or once the robot moves, a widened belief is lost as before."""
        if self.fit_tells_lost or not self.trusted or self.trusted_at is None:
            return False
        dx, dy, dth = relative(self.trusted_at, odom)
        return math.hypot(dx, dy) < STILL_MOVE and abs(dth) < STILL_TURN


class BudgetGovernor:
    """The level of `LEVELS` (beam step, most particles) the sensor update runs at."""

    def __init__(self, budget: float, levels: tuple[tuple[int, int], ...] = LEVELS, level: int = 0) -> None:
        self.budget = budget  # share of a scan period the sensor update may take
        self.levels = levels
        self.level = level
        self.cost_ema = 0.0  # s per update (average)
        self.costs: deque[float] = deque(maxlen=50)  # the last updates' costs (s)

    @property
    def beam_step(self) -> int:
        return self.levels[self.level][0]

    @property
    def n_max(self) -> int:
        return self.levels[self.level][1]

    def account(self, cost: float, particles: int, speed: float = 1.0, period: float = 0.1) -> int | None:
        """Count a sensor update of `cost` wall s with `particles` particles, at `speed` x real time
        (`period` sim s between scans); the new level if it changes (the filter must follow)."""
        self.costs.append(cost)
        if particles > self.levels[0][1] * 2:
            return None  # a global belief costs what it costs; it shrinks by itself
        self.cost_ema = cost if self.cost_ema == 0.0 else 0.9 * self.cost_ema + 0.1 * cost
        budget = self.budget * (period / max(speed, 1e-3))
        level = self.level
        if self.cost_ema > budget and level < len(self.levels) - 1:
            level += 1
        elif self.cost_ema < 0.3 * budget and level > 0:
            level -= 1
        if level == self.level:
            return None
        log.info(
            "sensor update %.1f ms for a %.1f ms budget: level %d -> %d (beam step %d, at most %d particles)",
            self.cost_ema * 1e3,
            budget * 1e3,
            self.level,
            level,
            *self.levels[level],
        )
        self.level = level
        self.cost_ema = 0.5 * budget  # judge the new level by its own costs
        return level
