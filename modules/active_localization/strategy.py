"""Choosing where to go to find out where the robot is (Beetz et al. 1998; book §3.1.1, §6.4.4).

Given the local maxima of the position belief (hypotheses with weights), active localization
picks the relative move that minimises the *expected entropy* over the hypotheses after the
move: for every candidate move and every hypothesis taken as the truth, the scans that the
robot would see along the move (at the end of each leg) are predicted from the map by ray
casting; the posterior over hypotheses given those scans says how well the move tells the
hypotheses apart. The expected entropy, plus a small cost per metre, ranks the candidates. A
move must be collision-free under every significant hypothesis: the same relative move leads
to different places depending on where the robot really is.

In the book's run (§6.4.4) two hypotheses remained, the west end of the hallway facing east
and the east end facing west, and the robot decided to enter the room to its left: a move
that leads into different rooms under the two hypotheses, whose scans differ.

The loop stops when the belief has one maximum that is accurate enough, after a bounded number
of moves, or when no move is expected to help. Plain numpy; no middleware.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass

import numpy as np
from scipy import ndimage

from maps import b21
from maps.poses import wrap_angle
from maps.raycast import Segments, cast
from maps.satd import LASER_HEIGHT, SatdMap

LEAVE = 0.15  # m around the start of a move that the safety check leaves out


@dataclass(frozen=True)
class ActiveParams:
    first_turns_deg: tuple[float, ...] = (0.0, 90.0, -90.0, 180.0)
    first_legs: tuple[float, ...] = (0.0, 0.5, 1.0, 1.5, 2.0, 3.0, 4.0)  # m
    second_turns_deg: tuple[float, ...] = (90.0, -90.0)
    second_legs: tuple[float, ...] = (0.0, 1.0, 2.0, 3.0)  # m
    beam_step_deg: float = 10.0  # predicted scans use a beam every 10 degrees
    sigma: float = 0.15  # m: range noise assumed when comparing predicted scans
    outlier: float = 0.1
    independent_beams: float = 15.0
    cost_per_metre: float = 0.01  # nats of entropy a metre of driving is worth
    min_weight: float = 0.02  # hypotheses lighter than this are ignored
    robot_height: float = 1.2  # m: obstacles below this block the robot's moves
    margin: float = 0.05  # m of clearance beyond the robot radius for a move to count as safe
    accuracy: float = 0.5  # m: stop criterion (POS-ACCURACY below this and POS-AMBIGUITY 1)
    max_steps: int = 6
    min_gain: float = 0.05  # nats: a move must be expected to remove at least this much entropy


@dataclass(frozen=True)
class PoseHypothesis:
    x: float
    y: float
    theta: float
    weight: float


@dataclass(frozen=True)
class RelativeMove:
    """Legs of (turn in place, then drive straight) in the robot frame; radians and metres."""

    legs: tuple[tuple[float, float], ...]
    expected_entropy: float
    length: float

    def poses(self, start: Sequence[float]) -> list[tuple[float, float, float]]:
        """The pose after each leg when started at `start`, e.g. to hand on as targets."""
        x, y, th = float(start[0]), float(start[1]), float(start[2])
        out = []
        for turn, dist in self.legs:
            th = wrap_angle(th + turn)
            x, y = x + dist * math.cos(th), y + dist * math.sin(th)
            out.append((x, y, th))
        return out


@dataclass(frozen=True)
class Decision:
    move: RelativeMove | None
    reason: str  # move | localized | max-steps | no-informative-move
    entropy: float  # entropy of the current hypotheses


def entropy(weights: np.ndarray) -> float:
    w = np.asarray(weights, dtype=float)
    w = w[w > 0] / w.sum()
    return float(-(w * np.log(w)).sum())


def localized(ambiguity: int, accuracy: float, threshold: float) -> bool:
    """The stop criterion: a single maximum of the belief, narrower than `threshold` metres."""
    return ambiguity == 1 and accuracy < threshold


class ActiveLocalizer:
    """Picks relative moves that disambiguate the position belief, a bounded number of times."""

    def __init__(
        self, satd: SatdMap, params: ActiveParams = ActiveParams(), resolution: float = 0.05
    ) -> None:
        self.satd = satd
        self.p = params
        self.resolution = resolution
        self.origin = (satd.bounds[0], satd.bounds[1])
        static = np.zeros_like(satd.occupancy_grid(LASER_HEIGHT, resolution))
        heights = {
            float(h) for h in np.arange(0.05, params.robot_height, 0.05)
        }  # plus the boxes' own extents:
        heights |= {
            z for b in satd.boxes() for z in (b.z0, b.z1) if 0.0 < z < params.robot_height
        }  # desk tops fall between samples
        for h in sorted(heights):
            static |= satd.occupancy_grid(float(h), resolution)
        self._static_grid = static
        self._static_segs = Segments.from_boxes([b for b in satd.boxes() if b.seen_at(LASER_HEIGHT)])
        self.set_door_angles({})
        self.steps = 0
        self._beams = np.radians(np.arange(-180.0, 180.0, params.beam_step_deg))
        self.candidates = self._candidates()

    def set_door_angles(self, angles: Mapping[str, float]) -> None:
        """Doors believed at these angles block moves and appear in predicted scans; others count as open."""
        doors = {k: float(v) for k, v in angles.items() if k in self.satd.doors}
        occ = self._static_grid | self.satd.occupancy_grid(
            -1.0, self.resolution, doors
        )  # doors only: no box below z=0
        self._free = ndimage.distance_transform_edt(~occ) * self.resolution > b21.RADIUS + self.p.margin
        leaves = [(*self.satd.doors[n].hinge, *self.satd.doors[n].leaf_end(a)) for n, a in doors.items()]
        self._segs = self._static_segs + (
            Segments.from_lines(leaves, label=-2) if leaves else Segments.empty()
        )

    def reset(self) -> None:
        """Start a new active localization episode (the step bound counts per episode)."""
        self.steps = 0

    def next_move(self, hypotheses: Iterable[PoseHypothesis], ambiguity: int, accuracy: float) -> Decision:
        """The stop criterion, the step bound, then the best move for these hypotheses."""
        hyps = [h for h in hypotheses if h.weight >= self.p.min_weight]
        h_now = entropy(np.array([h.weight for h in hyps])) if hyps else 0.0
        if localized(ambiguity, accuracy, self.p.accuracy):
            return Decision(None, "localized", h_now)
        if self.steps >= self.p.max_steps:
            return Decision(None, "max-steps", h_now)
        move = self.choose(hyps)
        if move is None or move.expected_entropy > h_now - self.p.min_gain:
            return Decision(None, "no-informative-move", h_now)
        self.steps += 1
        return Decision(move, "move", h_now)

    def choose(self, hypotheses: Sequence[PoseHypothesis]) -> RelativeMove | None:
        """The candidate move with the least expected entropy (plus driving cost); None if none is safe."""
        hyps = [h for h in hypotheses if h.weight >= self.p.min_weight]
        if not hyps:
            return None
        w = np.array([h.weight for h in hyps])
        w = w / w.sum()
        best: RelativeMove | None = None
        best_score = math.inf
        for legs in self.candidates:
            length = sum(d for _, d in legs)
            ends = [RelativeMove(legs, 0.0, length).poses((h.x, h.y, h.theta)) for h in hyps]
            if not all(self._safe((h.x, h.y), e) for h, e in zip(hyps, ends)):
                continue
            h_exp = self._expected_entropy(w, ends)
            score = h_exp + self.p.cost_per_metre * length
            if score < best_score:
                best_score, best = score, RelativeMove(legs, h_exp, length)
        return best

    def _expected_entropy(self, w: np.ndarray, ends: list[list[tuple[float, float, float]]]) -> float:
        """Σ_i w_i H(posterior | scans seen if hypothesis i is true)."""
        n = len(w)
        if n == 1:
            return 0.0
        scans = np.array([np.concatenate([self._predict(pose) for pose in e]) for e in ends])  # (n, beams)
        p = self.p
        diff = scans[:, None, :] - scans[None, :, :]  # truth i, hypothesis j
        gauss = np.exp(-0.5 * (diff / p.sigma) ** 2) / (p.sigma * math.sqrt(2 * math.pi))
        ll = np.log((1 - p.outlier) * gauss + p.outlier / b21.LASER_RANGE).sum(axis=2)
        ll *= min(1.0, p.independent_beams / self._beams.size)  # per predicted scan
        logpost = np.log(w)[None, :] + ll
        logpost -= logpost.max(axis=1, keepdims=True)
        post = np.exp(logpost)
        post /= post.sum(axis=1, keepdims=True)
        h = -(post * np.log(np.maximum(post, 1e-300))).sum(axis=1)
        return float(w @ h)

    def _predict(self, pose: tuple[float, float, float]) -> np.ndarray:
        x, y, th = pose
        r, _ = cast((x, y), self._beams + th, self._segs.near(x, y, b21.LASER_RANGE), b21.LASER_RANGE)
        return r

    def _safe(self, start: tuple[float, float], poses: list[tuple[float, float, float]]) -> bool:
        """Whether the straight legs from `start` through `poses` stay in free space.

        The first `LEAVE` metres are not checked: the robot is already there, perhaps closer to
        a wall than the margin, and may drive away from it.
        """
        pts = [start] + [(p[0], p[1]) for p in poses]
        for (x0, y0), (x1, y1) in zip(pts[:-1], pts[1:]):
            n = max(2, int(math.hypot(x1 - x0, y1 - y0) / self.resolution) + 1)
            xs, ys = np.linspace(x0, x1, n), np.linspace(y0, y1, n)
            away = np.hypot(xs - start[0], ys - start[1]) >= LEAVE
            xs, ys = xs[away], ys[away]
            c = np.floor((xs - self.origin[0]) / self.resolution).astype(int)
            r = np.floor((ys - self.origin[1]) / self.resolution).astype(int)
            inside = (r >= 0) & (c >= 0) & (r < self._free.shape[0]) & (c < self._free.shape[1])
            if not inside.all() or not self._free[r, c].all():
                return False
        return True

    def _candidates(self) -> list[tuple[tuple[float, float], ...]]:
        """Turn, drive, then optionally turn again and drive: the relative moves considered."""
        p = self.p
        out = []
        for t1 in np.radians(p.first_turns_deg):
            for d1 in p.first_legs:
                if d1 > 0:
                    out.append(((float(t1), float(d1)),))
                for t2 in np.radians(p.second_turns_deg):
                    for d2 in p.second_legs:
                        if d2 > 0:
                            out.append(((float(t1), float(d1)), (float(t2), float(d2))))
        return out


def from_clusters(clusters: Iterable[object]) -> list[PoseHypothesis]:
    """Hypotheses from anything with x, y, theta and weight attributes (e.g. MCL's maxima)."""
    return [PoseHypothesis(float(c.x), float(c.y), float(c.theta), float(c.weight)) for c in clusters]  # type: ignore[attr-defined]
