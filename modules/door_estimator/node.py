"""The door estimator process: door opening angles by template matching (book §2.3.1).

It pairs every pose estimate of the localization (`rhino/localization/pose`, whose `t` is the
time of the scan it was computed from) with that laser scan, and — while the robot is localized
and near a door — fuses the scan into the door angle beliefs of `DoorEstimator`. Doors are
permanent and change rarely, so it looks at most every `min_period` sim seconds while moving and
every `idle_period` while standing: enough for a door passed at full speed to be seen a dozen
times, cheap enough for `--speed 20`.

Clients register for doors: `srv/register` {client, doors: [ROOM, ...] | "all"} returns the
current beliefs {doors: {ROOM: {angle, state, confidence}}} (state "unknown" for a door not yet
seen with confidence); `srv/unregister` {client}. For a door some client registered, every
detected change of its state — and a change of its angle by more than `angle_report`, and the
same state seen again `refresh` sim s after it was last sent (fresh evidence for the SRC's
forgetting door beliefs) — goes out as a `DoorState` latched on
`rhino/door_estimator/door/<ROOM>` (late joiners ask the key).

The registrations and the confident beliefs are its configuration: after a restart the HLI
hands them back, and `restore` re-registers the clients and re-latches the doors.
Never reads ground truth; the map comes from `maps/<map>.yaml` directly.
"""

from __future__ import annotations

import logging
import math
import time
from collections import deque
from typing import Any

import numpy as np

from maps.poses import wrap_angle
from maps.satd import SatdMap
from modules.door_estimator.templates import DoorEstimator, DoorParams, DoorUpdate
from tcx import keys, topics
from tcx.messages import DoorState, LaserScan, PoseEstimate, floats
from tcx.module import Module
from tcx.params import MAP, Param

log = logging.getLogger(__name__)

BEAMS = 360


class DoorEstimatorNode(Module):
    """Door opening angles from laser scans at the localization's pose estimates."""

    NAME = "door_estimator"
    PARAMS = {
        "map": MAP,
        "min_period": Param(0.4, min=0.05, max=10.0, doc="sim s between looks while moving"),
        "idle_period": Param(2.0, min=0.1, max=60.0, doc="sim s between looks while standing"),
        "min_move": Param(0.2, min=0.0, max=5.0, doc="m driven that make a look due"),
        "min_turn": Param(math.radians(10.0), min=0.0, max=math.pi, doc="rad turned that make a look due"),
        "angle_report": Param(
            math.radians(10.0), min=0.0, max=math.pi, doc="rad: published without a state change"
        ),
        "refresh": Param(
            60.0, min=1.0, max=3600.0, doc="sim s: a door seen again in its state is published this often"
        ),
    }

    def setup(self) -> None:
        self.satd = SatdMap.load(self.params["map"])
        # The localization is good to a few cm and a fraction of a degree: a 3 x 3 grid of pose
        # corrections (instead of 5 x 3) is enough, and cheaper by 40 %.
        self.estimator = DoorEstimator(
            self.satd, DoorParams(heading_offsets_deg=(-1.0, 0.0, 1.0), lateral_offsets=(-0.03, 0.0, 0.03))
        )
        self.registrations: dict[str, list[str] | str] = {}
        self.published: dict[str, DoorState] = {}
        self.scans: deque[tuple[float, np.ndarray, np.ndarray]] = deque(maxlen=30)
        self.last_look: tuple[float, tuple[float, float, float]] | None = None
        self.looks = self.changes = self.unmatched = 0
        self.costs: deque[float] = deque(maxlen=50)
        self.sim_lag = 0.0
        # Every scan is kept (FIFO; storing one is cheap): with the newest-only channel, scans that
        # arrived while a look was being computed were dropped, their pose estimates then found no
        # scan to pair with, and a door passed at hallway speed could go unseen.
        self.bus.on(topics.SCAN, self._on_scan)
        self.bus.on(topics.POSE, self._on_pose, latest=True)
        self.bus.serve(keys.srv(self.NAME, "register"), self._register)
        self.bus.serve(keys.srv(self.NAME, "unregister"), self._unregister)

    # ------------------------------------------------------------------ inputs
    def _on_scan(self, msg: LaserScan, _key: str) -> None:
        try:
            ranges = floats(msg.ranges).astype(float)
            if ranges.shape[0] != BEAMS or not (0 < msg.increment < 0.1) or not (0 < msg.range_max <= 100):
                raise ValueError(f"expected {BEAMS} beams with a sane geometry")
        except ValueError as exc:
            self.bus.count_malformed(topics.SCAN.key, exc)
            return
        ranges = np.where(np.isfinite(ranges), np.clip(ranges, 0.0, msg.range_max), msg.range_max)
        self.scans.append((msg.t, ranges, msg.angle_min + msg.increment * np.arange(BEAMS)))
        self.report_progress(msg.t)
        self.sim_lag = max(0.0, self.clock.now() - msg.t)

    def _on_pose(self, msg: PoseEstimate, _key: str) -> None:
        if not msg.localized:
            return  # template matching from a wrong pose would invent door angles
        pose = (msg.x, msg.y, msg.theta)
        if not self._due(msg.t, pose):
            return
        scan = next((s for s in reversed(self.scans) if abs(s[0] - msg.t) < 1e-6), None)
        if scan is None:
            self.unmatched += 1
            return
        t0 = time.perf_counter()
        updates = self.estimator.update(pose, scan[1], scan[2], msg.t)
        self.costs.append(time.perf_counter() - t0)
        self.last_look = (msg.t, pose)
        self.looks += 1
        for u in updates:
            self._report(u)
        self.sim_lag = max(0.0, self.clock.now() - msg.t)

    def _due(self, t: float, pose: tuple[float, float, float]) -> bool:
        if self.last_look is None or t < self.last_look[0]:
            return True
        dt = t - self.last_look[0]
        if dt < self.params["min_period"]:
            return False
        (x0, y0, th0) = self.last_look[1]
        turned = abs(wrap_angle(pose[2] - th0))
        moved = (
            math.hypot(pose[0] - x0, pose[1] - y0) >= self.params["min_move"]
            or turned >= self.params["min_turn"]
        )
        return moved or dt >= self.params["idle_period"]

    # ------------------------------------------------------------------ outputs
    def _wanted(self, door: str) -> bool:
        return any(doors == "all" or door in doors for doors in self.registrations.values())

    def _report(self, u: DoorUpdate) -> None:
        if u.changed:
            self.changes += 1
            log.info(
                "door %s: %s -> %s (%.0f deg, p=%.2f)",
                u.door,
                u.previous,
                u.state,
                math.degrees(u.angle),
                u.confidence,
            )
        if not self._wanted(u.door):
            return
        last = self.published.get(u.door)
        confident = (
            u.state == self.estimator.beliefs[u.door].reported and u.confidence >= self.estimator.p.confidence
        )
        # a door seen again in the same state is news too, now and then: the SRC's belief about
        # it forgets toward the map's prior unless it hears again (src_agent/door_beliefs.py)
        if (
            u.changed
            or last is None
            and confident
            or (
                confident
                and last is not None
                and (
                    abs(u.angle - last.angle) > self.params["angle_report"]
                    or u.t - last.t >= self.params["refresh"]
                )
            )
        ):
            self._latch(
                DoorState(
                    u.t, u.door, float(u.angle), u.state, float(u.confidence), bool(u.changed or last is None)
                )
            )
            self._publish_config()

    def _latch(self, st: DoorState) -> None:
        self.published[st.door] = st
        self.bus.send(topics.DOOR.of(st.door), st)

    def _belief(self, door: str) -> dict[str, Any]:
        b = self.estimator.beliefs[door]
        probs = self.estimator.state_probabilities(door)
        if b.reported is None:
            return {"angle": float(self.estimator.angle(door)), "state": "unknown", "confidence": 0.0}
        return {
            "angle": float(self.estimator.angle(door)),
            "state": b.reported,
            "confidence": round(probs[b.reported], 4),
        }

    # ------------------------------------------------------------------ services
    def _doors_arg(self, args: dict[str, Any]) -> list[str] | str:
        doors = args.get("doors", "all")
        if doors == "all":
            return "all"
        if not isinstance(doors, list) or not all(isinstance(d, str) for d in doors):
            raise ValueError("'doors' must be a list of room names or \"all\"")
        unknown = sorted(set(doors) - set(self.satd.doors))
        if unknown:
            raise ValueError(f"no door(s) {', '.join(unknown)}; doors: {', '.join(sorted(self.satd.doors))}")
        return sorted(set(doors))

    def _register(self, args: dict[str, Any]) -> dict[str, Any]:
        client = args.get("client")
        if not isinstance(client, str) or not client or len(client) > 100:
            raise ValueError("'client' must be a non-empty name")
        doors = self._doors_arg(args)
        self.registrations[client] = doors
        self._publish_config()
        names = sorted(self.satd.doors) if doors == "all" else doors
        for name in names:  # a newly wanted door that was seen before is latched now
            if name not in self.published and self.estimator.beliefs[name].reported is not None:
                b = self._belief(name)
                self._latch(DoorState(self.clock.now(), name, b["angle"], b["state"], b["confidence"], False))
        return {"doors": {name: self._belief(name) for name in names}}

    def _unregister(self, args: dict[str, Any]) -> dict[str, Any]:
        client = args.get("client")
        if not isinstance(client, str):
            raise ValueError("'client' must be a name")
        known = self.registrations.pop(client, None) is not None
        self._publish_config()
        return {"unregistered": known}

    # ------------------------------------------------------------------ reconnection
    def _publish_config(self) -> None:
        beliefs = {name: {"angle": st.angle, "state": st.state} for name, st in self.published.items()}
        for name, b in self.estimator.beliefs.items():
            if name not in beliefs and b.reported is not None:
                beliefs[name] = {"angle": float(self.estimator.angle(name)), "state": b.reported}
        self.publish_config({"registrations": dict(self.registrations), "beliefs": beliefs})

    def restore(self, config: dict[str, Any]) -> None:
        regs = config.get("registrations") or {}
        for client, doors in regs.items():
            try:
                self.registrations[str(client)] = self._doors_arg({"doors": doors})
            except ValueError as exc:
                log.warning("restore: registration of %s dropped: %s", client, exc)
        for name, b in (config.get("beliefs") or {}).items():
            if name not in self.estimator.beliefs or not isinstance(b, dict):
                continue
            try:
                angle, state = float(b["angle"]), str(b["state"])
            except (KeyError, TypeError, ValueError):
                continue
            if self.estimator.beliefs[name].reported is None:  # not seen since the restart
                self.estimator.take_back(name, angle, state)
        for name, b in self.estimator.beliefs.items():
            if b.reported is not None and self._wanted(name):
                st = self._belief(name)
                self._latch(
                    DoorState(self.clock.now(), name, st["angle"], st["state"], st["confidence"], False)
                )
        log.info(
            "restored %d registrations and %d door beliefs",
            len(self.registrations),
            sum(1 for b in self.estimator.beliefs.values() if b.reported is not None),
        )

    def info(self) -> dict[str, Any]:
        return {
            "registrations": {c: d if d == "all" else len(d) for c, d in self.registrations.items()},
            "looks": self.looks,
            "changes": self.changes,
            "unmatched_poses": self.unmatched,
            "look_ms": round(1e3 * float(np.mean(self.costs)), 2) if self.costs else None,
            "sim_lag": round(self.sim_lag, 3),
            "doors": {n: b.reported for n, b in self.estimator.beliefs.items() if b.reported is not None},
        }
