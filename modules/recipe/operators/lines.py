"""Line extraction (probabilistic Hough on edges, or LSD) and matching of predicted lines.

Segments are (N, 4) float arrays of [x1, y1, x2, y2] in frame pixels. Matching is what
FIND-A-PREDICTED-LINE needs: a detected segment supports a predicted line when it runs in the
same direction (within `max_angle`) and both its ends lie within `max_distance` pixels of it;
the support of a predicted line is the fraction of its length that supporting segments cover
(overlaps counted once), so a line found in pieces counts as found.
"""

from __future__ import annotations

import math

import cv2
import numpy as np

from modules.recipe.operators import OpInput, OpResult, Params
from modules.recipe.operators.edges import canny

_LSD = None


def hough_lines(
    edges: np.ndarray,
    threshold: int = 25,
    min_length: float = 15.0,
    max_gap: float = 4.0,
    offset: tuple[int, int] = (0, 0),
    max_lines: int = 200,
) -> np.ndarray:
    """Segments in a binary edge image (probabilistic Hough), shifted by `offset` (x, y)."""
    found = cv2.HoughLinesP(
        edges, 1.0, math.pi / 180, int(threshold), minLineLength=float(min_length), maxLineGap=float(max_gap)
    )
    if found is None:
        return np.zeros((0, 4))
    segs = found.reshape(-1, 4).astype(float)[:max_lines]
    segs[:, [0, 2]] += offset[0]
    segs[:, [1, 3]] += offset[1]
    return segs


def lsd_lines(
    grey: np.ndarray, min_length: float = 15.0, offset: tuple[int, int] = (0, 0), max_lines: int = 200
) -> np.ndarray:
    """Segments found by OpenCV's line segment detector in a grey image."""
    global _LSD
    if _LSD is None:
        _LSD = cv2.createLineSegmentDetector()
    found = _LSD.detect(grey)[0]
    if found is None:
        return np.zeros((0, 4))
    segs = found.reshape(-1, 4).astype(float)
    segs = segs[np.hypot(segs[:, 2] - segs[:, 0], segs[:, 3] - segs[:, 1]) >= min_length][:max_lines]
    segs[:, [0, 2]] += offset[0]
    segs[:, [1, 3]] += offset[1]
    return segs


def support(
    predicted: np.ndarray,
    detected: np.ndarray,
    max_distance: float = 3.0,
    max_angle: float = math.radians(8.0),
) -> tuple[np.ndarray, list[list[int]]]:
    """Per predicted segment: the covered fraction of its length, and the supporting segments.

    A detected segment supports only the predicted segment it lies closest to, so that two
    predicted lines a few pixels apart cannot both claim one detected line.
    """
    pred = np.asarray(predicted, dtype=float).reshape(-1, 4)
    det = np.asarray(detected, dtype=float).reshape(-1, 4)
    cover = np.zeros(len(pred))
    who: list[list[int]] = [[] for _ in range(len(pred))]
    if len(pred) == 0 or len(det) == 0:
        return cover, who
    d_vec = det[:, 2:] - det[:, :2]
    d_len = np.maximum(np.hypot(d_vec[:, 0], d_vec[:, 1]), 1e-9)
    p_vec = pred[:, 2:] - pred[:, :2]
    lengths = np.hypot(p_vec[:, 0], p_vec[:, 1])
    t = p_vec / np.maximum(lengths, 1e-9)[:, None]  # (M, 2) directions
    n = np.stack([-t[:, 1], t[:, 0]], axis=1)
    rel1 = det[None, :, :2] - pred[:, None, :2]  # (M, N, 2)
    rel2 = det[None, :, 2:] - pred[:, None, :2]
    e1 = np.abs((rel1 * n[:, None]).sum(-1))
    e2 = np.abs((rel2 * n[:, None]).sum(-1))
    a = np.clip((rel1 * t[:, None]).sum(-1), 0, lengths[:, None])
    b = np.clip((rel2 * t[:, None]).sum(-1), 0, lengths[:, None])
    spans = np.stack([np.minimum(a, b), np.maximum(a, b)], axis=-1)
    aligned = np.abs(t @ d_vec.T) / d_len[None, :] >= math.cos(max_angle)
    ok = (
        aligned
        & (e1 <= max_distance)
        & (e2 <= max_distance)
        & (spans[..., 1] - spans[..., 0] > 0.5)
        & (lengths[:, None] > 1e-6)
    )
    dist = np.where(ok, (e1 + e2) / 2, np.inf)
    owner = np.argmin(dist, axis=0)
    for j in np.flatnonzero(np.isfinite(dist[owner, np.arange(len(det))])):
        who[owner[j]].append(int(j))
    for i, js in enumerate(who):
        covered, end = 0.0, -1.0
        for s, e in sorted(map(tuple, spans[i, js])):
            if e > end:
                covered += e - max(s, end)
                end = e
        cover[i] = covered / lengths[i] if lengths[i] > 0 else 0.0
    return cover, who


# ------------------------------------------------------------------ operators
def _detect(inp: OpInput, p: Params) -> np.ndarray:
    method = p.choice("method", "hough", ("hough", "lsd"))
    min_length = p.num("min_length", 15.0, 2.0, 2000.0)
    x, y, _, _ = inp.roi
    if method == "lsd":
        return lsd_lines(inp.grey(), min_length, (x, y))
    reg = inp.grey()
    binary = bool(reg.size) and int(np.count_nonzero((reg != 0) & (reg != 255))) == 0
    edges = (
        reg
        if binary
        else canny(
            reg, p.num("low", 25.0, 0.0, 1000.0), p.num("high", 70.0, 0.0, 1000.0), p.int("blur", 5, 0, 15)
        )
    )
    return hough_lines(
        edges, p.int("threshold", 25, 1, 1000), min_length, p.num("max_gap", 4.0, 0.0, 100.0), (x, y)
    )


def _lines(inp: OpInput, p: Params) -> OpResult:
    """Segments in the region: of an edge image as given, of a grey or colour one after Canny."""
    segs = _detect(inp, p)
    p.done()
    return OpResult(data={"lines": np.round(segs, 1).tolist(), "count": len(segs)})


def _match(inp: OpInput, p: Params) -> OpResult:
    """FIND-A-PREDICTED-LINE: detect segments in the region, match them to `predicted` lines."""
    predicted = p.segments("predicted")
    tol = p.num("max_distance", 4.0, 0.5, 100.0)
    angle = math.radians(p.num("max_angle", 8.0, 0.5, 45.0))
    segs = _detect(inp, p)
    p.done()
    cover, who = support(predicted, segs, tol, angle)
    lengths = np.hypot(predicted[:, 2] - predicted[:, 0], predicted[:, 3] - predicted[:, 1])
    confidence = float((cover * lengths).sum() / lengths.sum()) if lengths.sum() > 0 else 0.0
    matches = [
        {"predicted": i, "coverage": round(float(cover[i]), 3), "lines": np.round(segs[who[i]], 1).tolist()}
        for i in range(len(predicted))
    ]
    return OpResult(data={"confidence": round(confidence, 3), "matches": matches, "detected": len(segs)})


OPERATORS = {"lines": _lines, "match_lines": _match}
