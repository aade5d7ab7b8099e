"""Colour segmentation in HSV, with the named colours of the courier's letters and buttons.

Hue bands are OpenCV's (0..180); a pixel has a colour only when it is vivid (saturated and
bright enough): desks, walls and the floor are weakly saturated, so they belong to no band.
Sensor noise makes dark pixels look saturated (a few grey levels on a value of 60 are a lot), so
the image is median-filtered (3 x 3) before the test: that removes the speckle and keeps
everything two pixels wide or more.
Hue and saturation do not change when the light gets brighter or darker (the renderer, like a
camera with fixed white balance, scales all channels), so the bands hold from light 0.7 to 1.3.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from modules.recipe.operators import OpInput, OpResult, Params

HUE_BANDS: dict[str, tuple[tuple[int, int], ...]] = {
    "red": ((0, 8), (170, 180)),
    "yellow": ((20, 35),),
    "green": ((45, 85),),
    "blue": ((100, 130),),
}
MIN_SATURATION = 110
MIN_VALUE = 50


def colour_mask(
    bgr: np.ndarray,
    colour: str,
    min_sat: int = MIN_SATURATION,
    min_val: int = MIN_VALUE,
    out: np.ndarray | None = None,
) -> np.ndarray:
    """0/255 mask of the pixels of a named colour."""
    if colour not in HUE_BANDS:
        raise ValueError(f"unknown colour {colour!r:.30} (known: {sorted(HUE_BANDS)})")
    hsv = cv2.cvtColor(cv2.medianBlur(bgr, 3), cv2.COLOR_BGR2HSV)
    bands = HUE_BANDS[colour]
    mask = cv2.inRange(hsv, (bands[0][0], min_sat, min_val), (bands[0][1], 255, 255), dst=out)
    for lo, hi in bands[1:]:
        cv2.bitwise_or(mask, cv2.inRange(hsv, (lo, min_sat, min_val), (hi, 255, 255)), dst=mask)
    return mask


@dataclass(frozen=True)
class ColourVerdict:
    colour: str | None  # the dominant named colour, None when no vivid pixels
    confidence: float  # 0..1
    shares: dict[str, float]  # share of the region's pixels per colour
    pixels: int  # pixels of the dominant colour

    def to_dict(self) -> dict:
        return {
            "colour": self.colour,
            "confidence": round(self.confidence, 3),
            "shares": {k: round(v, 4) for k, v in self.shares.items()},
            "pixels": self.pixels,
        }


def classify_colour(bgr: np.ndarray, expected_pixels: float | None = None) -> ColourVerdict:
    """The dominant named colour of a region, with a confidence.

    Confidence = purity (the dominant colour's share of all coloured pixels) times presence
    (its pixels against half the `expected_pixels` of the object; 1 when not given).
    """
    if bgr.ndim != 3 or bgr.shape[2] != 3:
        raise ValueError("colour classification needs a colour (BGR) image")
    total = max(bgr.shape[0] * bgr.shape[1], 1)
    counts = {c: int(np.count_nonzero(colour_mask(bgr, c))) for c in HUE_BANDS}
    shares = {c: n / total for c, n in counts.items()}
    best = max(counts, key=counts.get)
    coloured = sum(counts.values())
    if counts[best] == 0:
        return ColourVerdict(None, 0.0, shares, 0)
    purity = counts[best] / coloured
    presence = 1.0 if not expected_pixels else min(1.0, counts[best] / (0.5 * expected_pixels))
    return ColourVerdict(best, purity * presence, shares, counts[best])


def _segment(inp: OpInput, p: Params) -> OpResult:
    """Mask of one named colour in the region; data: its share and bounding box (frame pixels)."""
    colour = p.choice("colour", "red", tuple(HUE_BANDS))
    min_sat = p.int("min_saturation", MIN_SATURATION, 0, 255)
    min_val = p.int("min_value", MIN_VALUE, 0, 255)
    p.done()
    if inp.image.ndim != 3:
        raise ValueError("segment_colour needs a colour image (grab with colour: true)")
    out = colour_mask(inp.region, colour, min_sat, min_val, out=inp.output(1))
    ys, xs = np.nonzero(out)
    bbox = (
        None
        if xs.size == 0
        else [
            int(inp.roi[0] + xs.min()),
            int(inp.roi[1] + ys.min()),
            int(xs.max() - xs.min() + 1),
            int(ys.max() - ys.min() + 1),
        ]
    )
    return OpResult(
        image=out,
        data={
            "colour": colour,
            "pixels": int(xs.size),
            "share": round(xs.size / max(out.size, 1), 4),
            "bbox": bbox,
        },
    )


def _classify(inp: OpInput, p: Params) -> OpResult:
    """The dominant named colour of the region."""
    expected = p.num("expected_pixels", 0.0, 0.0, 1e7)
    p.done()
    if inp.image.ndim != 3:
        raise ValueError("classify_colour needs a colour image (grab with colour: true)")
    return OpResult(data=classify_colour(inp.region, expected or None).to_dict())


OPERATORS = {"segment_colour": _segment, "classify_colour": _classify}
