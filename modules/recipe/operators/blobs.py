"""Blob detection: connected regions of a mask (after segmentation or differencing)."""

from __future__ import annotations

import cv2
import numpy as np

from modules.recipe.operators import OpInput, OpResult, Params


def find_blobs(
    mask: np.ndarray, min_area: int = 20, max_blobs: int = 50, offset: tuple[int, int] = (0, 0)
) -> list[dict]:
    """Connected non-zero regions, largest first: bbox [x, y, w, h], area, centroid (frame pixels)."""
    n, _, stats, centroids = cv2.connectedComponentsWithStats((mask > 0).astype(np.uint8), connectivity=8)
    blobs = []
    for i in range(1, n):
        x, y, w, h, area = (int(v) for v in stats[i])
        if area >= min_area:
            cx, cy = centroids[i]
            blobs.append(
                {
                    "bbox": [x + offset[0], y + offset[1], w, h],
                    "area": area,
                    "centroid": [round(float(cx) + offset[0], 1), round(float(cy) + offset[1], 1)],
                }
            )
    blobs.sort(key=lambda b: -b["area"])
    return blobs[:max_blobs]


def _blobs(inp: OpInput, p: Params) -> OpResult:
    min_area = p.int("min_area", 20, 1, 10**7)
    max_blobs = p.int("max_blobs", 50, 1, 1000)
    p.done()
    return OpResult(data={"blobs": find_blobs(inp.grey(), min_area, max_blobs, inp.roi[:2])})


OPERATORS = {"blobs": _blobs}
