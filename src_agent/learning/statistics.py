"""XFRMLEARN's test step statistics (book §5.4.3, §5.5): is the revised plan faster, and steadier?

Rhino's times for the same task vary drastically from run to run (Fig. 5.15), so a revision is
accepted only if a one-sided t-test gives 95 % confidence that the revised plan is faster than
the original one; a bootstrap estimates the probability that it also reduced the variance.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from scipy import stats


def _array(durations: Sequence[float]) -> np.ndarray:
    a = np.asarray(list(durations), dtype=float)
    if not np.all(np.isfinite(a)):
        raise ValueError("durations must be finite numbers")
    return a


def describe(durations: Sequence[float]) -> dict[str, float]:
    """Fig. 5.11's rows: n, mean, std and var (ddof=1; 0 for a single run), min, max, median, range."""
    a = _array(durations)
    if a.size == 0:
        raise ValueError("no durations to describe")
    var = float(np.var(a, ddof=1)) if a.size > 1 else 0.0
    return {
        "n": int(a.size),
        "mean": float(np.mean(a)),
        "std": math.sqrt(var),
        "min": float(np.min(a)),
        "max": float(np.max(a)),
        "median": float(np.median(a)),
        "var": var,
        "range": float(np.max(a) - np.min(a)),
    }


def faster(
    original: Sequence[float], revised: Sequence[float], confidence: float = 0.95
) -> tuple[bool, float]:
    """(accepted, p): one-sided Welch t-test that the revised plan takes less time than the
    original. Fewer than two runs of either plan prove nothing (p = 1). If neither plan varies
    at all the t-test is undefined; then the revised plan is accepted only if it is faster in
    every run (p = 0), a tie gives p = 0.5."""
    o, r = _array(original), _array(revised)
    if o.size < 2 or r.size < 2:
        return False, 1.0
    if np.var(o) == 0.0 and np.var(r) == 0.0:
        diff = float(o[0] - r[0])
        p = 0.0 if diff > 0 else 0.5 if diff == 0 else 1.0
    else:
        p = float(stats.ttest_ind(o, r, equal_var=False, alternative="greater").pvalue)
        if not math.isfinite(p):
            p = 1.0
    return p <= 1.0 - confidence, p


def variance_dropped(
    original: Sequence[float], revised: Sequence[float], n_boot: int = 2000, seed: int = 0
) -> float:
    """Bootstrap probability that the revised plan's variance is below the original's: resample
    both with replacement `n_boot` times and count how often var(revised) < var(original).
    0.5 (no evidence either way) with fewer than two runs of either plan."""
    o, r = _array(original), _array(revised)
    if o.size < 2 or r.size < 2 or n_boot < 1:
        return 0.5
    rng = np.random.default_rng(seed)
    vo = np.var(rng.choice(o, size=(n_boot, o.size), replace=True), axis=1, ddof=1)
    vr = np.var(rng.choice(r, size=(n_boot, r.size), replace=True), axis=1, ddof=1)
    return float(np.mean(vr < vo))


def improvement(original: Sequence[float], revised: Sequence[float]) -> float:
    """The fraction of the original mean time that the revised plan saves (negative: slower)."""
    o, r = _array(original), _array(revised)
    if o.size == 0 or r.size == 0:
        raise ValueError("improvement needs durations of both plans")
    mo = float(np.mean(o))
    if mo <= 0.0:
        raise ValueError(f"the original plan's mean time must be positive, not {mo}")
    return (mo - float(np.mean(r))) / mo
