"""Motion detection by frame differencing (the image-region-with-motion visual event, §3.1.4).

The camera must stand still between the two frames (the CAMERA and WHEELS valves see to that).
Its automatic brightness does not: the renderer, like the B21's camera, draws each frame at a
different light level, so the current frame is first scaled to the previous one's brightness
(ratio of medians); then pixels that differ by more than `threshold` grey levels, opened
against noise and joined by a dilation, form the moving regions.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from modules.recipe.operators import OpInput, OpResult, Params
from modules.recipe.operators.blobs import find_blobs


@dataclass(frozen=True)
class MotionParams:
    threshold: float = 25.0  # grey levels
    blur: int = 5
    min_area: int = 150  # pixels of a moving region
    dilate: int = 3  # pixels: joins the pieces of one moving person


def _grey(img: np.ndarray) -> np.ndarray:
    return img if img.ndim == 2 else cv2.cvtColor(img, cv2.COLOR_BGR2GRAY)


def detect_motion(
    previous: np.ndarray,
    current: np.ndarray,
    prm: MotionParams = MotionParams(),
    out: np.ndarray | None = None,
) -> tuple[list[dict], np.ndarray]:
    """Moving regions between two frames of a still camera (largest first) and the motion mask."""
    if previous.shape[:2] != current.shape[:2]:
        raise ValueError(f"motion: frames differ in size ({previous.shape[:2]} and {current.shape[:2]})")
    a, b = _grey(previous), _grey(current)
    if prm.blur > 1:
        a, b = (
            cv2.GaussianBlur(a, (prm.blur | 1, prm.blur | 1), 0),
            cv2.GaussianBlur(b, (prm.blur | 1, prm.blur | 1), 0),
        )
    gain = float(np.median(a[::4, ::4])) / max(float(np.median(b[::4, ::4])), 1.0)
    diff = cv2.absdiff(a.astype(np.float32), b.astype(np.float32) * np.float32(gain))
    mask = cv2.compare(diff, float(prm.threshold), cv2.CMP_GT, dst=out)
    kernel = np.ones((3, 3), np.uint8)
    cv2.morphologyEx(mask, cv2.MORPH_OPEN, kernel, dst=mask)
    if prm.dilate > 0:
        cv2.dilate(mask, np.ones((2 * prm.dilate + 1, 2 * prm.dilate + 1), np.uint8), dst=mask)
    return find_blobs(mask, prm.min_area), mask


def _difference(inp: OpInput, p: Params) -> OpResult:
    """Moving regions in the region between a reference frame (`images[0]`) and this one."""
    prm = MotionParams(
        p.num("threshold", 25.0, 1.0, 255.0),
        p.int("blur", 5, 0, 15),
        p.int("min_area", 150, 1, 10**7),
        p.int("dilate", 3, 0, 25),
    )
    p.done()
    if not inp.extras:
        raise ValueError("motion: give the reference frame as images: [id]")
    x, y, w, h = inp.roi
    prev = inp.extras[0]
    if prev.shape[:2] != inp.image.shape[:2]:
        raise ValueError(f"motion: frames differ in size ({prev.shape[:2]} and {inp.image.shape[:2]})")
    regions, mask = detect_motion(prev[y : y + h, x : x + w], inp.region, prm, out=inp.output(1))
    for r in regions:
        r["bbox"][0] += x
        r["bbox"][1] += y
        r["centroid"] = [r["centroid"][0] + x, r["centroid"][1] + y]
    return OpResult(
        image=mask,
        data={"regions": regions, "moving": round(float(np.count_nonzero(mask)) / max(mask.size, 1), 4)},
    )


OPERATORS = {"motion": _difference}
