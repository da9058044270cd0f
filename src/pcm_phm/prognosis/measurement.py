"""Measurement model: a feature's mean and spread versus degradation, with operating-condition inputs.

Measurement table (from the feature-selection database)
    :class:`MeasurementModel` — feature mean μ(d) and spread σ(d) per degradation level, μ made
    monotone by isotonic regression (pool-adjacent-violators) in the direction of its trend, both
    interpolated linearly in d (μ extrapolated linearly beyond the table, σ held). Likelihood of the
    mean z̄ of m records taken at one time:

        z̄ | d ~ N(μ(d), σ(d)²·(ρ + (1−ρ)/m)),

    with ρ the correlation between records of one snapshot (ρ = 1, the conservative default, treats
    them as one measurement; ``fit(groups=...)`` estimates ρ as an intra-class correlation).
    ``fit`` also looks for a bound L with σ(d) = c·|L − μ(d)| (weighted least squares of σ on μ,
    kept when c > 0 and R² ≥ 0.8): the feature's value at complete blocking (``limit``).

Operating condition as an input
    :class:`CovariateAdjustment` — at fixed degradation the feature also moves with the operating
    condition. With observed covariates c of each record (sensor readings only) and terms g_j(c)
    (``linear`` c, ``log`` ln c, ``log_sq`` (ln c)²), the transformed feature y = ln|L − z| (or z
    without a bound) is fitted on the feature-selection database as

        y_r = a_k(r) + Σ_j β_j·(g_j(c_r) − ḡ_j) + e_r      (level fixed effects a_k, common β),

    by least squares on the within-level deviations, and the table μ(d), σ(d) is fitted at the
    reference condition ḡ. A model that uses the table takes the covariates as its inputs u and
    compares each record with the prediction at its own condition: y' = y − Σ β_j (g_j(c) − ḡ_j)
    is the record at the reference condition (:meth:`MeasurementModel.adjust`), and the predicted
    record at c is the reference prediction moved by the same shift (:meth:`MeasurementModel.at_condition`).
    β and ḡ come from the feature-selection database; c are sensor readings (no truth involved).
    Which columns are covariates is the caller's choice (the PCM's: :mod:`pcm_phm.pcm`).
    :class:`RecordConditions` are such inputs with their records' shifts computed beforehand, for
    a whole history at once (a record's shift reads its own covariates only).

References: Barlow et al., "Statistical inference under order restrictions", 1972
(pool-adjacent-violators).
"""

from __future__ import annotations

import json
import os
import warnings
from collections.abc import Sequence
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path
from typing import Any

import numpy as np

from pcm_phm.errors import InputError
from pcm_phm.io import write_text_atomic
from pcm_phm.prognosis.covariates import (
    COVARIATE_TRANSFORMS,
    CovariateAdjustment,
    RecordConditions,
    _column,
)
from pcm_phm.prognosis.table_fit import (
    FloatArray,
    _fit_limit,
    _interp_extrap,
    _intraclass_correlation,
    isotonic,
)

__all__ = [
    "COVARIATE_TRANSFORMS",
    "MIN_ADJUSTED_SPAN",
    "CovariateAdjustment",
    "FloatArray",
    "MeasurementModel",
    "RecordConditions",
    "isotonic",
]


MIN_ADJUSTED_SPAN = 0.5
"""Least share of a feature's new-to-end change a covariate-adjusted table must keep [-], else
:meth:`MeasurementModel.fit` falls back to the table without covariates (with a warning). On
the study's feature-selection databases (conditions or monitor mix) the adjusted tables keep
0.97-1.00 of it; a quick database of 12 simulations a level, mostly ground runs over 0-90 degC,
left F_AS 0.00 (its ln-flow terms, fitted on a near-idle condition, extrapolate wildly)."""


@dataclass(frozen=True)
class MeasurementModel:
    """Feature mean and spread versus degradation, tabulated per level (see the module docstring).

    Attributes
    ----------
    degradation : ndarray (k,)
        Degradation levels d = φ/φ_crit [-], strictly increasing.
    mean, std : ndarray (k,)
        Monotone feature mean and its standard deviation at each level [feature unit].
    feature : str
        Name of the feature.
    window_correlation : float
        ρ in [0, 1], correlation of records taken at one time (1 = conservative).
    limit : float or None
        Bound L of the feature where its spread vanishes (multiplicative noise), or ``None``.
    covariates : CovariateAdjustment or None
        Correction of each record for its operating condition (:meth:`adjust`); the table holds
        adjusted values. ``None``: records are used as they are.
    """

    degradation: FloatArray
    mean: FloatArray
    std: FloatArray
    feature: str = ""
    window_correlation: float = 1.0
    limit: float | None = None
    covariates: CovariateAdjustment | None = None

    def __post_init__(self) -> None:
        d = np.asarray(self.degradation, dtype=float)
        m = np.asarray(self.mean, dtype=float)
        s = np.asarray(self.std, dtype=float)
        if d.ndim != 1 or d.size < 2 or m.shape != d.shape or s.shape != d.shape:
            raise InputError("degradation", d.shape, "at least 2 levels with matching mean/std")
        if np.any(np.diff(d) <= 0):
            raise InputError("degradation", d.tolist(), "strictly increasing levels")
        if np.any(s <= 0) or not (np.isfinite(m).all() and np.isfinite(s).all()):
            raise InputError("std", s.tolist(), "finite positive spreads and finite means")
        if not 0.0 <= self.window_correlation <= 1.0:
            raise InputError("window_correlation", self.window_correlation, "a number in [0, 1]")
        object.__setattr__(self, "degradation", d)
        object.__setattr__(self, "mean", m)
        object.__setattr__(self, "std", s)
        if self.limit is not None:
            lim = float(self.limit)
            if not np.isfinite(lim) or np.any((lim - m) * np.sign(m[-1] - m[0]) < 0):
                raise InputError("limit", self.limit, "a finite bound beyond every level mean")

    # --- tables derived once (cached on first use; the instance is immutable) ------------------
    @cached_property
    def mean_table(self) -> tuple[FloatArray, FloatArray]:
        """(d, μ) extended far out along the end slopes: one ``np.interp`` extrapolates linearly."""
        d, m = self.degradation, self.mean
        far = 1e3 * (d[-1] - d[0])
        lo_slope = (m[1] - m[0]) / (d[1] - d[0])
        hi_slope = (m[-1] - m[-2]) / (d[-1] - d[-2])
        xp = np.concatenate([[d[0] - far], d, [d[-1] + far]])
        fp = np.concatenate([[m[0] - lo_slope * far], m, [m[-1] + hi_slope * far]])
        return xp, fp

    @cached_property
    def relative_std(self) -> FloatArray:
        """r(d) = σ(d)/|L − μ(d)| at each level [-] (ones without a bound); levels whose gap is
        below 2 % of the new-filter gap take the value interpolated from the others."""
        if self.limit is None:
            return np.ones_like(self.std)
        gap = np.abs(float(self.limit) - self.mean)
        ok = gap > 0.02 * gap[0]
        rel = np.where(ok, self.std / np.where(ok, gap, 1.0), np.nan)
        last = np.flatnonzero(ok)
        if not last.size:
            return np.full(self.degradation.size, 1.0)
        return np.asarray(np.interp(np.arange(self.degradation.size), last, rel[last]))

    @property
    def gap_floor(self) -> float:
        """Smallest |L − z| used in logarithms: 10⁻³ of the new-filter gap (1 without a bound)."""
        return 1.0 if self.limit is None else 1e-3 * abs(float(self.limit) - float(self.mean[0]))

    @classmethod
    def fit(
        cls,
        levels_degradation: Any,
        feature_values: Any,
        feature: str = "",
        groups: Any = None,
        decimals: int = 9,
        covariates: Any = None,
        covariate_terms: Sequence[tuple[str, str]] = (),
    ) -> MeasurementModel:
        """Fit the table from per-record degradation levels and feature values.

        Parameters
        ----------
        levels_degradation : array (N,)
            Degradation d of each record (records share a few discrete levels) [-].
        feature_values : array (N,)
            The feature of each record [feature unit]; non-finite rows are dropped.
        feature : str
            Feature name, kept in the JSON.
        groups : array (N,), optional
            Simulation id of each record; if given, ρ is estimated as the intra-class correlation
            of records of one simulation, averaged over levels.
        decimals : int
            Levels are grouped after rounding to this many decimals.
        covariates : DataFrame or mapping of arrays (N,), optional
            The records' covariate columns (sensor readings); if given, a
            :class:`CovariateAdjustment` with ``covariate_terms`` is fitted first and the table is
            fitted on the adjusted values (module docstring).
        covariate_terms : sequence of (transform, column)
            Terms of the adjustment (needed with ``covariates``; the PCM's are
            :data:`pcm_phm.pcm.COVARIATE_TERMS`).
        """
        d = np.asarray(levels_degradation, dtype=float)
        z = np.asarray(feature_values, dtype=float)
        if d.shape != z.shape or d.ndim != 1:
            raise InputError("feature_values", z.shape, f"a 1-D array of shape {d.shape}")
        ok = np.isfinite(d) & np.isfinite(z)
        cov_data: Any = None
        if covariates is not None:
            if not covariate_terms:
                raise InputError(
                    "covariate_terms", (), "the (transform, column) terms of the covariates"
                )
            x = CovariateAdjustment.design(covariates, covariate_terms)
            if x.shape[0] != d.size:
                raise InputError("covariates", x.shape[0], f"{d.size} records")
            cov_data = {
                c: _column(covariates, c)[ok] for c in dict.fromkeys(c for _, c in covariate_terms)
            }
        d, z = np.round(d[ok], decimals), z[ok]
        g = None if groups is None else np.asarray(groups)[ok]
        plain = cls._fit_table(d, z, feature, g)
        if cov_data is None:
            return plain
        lim = plain.limit
        levels, inv = np.unique(d, return_inverse=True)
        if lim is not None:
            gap = np.abs(lim - z)
            gap0 = abs(lim - plain.mean[0])
            with np.errstate(divide="ignore"):
                y = np.where(gap > 0.02 * gap0, np.log(np.maximum(gap, 1e-300)), np.nan)
        else:
            y = z
        adj = CovariateAdjustment.fit(y, inv, cov_data, covariate_terms, log_space=lim is not None)
        z_adj = cls._apply(z, adj, cov_data, lim, plain.increasing)
        # the adjusted table keeps the raw records' direction (an adjustment that flipped it,
        # e.g. on a few records far from the reference condition, must not reverse the feature)
        model = cls._fit_table(d, z_adj, feature, g, lim, adj, plain.increasing)
        span, span_plain = np.ptp(model.mean), np.ptp(plain.mean)
        if not span >= MIN_ADJUSTED_SPAN * span_plain:
            warnings.warn(
                f"measurement model of {feature}: the covariate adjustment leaves "
                f"{span / span_plain if span_plain else 0.0:.2f} of the table's new-to-end "
                f"change ({d.size} records); fitted without covariates",
                stacklevel=2,
            )
            return plain
        return model

    @classmethod
    def _fit_table(
        cls,
        d: FloatArray,
        z: FloatArray,
        feature: str,
        g: Any,
        limit: float | None | str = "fit",
        covariates: CovariateAdjustment | None = None,
        increasing: bool | None = None,
    ) -> MeasurementModel:
        levels, inv, counts = np.unique(d, return_inverse=True, return_counts=True)
        if levels.size < 2:
            raise InputError("levels_degradation", levels.tolist(), "at least 2 distinct levels")
        sums = np.bincount(inv, weights=z)
        means = sums / counts
        var = np.bincount(inv, weights=(z - means[inv]) ** 2) / np.maximum(counts - 1, 1)
        std = np.sqrt(var)
        scale = float(np.nanmax(np.abs(means))) or 1.0
        floor = max(
            1e-12 * scale, 1e-3 * float(np.median(std[std > 0])) if np.any(std > 0) else 1e-12
        )
        std = np.maximum(std, floor)
        if increasing is None:  # the direction from the data (a weighted straight line)
            increasing = bool(np.polyfit(levels, means, 1, w=np.sqrt(counts))[0] >= 0)
        mono = isotonic(means, counts.astype(float), increasing=increasing)
        rho = 1.0
        if g is not None:
            rho = _intraclass_correlation(inv, g, z)
        lim = _fit_limit(mono, std, counts) if limit == "fit" else limit
        assert lim is None or isinstance(lim, float)
        return cls(levels, mono, std, feature, rho, lim, covariates)

    @staticmethod
    def _apply(
        z: FloatArray,
        adj: CovariateAdjustment,
        data: Any,
        limit: float | None,
        increasing: bool,
    ) -> FloatArray:
        shift = adj.shift(data)
        if limit is None:
            return np.asarray(z - shift)
        sign = 1.0 if increasing else -1.0
        gap = np.abs(limit - z)
        return np.asarray(limit - sign * gap * np.exp(-shift))

    def adjust(self, feature_values: Any, covariates: Any) -> FloatArray:
        """Feature values brought to the reference operating condition (module docstring).

        ``covariates`` holds the records' covariate columns (DataFrame or mapping); returns the
        values unchanged when the model has no :class:`CovariateAdjustment`.
        """
        z = np.asarray(feature_values, dtype=float)
        if self.covariates is None:
            return z
        return self._apply(z, self.covariates, covariates, self.limit, self.increasing)

    def condition_shift(self, covariates: Any) -> FloatArray:
        """Σ β_j (g_j(c) − ḡ_j) of each record [unit of y], 0 without covariates (module docstring)."""
        if self.covariates is None or covariates is None:
            return np.zeros(1)
        return self.covariates.shift(covariates)

    def at_condition(self, z_reference: Any, covariates: Any) -> FloatArray:
        """Predicted feature values at each record's condition from values at the reference
        condition (the inverse of :meth:`adjust`): z = L ∓ |L − z_ref|·e^{shift} or z_ref + shift.
        ``z_reference`` (n,) and the records' shifts broadcast to (n, m); returns the mean over
        the m records, shape (n,)."""
        z = np.asarray(z_reference, dtype=float)
        shift = self.condition_shift(covariates)
        if self.limit is None:
            return np.asarray(z + float(np.mean(shift)))
        sign = 1.0 if self.increasing else -1.0
        gap = np.abs(self.limit - z)
        return np.asarray(self.limit - sign * gap * float(np.mean(np.exp(shift))))

    # --- evaluation --------------------------------------------------------------------------
    @property
    def increasing(self) -> bool:
        """Whether the feature mean grows with degradation."""
        return bool(self.mean[-1] >= self.mean[0])

    def mean_at(self, d: Any) -> FloatArray:
        """μ(d) [feature unit], linear inside the table, linearly extrapolated outside."""
        xp, fp = self.mean_table
        return np.asarray(np.interp(d, xp, fp))

    def std_at(self, d: Any) -> FloatArray:
        """σ(d) [feature unit], linear inside the table, held constant outside."""
        return np.asarray(np.interp(d, self.degradation, self.std))

    def effective_std(self, d: Any, m: int) -> FloatArray:
        """Spread of the mean of ``m`` records: σ(d)·√(ρ + (1−ρ)/m)."""
        rho = self.window_correlation
        sd = self.std_at(d)
        return sd if m <= 1 or rho == 1.0 else sd * np.sqrt(rho + (1.0 - rho) / m)

    def log_likelihood(self, d: Any, z: Any) -> FloatArray:
        """Gaussian log p(z | d) for each degradation value (``z`` scalar or the records of one time)."""
        za = np.atleast_1d(np.asarray(z, dtype=float))
        zbar = float(np.mean(za))
        sd = self.effective_std(d, za.size)
        r = (zbar - self.mean_at(d)) / sd
        return -0.5 * r * r - np.log(sd) - 0.5 * np.log(2 * np.pi)

    def invert(self, z: Any) -> FloatArray:
        """Degradation whose mean feature equals ``z`` (approximate inverse of μ, for priors)."""
        m = self.mean if self.increasing else -self.mean
        za = np.asarray(z, dtype=float) if self.increasing else -np.asarray(z, dtype=float)
        mu, idx = np.unique(m, return_index=True)
        return _interp_extrap(za, mu, self.degradation[idx])

    # --- JSON --------------------------------------------------------------------------------
    def to_dict(self) -> dict[str, Any]:
        """A JSON-ready dictionary."""
        return {
            "kind": "pcm_phm.MeasurementModel",
            "feature": self.feature,
            "degradation": self.degradation.tolist(),
            "mean": self.mean.tolist(),
            "std": self.std.tolist(),
            "window_correlation": float(self.window_correlation),
            "limit": None if self.limit is None else float(self.limit),
            "covariates": None if self.covariates is None else self.covariates.to_dict(),
        }

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> MeasurementModel:
        """Inverse of :meth:`to_dict`."""
        try:
            return cls(
                np.asarray(data["degradation"], float),
                np.asarray(data["mean"], float),
                np.asarray(data["std"], float),
                str(data.get("feature", "")),
                float(data.get("window_correlation", 1.0)),
                None if data.get("limit") is None else float(data["limit"]),
                None
                if data.get("covariates") is None
                else CovariateAdjustment.from_dict(data["covariates"]),
            )
        except KeyError as exc:
            raise InputError(
                "measurement_model", f"missing {exc}", "degradation/mean/std"
            ) from None

    def save(self, path: str | os.PathLike[str]) -> None:
        """Write the model as JSON (atomically)."""
        write_text_atomic(path, json.dumps(self.to_dict(), indent=2))

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> MeasurementModel:
        """Read a model written by :meth:`save`."""
        try:
            data = json.loads(Path(path).read_text())
        except (OSError, json.JSONDecodeError) as exc:
            raise InputError(
                "measurement_model", str(path), f"a readable JSON file ({exc})"
            ) from None
        return cls.from_dict(data)
