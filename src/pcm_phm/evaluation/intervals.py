"""Intervals for reported figures: bootstrap over units and exact binomial bounds.

- :func:`bootstrap_ci` — percentile bootstrap of a statistic over independent units (histories,
  runs): the units are drawn with replacement ``n_boot`` times from a seeded generator and the
  statistic is recomputed on each resample; the interval is the (1 − level)/2 and (1 + level)/2
  quantiles of those values (Efron & Tibshirani, *An Introduction to the Bootstrap*, 1993, §13).
  Units are the resampling blocks, so predictions of one history stay together (their errors
  are correlated).
- :func:`clopper_pearson` — the exact (Clopper & Pearson 1934) interval of a binomial
  proportion k/n from the beta quantiles; :func:`clopper_pearson_upper` the one-sided upper
  bound (with k = 0: 1 − (1 − level)^(1/n), so 59 units with no alarm bound the rate by 4.95 %
  at 95 %).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
from scipy import stats

from pcm_phm.errors import InputError

DEFAULT_N_BOOT = 2000
"""Bootstrap resamples: the Monte-Carlo error of a 95 % percentile bound is then ≈ 1-2 % of the
interval's width (Efron & Tibshirani 1993, §19)."""


def _check_level(level: float) -> None:
    if not 0.0 < level < 1.0:
        raise InputError("level", level, "a confidence level in (0, 1)")


def bootstrap_ci(
    units: Sequence[Any] | np.ndarray,
    statistic: Callable[[Sequence[Any]], float] | None = None,
    *,
    n_boot: int = DEFAULT_N_BOOT,
    level: float = 0.95,
    seed: int | np.random.Generator = 0,
) -> tuple[float, float]:
    """Percentile-bootstrap interval of ``statistic`` over ``units``.

    Parameters
    ----------
    units : sequence
        The independent units: numbers (then the default statistic is their NaN-ignoring mean)
        or any objects that ``statistic`` understands (e.g. per-history tables).
    statistic : callable, optional
        Maps a list of units (a resample) to a number; NaN results are dropped.
    n_boot : int
        Number of resamples.
    level : float
        Two-sided confidence level.
    seed : int or Generator
        Seed of the resampling (same seed, same interval).

    Returns
    -------
    (lo, hi) : floats; (NaN, NaN) with no unit or no finite resample.

    >>> lo, hi = bootstrap_ci([0.8, 0.9, 1.0, 0.85, 0.95], seed=1)
    >>> 0.8 <= lo < 0.9 < hi <= 1.0
    True
    """
    _check_level(level)
    if int(n_boot) != n_boot or n_boot < 10:
        raise InputError("n_boot", n_boot, "an integer >= 10")
    items = list(units)
    n = len(items)
    if n == 0:
        return float("nan"), float("nan")
    rng = seed if isinstance(seed, np.random.Generator) else np.random.default_rng(seed)
    idx = rng.integers(0, n, size=(int(n_boot), n))
    if statistic is None:
        x = np.asarray(items, dtype=float)
        with np.errstate(invalid="ignore"):
            good = np.isfinite(x)
            sums = np.where(good, x, 0.0)[idx].sum(axis=1)
            counts = good[idx].sum(axis=1)
            vals = np.where(counts > 0, sums / np.maximum(counts, 1), np.nan)
    else:
        vals = np.array([statistic([items[i] for i in row]) for row in idx], dtype=float)
    vals = vals[np.isfinite(vals)]
    if vals.size == 0:
        return float("nan"), float("nan")
    a = (1.0 - level) / 2.0
    lo, hi = np.quantile(vals, [a, 1.0 - a])
    return float(lo), float(hi)


def clopper_pearson(k: int, n: int, level: float = 0.95) -> tuple[float, float]:
    """Exact two-sided interval of a binomial proportion k/n (NaN, NaN for n = 0).

    >>> lo, hi = clopper_pearson(0, 59)
    >>> lo, round(hi, 4)
    (0.0, 0.0606)
    """
    _check_level(level)
    k, n = int(k), int(n)
    if n < 0 or not 0 <= k <= max(n, 0):
        raise InputError("k/n", (k, n), "0 <= k <= n")
    if n == 0:
        return float("nan"), float("nan")
    a = (1.0 - level) / 2.0
    lo = 0.0 if k == 0 else float(stats.beta.ppf(a, k, n - k + 1))
    hi = 1.0 if k == n else float(stats.beta.ppf(1.0 - a, k + 1, n - k))
    return lo, hi


def clopper_pearson_upper(k: int, n: int, level: float = 0.95) -> float:
    """One-sided exact upper confidence bound of a binomial proportion k/n (NaN for n = 0).

    >>> round(clopper_pearson_upper(0, 59), 4)
    0.0495
    """
    _check_level(level)
    k, n = int(k), int(n)
    if n < 0 or not 0 <= k <= max(n, 0):
        raise InputError("k/n", (k, n), "0 <= k <= n")
    if n == 0:
        return float("nan")
    return 1.0 if k == n else float(stats.beta.ppf(level, k + 1, n - k))


def units_for_upper_bound(bound: float, level: float = 0.95) -> int:
    """Smallest number of units with no event whose one-sided upper bound is ≤ ``bound``.

    >>> units_for_upper_bound(0.05)
    59
    """
    _check_level(level)
    if not 0.0 < bound < 1.0:
        raise InputError("bound", bound, "a proportion in (0, 1)")
    return int(np.ceil(np.log(1.0 - level) / np.log(1.0 - bound)))
