"""The active localization process: moves that tell the pose hypotheses apart (book §3.1.1, §6.4.4).

Action `rhino/active_localization/act/localize` {max_steps?: int, global?: bool} → feedback
{step, ambiguity, accuracy, entropy, move?} → success {x, y, theta, steps} once the localization
reports one narrow maximum (its `localized`), or failure `no-informative-move` | `max-steps` |
`module-down` (data {module}).

`global: true` first restarts the localization from a uniform belief (`srv/global`) and gives
it `settle_global` sim seconds of scans: the book's relocalization (§6.4.4), for a robot whose
tracking stayed lost. Starting from the tracking's own maxima instead trusts that the robot is
near where it was believed; after a carry, the tracking's local search can settle on a
look-alike stretch of the hallway, a single maximum that no move would question.

Each step reads the local maxima of the belief (`rhino/localization/pose` hypotheses), asks
`ActiveLocalizer.next_move` for the relative move with the least expected entropy, and drives it
leg by leg through colli's `goto` (each leg's target is the leg applied to the current best
estimate; `require_localized: false`, since not being localized is the point). After a move the
belief gets `settle` sim seconds of scans before the next decision. The door estimator's
confident door angles go into the predicted scans and the safety check of the moves. When no
move is expected to tell hypotheses apart — a single maximum that is not yet `localized` (too
wide, or not confirmed from a second standpoint), or no informative move safe under every
hypothesis — the step is an exploring move: 1 m (or 0.5 m) straight, in a direction safe under
the likely hypotheses, so that the filter sees more. (Turning on the spot would not do: the
B21's two lasers already see all around.)
The map comes from `maps/<map>.yaml` directly.
"""

from __future__ import annotations

import dataclasses
import logging
import math
from dataclasses import dataclass
from typing import Any

from maps.poses import wrap_angle
from maps.satd import SatdMap
from modules.active_localization.strategy import ActiveLocalizer, Decision, PoseHypothesis, RelativeMove
from tcx import keys, topics
from tcx.actions import ActionClient, ActionServer, GoalHandle
from tcx.messages import ActionResult, DoorState, PoseEstimate
from tcx.module import Module
from tcx.params import MAP, Param

log = logging.getLogger(__name__)

LEG_TOLERANCE = 0.2  # m
MAX_STEPS = 50  # moves a goal may ask for
GOAL_ARGS = frozenset({"max_steps", "global"})


@dataclass
class Episode:
    handle: GoalHandle
    max_steps: int
    started: float
    step: int = 0
    legs: list[tuple[float, float]] = dataclasses.field(default_factory=list)
    goto_id: str | None = None
    waiting_since: float | None = None  # sim time from which a fresh estimate is awaited
    timer: Any = None


class ActiveLocalization(Module):
    """Relative moves that minimise the expected entropy of the pose belief, executed by colli."""

    NAME = "active_localization"
    PARAMS = {
        "map": MAP,
        "max_steps": Param(6, min=0, max=50, doc="moves per goal when the goal does not say (as a goal's)"),
        "settle": Param(1.5, min=0.0, max=30.0, doc="sim s the belief takes in scans after a move"),
        "settle_global": Param(3.0, min=0.0, max=60.0, doc="sim s after a global relocalization began"),
    }

    def setup(self) -> None:
        self.satd = SatdMap.load(self.params["map"])
        self.localizer = ActiveLocalizer(self.satd)
        self.doors: dict[str, float] = {}
        self.pose: PoseEstimate | None = None
        self.episode: Episode | None = None
        self.outcomes: dict[str, int] = {}
        self.bus.on(topics.POSE, self._on_pose, latest=True)
        self.bus.on(topics.DOOR, self._on_door)
        self.goto = ActionClient(self.bus, "colli", "goto")
        self.server = ActionServer(self.bus, self.NAME, "localize", self._on_goal, self._on_cancel)
        self.bus.watch_alive(self._on_alive)

    # ------------------------------------------------------------------ inputs
    def _on_alive(self, name: str, up: bool) -> None:
        if name == "door_estimator" and up:
            self.bus.call_async(
                keys.srv("door_estimator", "register"),
                {"client": self.NAME, "doors": "all"},
                self._on_registered,
            )
        if not up and name == "localization" and self.episode is not None:
            self._finish("failed", "module-down", module=name)

    def _on_registered(self, reply: Any) -> None:
        if reply is None or not reply.ok:
            return
        for name, b in ((reply.data or {}).get("doors") or {}).items():
            if (
                isinstance(b, dict)
                and b.get("state") in ("open", "closed", "ajar")
                and isinstance(b.get("angle"), (int, float))
            ):
                self.doors[name] = float(b["angle"])
        self.localizer.set_door_angles(self.doors)

    def _on_door(self, msg: DoorState, _key: str) -> None:
        if msg.door in self.satd.doors and msg.state in ("open", "closed", "ajar"):
            if abs(self.doors.get(msg.door, -1.0) - msg.angle) > math.radians(5.0):
                self.doors[msg.door] = min(max(msg.angle, 0.0), math.pi / 2)
                self.localizer.set_door_angles(self.doors)

    def _on_pose(self, msg: PoseEstimate, _key: str) -> None:
        self.pose = msg
        ep = self.episode
        if ep is not None and ep.waiting_since is not None and msg.t >= ep.waiting_since:
            ep.waiting_since = None
            self._decide()

    # ------------------------------------------------------------------ the action
    def _on_goal(self, handle: GoalHandle) -> None:
        # A goal the server does not understand is refused with the reason, not half obeyed: a
        # misspelt "globl" would run a tracking episode where a relocalization was meant. Zero
        # steps is allowed: it asks whether the robot is localized without moving it.
        unknown = set(handle.args) - GOAL_ARGS
        if unknown:
            raise ValueError(
                f"unknown arguments {sorted(map(str, unknown))[:5]} (known: {sorted(GOAL_ARGS)})"
            )
        steps = handle.args.get("max_steps", self.params["max_steps"])
        if isinstance(steps, bool) or not isinstance(steps, int) or not 0 <= steps <= MAX_STEPS:
            raise ValueError(f"max_steps must be an integer between 0 and {MAX_STEPS}, not {steps!r:.20}")
        uniform = handle.args.get("global", False)
        if not isinstance(uniform, bool):
            raise ValueError(f"global must be true or false, not {uniform!r:.20}")
        if self.episode is not None:
            self._finish("cancelled")
        self.localizer.reset()
        self.localizer.p = dataclasses.replace(self.localizer.p, max_steps=steps)
        now = self.clock.now()
        self.episode = Episode(handle, steps, now, waiting_since=None if uniform else now)
        log.info("active localization: up to %d moves%s", steps, ", from a uniform belief" if uniform else "")
        if uniform:
            self.bus.call_async(
                keys.srv("localization", "global"), {}, lambda r, e=self.episode: self._on_global(e, r)
            )

    def _on_global(self, ep: Episode, reply: Any) -> None:
        if ep is not self.episode:
            return
        if reply is None or not reply.ok:
            self._finish(
                "failed", "module-down", module="localization", detail="global localization not started"
            )
            return
        ep.waiting_since = self.clock.now() + float(self.params["settle_global"])

    def _on_cancel(self, handle: GoalHandle) -> None:
        if self.episode is not None and self.episode.handle is handle:
            self._finish("cancelled")
        else:
            handle.cancelled()

    def _finish(self, outcome: str, reason: str = "", **data: Any) -> None:
        ep, self.episode = self.episode, None
        if ep is None:
            return
        if ep.timer is not None:
            ep.timer.cancel()
        if ep.goto_id is not None:
            self.goto.cancel(ep.goto_id)
        key = reason or outcome
        self.outcomes[key] = self.outcomes.get(key, 0) + 1
        if outcome == "succeeded":
            ep.handle.succeed(**data)
        elif outcome == "cancelled":
            ep.handle.cancelled()
        else:
            ep.handle.fail(reason, **data)
        log.info(
            "active localization %s%s after %d moves", outcome, f" ({reason})" if reason else "", ep.step
        )

    def _decide(self) -> None:
        ep, est = self.episode, self.pose
        if ep is None or est is None:
            return
        hyps = [PoseHypothesis(*h[:4]) for h in est.hypotheses if len(h) >= 4]
        decision: Decision = self.localizer.next_move(hyps, est.ambiguity, est.accuracy)
        move = decision.move
        legs = list(move.legs) if move is not None else []
        if est.localized:
            reason = "localized"
        elif move is None and decision.reason != "max-steps":
            # No move is expected to tell the hypotheses apart (a single maximum, too wide or not yet
            # confirmed from a second standpoint; or no move safe under every hypothesis): explore,
            # with a short move that is safe under the likely ones, so that the filter sees more.
            legs = self._explore(hyps, ep.step)
            reason = "explore" if legs else decision.reason
        else:
            reason = decision.reason
        ep.handle.feedback(
            step=ep.step,
            ambiguity=est.ambiguity,
            accuracy=est.accuracy,
            entropy=decision.entropy,
            localized=est.localized,
            move=[[math.degrees(t), d] for t, d in legs] if legs else None,
        )
        if reason == "localized":
            self._finish("succeeded", x=est.x, y=est.y, theta=est.theta, steps=ep.step)
        elif ep.step >= ep.max_steps:
            self._finish("failed", "max-steps", ambiguity=est.ambiguity, accuracy=est.accuracy, steps=ep.step)
        elif not legs:
            self._finish(
                "failed",
                "no-informative-move" if reason != "max-steps" else reason,
                ambiguity=est.ambiguity,
                accuracy=est.accuracy,
                steps=ep.step,
            )
        else:
            ep.step += 1
            ep.legs = legs
            log.info(
                "move %d (%s): %s (entropy %.2f%s)",
                ep.step,
                reason,
                [(round(math.degrees(t)), d) for t, d in legs],
                decision.entropy,
                f" -> {move.expected_entropy:.2f} expected" if move is not None else "",
            )
            self._next_leg()

    def _explore(self, hyps: list[PoseHypothesis], step: int) -> list[tuple[float, float]]:
        """A straight move of 1 m (or 0.5 m) in the first direction that is safe under every
        hypothesis of some weight (at least the best one); directions rotate with the step."""
        likely = (
            sorted((h for h in hyps if h.weight >= 0.1), key=lambda h: -h.weight)
            or sorted(hyps, key=lambda h: -h.weight)[:1]
        )
        if not likely:
            return []
        turns = [0.0, math.pi / 2, -math.pi / 2, math.pi]
        turns = turns[step % 4 :] + turns[: step % 4]
        for dist in (1.0, 0.5):
            for turn in turns:
                legs = ((turn, dist),)
                if all(
                    self.localizer._safe((h.x, h.y), RelativeMove(legs, 0.0, dist).poses((h.x, h.y, h.theta)))
                    for h in likely
                ):
                    return list(legs)
        return []

    def _next_leg(self) -> None:
        ep, est = self.episode, self.pose
        if ep is None or est is None:
            return
        if not ep.legs:  # move done: let the belief take in a few scans, then decide again
            delay = self.clock.wall_delay(self.params["settle"])
            ep.timer = self.loop.call_later(delay, lambda e=ep: self._settled(e))
            return
        turn, dist = ep.legs.pop(0)
        th = wrap_angle(est.theta + turn)
        goal = [est.x + dist * math.cos(th), est.y + dist * math.sin(th), th]
        ep.goto_id = self.goto.send_goal(
            {"goal": goal, "tolerance": LEG_TOLERANCE, "require_localized": False},
            lambda r, e=ep: self._on_leg(e, r),
        )

    def _on_leg(self, ep: Episode, res: ActionResult) -> None:
        if ep is not self.episode:
            return
        ep.goto_id = None
        if res.status == "succeeded":
            self._next_leg()
            return
        if res.reason in ("server-lost", "unavailable", "module-down") or res.reason.startswith("rejected"):
            self._finish(
                "failed", "module-down", module=(res.data or {}).get("module", "colli"), detail=res.reason
            )
            return
        log.info("leg ended %s (%s): deciding again from here", res.status, res.reason)
        ep.legs = []  # blocked or unreachable under the believed pose: what was seen still counts
        self._next_leg()

    def _settled(self, ep: Episode) -> None:
        if ep is self.episode:
            ep.timer = None
            ep.waiting_since = self.clock.now()

    def info(self) -> dict[str, Any]:
        ep = self.episode
        return {
            "active": ep is not None,
            "step": ep.step if ep else None,
            "outcomes": dict(self.outcomes),
            "doors_known": len(self.doors),
        }
