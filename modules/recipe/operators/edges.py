"""Edge operators: Canny and Sobel (the book's edge detectors, §3.1.4)."""

from __future__ import annotations

import cv2
import numpy as np

from modules.recipe.operators import OpInput, OpResult, Params


def canny(
    grey: np.ndarray, low: float = 25.0, high: float = 70.0, blur: int = 5, out: np.ndarray | None = None
) -> np.ndarray:
    """Binary edges (0/255) of a grey image, smoothed first by a `blur` x `blur` Gaussian (0: none)."""
    src = cv2.GaussianBlur(grey, (blur | 1, blur | 1), 0) if blur > 1 else grey
    return cv2.Canny(src, low, high, edges=out, L2gradient=True)


def sobel(
    grey: np.ndarray, direction: str = "magnitude", ksize: int = 3, out: np.ndarray | None = None
) -> np.ndarray:
    """Gradient strength as uint8: |d/dx|, |d/dy| or their magnitude, scaled to 0..255."""
    gx = cv2.Sobel(grey, cv2.CV_32F, 1, 0, ksize=ksize) if direction != "y" else None
    gy = cv2.Sobel(grey, cv2.CV_32F, 0, 1, ksize=ksize) if direction != "x" else None
    mag = np.abs(gx) if gy is None else np.abs(gy) if gx is None else cv2.magnitude(gx, gy)
    return cv2.convertScaleAbs(mag, dst=out, alpha=255.0 / _step_response(ksize))


def _step_response(ksize: int) -> float:
    """The largest derivative a 0..255 step gives with this kernel: scales the result to 0..255."""
    kx, ky = cv2.getDerivKernels(1, 0, ksize)
    kernel = ky @ kx.T
    return 255.0 * float(kernel[kernel > 0].sum())


def _canny(inp: OpInput, p: Params) -> OpResult:
    """`threshold` is the book's single parameter (RPL-PROCESS-IMAGE :THRESHOLD 80): the upper
    hysteresis threshold, with the lower one at half of it (Canny's 2:1)."""
    if "threshold" in p.raw:
        high = p.num("threshold", 70.0, 0.0, 1000.0)
        low = p.num("low", high / 2, 0.0, 1000.0)
    else:
        low, high = p.num("low", 25.0, 0.0, 1000.0), p.num("high", 70.0, 0.0, 1000.0)
    blur = p.int("blur", 5, 0, 15)
    p.done()
    if low > high:
        raise ValueError("canny: low must not exceed high")
    out = canny(inp.grey(), low, high, blur, out=inp.output(1))
    return OpResult(image=out, data={"edge_pixels": int(np.count_nonzero(out))})


def _sobel(inp: OpInput, p: Params) -> OpResult:
    direction = p.choice("direction", "magnitude", ("x", "y", "magnitude"))
    ksize = p.int("ksize", 3, 1, 7)
    p.done()
    if ksize % 2 == 0:
        raise ValueError("sobel: ksize must be odd (1, 3, 5 or 7)")
    out = sobel(inp.grey(), direction, ksize, out=inp.output(1))
    return OpResult(image=out, data={"mean": round(float(out.mean()), 2)})


OPERATORS = {"canny": _canny, "sobel": _sobel}
