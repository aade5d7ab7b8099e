"""Monte Carlo localization of the B21 on the laser-height occupancy grid (book §2.3.1, §3.1.1).

The belief over the robot's pose is a weighted particle set. The percepts the plans use are
abstractions of it: the pose, POS-ACCURACY (the diameter of the global maximum) and
POS-AMBIGUITY (the number of local maxima whose probability exceeds a threshold). The maxima
are the connected regions of a weighted (x, y, theta) histogram of the particles.

* Sensor model: likelihood field (distance of each beam end point to the nearest surface,
  precomputed once by a Euclidean distance transform) with a Gaussian hit and a uniform random
  component; max-range beams are skipped, every `beam_step`-th beam is used. Doors are dynamic:
  the field counts every leaf both closed and open as a possible surface (see `from_map`), and
  beams ending on an ajar leaf or a person fall to the random component. Neighbouring beams
  share their errors, so a scan counts as at most `independent_beams` beams. The Gaussian's
  std is annealed with the spread of the maxima: wide while the belief is spread out (so that
  sparse particles feel the scan at all), narrow once converged (for accuracy).
* Motion model: the odometry model of Probabilistic Robotics (rot1, trans, rot2; alpha1..4).
* Resampling: low-variance (systematic) when the effective sample size drops; the number of
  particles adapts by KLD sampling (few hundred when converged, tens of thousands when spread).
* Global localization starts from a stratified uniform set (every free 0.5 m square, 36
  headings), so that no place's basin is left empty by chance.
* Recovery: augmented MCL. Short- and long-term averages of the scan likelihood (w_fast,
  w_slow) give the share of random particles injected, so a kidnapped robot (the book's 70°
  turn, §6.4.4) shows up as a drop in likelihood, a wider belief, and relocalizes. At first the
  injected particles are all drawn near the last confident pose (moved on by odometry) with any
  heading, so a turned or pushed robot is found quickly; only when the fit stays bad for
  `local_first` resamplings does half of them go uniformly over free space, so a carried robot
  is found eventually. Searching near the anchor first matters in the A-wing: its hallway is
  nearly point-symmetric, and uniform particles injected at once can settle in the mirror
  image of a robot that was merely turned.
* Sensor resetting (Lenser & Veloso 2000): when the fit has dropped by `reset_inject` or more,
  half of the particles injected near the anchor are drawn from the scan itself — around the
  best few poses of a correlative search of the scan over every heading within `reset_radius`
  of the anchor. Random draws alone leave it to luck which basin is found first: a turned
  robot standing in the hallway has a twin at about its own place, facing the other way, that
  fits the scan almost as well (92 % of the beams), and a belief that found only the twin kept
  it even after a metre of driving. Seeded from the scan, both basins hold particles and the
  scans decide between them. Only poses that explain the scan better than the anchor are
  seeded, and only on a real drop: when a person passing by spoils the fit, seeded look-alikes
  would count as second maxima, and the plans relocalize on those.
* Rival recheck: a global spell remembers the maxima it held (moved on by
  odometry, like the anchor). When the belief has narrowed to one, `recheck_rivals` spreads
  it evenly over the best and those look-alike places once, so that the scans (and the
  active localization's moves) must rule them out again. In the A-wing the offices repeat every
  4.05 m; from a uniform belief, a standing robot's scans can kill the true place's basin by
  a person's or a door's noise, and a short exploring move along the repetition confirms the
  twin.

Everything is vectorised over particles and beams; the class imports no middleware.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from scipy import ndimage
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

from maps import b21
from maps.poses import wrap_angle
from maps.satd import LASER_HEIGHT, SatdMap

TWO_PI = 2.0 * math.pi
CHUNK = 20000  # particles per vectorised block of the sensor model


def wrap(a: np.ndarray | float) -> np.ndarray | float:
    return wrap_angle(np.asarray(a))


@dataclass(frozen=True)
class MclParams:
    n_min: int = 300
    n_max: int = 5000
    global_cell: float = 0.5  # m: a uniform start puts `global_headings` particles in every such square
    global_headings: int = 36
    robot_radius: float = b21.RADIUS
    beam_step: int = 4  # use every 4th of the 360 beams
    sigma_hit: float = 0.05  # m: std of the likelihood field Gaussian once converged
    sigma_wide: float = 0.3  # m: std used while the belief is spread out (see _sigma)
    z_hit: float = 0.9
    z_rand: float = 0.1
    max_range: float = b21.LASER_RANGE
    max_range_margin: float = 0.05  # m: readings this close to max range count as "no return"
    field_cap: float = 2.0  # m: distances beyond this all look the same
    independent_beams: int = 30  # a scan weighs as much as this many independent beams at most
    alphas: tuple[float, float, float, float] = (0.02, 0.01, 0.02, 0.005)
    ess_threshold: float = 0.5  # resample when N_eff < this * N
    max_shrink: float = 2.0  # a resampling keeps at least 1/max_shrink of the particles
    roughening: float = 0.25  # jitter of resampled copies, as a fraction of the sensor std
    kld_err: float = 0.02
    kld_z: float = 2.33  # upper 1% quantile of the standard normal
    kld_bin: tuple[float, float] = (0.2, math.radians(10.0))
    alpha_slow: float = 0.01
    alpha_fast: float = 0.1
    inject_local_sigma: float = 0.5  # m: spread of injected particles around the estimate
    min_inject: float = 0.02  # ignore injection ratios below this (likelihood jitter)
    local_first: int = 15  # resamplings of a lost spell that inject near the anchor only
    anchor_diameter: float = 0.5  # m: a maximum this tight (and heavy) is a pose to search around when lost
    reset_inject: float = 0.1  # injection share (fit drop) from which the injection is seeded from the scan
    reset_radius: float = 1.0  # m around the anchor searched for poses that fit the scan (sensor resetting)
    reset_cell: float = 0.2  # m: position step of that search
    reset_heading: float = math.radians(5.0)  # heading step of that search
    reset_sigma: float = 0.15  # m: likelihood-field std of that search (smooth enough for its steps)
    reset_beams: int = 20  # beams of the scan the search uses
    reset_peaks: int = 6  # best separated poses of the search that seed particles
    reset_margin: float = (
        0.02  # a seed must fit better than the anchor by this (mean log-likelihood per beam)
    )
    reset_spread: tuple[float, float] = (0.08, math.radians(3.0))  # std of the particles seeded at a peak
    # The distance filter (Fox, Burgard & Thrun 1999; RHINO and MINERVA in their museums): while
    # the belief tracks one pose, a beam much shorter than the map lets it be from that pose, whose
    # end point is far from every surface, hit something the map does not hold (a visitor) and is
    # left out — it neither weighs the particles nor spoils the fit that triggers recovery.
    distance_filter: bool = False
    filter_gap: float = 0.3  # m: shorter than expected by this, and this far from any surface
    filter_track: float = 2.0  # m: the best maximum must be this narrow (and hold half the mass) to filter
    cluster_bin: tuple[float, float] = (0.5, math.radians(30.0))
    cluster_bin_mass: float = 0.002  # histogram bins lighter than this belong to no maximum
    cluster_weight: float = 0.05  # a maximum counts towards the ambiguity above this mass
    rivals: int = 8  # look-alike maxima a global spell remembers for the recheck
    rival_diameter: float = (
        1.0  # m: a maximum narrower than this is a place (a wide one is a region still being searched)
    )
    rival_spread: tuple[float, float] = (
        0.1,
        math.radians(3.0),
    )  # std of the belief around the best and each rival then


@dataclass(frozen=True)
class Hypothesis:
    """One local maximum of the belief: its mean pose, probability mass and diameter (m)."""

    x: float
    y: float
    theta: float
    weight: float
    diameter: float
    cov: np.ndarray = field(repr=False)


@dataclass(frozen=True)
class Estimate:
    """The abstract percepts: pose, covariance, POS-ACCURACY, POS-AMBIGUITY and the maxima."""

    x: float
    y: float
    theta: float
    cov: np.ndarray
    accuracy: float  # diameter of the global maximum (4 std along its major axis), m
    ambiguity: int  # number of maxima with mass above MclParams.cluster_weight
    n_particles: int
    best_weight: float  # probability mass of the global maximum
    hypotheses: tuple[Hypothesis, ...]
    likelihood_ratio: float  # w_fast / w_slow: < 1 when scans fit worse than they used to


class Mcl:
    """Particle filter localization. Feed odometry poses and scans; read `estimate()`."""

    def __init__(
        self,
        grid: np.ndarray,
        resolution: float,
        origin: tuple[float, float],
        params: MclParams = MclParams(),
        seed: int | None = None,
        field_grid: np.ndarray | None = None,
    ) -> None:
        """`grid`: static occupancy at laser height (rows = y). `field_grid`: the occupancy the
        likelihood field is built from (default `grid`); it may add surfaces that can be there."""
        self.p = params
        self.grid = np.asarray(grid, dtype=bool)
        self.resolution = float(resolution)
        self.origin = (float(origin[0]), float(origin[1]))
        self.rng = np.random.default_rng(seed)
        clear = ndimage.distance_transform_edt(~self.grid) * self.resolution
        self._free = ~self.grid
        self._fits = clear - self.resolution / 2 > params.robot_radius  # where the robot's centre can be
        self._fits[[0, -1], :] = False
        self._fits[:, [0, -1]] = False
        surfaces = self.grid if field_grid is None else np.asarray(field_grid, dtype=bool)
        dist = ndimage.distance_transform_edt(~surfaces) * self.resolution
        dist = np.maximum(dist - self.resolution / 2, 0.0)  # to the cell's edge, not its centre
        dist = np.minimum(dist, params.field_cap)
        dist[[0, -1], :] = params.field_cap  # the border cells stand for everything outside the map
        dist[:, [0, -1]] = params.field_cap
        self._dist = dist
        self._flat = dist.astype(np.float32).ravel()
        self.xs = np.zeros(0)
        self.ys = np.zeros(0)
        self.ths = np.zeros(0)
        self.w = np.zeros(0)
        self._odom: tuple[float, float, float] | None = None
        self.w_slow = 0.0
        self.w_fast = 0.0
        self._spread = math.inf
        self._anchor: tuple[float, float, float] | None = None  # last confident pose, moved by odometry
        self._lost_spell = 0  # consecutive resamplings with injection
        self._hyps: list[Hypothesis] | None = None  # the maxima of the current particle set, once computed
        self.resets = 0  # correlative searches made for sensor resetting
        self.filtered = 0  # readings the distance filter left out
        self.rechecks = 0  # global spells whose look-alikes were put back (recheck_rivals)
        self._rivals: list[
            list[float]
        ] = []  # [x, y, theta, weight]: other maxima of a global spell, moved by odometry
        self._recheck = False  # a global spell whose rivals have not been put back yet

    @classmethod
    def from_map(
        cls, satd: SatdMap, resolution: float = 0.05, params: MclParams = MclParams(), seed: int | None = None
    ) -> Mcl:
        """MCL on the SATD map's laser-height grid.

        Doors are dynamic, so the map cannot say where a leaf is. The likelihood field therefore
        counts every door leaf both closed and fully open as a surface: a beam that ends on a
        door (closed, open, or nearly so) is not held against a pose, while the free space and
        the robot's possible positions stay those of the door-less map. Without this a closed
        door, which looks like a wall, makes a look-alike place with a wall there fit better
        than the true one.
        """
        grid = satd.occupancy_grid(LASER_HEIGHT, resolution)
        closed = satd.occupancy_grid(LASER_HEIGHT, resolution, {d: 0.0 for d in satd.doors})
        opened = satd.occupancy_grid(-1.0, resolution, {d: math.pi / 2 for d in satd.doors})  # leaves only
        return cls(grid, resolution, satd.bounds[:2], params, seed, field_grid=closed | opened)

    # ---------------------------------------------------------------- initialisation
    def init_pose(
        self,
        x: float,
        y: float,
        th: float,
        sigma: tuple[float, float] = (0.1, math.radians(5.0)),
        n: int | None = None,
    ) -> None:
        """A Gaussian belief around a known pose (position tracking)."""
        self.init_hypotheses([(x, y, th, 1.0)], sigma, n)
        self._rivals, self._recheck = [], False  # told, not guessed: nothing to recheck

    def init_hypotheses(
        self,
        poses: Sequence[tuple[float, float, float, float]],
        sigma: tuple[float, float] = (0.1, math.radians(5.0)),
        n: int | None = None,
    ) -> None:
        """A mixture of Gaussians around weighted poses (x, y, theta, weight)."""
        n = n or self.p.n_max
        arr = np.asarray(poses, dtype=float).reshape(-1, 4)
        k = self.rng.choice(len(arr), size=n, p=arr[:, 3] / arr[:, 3].sum())
        self._set(
            arr[k, 0] + self.rng.normal(0, sigma[0], n),
            arr[k, 1] + self.rng.normal(0, sigma[0], n),
            arr[k, 2] + self.rng.normal(0, sigma[1], n),
        )
        if (
            len(arr) == 1 and sigma[0] <= self.p.anchor_diameter
        ):  # a pose told, not guessed: search there if lost
            self._anchor = (float(arr[0, 0]), float(arr[0, 1]), float(wrap(arr[0, 2])))

    def init_global(self, free_cells: np.ndarray | None = None) -> None:
        """A uniform belief over the free cells (global localization, e.g. after a kidnap).

        The set is stratified rather than drawn independently: every `global_cell` square
        with free space gets `global_headings` particles at evenly spaced (jittered) headings
        in random free cells of that square. Independent draws leave a fair share of the
        true pose's basin empty by chance (Poisson); a stratified set covers every basin.
        """
        mask = self._fits if free_cells is None else np.asarray(free_cells, dtype=bool)
        rows, cols = np.nonzero(mask)
        k = max(1, int(round(self.p.global_cell / self.resolution)))
        coarse = (rows // k) * (mask.shape[1] // k + 1) + cols // k
        order = np.argsort(coarse, kind="stable")
        coarse = coarse[order]
        starts = np.flatnonzero(np.r_[True, coarse[1:] != coarse[:-1]])
        counts = np.diff(np.r_[starts, coarse.size])
        m = self.p.global_headings
        pick = np.repeat(starts, m) + (self.rng.random(starts.size * m) * np.repeat(counts, m)).astype(
            np.int64
        )
        cell = order[pick]
        n = cell.size
        x = self.origin[0] + (cols[cell] + self.rng.random(n)) * self.resolution
        y = self.origin[1] + (rows[cell] + self.rng.random(n)) * self.resolution
        th = (np.tile(np.arange(m), starts.size) + self.rng.random(n)) * (TWO_PI / m) - math.pi
        self._set(x, y, th)
        self._rivals, self._recheck = [], True

    def _set(self, x: np.ndarray, y: np.ndarray, th: np.ndarray) -> None:
        self._hyps = None
        self.xs, self.ys, self.ths = x, y, wrap(th)
        self.w = np.full(x.size, 1.0 / x.size)
        self.w_slow = self.w_fast = 0.0
        self._anchor = None
        self._update_spread(self._clusters())

    def _uniform_free(self, n: int) -> tuple[np.ndarray, np.ndarray]:
        rows, cols = np.nonzero(self._fits)
        k = self.rng.integers(0, rows.size, n)
        x = self.origin[0] + (cols[k] + self.rng.random(n)) * self.resolution
        y = self.origin[1] + (rows[k] + self.rng.random(n)) * self.resolution
        return x, y

    # ---------------------------------------------------------------- motion
    def update_odometry(self, odom: tuple[float, float, float]) -> None:
        """Move the particles by the change of the odometry pose since the last call."""
        if self._odom is None:
            self._odom = tuple(odom)  # type: ignore[assignment]
            return
        x0, y0, t0 = self._odom
        x1, y1, t1 = odom
        self._odom = (x1, y1, t1)
        c, s = math.cos(t0), math.sin(t0)
        dx, dy = x1 - x0, y1 - y0
        self.move((c * dx + s * dy, -s * dx + c * dy, float(wrap(t1 - t0))))

    def move(self, delta: tuple[float, float, float]) -> None:
        """Apply a relative motion (dx, dy, dtheta in the robot frame) with sampled odometry noise."""
        dx, dy, dth = delta
        trans = math.hypot(dx, dy)
        if trans < 1e-6 and abs(dth) < 1e-6:
            return
        rot1 = math.atan2(dy, dx) if trans > 0.01 else 0.0
        backwards = abs(rot1) > math.pi / 2
        if backwards:  # driving backwards: a small rot1 with negative translation
            rot1 = float(wrap(rot1 - math.pi))
            trans = -trans
        rot2 = float(wrap(dth - rot1))
        a1, a2, a3, a4 = self.p.alphas
        n = self.xs.size
        r1 = rot1 + self.rng.normal(0, math.sqrt(a1 * rot1**2 + a2 * trans**2), n)
        tr = trans + self.rng.normal(0, math.sqrt(a3 * trans**2 + a4 * (rot1**2 + rot2**2)), n)
        r2 = rot2 + self.rng.normal(0, math.sqrt(a1 * rot2**2 + a2 * trans**2), n)
        h = self.ths + r1
        self._hyps = None
        self.xs = self.xs + tr * np.cos(h)
        self.ys = self.ys + tr * np.sin(h)
        self.ths = wrap(h + r2)
        if self._anchor is not None:
            ax, ay, ath = self._anchor
            self._anchor = (
                ax + trans * math.cos(ath + rot1),
                ay + trans * math.sin(ath + rot1),
                float(wrap(ath + dth)),
            )
        for r in self._rivals:
            r[:3] = [
                r[0] + trans * math.cos(r[2] + rot1),
                r[1] + trans * math.sin(r[2] + rot1),
                float(wrap(r[2] + dth)),
            ]

    # ---------------------------------------------------------------- sensing
    def log_likelihood(
        self,
        x: np.ndarray,
        y: np.ndarray,
        th: np.ndarray,
        ranges: np.ndarray,
        angles: np.ndarray,
        beam_step: int | None = None,
        sigma: float | None = None,
    ) -> np.ndarray:
        """Per-pose mean log-likelihood per used beam of a scan (robot-frame angles); `sigma`
        overrides the annealed std of the likelihood field."""
        step = beam_step or self.p.beam_step
        r = np.asarray(ranges, dtype=float)[::step]
        a = np.asarray(angles, dtype=float)[::step]
        keep = (r < self.p.max_range - self.p.max_range_margin) & (r > 0.05)
        r, a = r[keep], a[keep]
        if r.size == 0:
            return np.zeros(np.size(x))
        sigma = sigma or self._sigma()
        const = self.p.z_rand / self.p.max_range
        out = np.empty(np.size(x))
        for i in range(0, out.size, CHUNK):  # bounded memory for large (global) particle sets
            sl = slice(i, i + CHUNK)
            h = th[sl, None] + a[None, :]
            d = self._distance(x[sl, None] + r * np.cos(h), y[sl, None] + r * np.sin(h))
            pz = self.p.z_hit * np.exp(-0.5 * (d / sigma) ** 2) + const
            out[sl] = np.log(pz).mean(axis=1)
        inside = self._lookup(self._free, x, y)
        return np.where(inside, out, out + math.log(1e-3))  # a robot centre cannot be in a wall

    def _sigma(self) -> float:
        """Likelihood-field std, annealed with the spread of the belief's local maxima.

        A narrow Gaussian makes tracking accurate, but a spread-out belief (global localization,
        recovery) has no particle close enough to feel it: every pose would look equally bad.
        So the std follows the positional spread *within* the maxima (mass outside any maximum
        counts as 1 m spread), between `sigma_hit` and `sigma_wide`. Using the spread within
        maxima, not of the whole set, lets look-alike places that have each converged be told
        apart by the narrow model while both are still held.
        """
        return min(max(self._spread, self.p.sigma_hit), self.p.sigma_wide)

    def _beam_count(self, n_beams: int) -> float:
        """How many independent beams a scan is worth under the current (annealed) sensor std.

        With the narrow model a scan counts as `independent_beams`; with a wider model fewer
        (the blurred field makes neighbouring beams even more alike), down to 5. This keeps the
        weight of a sparsely sampled basin close to its integral instead of to the luck of its
        best particle, so symmetric places keep their share until the narrow model decides.
        """
        return min(n_beams, max(5.0, self.p.independent_beams * self.p.sigma_hit / self._sigma()))

    def _update_spread(self, hyps: Sequence[Hypothesis]) -> None:
        inside = sum(h.weight for h in hyps)
        var = sum(h.weight * float(np.linalg.eigvalsh(h.cov[:2, :2])[-1]) for h in hyps)
        self._spread = math.sqrt(var + max(0.0, 1.0 - inside) * 1.0)

    def update_scan(self, ranges: np.ndarray, angles: np.ndarray, weight: float = 1.0) -> None:
        """Weight the particles by a laser scan, then resample / inject when needed.

        `weight` (0..1] tempers the scan's evidence: a scan taken from the same standpoint as the
        previous one is not independent of it (the same surfaces, the same systematic errors), so
        a standing robot can give its repeated scans a small weight and still notice a change of
        fit (the likelihood averages, and so the recovery, do not depend on it)."""
        # A large (spread-out) set is weighted with a third of the beams: the cost stays bounded
        # and, with at most `independent_beams` counted, the weights hardly change.
        step = self.p.beam_step * (3 if self.xs.size > self.p.n_max else 1)
        if self.p.distance_filter:
            ranges = self.distance_filtered(ranges, angles, step)
        n_beams = int(
            np.count_nonzero(np.asarray(ranges)[::step] < self.p.max_range - self.p.max_range_margin)
        )
        if n_beams == 0 or self.xs.size == 0:
            return
        ll = self.log_likelihood(self.xs, self.ys, self.ths, ranges, angles, step)
        w_avg = float(np.sum(self.w * np.exp(ll)))  # per-beam geometric-mean likelihood
        if self.w_slow == 0.0:
            self.w_slow = self.w_fast = w_avg
        else:
            self.w_slow += self.p.alpha_slow * (w_avg - self.w_slow)
            self.w_fast += self.p.alpha_fast * (w_avg - self.w_fast)
        logw = np.log(self.w) + ll * self._beam_count(n_beams) * min(max(weight, 0.0), 1.0)
        logw -= logw.max()
        w = np.exp(logw)
        self.w = w / w.sum()
        inject = max(0.0, 1.0 - self.w_fast / self.w_slow)
        inject = inject if inject >= self.p.min_inject else 0.0
        n_eff = 1.0 / float(np.sum(self.w**2))
        # The belief after this scan is the weighted set: its maxima are taken before resampling,
        # whose injected particles are a hedge for the next scan (they have not been weighed yet)
        # and would otherwise widen the best maximum of a robot that is where it thinks it is.
        hyps = self._clusters()
        self._update_spread(hyps)
        best = hyps[0]
        if (
            best.weight >= 0.9
            and best.diameter <= self.p.anchor_diameter
            and self.w_fast >= 0.95 * self.w_slow
        ):
            self._anchor = (best.x, best.y, best.theta)
        if self._recheck:
            self._remember_rivals(hyps)
        if n_eff < self.p.ess_threshold * self.xs.size or inject > 0.0:
            self._resample(inject, ranges, angles)
        self._hyps = hyps  # estimate() right after a scan reuses them (until the particles move)

    def distance_filtered(self, ranges: np.ndarray, angles: np.ndarray, step: int = 1) -> np.ndarray:
        """The scan with the readings the distance filter leaves out set to max range (no return):
        only while the belief tracks one pose, and only every `step`-th beam is looked at (the
        ones the sensor model uses)."""
        hyps = self._hyps if self._hyps is not None else self._clusters()
        if not hyps or hyps[0].weight < 0.5 or hyps[0].diameter > self.p.filter_track:
            return ranges
        best = hyps[0]
        r = np.array(ranges, dtype=float)
        idx = np.arange(0, r.size, step)
        ri, ai = r[idx], np.asarray(angles, dtype=float)[idx]
        hit = (ri < self.p.max_range - self.p.max_range_margin) & (ri > 0.05)
        if not hit.any():
            return ranges
        idx, ri, ai = idx[hit], ri[hit], ai[hit]
        h = best.theta + ai
        ex, ey = best.x + ri * np.cos(h), best.y + ri * np.sin(h)
        far = self._distance(ex, ey) > self.p.filter_gap  # the end point is on no surface of the map
        if not far.any():
            return ranges
        idx, ri, h = idx[far], ri[far], h[far]
        marks = np.arange(1, int(self.p.max_range / self.resolution) + 1) * self.resolution
        px = best.x + marks[None, :] * np.cos(h)[:, None]
        py = best.y + marks[None, :] * np.sin(h)[:, None]
        occ = self._lookup(self.grid, px, py)
        expected = np.where(occ.any(axis=1), marks[occ.argmax(axis=1)], self.p.max_range)
        short = ri < expected - self.p.filter_gap
        r[idx[short]] = self.p.max_range
        self.filtered += int(short.sum())
        return r

    def _remember_rivals(self, hyps: Sequence[Hypothesis]) -> None:
        """Keep the heaviest maxima of the global spell (at their latest pose). The best counts too:
        a basin can fall from best to nothing in one scan, and the recheck leaves out whichever
        is best then."""
        for h in hyps:
            if h.weight < self.p.cluster_weight or h.diameter > self.p.rival_diameter:
                continue
            known = next((r for r in self._rivals if _same_place(r[0], r[1], r[2], h)), None)
            if known is None:
                self._rivals.append([h.x, h.y, h.theta, h.weight])
            else:
                known[:] = [h.x, h.y, h.theta, max(known[3], h.weight)]
        self._rivals.sort(key=lambda r: -r[3])
        del self._rivals[self.p.rivals :]

    def recheck_rivals(self) -> int:
        """Once per global spell: spread the belief evenly over the current best and the
        look-alike maxima the spell held besides it. Evenly: the narrowing is what is in doubt,
        and a prior for the best would let it win again where the scans cannot tell the places
        apart (then only the active localization's moves can). Returns how many places were put
        back (0: none left, or already rechecked); the caller must not trust the belief while
        they are held."""
        if not self._recheck or self.xs.size == 0:
            return 0
        self._recheck = False
        best = self.estimate().hypotheses[0]
        rivals = [r for r in self._rivals if not _same_place(r[0], r[1], r[2], best)]
        self._rivals = []
        if not rivals:
            return 0
        poses = [(best.x, best.y, best.theta, 1.0)] + [(r[0], r[1], r[2], 1.0) for r in rivals]
        self.init_hypotheses(poses, self.p.rival_spread, max(self.p.n_max, self.xs.size))
        self.rechecks += 1
        return len(rivals)

    def _resample(self, inject: float, ranges: np.ndarray, angles: np.ndarray) -> None:
        """Low-variance resampling to a KLD-sized set, replacing a share `inject` by random particles.

        The set shrinks by at most `max_shrink` per resampling, and copies are roughened by a
        jitter that scales with the sensor model's current std: after one scan of a uniform
        belief, every look-alike place keeps enough particles to settle into its best fit
        before the scans decide between them. When the fit has dropped by `reset_inject` or more,
        the injected particles near the anchor are half drawn around the poses that explain this
        scan best (`_scan_peaks`), half at random.
        """
        sigma = self._sigma()
        n_cap = max(self.p.n_max, self.xs.size)
        idx = _systematic(self.w, n_cap, self.rng)
        idx = idx[self.rng.permutation(idx.size)]
        n = max(
            self._kld_size(self.xs[idx], self.ys[idx], self.ths[idx]), int(self.xs.size / self.p.max_shrink)
        )
        idx = idx[: min(n, n_cap)]
        n = idx.size
        jitter = self.p.roughening * sigma
        x = self.xs[idx] + self.rng.normal(0, jitter, n)
        y = self.ys[idx] + self.rng.normal(0, jitter, n)
        th = self.ths[idx] + self.rng.normal(0, jitter / 4.0, n)  # ~1 degree per 5 cm
        k = int(round(inject * n))
        self._lost_spell = self._lost_spell + 1 if k else 0
        if k:
            local = 0 if self._anchor is None else k if self._lost_spell <= self.p.local_first else k // 2
            th[:k] = self.rng.uniform(-math.pi, math.pi, k)
            if local:
                x[:local] = self._anchor[0] + self.rng.normal(0, self.p.inject_local_sigma, local)
                y[:local] = self._anchor[1] + self.rng.normal(0, self.p.inject_local_sigma, local)
                lost = inject >= self.p.reset_inject  # not a passing person's dip: the search costs ~6 ms
                peaks = self._scan_peaks(ranges, angles, self._anchor) if lost else np.zeros((0, 3))
                m = local // 2 if peaks.size else 0
                if m:
                    at = peaks[np.arange(m) % len(peaks)]
                    sxy, sth = self.p.reset_spread
                    x[:m] = at[:, 0] + self.rng.normal(0, sxy, m)
                    y[:m] = at[:, 1] + self.rng.normal(0, sxy, m)
                    th[:m] = at[:, 2] + self.rng.normal(0, sth, m)
            gx, gy = self._uniform_free(k - local)
            x[local:k], y[local:k] = gx, gy
        self.xs, self.ys, self.ths = x, y, wrap(th)
        self.w = np.full(n, 1.0 / n)

    def _scan_peaks(
        self, ranges: np.ndarray, angles: np.ndarray, around: tuple[float, float, float]
    ) -> np.ndarray:
        """The best separated poses (rows x, y, theta) for this scan within `reset_radius` of `around`
        that explain it better than `around` itself does.

        A correlative search: every `reset_cell` position where the robot fits, every
        `reset_heading` heading, scored with a smooth likelihood field; the best ones at least a
        cell or 20 degrees apart from each better one are the peaks. Only poses that beat the
        anchor by `reset_margin` count: when the scans fit worse because a person stands by the
        robot, the anchor is still the best pose and nothing is seeded (look-alike poses would
        show up as second maxima, and the plans relocalize on those); after a kidnap the anchor
        fits badly and the turned robot and its look-alikes are seeded.
        """
        p = self.p
        n = int(p.reset_radius / p.reset_cell)
        g = np.arange(-n, n + 1) * p.reset_cell
        dx, dy = np.meshgrid(g, g)
        near = np.hypot(dx, dy) <= p.reset_radius
        px, py = around[0] + dx[near], around[1] + dy[near]
        fits = self._lookup(self._fits, px, py)
        px, py = px[fits], py[fits]
        if px.size == 0:
            return np.zeros((0, 3))
        self.resets += 1
        heads = np.arange(-math.pi, math.pi, p.reset_heading)
        x, y = np.repeat(px, heads.size), np.repeat(py, heads.size)
        th = np.tile(heads, px.size)
        step = max(1, len(ranges) // p.reset_beams)
        score = self.log_likelihood(x, y, th, ranges, angles, step, p.reset_sigma)
        here = self.log_likelihood(*(np.array([v]) for v in around), ranges, angles, step, p.reset_sigma)[0]
        order = np.argsort(-score)[: 50 * p.reset_peaks]
        order = order[score[order] > here + p.reset_margin]
        peaks: list[int] = []
        for i in order:
            if all(
                math.hypot(x[i] - x[j], y[i] - y[j]) > p.reset_cell * 1.5
                or abs(float(wrap(th[i] - th[j]))) > math.radians(20.0)
                for j in peaks
            ):
                peaks.append(int(i))
                if len(peaks) == p.reset_peaks:
                    break
        return np.stack([x[peaks], y[peaks], th[peaks]], axis=1)

    def _kld_size(self, x: np.ndarray, y: np.ndarray, th: np.ndarray) -> int:
        """Smallest prefix length m of the (shuffled) resample with m >= KLD bound for its bins."""
        bx, bt = self.p.kld_bin
        keys = (
            np.floor(x / bx).astype(np.int64) * 100_003 + np.floor(y / bx).astype(np.int64)
        ) * 64 + np.floor((th + math.pi) / bt).astype(np.int64)
        _, first = np.unique(keys, return_index=True)
        new_bin = np.zeros(keys.size, dtype=np.int64)
        new_bin[first] = 1
        k = np.cumsum(new_bin)  # distinct bins among the first m+1 samples
        km1 = np.maximum(k - 1, 1).astype(float)
        a = 2.0 / (9.0 * km1)
        bound = km1 / (2.0 * self.p.kld_err) * (1.0 - a + np.sqrt(a) * self.p.kld_z) ** 3
        m = np.arange(1, keys.size + 1)
        ok = (m >= bound) & (m >= self.p.n_min)
        return int(m[np.argmax(ok)]) if ok.any() else keys.size

    # ---------------------------------------------------------------- estimate
    def estimate(self) -> Estimate:
        """Pose of the global maximum, its accuracy, and the ambiguity of the belief."""
        if self.xs.size == 0:
            raise RuntimeError("the filter has no belief yet: call init_pose, init_hypotheses or init_global")
        hyps = self._hyps if self._hyps is not None else self._clusters()
        self._hyps = hyps
        best = hyps[0]
        ambiguity = sum(1 for h in hyps if h.weight >= self.p.cluster_weight)
        ratio = self.w_fast / self.w_slow if self.w_slow > 0 else 1.0
        return Estimate(
            best.x,
            best.y,
            best.theta,
            best.cov,
            best.diameter,
            ambiguity,
            int(self.xs.size),
            best.weight,
            tuple(hyps),
            ratio,
        )

    def _clusters(self) -> list[Hypothesis]:
        """Connected regions of heavy cells of a weighted (x, y, theta) histogram, heaviest first."""
        bxy, bth = self.p.cluster_bin
        ix = np.floor((self.xs - self.origin[0]) / bxy).astype(np.int64)
        iy = np.floor((self.ys - self.origin[1]) / bxy).astype(np.int64)
        nt = int(round(TWO_PI / bth))
        it = np.floor((self.ths + math.pi) / bth).astype(np.int64) % nt
        ix -= ix.min()
        iy -= iy.min()
        shape = (int(ix.max()) + 1, int(iy.max()) + 1, nt)
        flat = np.ravel_multi_index((ix, iy, it), shape)
        mass = np.bincount(flat, weights=self.w, minlength=int(np.prod(shape))).reshape(shape)
        heavy = mass >= min(self.p.cluster_bin_mass, mass.max())
        labels = _periodic_labels(heavy)
        lab = labels.ravel()[flat]
        out = []
        for c in np.unique(lab[lab > 0]):
            sel = lab == c
            out.append(self._summarise(sel))
        out.sort(key=lambda h: -h.weight)
        return out

    def _summarise(self, sel: np.ndarray) -> Hypothesis:
        w = self.w[sel]
        tot = float(w.sum())
        wn = w / tot
        x, y, th = self.xs[sel], self.ys[sel], self.ths[sel]
        mx, my = float(wn @ x), float(wn @ y)
        mt = math.atan2(float(wn @ np.sin(th)), float(wn @ np.cos(th)))
        d = np.stack([x - mx, y - my, wrap(th - mt)])
        cov = (d * wn) @ d.T
        lam = float(np.linalg.eigvalsh(cov[:2, :2])[-1])
        return Hypothesis(mx, my, mt, tot, 4.0 * math.sqrt(max(lam, 0.0)), cov)

    # ---------------------------------------------------------------- grid helpers
    def _distance(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """Bilinear likelihood-field distance at world points (flat float32 gathers: the hot loop)."""
        ny, nx = self._dist.shape
        fx = (x - self.origin[0]) * (1.0 / self.resolution) - 0.5
        fy = (y - self.origin[1]) * (1.0 / self.resolution) - 0.5
        np.clip(fx, 0.0, nx - 1.001, out=fx)
        np.clip(fy, 0.0, ny - 1.001, out=fy)
        c0 = fx.astype(np.int32)
        r0 = fy.astype(np.int32)
        tx = (fx - c0).astype(np.float32)
        ty = (fy - r0).astype(np.float32)
        i0 = r0 * nx + c0
        f = self._flat
        a, b = np.take(f, i0), np.take(f, i0 + 1)
        c, d = np.take(f, i0 + nx), np.take(f, i0 + nx + 1)
        top = a + (b - a) * tx
        bottom = c + (d - c) * tx
        return top + (bottom - top) * ty

    def _lookup(self, grid: np.ndarray, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        c = np.floor((x - self.origin[0]) / self.resolution).astype(np.int64)
        r = np.floor((y - self.origin[1]) / self.resolution).astype(np.int64)
        ok = (r >= 0) & (c >= 0) & (r < grid.shape[0]) & (c < grid.shape[1])
        res = np.zeros(np.shape(x), dtype=bool)
        res[ok] = grid[r[ok], c[ok]]
        return res


def _same_place(x: float, y: float, th: float, h: Hypothesis) -> bool:
    """Within a metre and 30 degrees of maximum `h`: the same basin."""
    return math.hypot(x - h.x, y - h.y) < 1.0 and abs(float(wrap(th - h.theta))) < math.radians(30.0)


def _systematic(w: np.ndarray, n: int, rng: np.random.Generator) -> np.ndarray:
    """Low-variance resampling: n indices drawn with one random offset."""
    positions = (rng.random() + np.arange(n)) / n
    cum = np.cumsum(w)
    cum[-1] = 1.0
    return np.searchsorted(cum, positions)


def _periodic_labels(mask: np.ndarray) -> np.ndarray:
    """Connected components (26-connectivity) of a boolean (x, y, theta) array, theta periodic."""
    ext = np.concatenate([mask, mask[:, :, :1]], axis=2)  # slice 0 repeated after the last one
    labels, n = ndimage.label(ext, structure=np.ones((3, 3, 3)))
    if n == 0:
        return labels[:, :, :-1]
    a, b = labels[:, :, 0].ravel(), labels[:, :, -1].ravel()
    pair = (a > 0) & (b > 0)
    graph = coo_matrix((np.ones(int(pair.sum())), (a[pair], b[pair])), shape=(n + 1, n + 1))
    _, comp = connected_components(graph, directed=False)
    merged = comp[labels[:, :, :-1]] + 1  # component ids shifted so that background stays 0
    merged[labels[:, :, :-1] == 0] = 0
    return merged
