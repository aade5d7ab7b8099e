"""Recognizing a known piece of furniture in a camera image (book §6.4.2, Fig. 6.11).

Rhino predicts where the edges of a piece of furniture (the long vertical lines of the shelf, the
rim of a desk top) should appear, from its estimated pose, the camera's pan and tilt and the SATD
geometry; the uncertainty of the pose estimate (σ of x, y, θ) gives each predicted edge a region
of interest; lines are detected in the regions and matched to the predictions. The matches then
say two things: whether the object is there (confidence: the share of the predicted edge length
that detected lines cover) and how the pose estimate is off (a pose correction).

Steps, each a function here:

1. `model_edges`: the 3-D edges of the object's boxes (a shelf is one box; a desk or table its
   top slab and four legs).
2. `predict`: the edges the camera can see from a pose — one of the adjacent faces turned
   towards the camera, not hidden behind walls, other furniture or the object itself
   (`Occluders`), the longest visible run of each edge inside the image. An edge between two
   faces in view (a crease) shows little contrast and counts less than an outline edge.
3. `rois`: for each predicted edge, the image region it may fall in when the pose is off by up
   to `k` σ (the projection linearized in the pose).
4. Canny edges and Hough segments in the regions (`modules.recipe.operators.lines`).
5. Hypotheses: the estimated pose, and for each (predicted edge, detected segment) pair in its
   region the pose that would put that edge on that segment (a MAP step with the pose prior) —
   for the few longest predicted edges.
   Each hypothesis is refined — match within a window, fit, shrink the window (8, 5, 3 px) —
   by Gauss-Newton on point-to-line distances with a Huber weight and the prior, and scored by
   the support all predicted edges find at it; the best one is the corrected pose.

The camera model is `CameraModel` (the renderer's). Nothing here imports middleware.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import lru_cache
from typing import Any

import cv2
import numpy as np

from maps.satd import Furniture, SatdMap
from modules.recipe.operators import Rect, clip_rect
from modules.recipe.operators.edges import canny
from modules.recipe.operators.lines import hough_lines, support
from modules.recipe.tasks.camera import CameraModel

SAMPLES = 33  # points per 3-D edge for visibility
SIGMA_PX = 1.0  # accuracy of a detected line's position (pixels)
HUBER_PX = 2.0
Pose = tuple[float, float, float]


@dataclass(frozen=True)
class Edge3D:
    name: str
    kind: str  # vertical | top | bottom
    a: np.ndarray  # (3,) end points in the world (m)
    b: np.ndarray
    faces: tuple[tuple[np.ndarray, float], ...]  # adjacent faces as planes n·p = d, n pointing out


@dataclass
class Predicted:
    """An edge as the camera should see it: its visible 3-D part and that part in the image."""

    edge: Edge3D
    a: np.ndarray
    b: np.ndarray
    segment: np.ndarray  # (4,) x1, y1, x2, y2 in pixels
    length: float  # pixels
    crease: bool  # both adjacent faces are in view: an edge inside the object's outline
    roi: Rect | None = None


@dataclass(frozen=True)
class RecognitionParams:
    k_sigma: float = 2.5  # regions cover the projections of poses this many σ off
    roi_margin: float = 6.0  # pixels added around each region
    min_edge_length: float = 20.0  # pixels: shorter predicted edges are not looked for
    canny_low: float = 15.0  # low: a light desk against a light wall is a step of ~20 grey levels
    canny_high: float = 40.0
    hough_threshold: int = 25
    min_line_length: float = 15.0
    max_line_gap: float = 4.0
    hypothesis_edges: int = 6  # predicted edges whose candidate matches seed pose hypotheses
    candidates_per_edge: int = 6
    max_angle_deg: float = 8.0  # a detected line runs within this of the predicted direction
    candidate_angle_deg: float = 12.0  # looser, for hypotheses (the pose error turns lines a little)
    match_distance: float = 3.0  # pixels between a predicted and a supporting line
    refine_distances: tuple[float, ...] = (8.0, 5.0, 3.0)  # pixels: matching windows of the refinement steps
    crease_weight: float = 0.25  # edges between two faces in view show little contrast: they count less
    min_confidence: float = 0.5
    max_mahalanobis: float = 4.0  # a correction further off than this (in σ) is not believed


@dataclass
class Recognition:
    furniture: str
    recognized: bool
    confidence: float  # share of the predicted edge length covered by detected lines
    correction: Pose  # add to the estimated pose to get `pose`
    pose: Pose  # the corrected pose estimate
    sigma: Pose  # its standard deviations (from the fit)
    edges_predicted: int
    edges_matched: int  # predicted edges with at least half their length covered
    reason: str = ""
    predicted: list[list[float]] = field(default_factory=list)  # at the estimate (Fig. 6.11 black)
    matched: list[list[float]] = field(default_factory=list)  # supporting lines at the corrected pose (white)
    rois: list[Rect] = field(default_factory=list)

    def to_dict(self) -> dict[str, Any]:
        return {
            "furniture": self.furniture,
            "recognized": self.recognized,
            "confidence": round(self.confidence, 3),
            "correction": [round(v, 4) for v in self.correction],
            "pose": [round(v, 4) for v in self.pose],
            "sigma": [round(v, 4) for v in self.sigma],
            "edges_predicted": self.edges_predicted,
            "edges_matched": self.edges_matched,
            "reason": self.reason,
            "predicted": [[round(v, 1) for v in s] for s in self.predicted],
            "matched": [[round(v, 1) for v in s] for s in self.matched],
            "rois": [list(r) for r in self.rois],
        }


# ------------------------------------------------------------------ geometry
def model_edges(f: Furniture) -> list[Edge3D]:
    """The edges of a piece of furniture's boxes (one box for a shelf; top slab and legs of a desk)."""
    edges: list[Edge3D] = []
    for i, b in enumerate(f.boxes()):
        part = b.kind if b.kind != "leg" else f"leg {i}"
        side = {
            "west": (np.array([-1.0, 0, 0]), -b.x0),
            "east": (np.array([1.0, 0, 0]), b.x1),
            "south": (np.array([0, -1.0, 0]), -b.y0),
            "north": (np.array([0, 1.0, 0]), b.y1),
        }
        top, bottom = (np.array([0, 0, 1.0]), b.z1), (np.array([0, 0, -1.0]), -b.z0)
        corners = {
            "south-west": (b.x0, b.y0),
            "south-east": (b.x1, b.y0),
            "north-east": (b.x1, b.y1),
            "north-west": (b.x0, b.y1),
        }
        for name, (px, py) in corners.items():
            ns, ew = name.split("-")
            edges.append(
                Edge3D(
                    f"{part} {name} vertical",
                    "vertical",
                    np.array([px, py, b.z0]),
                    np.array([px, py, b.z1]),
                    (side[ns], side[ew]),
                )
            )
        runs = {
            "south": ((b.x0, b.y0), (b.x1, b.y0)),
            "east": ((b.x1, b.y0), (b.x1, b.y1)),
            "north": ((b.x1, b.y1), (b.x0, b.y1)),
            "west": ((b.x0, b.y1), (b.x0, b.y0)),
        }
        for name, ((ax, ay), (bx, by)) in runs.items():
            for level, z, face in (("top", b.z1, top), ("bottom", b.z0, bottom)):
                edges.append(
                    Edge3D(
                        f"{part} {name} {level}",
                        level,
                        np.array([ax, ay, z]),
                        np.array([bx, by, z]),
                        (side[name], face),
                    )
                )
    return edges


class Occluders:
    """The map's boxes (walls and furniture, the object's own included) that can hide an edge.

    A point on a box's near face is not hidden by that box (the test stops 2 cm short of the
    point), one on its far side is: so the object hides its own back edges, and a desk top the
    upper part of its legs.
    """

    def __init__(self, satd: SatdMap) -> None:
        boxes = satd.boxes()
        arr = np.array([[b.x0, b.y0, b.x1, b.y1, b.z0, b.z1] for b in boxes], dtype=float).reshape(-1, 6)
        self.x0, self.y0, self.x1, self.y1, self.z0, self.z1 = (arr[:, i][None, :] for i in range(6))

    def hidden(self, points: np.ndarray, camera: np.ndarray) -> np.ndarray:
        """Whether the segment from the camera to each point passes through a box (2-cm slack)."""
        d = points[:, :2] - camera[:2]
        dist = np.maximum(np.hypot(d[:, 0], d[:, 1]), 1e-9)
        stop = (1.0 - 0.02 / dist)[:, None]
        dx = np.where(np.abs(d[:, 0]) < 1e-12, 1e-12, d[:, 0])[:, None]
        dy = np.where(np.abs(d[:, 1]) < 1e-12, 1e-12, d[:, 1])[:, None]
        tx0, tx1 = (self.x0 - camera[0]) / dx, (self.x1 - camera[0]) / dx
        ty0, ty1 = (self.y0 - camera[1]) / dy, (self.y1 - camera[1]) / dy
        s_in = np.maximum(np.maximum(np.minimum(tx0, tx1), np.minimum(ty0, ty1)), 0.0)
        s_out = np.minimum(np.minimum(np.maximum(tx0, tx1), np.maximum(ty0, ty1)), stop)
        dz = (points[:, 2] - camera[2])[:, None]
        z_in, z_out = camera[2] + s_in * dz, camera[2] + s_out * dz
        hit = (s_in < s_out) & (np.maximum(z_in, z_out) >= self.z0) & (np.minimum(z_in, z_out) <= self.z1)
        return hit.any(axis=1)


def predict(
    edges: list[Edge3D],
    pose: Pose,
    pan: float,
    tilt: float,
    cam: CameraModel,
    occluders: Occluders | None = None,
    min_length: float = 20.0,
) -> list[Predicted]:
    """The edges visible from `pose`, each cut to its longest visible run inside the image."""
    eye = np.array([pose[0], pose[1], cam.mount])
    out = []
    s = np.linspace(0.0, 1.0, SAMPLES)[:, None]
    for e in edges:
        facing = sum(float(n @ eye) > d + 1e-6 for n, d in e.faces)
        if facing == 0:
            continue  # both adjacent faces turn away: the edge is on the far side
        pts = e.a + s * (e.b - e.a)
        uv, ok = cam.project(pose, pan, tilt, pts)
        ok &= cam.inside(uv)
        if occluders is not None and ok.any():
            ok &= ~occluders.hidden(pts, eye)
        run = _longest_run(ok)
        if run is None:
            continue
        i, j = run
        seg = np.concatenate([uv[i], uv[j]])
        length = float(np.hypot(seg[2] - seg[0], seg[3] - seg[1]))
        if length >= min_length:
            out.append(Predicted(e, pts[i], pts[j], seg, length, crease=facing == 2))
    return out


def _longest_run(mask: np.ndarray) -> tuple[int, int] | None:
    best, start, best_len = None, None, 1
    for k, v in enumerate(np.append(mask, False)):
        if v and start is None:
            start = k
        elif not v and start is not None:
            if k - start > best_len:
                best, best_len = (start, k - 1), k - start
            start = None
    return best


def project_segments(
    preds: list[Predicted], pose: np.ndarray, pan: float, tilt: float, cam: CameraModel
) -> np.ndarray:
    """(N, 4) image segments of the predicted edges' visible parts seen from another pose."""
    if not preds:
        return np.zeros((0, 4))
    pts = np.concatenate([np.stack([p.a for p in preds]), np.stack([p.b for p in preds])])
    uv, _ = cam.project(pose, pan, tilt, pts)
    n = len(preds)
    return np.concatenate([uv[:n], uv[n:]], axis=1)


def rois(
    preds: list[Predicted],
    pose: Pose,
    sigma: Pose,
    pan: float,
    tilt: float,
    cam: CameraModel,
    k: float = 2.5,
    margin: float = 6.0,
) -> list[Rect | None]:
    """Per predicted edge: the image region its projection may fall in for poses k σ off."""
    out: list[Rect | None] = []
    p0 = np.asarray(pose, dtype=float)
    for pe in preds:
        pts = np.stack([pe.a, pe.b, (pe.a + pe.b) / 2])
        uv0, _ = cam.project(p0, pan, tilt, pts)
        var = np.zeros_like(uv0)
        for i in range(3):
            step = np.zeros(3)
            step[i] = 1e-4
            uv, _ = cam.project(p0 + step, pan, tilt, pts)
            var += ((uv - uv0) / 1e-4 * sigma[i]) ** 2
        ext = k * np.sqrt(var) + margin
        lo, hi = (uv0 - ext).min(axis=0), (uv0 + ext).max(axis=0)
        out.append(clip_rect(lo[0], lo[1], hi[0] - lo[0] + 1, hi[1] - lo[1] + 1, cam.width, cam.height))
    return out


# ------------------------------------------------------------------ pose fit
def _residuals(
    pose: np.ndarray,
    a: np.ndarray,
    b: np.ndarray,
    s1: np.ndarray,
    s2: np.ndarray,
    pan: float,
    tilt: float,
    cam: CameraModel,
) -> np.ndarray:
    """Signed distances of detected segment ends from their predicted lines (pixels)."""
    n = len(a)
    uv, _ = cam.project(pose, pan, tilt, np.concatenate([a, b]))
    ua, ub = uv[:n], uv[n:]
    t = ub - ua
    nrm = np.stack([-t[:, 1], t[:, 0]], axis=1) / np.maximum(np.hypot(t[:, 0], t[:, 1]), 1e-9)[:, None]
    return np.concatenate([((s1 - ua) * nrm).sum(axis=1), ((s2 - ua) * nrm).sum(axis=1)])


def fit_pose(
    start: np.ndarray,
    prior: np.ndarray,
    sigma: np.ndarray,
    matches: list[tuple[Predicted, np.ndarray]],
    pan: float,
    tilt: float,
    cam: CameraModel,
    iterations: int = 4,
) -> tuple[np.ndarray, np.ndarray]:
    """MAP pose: predicted edges onto their matched segments, with the estimate as Gaussian prior.

    Returns the pose and its covariance (3 x 3).
    """
    p = np.array(start, dtype=float)
    info = np.diag(1.0 / sigma**2)
    if not matches:
        return p, np.linalg.inv(info)
    a = np.stack([m[0].a for m in matches])
    b = np.stack([m[0].b for m in matches])
    s1 = np.stack([m[1][:2] for m in matches])
    s2 = np.stack([m[1][2:] for m in matches])
    prior_rows = np.diag(1.0 / sigma)
    for _ in range(iterations):
        r = _residuals(p, a, b, s1, s2, pan, tilt, cam)
        jac = np.empty((len(r), 3))
        for i, eps in enumerate((1e-4, 1e-4, 1e-5)):
            q = p.copy()
            q[i] += eps
            jac[:, i] = (_residuals(q, a, b, s1, s2, pan, tilt, cam) - r) / eps
        w = np.sqrt(np.where(np.abs(r) <= HUBER_PX, 1.0, HUBER_PX / np.maximum(np.abs(r), 1e-9))) / SIGMA_PX
        lhs = np.vstack([jac * w[:, None], prior_rows])
        rhs = np.concatenate([-r * w, -(p - prior) / sigma])
        dp = np.linalg.lstsq(lhs, rhs, rcond=None)[0]
        p += dp
        info = lhs.T @ lhs
        if abs(dp[0]) + abs(dp[1]) < 1e-4 and abs(dp[2]) < 1e-5:
            break
    return p, np.linalg.inv(info)


# ------------------------------------------------------------------ recognition
def detect_in_rois(
    grey: np.ndarray, regions: list[Rect | None], prm: RecognitionParams
) -> tuple[np.ndarray, list[np.ndarray]]:
    """Segments found in each region (Canny over the regions' hull, Hough per region)."""
    live = [r for r in regions if r is not None]
    if not live:
        return np.zeros((0, 4)), [np.zeros((0, 4)) for _ in regions]
    hx0, hy0 = min(r[0] for r in live), min(r[1] for r in live)
    hx1, hy1 = max(r[0] + r[2] for r in live), max(r[1] + r[3] for r in live)
    edges = canny(grey[hy0:hy1, hx0:hx1], prm.canny_low, prm.canny_high)
    per: list[np.ndarray] = []
    for r in regions:
        if r is None:
            per.append(np.zeros((0, 4)))
            continue
        x, y, w, h = r
        sub = edges[y - hy0 : y - hy0 + h, x - hx0 : x - hx0 + w]
        per.append(hough_lines(sub, prm.hough_threshold, prm.min_line_length, prm.max_line_gap, (x, y)))
    allsegs = (
        np.unique(np.round(np.concatenate(per), 1), axis=0) if any(len(s) for s in per) else np.zeros((0, 4))
    )
    return allsegs, per


def _refine(
    start: np.ndarray,
    prior: np.ndarray,
    sigma: np.ndarray,
    preds: list[Predicted],
    detected: np.ndarray,
    windows: tuple[float, ...],
    max_angle: float,
    pan: float,
    tilt: float,
    cam: CameraModel,
) -> tuple[np.ndarray, np.ndarray]:
    """Match within shrinking windows and fit the pose to the matches, window after window."""
    p, cov = start, np.diag(sigma**2)
    lengths = np.array([pe.length for pe in preds])
    for tol in windows:
        _, _, who = _score(project_segments(preds, p, pan, tilt, cam), lengths, detected, tol, max_angle)
        matches = [(pe, detected[j]) for pe, js in zip(preds, who) for j in js]
        if not matches:
            break
        p, cov = fit_pose(p, prior, sigma, matches, pan, tilt, cam)
    return p, cov


def _score(
    segs: np.ndarray, lengths: np.ndarray, detected: np.ndarray, tol: float, angle: float
) -> tuple[float, np.ndarray, list[list[int]]]:
    cover, who = support(segs, detected, tol, angle)
    return float((np.minimum(cover, 1.0) * lengths).sum() / max(lengths.sum(), 1e-9)), cover, who


def _angle_ok(pred: np.ndarray, seg: np.ndarray, max_angle: float) -> bool:
    t = pred[2:] - pred[:2]
    d = seg[2:] - seg[:2]
    return abs(float(t @ d)) / max(float(np.hypot(*t) * np.hypot(*d)), 1e-9) >= math.cos(max_angle)


def recognize_furniture(
    image: np.ndarray,
    satd: SatdMap,
    name: str,
    pose: Pose,
    sigma: Pose,
    pan: float = 0.0,
    tilt: float = 0.0,
    prm: RecognitionParams | None = None,
) -> Recognition:
    """Is furniture `name` where the pose estimate says it should be seen, and how is the pose off?

    `image` is the camera frame (BGR or grey) grabbed at the estimated `pose` (x, y, θ of the
    robot) with the head at `pan`, `tilt`; `sigma` the standard deviations of the estimate.
    """
    prm = prm or RecognitionParams()
    if name not in satd.furniture:
        raise ValueError(f"unknown furniture {name!r} (not in map {satd.name})")
    sig = np.asarray(sigma, dtype=float)
    if sig.shape != (3,) or not np.all(np.isfinite(sig)) or np.any(sig <= 0):
        raise ValueError("sigma must be three positive numbers (m, m, rad)")
    p0 = np.asarray(pose, dtype=float)
    if p0.shape != (3,) or not np.all(np.isfinite(p0)):
        raise ValueError("pose must be three finite numbers (x, y in m, heading in rad)")
    cam = CameraModel(width=image.shape[1], height=image.shape[0])
    grey = image if image.ndim == 2 else cv2.cvtColor(image, cv2.COLOR_BGR2GRAY)
    edges = model_edges(satd.furniture[name])
    occ = occluders_of(satd)
    preds = predict(edges, pose, pan, tilt, cam, occ, prm.min_edge_length)
    failed = Recognition(name, False, 0.0, (0.0, 0.0, 0.0), tuple(p0), tuple(sig), len(preds), 0)
    if not preds:
        failed.reason = "not in view from the estimated pose"
        return failed
    regions = rois(preds, pose, sigma, pan, tilt, cam, prm.k_sigma, prm.roi_margin)
    for pe, r in zip(preds, regions):
        pe.roi = r
    failed.predicted = [pe.segment.tolist() for pe in preds]
    failed.rois = [r for r in regions if r is not None]
    detected, per_roi = detect_in_rois(grey, regions, prm)
    if len(detected) == 0:
        failed.reason = "no lines in the regions of interest"
        return failed
    max_angle = math.radians(prm.max_angle_deg)
    lengths = _weighted_lengths(preds, prm)

    # hypotheses: the estimate, and each candidate match alone (with the prior)
    hyps = [p0]
    cand_angle = math.radians(prm.candidate_angle_deg)
    leading = np.argsort(-lengths)[: prm.hypothesis_edges]  # the longest outline edges say the most
    for i in leading:
        pe, segs = preds[i], per_roi[i]
        ok = [s for s in segs if _angle_ok(pe.segment, s, cand_angle)]
        ok.sort(key=lambda s: -float(np.hypot(s[2] - s[0], s[3] - s[1])))
        for s in ok[: prm.candidates_per_edge]:
            hyps.append(fit_pose(p0, p0, sig, [(pe, s)], pan, tilt, cam, iterations=3)[0])
    best, best_score, cov = p0, -1.0, np.diag(sig**2)
    seen: set[tuple[int, ...]] = set()
    for h in hyps:
        cell = tuple(np.round((h - p0) / sig / 0.25).astype(int))  # hypotheses this close refine alike
        if cell in seen:
            continue
        seen.add(cell)
        p, c = _refine(h, p0, sig, preds, detected, prm.refine_distances, max_angle, pan, tilt, cam)
        if not _plausible(p, p0, sig, prm.max_mahalanobis):
            continue
        score = _score(
            project_segments(preds, p, pan, tilt, cam), lengths, detected, prm.match_distance, max_angle
        )[0]
        if score > best_score:
            best, best_score, cov = p, score, c
    p = best

    final = predict(edges, tuple(p), pan, tilt, cam, occ, prm.min_edge_length)
    fsegs = np.array([pe.segment for pe in final]).reshape(-1, 4)
    conf, cover, who = _score(fsegs, _weighted_lengths(final, prm), detected, prm.match_distance, max_angle)
    plausible = _plausible(p, p0, sig, prm.max_mahalanobis)
    matched = int((cover >= 0.5).sum())
    recognized = plausible and conf >= prm.min_confidence and matched >= 2
    reason = (
        ""
        if recognized
        else (
            "the correction is implausibly large for the pose uncertainty"
            if not plausible
            else f"only {matched} of {len(final)} predicted edges found"
            if matched < 2
            else f"confidence {conf:.2f} below {prm.min_confidence}"
        )
    )
    corr = p - p0
    corr[2] = math.remainder(corr[2], 2 * math.pi)
    return Recognition(
        name,
        recognized,
        conf if plausible else 0.0,
        tuple(float(v) for v in corr),
        tuple(float(v) for v in p),
        tuple(float(v) for v in np.sqrt(np.clip(np.diag(cov), 0, None))),
        len(final),
        matched,
        reason,
        predicted=failed.predicted,
        matched=[detected[j].tolist() for js in who for j in js],
        rois=failed.rois,
    )


@lru_cache(maxsize=4)
def occluders_of(satd: SatdMap) -> Occluders:
    return Occluders(satd)


def _weighted_lengths(preds: list[Predicted], prm: RecognitionParams) -> np.ndarray:
    return np.array([pe.length * (prm.crease_weight if pe.crease else 1.0) for pe in preds])


def _plausible(p: np.ndarray, p0: np.ndarray, sigma: np.ndarray, bound: float) -> bool:
    d = (p - p0) / sigma
    return float(np.sqrt(d @ d)) <= bound
