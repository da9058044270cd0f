"""Prognostic performance metrics (Saxena et al. 2008, 2009, 2010), on remaining useful life.

Notation: predictions made at times t_i (i = 1..n, increasing) from the start of prediction t_P
(e.g. the detection time) up to the end of life t_EoL; true RUL r*_i = t_EoL − t_i; predicted RUL
r̂_i (the median of the RUL distribution by default).

- Relative accuracy            RA_i = 1 − |r*_i − r̂_i| / r*_i                       (r*_i > 0)
- Mean RA after detection      RA̅ = (1/n) Σ_{t_i ≥ t_P} RA_i
- Cumulative relative accuracy CRA_λ = Σ_{i∈ℓ_λ} w_i·RA_i / Σ_{i∈ℓ_λ} w_i,
  ℓ_λ = {i : t_P ≤ t_i ≤ t_λ}, t_λ = t_P + λ·(t_EoL − t_P) (all predictions when λ is None);
  weights w_i uniform by default (Saxena 2009 suggests weighting late predictions more).
- α-λ accuracy: at the first prediction with t_i ≥ t_λ, pass when the RUL distribution puts a
  probability mass π ≥ β inside [r*(1 − α), r*(1 + α)] (β = 0.5).
- Prognostic horizon PH = t_EoL − t_j, j the first prediction whose mass inside the constant-width
  bounds r*_j ± α_PH·t_EoL is ≥ β (Saxena 2010); 0 when no prediction qualifies.
- Convergence of a metric M (default |r* − r̂|) over [t_P, t_EoUP], the centroid of the area under
  M(t) with the rectangle rule (Saxena 2010, Eq. 12-14):
      x_c = ½ Σ (t_{i+1}² − t_i²) M_i / Σ (t_{i+1} − t_i) M_i,
      y_c = ½ Σ (t_{i+1} − t_i) M_i² / Σ (t_{i+1} − t_i) M_i,
      C_M = √((x_c − t_P)² + y_c²)      (smaller = faster convergence; same unit as t when M is in t).
- Coverage of the central q-interval: the share of predictions whose [p_(50−q/2), p_(50+q/2)]
  contains r*.

ProgPy's ``UncertainData.relative_accuracy`` is another quantity: 1 − |ToE* − mean(ToE)|/ToE*, on the
time of event (absolute) and with the mean; it is always closer to 1 than RA on RUL.

References: A. Saxena et al., "Metrics for evaluating performance of prognostic techniques",
PHM 2008; "On applying the prognostic performance metrics", PHM 2009; "Metrics for offline
evaluation of prognostic performance", IJPHM 1(1), 2010.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from pcm_phm.errors import InputError

FloatArray = NDArray[np.float64]


def _arr(x: Any, name: str) -> FloatArray:
    a = np.asarray(x, dtype=float)
    if a.ndim > 1:
        raise InputError(name, a.shape, "a scalar or 1-D array")
    return a


def relative_accuracy(rul_true: Any, rul_pred: Any) -> Any:
    """RA = 1 − |r* − r̂|/r* (NaN where r* ≤ 0).

    >>> float(relative_accuracy(100.0, 80.0))
    0.8
    """
    rt, rp = _arr(rul_true, "rul_true"), _arr(rul_pred, "rul_pred")
    with np.errstate(divide="ignore", invalid="ignore"):
        ra = np.where(rt > 0, 1.0 - np.abs(rt - rp) / np.where(rt > 0, rt, 1.0), np.nan)
    return float(ra) if ra.ndim == 0 else ra


def mean_relative_accuracy(
    time: Any, rul_true: Any, rul_pred: Any, t_start: float | None = None
) -> float:
    """Mean of RA over the predictions with t ≥ ``t_start`` and r* > 0 (NaN if none)."""
    t = _arr(time, "time")
    ra = np.atleast_1d(relative_accuracy(rul_true, rul_pred))
    sel = np.isfinite(ra) & (t >= (-np.inf if t_start is None else t_start))
    return float(ra[sel].mean()) if sel.any() else float("nan")


def cumulative_relative_accuracy(
    time: Any,
    rul_true: Any,
    rul_pred: Any,
    t_start: float,
    t_eol: float,
    weights: Any = None,
    lam: float | None = None,
) -> float:
    """CRA_λ: weighted mean of RA over t_P ≤ t ≤ t_λ (all t ≥ t_P if ``lam`` is None)."""
    t = _arr(time, "time")
    ra = np.atleast_1d(relative_accuracy(rul_true, rul_pred))
    w = np.ones_like(t) if weights is None else _arr(weights, "weights")
    if w.shape != t.shape or np.any(w < 0):
        raise InputError("weights", w.shape, f"non-negative weights of shape {t.shape}")
    t_hi = np.inf if lam is None else t_start + lam * (t_eol - t_start)
    sel = np.isfinite(ra) & (t >= t_start) & (t <= t_hi) & (w > 0)
    return float(np.sum(w[sel] * ra[sel]) / np.sum(w[sel])) if sel.any() else float("nan")


def alpha_bounds(rul_true: Any, alpha: float) -> tuple[Any, Any]:
    """The α-λ cone [r*(1 − α), r*(1 + α)]."""
    rt = _arr(rul_true, "rul_true")
    return rt * (1 - alpha), rt * (1 + alpha)


@dataclass(frozen=True)
class AlphaLambdaResult:
    """Outcome of the α-λ test: ``passed``, the evaluation time ``t_lambda`` and index, the mass."""

    passed: bool
    t_lambda: float
    index: int
    mass: float


def alpha_lambda(
    time: Any,
    mass_in_bounds: Any,
    t_start: float,
    t_eol: float,
    lam: float = 0.5,
    beta: float = 0.5,
) -> AlphaLambdaResult:
    """α-λ accuracy at t_λ = t_P + λ(t_EoL − t_P), from the mass of each prediction in its cone.

    ``mass_in_bounds[i]`` is the RUL distribution's probability mass inside
    [r*_i(1 − α), r*_i(1 + α)] (see :func:`alpha_bounds`). The first prediction with t_i ≥ t_λ is
    used; if there is none, the test fails with index −1.
    """
    t = _arr(time, "time")
    m = _arr(mass_in_bounds, "mass_in_bounds")
    if not 0 <= lam <= 1:
        raise InputError("lam", lam, "a number in [0, 1]")
    t_lam = t_start + lam * (t_eol - t_start)
    idx = np.flatnonzero(t >= t_lam - 1e-9 * max(abs(t_lam), 1.0))
    if idx.size == 0:
        return AlphaLambdaResult(False, float(t_lam), -1, float("nan"))
    i = int(idx[0])
    return AlphaLambdaResult(bool(m[i] >= beta), float(t_lam), i, float(m[i]))


def prognostic_horizon(time: Any, mass_in_bounds: Any, t_eol: float, beta: float = 0.5) -> float:
    """PH = t_EoL − t_j with j the first prediction whose mass in its PH bounds is ≥ β (else 0).

    The PH bounds of Saxena 2010 are r*_j ± α_PH·t_EoL (see :func:`ph_bounds`).
    """
    t = _arr(time, "time")
    m = _arr(mass_in_bounds, "mass_in_bounds")
    ok = np.flatnonzero(m >= beta)
    return float(t_eol - t[ok[0]]) if ok.size else 0.0


def ph_bounds(rul_true: Any, t_eol: float, alpha: float) -> tuple[Any, Any]:
    """Constant-width prognostic-horizon bounds r* ± α·t_EoL."""
    rt = _arr(rul_true, "rul_true")
    return rt - alpha * t_eol, rt + alpha * t_eol


def convergence(time: Any, metric: Any, t_start: float | None = None) -> float:
    """Distance from (t_P, 0) to the centroid of the area under ``metric`` (Saxena 2010).

    ``metric[i]`` holds M at ``time[i]``; the last point closes the area (rectangle rule on
    [t_i, t_{i+1})). NaN with fewer than 2 points or a zero area.

    >>> round(convergence([0.0, 1.0, 2.0], [2.0, 2.0, 0.0]), 6)  # x_c = 1, y_c = 1
    1.414214
    """
    t = _arr(time, "time")
    m = _arr(metric, "metric")
    ok = np.isfinite(t) & np.isfinite(m)
    t, m = t[ok], m[ok]
    if t.size < 2:
        return float("nan")
    t0 = t[0] if t_start is None else t_start
    dt = np.diff(t)
    mi = m[:-1]
    area = np.sum(dt * mi)
    if area <= 0:
        return float("nan")
    xc = 0.5 * np.sum((t[1:] ** 2 - t[:-1] ** 2) * mi) / area
    yc = 0.5 * np.sum(dt * mi**2) / area
    return float(np.hypot(xc - t0, yc))


def coverage(rul_true: Any, lower: Any, upper: Any) -> float:
    """Share of predictions with lower ≤ r* ≤ upper (NaN if empty).

    A prediction whose bound is NaN issued no interval (a point predictor) and is left out; an
    infinite upper bound (a censored distribution) is an interval that holds every r*.

    >>> coverage([10.0, 20.0, 30.0], [5.0, 25.0, float("nan")], [15.0, float("inf"), 40.0])
    0.5
    """
    rt, lo, hi = _arr(rul_true, "rul_true"), _arr(lower, "lower"), _arr(upper, "upper")
    ok = np.isfinite(rt) & ~np.isnan(lo) & ~np.isnan(hi)
    if not ok.any():
        return float("nan")
    return float(np.mean((lo[ok] <= rt[ok]) & (rt[ok] <= hi[ok])))
