"""Regions of interest: RPL-CREATE-ROI as an operator (the capture server's `srv/roi` does the
same as a table entry without a processing server)."""

from __future__ import annotations

import numpy as np

from modules.recipe.operators import OpInput, OpResult, Params, clip_rect


def _create_roi(inp: OpInput, p: Params) -> OpResult:
    """A rectangle (x, y, w, h), or `around` a point with `size` (w, h); clipped to the frame."""
    h, w = inp.image.shape[:2]
    if "around" in p.raw:
        cx, cy = p.vector("around", 2)
        sw, sh = p.vector("size", 2, (64.0, 64.0))
        rect = (cx - sw / 2, cy - sh / 2, sw, sh)
    else:
        rect = p.vector("rect", 4)
    p.done()
    roi = clip_rect(*rect, w, h)
    if roi is None:
        raise ValueError(f"create_roi: {[round(v, 1) for v in rect]} lies outside the {w}x{h} frame")
    return OpResult(roi=roi, data={"roi": list(roi)})


def _bounding_roi(inp: OpInput, p: Params) -> OpResult:
    """The bounding box of the non-zero pixels of the region (e.g. of a segmentation mask)."""
    margin = p.int("margin", 0, 0, 1000)
    p.done()
    reg = inp.grey()
    ys, xs = np.nonzero(reg)
    if xs.size == 0:
        return OpResult(data={"roi": None, "pixels": 0})
    x0, y0 = inp.roi[0], inp.roi[1]
    h, w = inp.image.shape[:2]
    roi = clip_rect(
        x0 + xs.min() - margin,
        y0 + ys.min() - margin,
        xs.max() - xs.min() + 1 + 2 * margin,
        ys.max() - ys.min() + 1 + 2 * margin,
        w,
        h,
    )
    return OpResult(roi=roi, data={"roi": list(roi) if roi else None, "pixels": int(xs.size)})


OPERATORS = {"create_roi": _create_roi, "bounding_roi": _bounding_roi}
