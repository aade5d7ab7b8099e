"""The localization process: Monte Carlo localization on every laser scan (book §2.3.1, §3.1.1).

Input: the merged laser scan `rhino/laser_server/scan` (its `odom` is the odometry pose at the
scan). On every scan the particles are moved by the odometry since the previous one and, when
the robot has moved (or `idle_period` sim seconds have passed, so that a robot turned while
standing is noticed), weighted by the scan. Output, for every scan: `rhino/localization/pose`
(`PoseEstimate`: ROBOT-X/Y/O, POS-ACCURACY, POS-AMBIGUITY, the local maxima best first) and the
progress report for the world's backpressure.

Services: `srv/set_pose` {x, y, theta, sigma_xy?, sigma_theta?} (position tracking from a known
pose: what `rhino up --scenario` tells it), `srv/global` {} (uniform belief: global
localization). It starts globally unless `--set initial_pose=[x, y, theta]` says otherwise.

Keeping up: the sensor update must fit the wall time one scan period takes at the current
speed. The cost per update is measured; when it exceeds `budget` of that period the filter uses
fewer beams and fewer particles (levels of `LEVELS`), when it is far below it goes back up
(`trust.BudgetGovernor`). Whether the estimate is `localized` is `trust.TrustMonitor`'s call.
Lag (sim now − t of the last processed scan) and the level are in the status info.

Reconnection: about once per sim second it publishes {"pose", "odom", "t"} (the estimate with
the odometry pose it belongs to) as its configuration; after a restart the HLI hands it back
and `restore` resumes tracking there, moved on by the odometry since — no global search.

The map comes from `maps/<map>.yaml` directly (the SATD file is static), not over the bus.

Crowds: on a map with exhibits (a museum, book §6.2) the distance filter is on (`distance_filter`
auto): the visitors around the robot block many beams, and without it the fit dropped, the
recovery injected particles and the belief settled at a look-alike place of the large hall.
With the filter on, a drop of the fit alone no longer makes the estimate lost (see
`TrustMonitor`): among visitors the fit measures the crowd, not the pose.
"""

from __future__ import annotations

import dataclasses
import logging
import math
import time
from collections import deque
from typing import Any

import numpy as np

from maps.poses import carry, relative, wrap_angle
from maps.satd import SatdMap
from modules.localization.mcl import Estimate, Mcl, MclParams
from modules.localization.trust import LEVELS, BudgetGovernor, TrustMonitor, TrustParams
from tcx import keys, topics
from tcx.messages import LaserScan, PoseEstimate, floats
from tcx.module import Module
from tcx.params import MAP, Param

log = logging.getLogger(__name__)

BEAMS = 360
MAX_HYPOTHESES = 10


def _pose3(value: Any, what: str) -> tuple[float, float, float]:
    if not isinstance(value, (list, tuple)) or len(value) != 3:
        raise ValueError(f"{what} must be [x, y, theta]")
    out = tuple(float(v) for v in value)
    if not all(math.isfinite(v) for v in out):
        raise ValueError(f"{what} must be finite")
    return out  # type: ignore[return-value]


def _number(args: dict[str, Any], name: str, default: float | None = None) -> float:
    v = args.get(name, default)
    if v is None or isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        raise ValueError(f"{name!r} must be a finite number")
    return float(v)


class Localization(Module):
    """Monte Carlo localization: pose, accuracy and ambiguity from laser scans and odometry."""

    NAME = "localization"
    PARAMS = {
        "map": MAP,
        "initial_pose": Param(
            None, type=list, item=float, length=3, doc="[x, y, theta] to track from; null: global (at start)"
        ),
        "seed": Param(0, min=0, doc="seed of the particle filter (at start)"),
        "resolution": Param(0.05, min=0.01, max=0.5, doc="m per cell of the likelihood field (at start)"),
        # m: `localized` needs ambiguity 1 and accuracy below this
        "localized_accuracy": Param(0.5, min=0.01, max=10.0, doc="m: narrower than this is localized"),
        # m: a maximum this wide (or several) means lost (see _localized)
        "lost_accuracy": Param(1.0, min=0.05, max=20.0, doc="m: a maximum this wide means lost"),
        # scans fitting this much worse than they used to (w_fast / w_slow) mean lost too
        "lost_ratio": Param(0.9, min=0.0, max=1.0, doc="w_fast / w_slow below this means lost"),
        "min_move": Param(0.03, min=0.0, max=5.0, doc="m driven that trigger a sensor update"),
        "min_turn": Param(math.radians(1.5), min=0.0, max=math.pi, doc="rad turned that trigger one"),
        # sim s: sensor update at least this often when standing (a turned robot is noticed)
        "idle_period": Param(0.5, min=0.05, max=60.0, doc="sim s between updates when standing"),
        # evidence of a scan from the same standpoint as the last update
        "idle_weight": Param(0.25, min=0.0, max=1.0, doc="weight of a scan from the same standpoint"),
        # m driven that confirm a regained belief (turning does not: the lasers see all around)
        "retest_move": Param(0.5, min=0.0, max=20.0, doc="m driven that confirm a regained belief"),
        "budget": Param(0.6, min=0.05, max=1.0, doc="share of a scan period the sensor update may take"),
        "config_period": Param(1.0, min=0.05, max=60.0, doc="sim s between published configurations"),
        # Fox et al.'s distance filter (MclParams.distance_filter): readings much shorter than the
        # map allows, people in front of the robot, are left out while it tracks its pose
        "distance_filter": Param(
            "auto", choices=("auto", "on", "off"), doc="auto: on for a map with exhibits (a museum's crowds)"
        ),
    }

    def setup(self) -> None:
        self.satd = SatdMap.load(self.params["map"])
        self.governor = BudgetGovernor(self.params["budget"])
        self.mcl = Mcl.from_map(
            self.satd, float(self.params["resolution"]), self._mcl_params(), seed=int(self.params["seed"])
        )
        self.pending: tuple[str, Any] | None = None  # (set_pose|restore, pose) applied at the next scan
        self.trust = TrustMonitor(  # see TrustMonitor.assess
            TrustParams.from_params(self.params), self.mcl, fit_tells_lost=not self.mcl.p.distance_filter
        )
        initial = self.params["initial_pose"]
        if initial not in (None, "", []):
            self.pending = ("set_pose", (_pose3(initial, "initial_pose"), (0.1, math.radians(5.0))))
            self.trust.track()
        else:
            self.mcl.init_global()
        self.estimate: Estimate | None = None
        self.last_update_odom: tuple[float, float, float] | None = None
        self.last_update_t = -math.inf
        self.last_t: float | None = None
        self.last_odom: tuple[float, float, float] | None = None
        self.last_config_t = -math.inf
        self.scans = self.updates = self.dropped = 0
        self.lags: deque[float] = deque(maxlen=100)
        self.sim_lag = 0.0
        self.bus.on(topics.SCAN, self._on_scan, latest=True)
        self.bus.serve(keys.srv(self.NAME, "set_pose"), self._set_pose)
        self.bus.serve(keys.srv(self.NAME, "global"), self._global)

    def _mcl_params(self) -> MclParams:
        mode = self.params["distance_filter"]
        crowded = mode == "on" or (mode == "auto" and bool(self.satd.exhibits))
        return MclParams(
            beam_step=self.governor.beam_step, n_max=self.governor.n_max, distance_filter=crowded
        )

    def on_params_changed(self, names: set[str]) -> None:
        self.trust.params = TrustParams.from_params(self.params)
        self.governor.budget = self.params["budget"]

    # ------------------------------------------------------------------ services
    def _set_pose(self, args: dict[str, Any]) -> dict[str, Any]:
        pose = (_number(args, "x"), _number(args, "y"), wrap_angle(_number(args, "theta")))
        sigma = (_number(args, "sigma_xy", 0.1), _number(args, "sigma_theta", math.radians(5.0)))
        if not (0.0 < sigma[0] <= 20.0 and 0.0 < sigma[1] <= 2 * math.pi):
            raise ValueError("sigma_xy must be in (0, 20] m and sigma_theta in (0, 2 pi] rad")
        if not (
            self.satd.bounds[0] <= pose[0] <= self.satd.bounds[2]
            and self.satd.bounds[1] <= pose[1] <= self.satd.bounds[3]
        ):
            raise ValueError(f"pose ({pose[0]:.2f}, {pose[1]:.2f}) lies outside the map")
        self.pending = ("set_pose", (pose, sigma))
        self.trust.track()
        log.info("pose set to (%.2f, %.2f, %.1f deg)", pose[0], pose[1], math.degrees(pose[2]))
        return {"pose": list(pose), "sigma": list(sigma)}

    def _global(self, _args: dict[str, Any]) -> dict[str, Any]:
        self.pending = None
        self.mcl.init_global()
        self.trust.search()
        self.last_update_t = -math.inf
        log.info("global localization started (%d particles)", self.mcl.xs.size)
        return {"particles": int(self.mcl.xs.size)}

    def restore(self, config: dict[str, Any]) -> None:
        pose, odom = config.get("pose"), config.get("odom")
        if pose is None or odom is None:
            return  # was not localized: a global search is what it was doing anyway
        self.pending = ("restore", (_pose3(pose, "pose"), _pose3(odom, "odom")))
        self.trust.track()
        log.info("restoring the pose (%.2f, %.2f, %.1f deg)", pose[0], pose[1], math.degrees(pose[2]))

    # ------------------------------------------------------------------ scans
    def _on_scan(self, msg: LaserScan, _key: str) -> None:
        try:
            ranges = floats(msg.ranges).astype(float)
            odom = _pose3(msg.odom, "odom")
            if ranges.shape[0] != BEAMS or not (0 < msg.increment < 0.1) or not (0 < msg.range_max <= 100):
                raise ValueError(f"expected {BEAMS} beams with a sane geometry")
        except ValueError as exc:
            self.bus.count_malformed(topics.SCAN.key, exc)
            return
        if self.last_t is not None and msg.t < self.last_t - 1.0:  # the world restarted: time went back
            self.last_update_t = -math.inf
        if self.last_t is not None and msg.t <= self.last_t and msg.t >= self.last_t - 1.0:
            return  # an old scan delivered late
        if self.last_t is not None and msg.t - self.last_t > 0.15:
            self.dropped += int(round((msg.t - self.last_t) / 0.1)) - 1
        self.last_t = msg.t
        self.scans += 1
        ranges = np.where(np.isfinite(ranges), np.clip(ranges, 0.0, msg.range_max), msg.range_max)
        angles = msg.angle_min + msg.increment * np.arange(BEAMS)
        moved = odom != self.last_odom
        self.mcl.update_odometry(odom)
        self.last_odom = odom
        if self.pending is not None:
            self._apply_pending(odom)
            moved = True
        due, moved_since = self._due(msg.t, odom)
        if due:
            t0 = time.perf_counter()
            self.mcl.update_scan(ranges, angles, 1.0 if moved_since else self.params["idle_weight"])
            self.estimate = self.mcl.estimate()
            self._account(time.perf_counter() - t0)
            self.last_update_odom, self.last_update_t = odom, msg.t
            self.updates += 1
        elif self.estimate is None or moved:
            self.estimate = self.mcl.estimate()  # moved by odometry only
        self._publish(msg.t, odom)
        self.report_progress(msg.t)
        self.sim_lag = max(0.0, self.clock.now() - msg.t)
        self.lags.append(self.sim_lag)

    def _apply_pending(self, odom: tuple[float, float, float]) -> None:
        kind, data = self.pending  # type: ignore[misc]
        self.pending = None
        self.trust.told()  # told, not guessed
        if kind == "set_pose":
            pose, sigma = data
            self.mcl.init_pose(*pose, sigma=sigma)
        else:  # restore: the saved pose, moved on by the odometry since it was saved
            pose, saved_odom = data
            here = carry(pose, saved_odom, odom)
            self.mcl.init_pose(*here, sigma=(0.15, math.radians(5.0)))
        self.last_update_t = -math.inf

    def _due(self, t: float, odom: tuple[float, float, float]) -> tuple[bool, bool]:
        """(update now, the robot moved since the last update)."""
        if self.last_update_odom is None:
            return True, True
        d = relative(self.last_update_odom, odom)
        moved = math.hypot(d[0], d[1]) >= self.params["min_move"] or abs(d[2]) >= self.params["min_turn"]
        return moved or t - self.last_update_t >= self.params["idle_period"], moved

    def _account(self, cost: float) -> None:
        """Adapt beams and particles to the wall time one scan period has at this speed."""
        speed = self.clock.requested if self.clock.synced else 1.0
        level = self.governor.account(cost, self.mcl.xs.size, speed)
        if level is not None:
            step, n_max = LEVELS[level]
            self.mcl.p = dataclasses.replace(self.mcl.p, beam_step=step, n_max=n_max)

    def _localized(self, e: Estimate, odom: tuple[float, float, float]) -> bool:
        """One narrow maximum that is trusted (`TrustMonitor.assess`); the estimate is taken
        again when the look-alike places of a global search were put back for a recheck."""
        localized = self.trust.assess(e, odom)
        if self.trust.rivals:
            self.estimate = self.mcl.estimate()
        return localized

    def _publish(self, t: float, odom: tuple[float, float, float]) -> None:
        e = self.estimate
        if e is None:
            return
        hyps = [[h.x, h.y, h.theta, h.weight] for h in e.hypotheses[:MAX_HYPOTHESES]]
        localized = self._localized(e, odom)
        cov = [
            float(v)
            for v in np.nan_to_num(np.asarray(e.cov, dtype=float).ravel(), nan=1e3, posinf=1e3, neginf=-1e3)
        ]
        self.bus.send(
            topics.POSE,
            PoseEstimate(
                t,
                float(e.x),
                float(e.y),
                float(e.theta),
                cov,
                float(e.accuracy),
                int(e.ambiguity),
                int(e.n_particles),
                hyps,
                localized,
            ),
        )
        if t - self.last_config_t >= self.params["config_period"] or t < self.last_config_t:
            self.last_config_t = t
            pose = [float(e.x), float(e.y), float(e.theta)] if localized else None
            self.publish_config({"pose": pose, "odom": list(odom) if localized else None, "t": t})

    def info(self) -> dict[str, Any]:
        e = self.estimate
        return {
            "mode": self.trust.mode,
            "scans": self.scans,
            "updates": self.updates,
            "dropped_scans": self.dropped,
            "particles": int(self.mcl.xs.size),
            "level": self.governor.level,
            "beam_step": self.governor.beam_step,
            "update_ms": round(1e3 * float(np.mean(self.governor.costs)), 2) if self.governor.costs else None,
            "sim_lag": round(self.sim_lag, 3),
            "sim_lag_max": round(max(self.lags), 3) if self.lags else None,
            "ambiguity": e.ambiguity if e else None,
            "accuracy": round(e.accuracy, 3) if e else None,
            "likelihood_ratio": round(e.likelihood_ratio, 3) if e else None,
            "trusted": self.trust.trusted,
            "sensor_resets": self.mcl.resets,
            "rival_rechecks": self.mcl.rechecks,
            "filtered": self.mcl.filtered,
        }
