"""Remaining-useful-life distributions as weighted samples.

A prediction made at time t_p gives weighted samples of the time of event (ToE, the time of
failure) {(ToE_i, w_i)}, Σ w_i = 1; the RUL samples are r_i = ToE_i − t_p. Samples that do not
reach the hazard zone within the prediction horizon are censored and carry ToE = +inf.

Weighted statistics (vocabulary as in ProgPy's ``UncertainData``):

- mean  r̄ = Σ w_i r_i (``inf`` if any censored sample has weight),
- percentile q: the inverted weighted CDF, the smallest r_(k) with Σ_{j≤k} w_(j) ≥ q/100
  (samples sorted; for equal weights this is numpy's ``inverted_cdf`` quantile),
- ``prob_in(lo, hi)`` = Σ w_i 1[lo ≤ r_i ≤ hi] (the probability mass used by the α-λ metric).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from functools import cached_property
from typing import Any

import numpy as np
from numpy.typing import NDArray

from pcm_phm.errors import InputError
from pcm_phm.reprs import short_repr

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class RULDistribution:
    """Weighted samples of the time of event predicted at ``t_prediction``.

    Attributes
    ----------
    t_prediction : float
        Time at which the prediction is made [model time unit, e.g. flight hours].
    time_of_event : ndarray (n,)
        Samples of the time of event (ToE) [same unit]; ``inf`` for censored samples.
    weights : ndarray (n,)
        Normalised sample weights [-] (Σ = 1).
    method : str
        ``"first_passage"`` or ``"orchard"``.
    trajectory_times : ndarray (m,), optional
        Times of the saved projections [same unit].
    trajectory_quantiles : ndarray (3, m, n_states), optional
        Weighted 5 %, 50 % and 95 % quantiles of the projected states at ``trajectory_times``.
    """

    __repr__ = short_repr

    t_prediction: float
    time_of_event: FloatArray
    weights: FloatArray
    method: str = "first_passage"
    trajectory_times: FloatArray | None = field(default=None, repr=False)
    trajectory_quantiles: FloatArray | None = field(default=None, repr=False)

    def __post_init__(self) -> None:
        toe = np.asarray(self.time_of_event, dtype=float)
        w = np.asarray(self.weights, dtype=float)
        if toe.ndim != 1 or toe.shape != w.shape or toe.size == 0:
            raise InputError("weights", w.shape, f"a non-empty 1-D array of shape {toe.shape}")
        if np.any(w < 0) or not np.isfinite(w).all() or w.sum() <= 0:
            raise InputError("weights", "negative/non-finite", "finite non-negative weights")
        object.__setattr__(self, "time_of_event", toe)
        object.__setattr__(self, "weights", w / w.sum())

    # --- samples -----------------------------------------------------------------------------
    @property
    def samples(self) -> FloatArray:
        """RUL samples r_i = ToE_i − t_prediction [time unit]."""
        return self.time_of_event - self.t_prediction

    @cached_property
    def _sorted(self) -> tuple[FloatArray, FloatArray]:
        """(RUL samples sorted (stable), their cumulative weights), computed once: what
        :meth:`percentile` and :meth:`cdf` read (the instance is immutable)."""
        s = self.samples
        order = np.argsort(s, kind="stable")
        return s[order], np.cumsum(self.weights[order])

    @property
    def censored_fraction(self) -> float:
        """Probability mass of samples that did not fail within the horizon [-]."""
        return float(self.weights[~np.isfinite(self.time_of_event)].sum())

    # --- statistics of the RUL ---------------------------------------------------------------
    @property
    def mean(self) -> float:
        """Weighted mean RUL [time unit] (``inf`` if censored mass > 0)."""
        if self.censored_fraction > 0:
            return float("inf")
        return float(np.dot(self.weights, self.samples))

    @property
    def std(self) -> float:
        """Weighted standard deviation of the RUL [time unit] (``inf`` if censored mass > 0)."""
        if self.censored_fraction > 0:
            return float("inf")
        m = self.mean
        return float(np.sqrt(np.dot(self.weights, (self.samples - m) ** 2)))

    @property
    def median(self) -> float:
        """Weighted median RUL [time unit]."""
        return self.percentile(50.0)

    def percentile(self, q: Any) -> Any:
        """Weighted percentile(s) ``q`` in [0, 100] of the RUL (inverted weighted CDF)."""
        qa = np.asarray(q, dtype=float)
        if np.any((qa < 0) | (qa > 100)) or not np.isfinite(qa).all():
            raise InputError("q", q, "percentiles in [0, 100]")
        s, cw = self._sorted
        return _quantile_sorted(s, cw, qa / 100.0)

    def cdf(self, r: Any) -> Any:
        """P(RUL ≤ r) for scalar or array ``r`` [time unit]."""
        s, cw = self._sorted
        k = np.searchsorted(s, np.asarray(r, dtype=float), side="right")
        out = np.where(k > 0, cw[np.maximum(k - 1, 0)], 0.0)
        return float(out) if np.ndim(out) == 0 else out

    def prob_in(self, lo: float, hi: float) -> float:
        """Probability mass [-] of the RUL in [lo, hi]."""
        s = self.samples
        return float(self.weights[(s >= lo) & (s <= hi)].sum())

    def spread(self, factor: float) -> RULDistribution:
        """The distribution with every finite RUL sample's distance from the median scaled by
        ``factor`` (> 0): r' = m + factor (r − m). The median, the weights and the censored
        samples stay; each percentile q moves to m + factor (q − m) exactly (the map is
        monotone). ``factor`` < 1 narrows intervals that are too wide (a calibration of their
        width, :data:`pcm_phm.pipeline.config.RUL_SPREAD`); RUL samples ≥ 0 stay ≥ 0. Itself at
        1, or when the median is censored."""
        if not isinstance(factor, int | float) or not math.isfinite(factor) or factor <= 0:
            raise InputError("factor", factor, "a finite spread factor > 0")
        m = float(self.median)
        if factor == 1.0 or not math.isfinite(m):
            return self
        r = self.samples
        finite = np.isfinite(r)
        toe = self.time_of_event.copy()
        toe[finite] = self.t_prediction + m + factor * (r[finite] - m)
        return RULDistribution(self.t_prediction, toe, self.weights, self.method)

    @classmethod
    def mixture(cls, parts: Sequence[RULDistribution], weights: Sequence[float]) -> RULDistribution:
        """The linear pool Σ_j w_j·p_j of distributions predicted at the same time: every part's
        samples, each weighted by its own weight times its part's ``weights[j]`` (normalised).
        The saved projections are those of the first part that has them (a particle filter's;
        a similarity posterior projects no state).

        >>> a = RULDistribution(10.0, np.array([20.0, 30.0]), np.array([0.5, 0.5]))
        >>> b = RULDistribution(10.0, np.array([50.0]), np.array([1.0]))
        >>> m = RULDistribution.mixture([a, b], [0.5, 0.5])
        >>> m.median, round(m.prob_in(35.0, 45.0), 3)
        (20.0, 0.5)
        """
        w = np.asarray(weights, dtype=float)
        if len(parts) == 0 or w.shape != (len(parts),) or np.any(w < 0) or w.sum() <= 0:
            raise InputError("weights", list(w), "one non-negative weight per part, not all 0")
        t = parts[0].t_prediction
        if any(abs(p.t_prediction - t) > 1e-9 * max(abs(t), 1.0) for p in parts):
            raise InputError(
                "parts", [p.t_prediction for p in parts], "distributions predicted at one time"
            )
        keep = [i for i in range(len(parts)) if w[i] > 0]
        toe = np.concatenate([parts[i].time_of_event for i in keep])
        ws = np.concatenate([parts[i].weights * (w[i] / w.sum()) for i in keep])
        shown = next((p for p in parts if p.trajectory_quantiles is not None), None)
        return cls(
            t, toe, ws, method=parts[keep[0]].method,
            trajectory_times=shown.trajectory_times if shown is not None else None,
            trajectory_quantiles=shown.trajectory_quantiles if shown is not None else None,
        )  # fmt: skip

    def to_pandas(self) -> Any:
        """The samples as a DataFrame (``time_of_event``, ``rul``, ``weight``)."""
        # lazy: pandas (about 0.4 s) only for the table
        import pandas as pd

        return pd.DataFrame(
            {"time_of_event": self.time_of_event, "rul": self.samples, "weight": self.weights}
        )


def weighted_quantile(values: FloatArray, weights: FloatArray, p: Any) -> Any:
    """Inverted-CDF weighted quantile(s) ``p`` in [0, 1] of ``values`` with ``weights``.

    Returns the smallest sorted value v_(k) with Σ_{j≤k} w_(j) ≥ p·Σw (``p = 0`` gives the minimum).

    >>> float(weighted_quantile(np.array([3.0, 1.0, 2.0]), np.ones(3), 0.5))
    2.0
    >>> float(weighted_quantile(np.array([1.0, 2.0]), np.array([0.8, 0.2]), 0.5))
    1.0
    """
    v = np.asarray(values, dtype=float)
    w = np.asarray(weights, dtype=float)
    order = np.argsort(v, kind="stable")
    return _quantile_sorted(v[order], np.cumsum(w[order]), p)


def _quantile_sorted(v: FloatArray, cw: FloatArray, p: Any) -> Any:
    """:func:`weighted_quantile` of sorted values ``v`` with cumulative weights ``cw``."""
    pa = np.asarray(p, dtype=float)
    k = np.searchsorted(cw, pa * cw[-1] * (1 - 1e-12), side="left")
    out = v[np.minimum(k, v.size - 1)]
    return float(out) if np.ndim(out) == 0 else out


def weighted_quantile_columns(values: FloatArray, weights: FloatArray, p: Any) -> FloatArray:
    """:func:`weighted_quantile` of every column of ``values``, one sort for all of them.

    ``values`` (n, ...) are n samples of several variables [any unit], ``weights`` (n,) finite
    and non-negative [-], ``p`` (k,) in [0, 1]; returns shape (k, ...), entry [j, c] equal to
    ``weighted_quantile(values[:, c], weights, p[j])`` (the same sort, sums and selection).

    >>> weighted_quantile_columns(np.array([[3.0, 0.0], [1.0, 2.0], [2.0, 1.0]]), np.ones(3),
    ...                           np.array([0.5])).tolist()
    [[2.0, 1.0]]
    """
    v = np.asarray(values, dtype=float)
    w = np.asarray(weights, dtype=float)
    pa = np.atleast_1d(np.asarray(p, dtype=float))
    order = np.argsort(v, axis=0, kind="stable")
    cw = np.cumsum(w[order], axis=0)  # running sums down each column, as a 1-D cumsum
    target = pa.reshape(-1, *(1,) * v.ndim) * cw[-1] * (1 - 1e-12)  # (k, 1, ...)
    # first index with cw ≥ target (searchsorted "left": cw does not decrease, w ≥ 0)
    k = np.minimum(np.sum(cw < target, axis=1), v.shape[0] - 1)
    v_sorted = np.take_along_axis(v, order, axis=0)
    return np.take_along_axis(v_sorted[None], k[:, None], axis=1)[:, 0]
