"""The HLI's decision logic: which module is down or hung, and whether to restart it now.

Rhino's HLI "monitors the operational status of the modules, resets and reconnects modules
after module failures" (§2.3.1). A crash shows as a lost liveliness token; a hang only as a
stale heartbeat (zenoh's threads keep a hung process's token alive). Restarts back off
exponentially and are budgeted per minute; a module over budget is marked failed and left
alone until an operator intervenes. Plain class, no bus: the node feeds it events and the
wall clock, and carries out the actions it returns.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass, field
from typing import Any

HANG_AFTER = 3.0  # wall s without a heartbeat while the token is alive
BACKOFF = (0.0, 0.5, 1.0, 2.0, 4.0)  # wall s before the n-th consecutive restart
BUDGET = 6  # restarts per minute before a module is marked failed


START_CHECK = (
    5.0  # wall s without a token after a restart before asking supervisord whether the process still runs
)
START_LIMIT = (
    30.0  # wall s for a restarted, still running module to show its token before it is restarted again
)
STABLE_AFTER = 10.0  # wall s up before the back-off is forgotten


@dataclass
class ModuleHealth:
    name: str
    state: str = "unknown"  # unknown | up | down | hung | restarting | failed
    alive: bool = False
    last_beat: float | None = None
    up_since: float | None = None
    down_since: float | None = None
    next_try: float = 0.0
    restart_at: float | None = None
    checked_at: float | None = None
    restarts: int = 0
    consecutive: int = 0
    recent: deque = field(default_factory=deque)
    down_seconds: float = 0.0
    latencies: list[float] = field(default_factory=list)  # down -> alive again, wall s
    reason: str = ""

    def as_dict(self) -> dict[str, Any]:
        return {
            "state": self.state,
            "alive": self.alive,
            "restarts": self.restarts,
            "down_seconds": round(self.down_seconds, 3),
            "reason": self.reason,
            "last_restart_latency": round(self.latencies[-1], 3) if self.latencies else None,
        }


class Watchdog:
    def __init__(self, modules: list[str], hang_after: float = HANG_AFTER) -> None:
        self.hang_after = hang_after
        self.health: dict[str, ModuleHealth] = {m: ModuleHealth(m) for m in modules}

    # ------------------------------------------------------------------ events
    def on_alive(self, name: str, up: bool, now: float) -> None:
        h = self.health.get(name)
        if h is None:
            return
        h.alive = up
        if up:
            if h.down_since is not None:
                h.down_seconds += now - h.down_since
                h.latencies.append(now - h.down_since)
                h.down_since = None
            h.state, h.reason, h.last_beat, h.up_since, h.restart_at = "up", "", now, now, None
        elif h.state not in ("failed", "restarting"):
            self._mark_down(h, "down", "crashed (liveliness lost)", now)

    def on_heartbeat(self, name: str, now: float) -> None:
        h = self.health.get(name)
        if h is None:
            return
        h.last_beat = now
        if h.state == "up" and h.up_since is not None and now - h.up_since > STABLE_AFTER:
            h.consecutive = 0

    def on_exited(self, name: str, now: float) -> None:
        """supervisord reports the process gone (asked after a restart showed no token for a while)."""
        h = self.health.get(name)
        if h is not None and h.state in ("up", "unknown", "hung", "restarting"):
            h.alive = False
            self._mark_down(
                h, "down", "process exited" + (" while starting" if h.state == "restarting" else ""), now
            )

    def _mark_down(self, h: ModuleHealth, state: str, reason: str, now: float) -> None:
        if h.down_since is None:
            h.down_since = now
        h.state, h.reason = state, reason
        h.next_try = max(
            h.next_try, now + (BACKOFF[min(h.consecutive, len(BACKOFF) - 1)] if h.consecutive else 0.0)
        )

    # ------------------------------------------------------------------ decisions
    def tick(self, now: float) -> list[tuple[str, str]]:
        """Actions due now: ("kill", name) for a hung module, ("restart", name), ("failed", name),
        ("check", name) for a restarted module slow to show its token: is its process still running?
        (a slow start on a loaded machine is waited for, not killed and started again)."""
        actions: list[tuple[str, str]] = []
        for h in self.health.values():
            if h.state == "up" and h.last_beat is not None and now - h.last_beat > self.hang_after:
                self._mark_down(h, "hung", f"no heartbeat for {now - h.last_beat:.1f} s", now)
                actions.append(("kill", h.name))
            if h.state == "restarting" and h.restart_at is not None:
                if now - h.restart_at > START_LIMIT:
                    self._mark_down(h, "down", "did not come back after a restart", now)
                elif now - (h.checked_at or h.restart_at) > START_CHECK:
                    h.checked_at = now
                    actions.append(("check", h.name))
            if h.state not in ("down", "hung") or now < h.next_try:
                continue
            while h.recent and now - h.recent[0] > 60.0:
                h.recent.popleft()
            if len(h.recent) >= BUDGET:
                h.state, h.reason = "failed", f"{len(h.recent)} restarts within a minute"
                actions.append(("failed", h.name))
                continue
            h.state, h.restart_at, h.checked_at = "restarting", now, None
            h.restarts += 1
            h.consecutive += 1
            h.recent.append(now)
            h.next_try = now + BACKOFF[min(h.consecutive, len(BACKOFF) - 1)]
            actions.append(("restart", h.name))
        return actions

    def summary(self) -> dict[str, dict[str, Any]]:
        return {n: h.as_dict() for n, h in sorted(self.health.items())}
