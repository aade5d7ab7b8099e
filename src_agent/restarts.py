"""Starting the top-level plan anew when it ends, with a back-off and one report per streak.

The courier's top-level plan runs for ever; requests and execution state live outside it, so
a plan that failed loses nothing by being started again. But a failure that comes back at
once (a wrong belief: every navigation refused, so PARK fails as soon as it starts) once made
the SRC fail ~60 times a second — 45 % of a core and 1.1 MB of trace a minute. Restarts
therefore back off on sim time (0.5 s doubling to 30 s; forgotten once a plan has run for
STABLE_AFTER), and a failure that repeats is traced once when it first happens and once, with
its count, when the streak ends (another reason, or a plan that ran long enough).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

BACKOFF = (0.5, 1.0, 2.0, 4.0, 8.0, 16.0, 30.0)  # sim s before the n-th consecutive restart
STABLE_AFTER = 60.0  # sim s a top-level plan must run before its failure starts a new streak


@dataclass
class Streak:
    reason: str
    since: float
    count: int = 1


class RestartBackoff:
    """Decides how long to wait before the next start and what to report (plain class)."""

    def __init__(self, report: Callable[..., None]) -> None:
        self.report = report  # report(kind, **data): the SRC's trace
        self.streak: Streak | None = None
        self.consecutive = 0

    def ended(self, reason: str, started: float, now: float) -> float:
        """The top-level plan that started at `started` ended at `now` for `reason`: report it as
        due, and return the sim seconds to wait before starting it again."""
        if now - started >= STABLE_AFTER:
            self.consecutive = 0
        if self.streak is not None and (self.streak.reason != reason or self.consecutive == 0):
            self.close(now)
        if self.streak is None:
            self.streak = Streak(reason, now)
            self.report("failure", reason=reason, restart=True)
        else:
            self.streak.count += 1
        delay = BACKOFF[min(self.consecutive, len(BACKOFF) - 1)]
        self.consecutive += 1
        return delay

    def running(self, started: float, now: float) -> None:
        """The plan started at `started` is still running at `now`: a streak ends once it is stable."""
        if self.streak is not None and now - started >= STABLE_AFTER:
            self.close(now)
            self.consecutive = 0

    def close(self, now: float) -> None:
        s, self.streak = self.streak, None
        if s is not None and s.count > 1:
            self.report(
                "failure-repeated", reason=s.reason, count=s.count, since=round(s.since, 3), until=now
            )
