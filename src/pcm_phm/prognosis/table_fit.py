"""The statistics a measurement table is fitted with: a weighted monotone fit
(pool-adjacent-violators), linear interpolation with linear extrapolation, the bound of a
multiplicative spread and the intra-class correlation of records taken at one time.

References: Barlow et al., "Statistical inference under order restrictions", 1972
(pool-adjacent-violators).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]


def isotonic(y: FloatArray, w: FloatArray | None = None, increasing: bool = True) -> FloatArray:
    """Weighted least-squares monotone fit (pool-adjacent-violators).

    >>> isotonic(np.array([1.0, 3.0, 2.0, 4.0])).tolist()
    [1.0, 2.5, 2.5, 4.0]
    """
    y = np.asarray(y, dtype=float)
    w = np.ones_like(y) if w is None else np.asarray(w, dtype=float)
    if not increasing:
        return -isotonic(-y, w, True)
    vals: list[float] = []
    wts: list[float] = []
    cnt: list[int] = []
    for yi, wi in zip(y, w, strict=True):
        vals.append(float(yi))
        wts.append(float(wi))
        cnt.append(1)
        while len(vals) > 1 and vals[-2] > vals[-1]:
            wsum = wts[-2] + wts[-1]
            v = (vals[-2] * wts[-2] + vals[-1] * wts[-1]) / wsum
            c = cnt[-2] + cnt[-1]
            vals[-2:] = [v]
            wts[-2:] = [wsum]
            cnt[-2:] = [c]
    return np.repeat(np.array(vals), cnt)


def _interp_extrap(x: FloatArray, xp: FloatArray, fp: FloatArray) -> FloatArray:
    """Linear interpolation with linear extrapolation beyond both ends of ``xp``."""
    x = np.asarray(x, dtype=float)
    y = np.interp(x, xp, fp)
    if xp.size >= 2:
        lo_slope = (fp[1] - fp[0]) / (xp[1] - xp[0])
        hi_slope = (fp[-1] - fp[-2]) / (xp[-1] - xp[-2])
        y = np.where(x < xp[0], fp[0] + lo_slope * (x - xp[0]), y)
        y = np.where(x > xp[-1], fp[-1] + hi_slope * (x - xp[-1]), y)
    return y


def _fit_limit(mean: FloatArray, std: FloatArray, counts: Any, min_r2: float = 0.8) -> float | None:
    """Bound L of a multiplicative spread σ = c·|L − μ| (weighted least squares σ = α + β μ).

    Returns ``None`` when the spread does not shrink towards a bound (c ≤ 0 or R² < ``min_r2``).
    """
    w = np.sqrt(np.asarray(counts, dtype=float))
    beta, alpha = np.polyfit(mean, std, 1, w=w)
    c = -beta if mean[-1] >= mean[0] else beta
    if not c > 0:
        return None
    pred = alpha + beta * mean
    r2 = 1.0 - np.sum(w**2 * (std - pred) ** 2) / max(
        np.sum(w**2 * (std - std.mean()) ** 2), 1e-300
    )
    if r2 < min_r2:
        return None
    lim = -alpha / beta
    lo, hi = (mean.max(), np.inf) if mean[-1] >= mean[0] else (-np.inf, mean.min())
    return float(np.clip(lim, lo, hi))


def _intraclass_correlation(level_index: Any, groups: Any, z: FloatArray) -> float:
    """One-way ANOVA intra-class correlation of ``z`` within ``groups``, averaged over levels."""
    rhos: list[float] = []
    for lev in np.unique(level_index):
        sel = level_index == lev
        zg, gg = z[sel], np.asarray(groups)[sel]
        _, ginv, gcount = np.unique(gg, return_inverse=True, return_counts=True)
        k = gcount.size
        if k < 2 or zg.size <= k:
            continue
        gmean = np.bincount(ginv, weights=zg) / gcount
        grand = zg.mean()
        msb = np.sum(gcount * (gmean - grand) ** 2) / (k - 1)
        msw = np.sum((zg - gmean[ginv]) ** 2) / (zg.size - k)
        n0 = (zg.size - np.sum(gcount**2) / zg.size) / (k - 1)
        denom = msb + (n0 - 1) * msw
        if denom > 0:
            rhos.append(float(np.clip((msb - msw) / denom, 0.0, 1.0)))
    return float(np.mean(rhos)) if rhos else 1.0
