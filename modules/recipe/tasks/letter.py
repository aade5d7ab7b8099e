"""Checking the colour of a letter on a desk before loading it (book §3.2.4, TRY-LOAD-LETTER).

Before asking a person to put a letter into its bin, Rhino looks at where the letter should lie:
the letter's top (its extent at the desk's height) is projected from the estimated pose into the
image, the region grows by the pose uncertainty, and within it the pixels of each named colour
are segmented in HSV. The colour wins whose connected blob lies nearest the predicted position
(among blobs of at least a fifth of the letter's expected image area); its confidence is the
colour's purity around the blob times how much of the expected area it fills.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import cv2
import numpy as np

from modules.recipe.operators import Rect, clip_rect
from modules.recipe.operators.blobs import find_blobs
from modules.recipe.operators.colour import HUE_BANDS, colour_mask
from modules.recipe.tasks.camera import CameraModel

LETTER_SIZE = (0.30, 0.22, 0.012)  # m: the renderer's letters (x extent, y extent, thickness)


@dataclass
class LetterColour:
    colour: str | None  # None: no coloured letter where one should be
    confidence: float
    roi: Rect | None  # where it was looked for
    bbox: list[int] | None = None  # the letter's blob in the image
    pixels: dict[str, int] = field(default_factory=dict)  # per colour, in the region
    expected_pixels: float = 0.0

    def to_dict(self) -> dict[str, Any]:
        return {
            "colour": self.colour,
            "confidence": round(self.confidence, 3),
            "roi": list(self.roi) if self.roi else None,
            "bbox": self.bbox,
            "pixels": self.pixels,
            "expected_pixels": round(self.expected_pixels, 1),
        }


def letter_region(
    position: tuple[float, float, float],
    pose: tuple[float, float, float],
    sigma: tuple[float, float, float],
    pan: float,
    tilt: float,
    cam: CameraModel,
    size: tuple[float, float, float] = LETTER_SIZE,
    k: float = 2.0,
    margin: float = 4.0,
) -> tuple[Rect | None, np.ndarray, float]:
    """The region to look in, the predicted image centre of the letter and its expected area (pixels)."""
    x, y, z = position
    sx, sy, sz = size
    top = np.array(
        [[x + ex * sx / 2, y + ey * sy / 2, z + sz] for ex, ey in ((-1, -1), (1, -1), (1, 1), (-1, 1))]
    )
    pts = np.vstack([top, [[x, y, z + sz]]])
    p0 = np.asarray(pose, dtype=float)
    uv0, ok = cam.project(p0, pan, tilt, pts)
    if not ok.all():
        return None, uv0[-1], 0.0
    var = np.zeros_like(uv0)
    for i in range(3):
        step = np.zeros(3)
        step[i] = 1e-4
        uv, _ = cam.project(p0 + step, pan, tilt, pts)
        var += ((uv - uv0) / 1e-4 * sigma[i]) ** 2
    ext = k * np.sqrt(var) + margin
    lo, hi = (uv0 - ext).min(axis=0), (uv0 + ext).max(axis=0)
    area = float(cv2.contourArea(uv0[:4].astype(np.float32)))
    return clip_rect(lo[0], lo[1], hi[0] - lo[0] + 1, hi[1] - lo[1] + 1, cam.width, cam.height), uv0[-1], area


def check_letter_colour(
    image: np.ndarray,
    position: tuple[float, float, float],
    pose: tuple[float, float, float],
    sigma: tuple[float, float, float] = (0.1, 0.1, 0.05),
    pan: float = 0.0,
    tilt: float = 0.0,
    colours: tuple[str, ...] = tuple(HUE_BANDS),
    size: tuple[float, float, float] = LETTER_SIZE,
) -> LetterColour:
    """The colour of the letter expected at `position` (x, y, z of the surface it lies on)."""
    if image.ndim != 3 or image.shape[2] != 3:
        raise ValueError("the letter colour check needs a colour (BGR) image")
    unknown = set(colours) - set(HUE_BANDS)
    if unknown:
        raise ValueError(f"unknown colours {sorted(unknown)} (known: {sorted(HUE_BANDS)})")
    cam = CameraModel(width=image.shape[1], height=image.shape[0])
    roi, centre, expected = letter_region(position, pose, sigma, pan, tilt, cam, size)
    if roi is None:
        return LetterColour(None, 0.0, None, expected_pixels=expected)
    x, y, w, h = roi
    region = image[y : y + h, x : x + w]
    masks = {c: colour_mask(region, c) for c in colours}
    pixels = {c: int(np.count_nonzero(m)) for c, m in masks.items()}
    best: tuple[float, str, dict] | None = None
    for c, m in masks.items():
        for blob in find_blobs(m, max(int(0.2 * expected), 4), offset=(x, y)):
            d = float(np.hypot(blob["centroid"][0] - centre[0], blob["centroid"][1] - centre[1]))
            if best is None or d < best[0]:
                best = (d, c, blob)
    if best is None:
        return LetterColour(None, 0.0, roi, pixels=pixels, expected_pixels=expected)
    _, colour, blob = best
    bx, by, bw, bh = blob["bbox"]
    window = (slice(by - y, by - y + bh), slice(bx - x, bx - x + bw))
    inside = {c: int(np.count_nonzero(m[window])) for c, m in masks.items()}
    purity = inside[colour] / max(sum(inside.values()), 1)
    presence = min(1.0, blob["area"] / max(0.5 * expected, 1.0))
    return LetterColour(colour, purity * presence, roi, blob["bbox"], pixels, expected)


@dataclass
class DeskLetters:
    """The coloured letters seen on a desk top (the robot does not know where on it they lie)."""

    desk: str
    letters: list[dict[str, Any]]  # {colour, bbox, area, purity}, largest first
    roi: Rect | None
    expected_pixels: float  # the image area one letter would have at the desk's centre

    @property
    def colours(self) -> list[str]:
        return sorted({lt["colour"] for lt in self.letters})

    def to_dict(self) -> dict[str, Any]:
        return {
            "desk": self.desk,
            "letters": self.letters,
            "colours": self.colours,
            "roi": list(self.roi) if self.roi else None,
            "expected_pixels": round(self.expected_pixels, 1),
        }


def letters_on_desk(
    image: np.ndarray,
    desk: Any,
    pose: tuple[float, float, float],
    sigma: tuple[float, float, float],
    pan: float = 0.0,
    tilt: float = 0.0,
    k: float = 2.0,
) -> DeskLetters:
    """Letters of the four colours on the top of `desk` (a `maps.satd.Furniture`).

    The desk top's outline is projected from the estimated pose and widened by the pose
    uncertainty; inside it, each colour's blobs of at least a fifth of a letter's expected image
    area count as letters — so a person or a poster behind the desk does not.
    """
    if image.ndim != 3 or image.shape[2] != 3:
        raise ValueError("the letter colour check needs a colour (BGR) image")
    cam = CameraModel(width=image.shape[1], height=image.shape[0])
    x0, y0, x1, y1 = desk.footprint()
    z = desk.size[2]
    top = np.array([[x0, y0, z], [x1, y0, z], [x1, y1, z], [x0, y1, z]])
    p0 = np.asarray(pose, dtype=float)
    uv0, ok = cam.project(p0, pan, tilt, top)
    _, _, expected = letter_region((desk.pose[0], desk.pose[1], z), pose, sigma, pan, tilt, cam)
    if not ok.all() or expected <= 0:
        return DeskLetters(desk.name, [], None, expected)
    spread = np.zeros(2)
    for i in range(3):
        step = np.zeros(3)
        step[i] = 1e-4
        uv, _ = cam.project(p0 + step, pan, tilt, top)
        spread = np.maximum(spread, np.abs((uv - uv0) / 1e-4 * sigma[i]).max(axis=0))
    grow = int(np.ceil(k * float(spread.max()))) + 2
    lo, hi = uv0.min(axis=0) - grow, uv0.max(axis=0) + grow
    roi = clip_rect(lo[0], lo[1], hi[0] - lo[0] + 1, hi[1] - lo[1] + 1, cam.width, cam.height)
    if roi is None:
        return DeskLetters(desk.name, [], None, expected)
    rx, ry, rw, rh = roi
    region = image[ry : ry + rh, rx : rx + rw]
    surface = np.zeros((rh, rw), np.uint8)
    cv2.fillConvexPoly(surface, np.round(uv0 - (rx, ry)).astype(np.int32), 255)
    surface = cv2.dilate(surface, np.ones((2 * grow + 1, 2 * grow + 1), np.uint8))
    masks = {c: cv2.bitwise_and(colour_mask(region, c), surface) for c in HUE_BANDS}
    letters = []
    for c, m in masks.items():
        for blob in find_blobs(m, max(int(0.2 * expected), 4), offset=(rx, ry)):
            bx, by, bw, bh = blob["bbox"]
            window = (slice(by - ry, by - ry + bh), slice(bx - rx, bx - rx + bw))
            inside = sum(int(np.count_nonzero(mm[window])) for mm in masks.values())
            letters.append(
                {
                    "colour": c,
                    "bbox": blob["bbox"],
                    "area": blob["area"],
                    "purity": round(int(np.count_nonzero(m[window])) / max(inside, 1), 3),
                }
            )
    letters.sort(key=lambda lt: -lt["area"])
    return DeskLetters(desk.name, letters, roi, expected)
