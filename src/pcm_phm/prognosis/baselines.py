"""Baseline RUL predictors: what a prognosis must beat, on the same predictions.

Generic (no product names): each predictor sees a unit's health-indicator observations up to the
prediction time and, where it learns, a training set of run-to-failure units. The PCM fleet
adapter is :mod:`pcm_phm.pcm.baselines`, the recorded-run one :mod:`pcm_phm.records.phme20`.

- **Population life** (:func:`population_rul`): r̂ = max(L̄ − a, 0), L̄ the mean (or median) life
  of the training units and a the unit's age (time since its new element was fitted).
- **Bayesian similarity** (:class:`SimilarityFilter`, :func:`similarity_distributions`): each
  training unit's degradation curve Y_k(u) is a template, run by the unit at a constant speed s
  (u = s·a), log-normal prior on s; the posterior over the pairs (k, s) weighs the Student-t likelihood of the unit's
  observations so far, z_j ~ Y_k(s·a_j) + σ(Y)·t_ν, σ² = σ_a² + (σ_rel·Y)²; the predicted time of
  failure of a pair is t_0 + L_k/s, and the pairs already failed before the prediction time get
  no weight (the unit is known to be running). The RUL distribution is the posterior over pairs
  (Wang, Yu, Siegel & Lee, "A similarity-based prognostics approach for remaining useful life
  estimation of engineered systems", PHM 2008, with time-warped templates).
- **Exponential extrapolation** (:func:`exponential_rul`): the observations so far fitted by
  z(t) = a + b·exp(c·(t − t_p)), b > 0, c > 0 (c on a logarithmic grid, a and b linear least
  squares for each c: variable projection), extrapolated to the failure threshold:
  t_f = t_p + ln((z_fail − a)/b)/c (t_f = t_p if the fit is already above it). No growth gives no
  crossing: the RUL is the horizon. The classical practice for filter clogging (e.g. Eker, Camci
  & Jennions, "Physics-based prognostic modelling of filter clogging phenomena", Mech. Syst.
  Signal Process. 75, 2016).

Every predictor is causal: its RUL at t reads the observations at times ≤ t only.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from pcm_phm.errors import InputError
from pcm_phm.prognosis.rul import RULDistribution
from pcm_phm.prognosis.table_fit import isotonic

FloatArray = NDArray[np.float64]

SIMILARITY_SPEEDS = np.geomspace(0.4, 2.5, 121)
"""Speed grid of the similarity baseline [-] (a factor 2.5 either way of a template's life;
the PHME20 training lives span a factor 1.6, the simulated fleets' a factor 8 around the mean,
covered together with the spread of the templates' own lives)."""


NEGLIGIBLE_WEIGHT = 1e-12
"""Pairs whose posterior weight is below this share of the largest are left out of a similarity
RUL distribution (with 6000 pairs at most 6e-9 of the mass: speed only)."""


def population_rul(lives: Any, age: Any, statistic: str = "mean") -> FloatArray:
    """RUL of the population-life baseline: max(L̄ − age, 0) [time unit].

    ``statistic`` is ``"mean"`` or ``"median"`` of the training ``lives``.

    >>> population_rul([100.0, 200.0, 600.0], [50.0, 400.0]).tolist()
    [250.0, 0.0]
    >>> population_rul([100.0, 200.0, 600.0], [50.0], "median").tolist()
    [150.0]
    """
    life = np.asarray(lives, dtype=float)
    life = life[np.isfinite(life)]
    if life.size == 0:
        raise InputError("lives", list(np.asarray(lives).ravel()), "at least one finite life")
    if statistic not in ("mean", "median"):
        raise InputError("statistic", statistic, "'mean' or 'median'")
    ref = float(np.mean(life) if statistic == "mean" else np.median(life))
    return np.asarray(np.maximum(ref - np.asarray(age, dtype=float), 0.0), dtype=float)


@dataclass(frozen=True)
class CurveTemplates:
    """Degradation curves of training units on a common age grid ``u_m = m·du`` [time unit].

    ``values[k, m]`` is unit k's smoothed, non-decreasing health indicator at age u_m, held at its
    last value past its life; ``lives[k]`` its life [time unit].
    """

    du: float
    values: FloatArray  # (K, M)
    lives: FloatArray  # (K,)

    @property
    def n_templates(self) -> int:
        return int(self.values.shape[0])

    def level(self, k: NDArray[np.intp], u: FloatArray) -> FloatArray:
        """Y_k(u) (linear interpolation on the grid; first value before 0, last past the end)."""
        pos = np.clip(u / self.du, 0.0, self.values.shape[1] - 1.0)
        i = np.minimum(np.floor(pos).astype(np.intp), self.values.shape[1] - 2)
        f = pos - i
        return np.asarray(self.values[k, i] * (1.0 - f) + self.values[k, i + 1] * f)

    @classmethod
    def from_curves(
        cls,
        curves: Sequence[tuple[FloatArray, FloatArray, float]],
        failure: float,
        smooth: int = 9,
    ) -> CurveTemplates:
        """Templates from ``(age, indicator, life)`` of each training unit.

        Each curve is smoothed by a centred moving average over ``smooth`` points, made
        non-decreasing (isotonic regression) and closed by the point (life, ``failure``): the
        indicator reaches the failure threshold at the unit's end of life by definition. The grid
        step is the median step of the curves.
        """
        if not curves:
            raise InputError("curves", [], "at least one training unit's curve")
        steps = [np.median(np.diff(a)) for a, _, _ in curves if len(a) > 1]
        du = float(np.median(steps)) if steps else 1.0
        lives = np.array([float(life) for _, _, life in curves])
        if not (np.isfinite(lives).all() and (lives > 0).all()):
            raise InputError("lives", lives.tolist(), "finite positive lives")
        grid = np.arange(0.0, float(lives.max()) + du, du)
        values = np.empty((len(curves), grid.size + 1))
        for k, (age, hi, life) in enumerate(curves):
            a = np.asarray(age, dtype=float)
            y = np.asarray(hi, dtype=float)
            keep = np.isfinite(a) & np.isfinite(y) & (a < life)
            a, y = a[keep], y[keep]
            if a.size:
                y = isotonic(moving_average(y, smooth))
                y = np.minimum(y, failure)
            a = np.r_[a, life]
            y = np.r_[y, failure]
            values[k, :-1] = np.interp(grid, a, y)
            values[k, -1] = values[k, -2]
        return cls(du=du, values=values, lives=lives)


def moving_average(y: FloatArray, width: int) -> FloatArray:
    """Centred moving average over ``width`` points (shrinking at the ends).

    >>> moving_average(np.array([0.0, 3.0, 6.0, 9.0]), 3).tolist()
    [1.5, 3.0, 6.0, 7.5]
    """
    y = np.asarray(y, dtype=float)
    if width <= 1 or y.size == 0:
        return y.copy()
    c = np.concatenate([[0.0], np.cumsum(y)])
    half = width // 2
    i = np.arange(y.size)
    lo = np.maximum(i - half, 0)
    hi = np.minimum(i + half + 1, y.size)
    return np.asarray((c[hi] - c[lo]) / (hi - lo))


class SimilarityFilter:
    """Bayesian similarity as an online filter over the pairs (template k, speed s).

    The state is one log weight per pair (K·S numbers, bounded whatever the length of the
    record): :meth:`update` adds the Student-t log likelihood of one observation, :meth:`predict`
    gives the RUL distribution at a time (module docstring). Observations must come in time
    order; what :meth:`predict` returns at t depends only on the observations passed before it.

    Parameters
    ----------
    level : callable
        ``level(k, u)``: the predicted observation of template ``k`` at clock ``u`` (arrays of
        the same shape).
    lives : array (K,)
        Each template's life on its own clock [time unit].
    t_start : float
        The unit's start (age 0: a new element) [time unit].
    sigma_a, sigma_rel, nu : float
        Observation noise: scale σ_a + relative part σ_rel (in quadrature), Student-t ν.
    log_speed_mean, log_speed_std : float
        Log-normal prior of the speed s [-].
    horizon : float
        Times of failure later than t + horizon are censored (``inf``).
    """

    def __init__(
        self,
        level: Callable[[NDArray[np.intp], FloatArray], FloatArray],
        lives: FloatArray,
        t_start: float,
        *,
        sigma_a: float,
        sigma_rel: float = 0.0,
        nu: float = 4.0,
        log_speed_mean: float = 0.0,
        log_speed_std: float = 0.3,
        speeds: FloatArray = SIMILARITY_SPEEDS,
        horizon: float = np.inf,
    ) -> None:
        if not (sigma_a > 0 and np.isfinite(sigma_a)):
            raise InputError("sigma_a", sigma_a, "a positive noise scale")
        if not (log_speed_std > 0 and np.isfinite(log_speed_std)):
            raise InputError("log_speed_std", log_speed_std, "a positive spread")
        life = np.asarray(lives, dtype=float)
        self._level = level
        self._k = np.repeat(np.arange(life.size, dtype=np.intp), speeds.size)
        self._speed = np.tile(np.asarray(speeds, dtype=float), life.size)
        self.t_start = float(t_start)
        self.sigma_a, self.sigma_rel, self.nu = float(sigma_a), float(sigma_rel), float(nu)
        self.horizon = float(horizon)
        self.time_of_event = self.t_start + life[self._k] / self._speed
        self.log_weights = -0.5 * ((np.log(self._speed) - log_speed_mean) / log_speed_std) ** 2
        self.last_time = -np.inf

    def update(self, t: float, z: float) -> None:
        """Weigh every pair by the likelihood of the observation ``z`` at time ``t``."""
        if t < self.last_time:
            raise InputError("t", t, f"observations in time order (after {self.last_time})")
        self.last_time = float(t)
        if not np.isfinite(z):
            return
        mean = self._level(self._k, self._speed * (t - self.t_start))
        std = np.sqrt(self.sigma_a**2 + (self.sigma_rel * mean) ** 2)
        r2 = ((z - mean) / std) ** 2
        self.log_weights = self.log_weights - (
            0.5 * (self.nu + 1.0) * np.log1p(r2 / self.nu) + np.log(std)
        )

    def predict(self, t: float) -> RULDistribution:
        """The RUL distribution at ``t``: the posterior over the pairs not yet failed at t (all
        of them when every pair has failed), failures past t + horizon censored."""
        logw = self.log_weights
        alive = self.time_of_event > t
        if alive.any():  # the unit is running at t: the pairs failed before carry no weight
            logw = np.where(alive, logw, -np.inf)
        if not np.isfinite(logw.max()):  # the data ruled out every pair (nothing like them was
            # trained on, e.g. another time scale): no posterior, the surviving pairs alike
            logw = np.where(alive, 0.0, -np.inf) if alive.any() else np.zeros_like(logw)
        w = np.exp(logw - logw.max())
        keep = w > NEGLIGIBLE_WEIGHT  # the pairs the data ruled out (at most K·S·1e-12 of mass)
        event = np.maximum(self.time_of_event[keep], t)
        event = np.where(event - t > self.horizon, np.inf, event)
        return RULDistribution(float(t), event, w[keep])


def similarity_distributions(
    level: Callable[[NDArray[np.intp], FloatArray], FloatArray],
    lives: FloatArray,
    time: Any,
    z: Any,
    t_start: float,
    t_pred: Any,
    **options: Any,
) -> list[RULDistribution]:
    """The similarity baseline's RUL distribution at each of ``t_pred`` (sorted), each from the
    observations ``(time, z)`` (sorted) at times ≤ it: a :class:`SimilarityFilter` (``options``
    are its keyword arguments) fed in time order."""
    return predict_along(SimilarityFilter(level, lives, t_start, **options), time, z, t_pred)


def predict_along(flt: SimilarityFilter, time: Any, z: Any, t_pred: Any) -> list[RULDistribution]:
    """Feed ``flt`` the observations ``(time, z)`` (sorted) in time order and predict at each of
    ``t_pred`` (sorted) from the observations at times ≤ it."""
    t = np.asarray(time, dtype=float)
    obs = np.asarray(z, dtype=float)
    out = []
    j = 0
    for tp in np.atleast_1d(np.asarray(t_pred, dtype=float)):
        while j < t.size and t[j] <= tp:
            flt.update(float(t[j]), float(obs[j]))
            j += 1
        out.append(flt.predict(float(tp)))
    return out


def fit_exponential(
    t: FloatArray, z: FloatArray, t_ref: float, n_grid: int = 160
) -> tuple[float, float, float]:
    """Least-squares ``(a, b, c)`` of ``z ≈ a + b·exp(c·(t − t_ref))`` with b > 0, c > 0.

    ``c`` is searched on ``n_grid`` log-spaced values in [0.01, 50]/span (span = data time
    range). Returns ``(mean(z), 0, 0)`` when no growing fit exists.

    >>> t = np.linspace(0.0, 10.0, 50)
    >>> a, b, c = fit_exponential(t, 1.0 + 2.0 * np.exp(0.3 * (t - 10.0)), 10.0, n_grid=400)
    >>> round(a, 2), round(b, 2), round(c, 2)
    (1.0, 2.0, 0.3)
    """
    t = np.asarray(t, dtype=float)
    z = np.asarray(z, dtype=float)
    span = max(float(t.max() - t.min()), 1e-12)
    cs = np.geomspace(0.01, 50.0, n_grid) / span
    e = np.exp(np.outer(cs, t - t_ref))  # (G, n)
    n = t.size
    se, see = e.sum(axis=1), (e * e).sum(axis=1)
    sz, sez = z.sum(), e @ z
    det = n * see - se**2
    ok = det > 1e-12 * np.maximum(n * see, 1e-300)
    b = np.where(ok, (n * sez - se * sz) / np.where(ok, det, 1.0), 0.0)
    a = (sz - b * se) / n
    resid = ((z[None, :] - a[:, None] - b[:, None] * e) ** 2).sum(axis=1)
    resid = np.where(ok & (b > 0), resid, np.inf)
    i = int(np.argmin(resid))
    growth = b[i] * (1.0 - np.exp(cs[i] * (t.min() - t_ref))) if np.isfinite(resid[i]) else 0.0
    if not growth > 1e-9 * max(float(np.abs(z).max()), 1e-300):  # no (measurable) growth
        return float(z.mean()), 0.0, 0.0
    return float(a[i]), float(b[i]), float(cs[i])


def exponential_rul(
    t: FloatArray, z: FloatArray, t_pred: float, failure: float, horizon: float
) -> float:
    """Baseline RUL at ``t_pred`` from the data ``(t, z)`` with ``t ≤ t_pred`` [time unit].

    Capped at ``horizon``; 0 when the fitted curve is already above ``failure``.
    """
    t = np.asarray(t, dtype=float)
    z = np.asarray(z, dtype=float)
    mask = t <= t_pred
    if mask.sum() < 3:
        return float(horizon)
    a, b, c = fit_exponential(t[mask], z[mask], t_pred)
    if b <= 0 or c <= 0 or failure <= a:
        return float(horizon)
    ratio = (failure - a) / b
    if ratio <= 1.0:
        return 0.0
    return float(min(np.log(ratio) / c, horizon))
