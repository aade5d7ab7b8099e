"""Door opening angles by template matching against ideal scans (Schulz & Burgard 2001; book §2.3.1).

Doors are permanent parts of the world model whose state changes rarely. For every door near
the robot, the estimator renders the ideal laser ranges for a set of sampled opening angles
(0..90°) from the *estimated* robot pose with `maps.raycast`, compares them with the measured
beams that look at the door, and keeps a discrete Bayes filter over the angle per door. A small
per-second probability of an exogenous change (a person moves the door) keeps the filter able
to follow a door that is opened or closed later.

Robustness:
* Only beams whose ideal range depends on the angle are compared (the others say nothing
  about the door). A beam much shorter than every template is occluded (a person in front of
  the door) and is left out; with too few informative beams left, the door is not in view.
* Each beam's likelihood is a Gaussian around the template range mixed with a uniform outlier
  term; the scan counts as `independent_beams` beams at most.
* The pose is an estimate (a few cm, a couple of degrees off): the likelihood of an angle is
  averaged over small pose corrections (a heading and lateral grid), so a slightly misplaced
  jamb does not favour a wrong angle.

The estimator never sees ground truth, only the pose estimate and the scan; it imports no
middleware: the door_estimator process wraps it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from maps import b21
from maps.poses import wrap_angle
from maps.raycast import Segments, cast
from maps.satd import LASER_HEIGHT, Door, SatdMap


@dataclass(frozen=True)
class DoorParams:
    angle_step_deg: float = 5.0  # templates at 0, 5, ..., 90 degrees
    max_distance: float = (
        5.0  # m to the doorway centre: a robot on the far side of the hallway is 4.2 m from A-120
    )
    min_beams: int = 5  # informative, unoccluded beams needed to update a door
    informative: float = 0.10  # m: a beam is informative when its templates differ by this much
    sigma: float = 0.08  # m: template range noise (laser noise + pose error)
    outlier: float = 0.1  # mixture weight of the uniform term per beam
    occluded: float = 0.3  # m: a beam this much shorter than every template is occluded
    independent_beams: float = 15.0
    heading_offsets_deg: tuple[float, ...] = (-2.0, -1.0, 0.0, 1.0, 2.0)
    lateral_offsets: tuple[float, ...] = (-0.05, 0.0, 0.05)  # m, along the doorway's wall
    change_rate: float = 0.01  # per second: probability rate of an exogenous door change
    confidence: float = 0.8  # probability of the state needed to report it (and a change)
    max_range: float = b21.LASER_RANGE


def logsumexp(a: np.ndarray, axis: int | None = None) -> np.ndarray:
    """log(sum(exp(a))) without overflow. scipy.special's costs 0.35 ms a call in its array-API
    dispatch, a quarter of a look; the arrays here are a few hundred numbers."""
    a = np.asarray(a, dtype=float)
    top = np.max(a, axis=axis, keepdims=True)
    top = np.where(np.isfinite(top), top, 0.0)
    with np.errstate(divide="ignore"):
        out = np.log(np.sum(np.exp(a - top), axis=axis, keepdims=True)) + top
    return out.squeeze(axis=axis) if axis is not None else out.reshape(())


@dataclass(frozen=True)
class DoorUpdate:
    """What the estimator publishes for a door it has just seen."""

    door: str
    angle: float  # radians: posterior mean within the most probable state
    state: str  # open | closed | ajar (SatdMap.door_state thresholds)
    confidence: float  # posterior probability of `state`
    changed: bool  # the confident state differs from the last confident state reported
    previous: str | None  # that last confident state (None the first time)
    beams: int  # informative beams used
    t: float


@dataclass
class DoorBelief:
    """Discrete belief over a door's opening angle."""

    angles: np.ndarray  # radians
    p: np.ndarray
    t: float | None = None  # time of the last update
    reported: str | None = None  # last confident state reported


class DoorEstimator:
    """A Bayes filter over the opening angle of every door of the SATD map."""

    def __init__(self, satd: SatdMap, params: DoorParams = DoorParams()) -> None:
        self.satd = satd
        self.p = params
        n = int(round(90.0 / params.angle_step_deg)) + 1
        self.angles = np.radians(np.linspace(0.0, 90.0, n))
        self._states = np.array([satd.door_state(float(a)) for a in self.angles])
        self._in_state = {s: self._states == s for s in ("open", "ajar", "closed")}  # template masks
        self._angle_of: dict[str, tuple[np.ndarray, float]] = {}  # door -> (belief it is of, angle)
        self._static = Segments.from_boxes([b for b in satd.boxes() if b.seen_at(LASER_HEIGHT)])
        # the angles a door may have: all, but only the open ones for a door the map says always
        # stands open (P(open) 1: the museum's galleries) and the closed ones for one never open —
        # visitors standing in a 2 m doorway match the closed templates now and then, and a
        # doorway believed closed cuts the planner's routes through it
        self.support = {name: self._support(d.p_open) for name, d in satd.doors.items()}
        # the uninformed belief over those angles (where an exogenous change drifts toward)
        self.flat = {name: np.where(m, 1.0 / m.sum(), 0.0) for name, m in self.support.items()}
        self.beliefs = {name: DoorBelief(self.angles, self.flat[name].copy()) for name in satd.doors}
        self._leaf_ends = {
            name: np.array([d.leaf_end(float(a)) for a in self.angles]) for name, d in satd.doors.items()
        }
        # the lateral corrections move the origin: the scene is culled with this much more than the
        # beams' wedge
        self._cull_spread = math.atan2(
            max(map(abs, params.lateral_offsets), default=0.0), 0.5
        ) + math.radians(2.0)

    def _support(self, p_open: float) -> np.ndarray:
        if p_open >= 1.0:
            return self._in_state["open"]
        if p_open <= 0.0:
            return self._in_state["closed"]
        return np.ones(self.angles.size, dtype=bool)

    # ---------------------------------------------------------------- queries
    def belief(self, door: str) -> DoorBelief:
        return self.beliefs[door]

    def state_probabilities(self, door: str) -> dict[str, float]:
        b = self.beliefs[door]
        return {s: float(b.p[mask].sum()) for s, mask in self._in_state.items()}

    def angle(self, door: str) -> float:
        """Posterior mean of the angle within the most probable state (open, ajar or closed).

        Within a state the templates may be indistinguishable from where the robot stands (a
        fully open leaf hidden behind its jamb looks like one at 70°); the mean then lies in the
        middle of what is possible instead of at an arbitrary end.
        """
        b = self.beliefs[door]
        cached = self._angle_of.get(door)
        if cached is not None and cached[0] is b.p:  # a belief is replaced, never changed in place
            return cached[1]
        probs = self.state_probabilities(door)
        sel = self._in_state[max(probs, key=probs.get)]  # type: ignore[arg-type]
        w = b.p[sel]
        angle = float(w @ b.angles[sel] / w.sum())
        self._angle_of[door] = (b.p, angle)  # every look asks for the angles of all other doors
        return angle

    def known_angles(self) -> dict[str, float]:
        """Best angles of the doors seen with confidence (what a planner blocks doorways with).

        Doors never seen are left out: their flat belief would otherwise read as "ajar".
        """
        return {name: self.angle(name) for name, b in self.beliefs.items() if b.reported is not None}

    def take_back(self, door: str, angle: float, state: str) -> None:
        """Believe `door` at about `angle` in `state` again (kept across a restart), within the
        angles it may have."""
        b = self.beliefs[door]
        p = (np.exp(-0.5 * ((b.angles - angle) / math.radians(5.0)) ** 2) + 1e-3) * self.support[door]
        b.p = p / p.sum()
        probs = self.state_probabilities(door)
        b.reported = state if probs.get(state, 0.0) > 0.0 else max(probs, key=probs.get)  # type: ignore[arg-type]

    # ---------------------------------------------------------------- update
    def update(
        self, pose: tuple[float, float, float], ranges: np.ndarray, angles: np.ndarray, t: float
    ) -> list[DoorUpdate]:
        """Fuse one scan (robot-frame beam angles) taken at estimated `pose`; updates doors in view only."""
        ranges = np.minimum(np.asarray(ranges, dtype=float), self.p.max_range)
        angles = np.asarray(angles, dtype=float)
        out = []
        for name, door in self.satd.doors.items():
            cx, cy = door.centre
            if math.hypot(cx - pose[0], cy - pose[1]) > self.p.max_distance:
                continue
            ll, used = self._log_likelihood(door, pose, ranges, angles)
            if used < self.p.min_beams:
                continue
            out.append(self._fuse(name, ll, used, t))
        return out

    def _fuse(self, name: str, ll: np.ndarray, used: int, t: float) -> DoorUpdate:
        b = self.beliefs[name]
        if b.t is not None and t > b.t:  # exogenous change since the last look
            q = 1.0 - math.exp(-self.p.change_rate * (t - b.t))
            b.p = (1.0 - q) * b.p + q * self.flat[name]
        with np.errstate(divide="ignore"):
            logp = np.where(self.support[name], np.log(np.maximum(b.p, 1e-300)), -np.inf) + ll
        b.p = np.exp(logp - logsumexp(logp))
        b.t = t
        probs = self.state_probabilities(name)
        state = max(probs, key=probs.get)  # type: ignore[arg-type]
        conf = probs[state]
        previous = b.reported
        changed = conf >= self.p.confidence and state != b.reported
        if changed:
            b.reported = state
        return DoorUpdate(name, self.angle(name), state, conf, changed, previous, used, t)

    def _log_likelihood(
        self, door: Door, pose: tuple[float, float, float], ranges: np.ndarray, angles: np.ndarray
    ) -> tuple[np.ndarray, int]:
        """Log-likelihood of the scan for every template angle, marginalised over pose corrections."""
        beams, wedge = self._beams_towards(door, pose, angles)
        if beams.size < self.p.min_beams:
            return np.zeros(self.angles.size), 0
        z = ranges[beams]
        others = self._other_leaves(door.name)
        segs = (self._static + others).near(pose[0], pose[1], self.p.max_range)
        centre, lo, hi = wedge
        segs = segs.in_wedge(
            pose[0], pose[1], centre, max(lo - self._cull_spread, -3.1), min(hi + self._cull_spread, 3.1)
        )
        lls, used_best = [], 0
        dths = np.radians(np.asarray(self.p.heading_offsets_deg, dtype=float))
        for dx in self.p.lateral_offsets:  # doorways lie in east-west walls: shift along x
            origin = (pose[0] + dx, pose[1])
            world = (angles[beams] + pose[2])[None, :] + dths[:, None]  # (n_headings, n_beams)
            templates = self._templates(door, origin, world.ravel(), segs).reshape(
                self.angles.size, *world.shape
            )
            ll, used = self._compare(z, templates)
            seen = used >= self.p.min_beams  # a correction that sees no door says nothing about it
            lls.extend(ll[seen])
            used_best = max(used_best, int(used.max()))
        if not lls:
            return np.zeros(self.angles.size), 0
        return logsumexp(np.array(lls), axis=0) - math.log(len(lls)), used_best

    def _templates(
        self, door: Door, origin: tuple[float, float], world: np.ndarray, segs: Segments
    ) -> np.ndarray:
        """Ideal ranges (n_angles, n_beams): the static scene with the leaf at each template angle.

        Every heading correction's beams go through one `cast` call: the Python overhead of a
        call per correction was most of a look's cost.
        """
        static, _ = cast(origin, world, segs, self.p.max_range)
        return np.minimum(static[None, :], self._leaf_ranges(door, origin, world))

    def _leaf_ranges(self, door: Door, origin: tuple[float, float], world: np.ndarray) -> np.ndarray:
        """Distance along each beam to the leaf at every template angle (max range if missed)."""
        ox, oy = origin
        hx, hy = door.hinge
        ends = self._leaf_ends[door.name]  # (K, 2)
        sx, sy = (ends[:, 0] - hx)[:, None], (ends[:, 1] - hy)[:, None]  # leaf direction
        dx, dy = np.cos(world)[None, :], np.sin(world)[None, :]
        wx, wy = hx - ox, hy - oy
        denom = dx * sy - dy * sx
        with np.errstate(divide="ignore", invalid="ignore"):
            t = (wx * sy - wy * sx) / denom
            u = (wx * dy - wy * dx) / denom
        hit = (np.abs(denom) > 1e-12) & (t > 1e-9) & (u >= 0.0) & (u <= 1.0) & (t <= self.p.max_range)
        return np.where(hit, t, self.p.max_range)

    def _compare(self, z: np.ndarray, templates: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Log-likelihoods (n_headings, n_angles) of beams `z` given templates
        (n_angles, n_headings, n_beams), and the number of beams each heading correction used."""
        p = self.p
        lo, hi = templates.min(axis=0), templates.max(axis=0)  # (n_headings, n_beams)
        use = ((hi - lo) > p.informative) & ~(z[None, :] < lo - p.occluded)
        n = use.sum(axis=1)
        d = z[None, None, :] - templates
        gauss = np.exp(-0.5 * (d / p.sigma) ** 2) / (p.sigma * math.sqrt(2 * math.pi))
        terms = np.log((1 - p.outlier) * gauss + p.outlier / p.max_range) * use[None, :, :]
        ll = terms.sum(axis=2).T * np.minimum(1.0, p.independent_beams / np.maximum(n, 1))[:, None]
        return ll, n

    def _beams_towards(
        self, door: Door, pose: tuple[float, float, float], angles: np.ndarray
    ) -> tuple[np.ndarray, tuple[float, float, float]]:
        """Indices of beams whose direction falls within the angular span of the door's swept area,
        and that span as (centre bearing, lo, hi) with a margin for the pose corrections."""
        hx, hy = door.hinge
        reg = door.doorway
        pts = np.array(
            [
                (hx, hy),
                *self._leaf_ends[door.name][::3],
                (reg.x0, reg.y0),
                (reg.x1, reg.y0),
                (reg.x0, reg.y1),
                (reg.x1, reg.y1),
            ]
        )
        bearings = np.arctan2(pts[:, 1] - pose[1], pts[:, 0] - pose[0])
        centre = math.atan2(door.centre[1] - pose[1], door.centre[0] - pose[0])
        rel = wrap_angle(bearings - centre)
        margin = math.radians(max(self.p.heading_offsets_deg, default=0.0) + 1.0)
        lo, hi = float(rel.min() - margin), float(rel.max() + margin)
        beam_rel = wrap_angle(angles + pose[2] - centre)
        return np.flatnonzero((beam_rel >= lo) & (beam_rel <= hi)), (centre, lo, hi)

    def _other_leaves(self, name: str) -> Segments:
        """The other doors' leaves at their best angle, for doors already known with confidence."""
        lines = [
            (*d.hinge, *d.leaf_end(self.angle(n)))
            for n, d in self.satd.doors.items()
            if n != name and self.beliefs[n].reported is not None
        ]
        return Segments.from_lines(lines, label=1) if lines else Segments.empty()
