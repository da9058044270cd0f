"""The operating condition as an input of a measurement model: :class:`CovariateAdjustment`, the
feature's linear correction for observed covariates (level fixed effects), and
:class:`RecordConditions`, a time's covariate columns with their shifts computed beforehand
(the model: :mod:`pcm_phm.prognosis.measurement`).
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from pcm_phm.errors import InputError
from pcm_phm.prognosis.table_fit import FloatArray

COVARIATE_TRANSFORMS = ("linear", "log", "log_sq")


def _column(data: Any, name: str) -> FloatArray:
    try:
        col = data[name]
    except (KeyError, IndexError, TypeError, ValueError):
        raise InputError(
            "covariates", f"no column '{name}'", "a table with the covariate columns"
        ) from None
    return np.asarray(col, dtype=float)


@dataclass(frozen=True)
class CovariateAdjustment:
    """Linear correction of the (transformed) feature for observed covariates (module docstring).

    Attributes
    ----------
    terms : tuple of (transform, column)
        ``transform`` in ``linear`` (c), ``log`` (ln c), ``log_sq`` ((ln c)²); ``column`` a record
        column in SI units (e.g. ``q_actuators_lvdt_m3s`` [m^3/s], ``t_oil_c`` [degC]).
    coefficients : ndarray (p,)
        β_j [unit of y per unit of g_j].
    centres : ndarray (p,)
        Reference values ḡ_j of the terms (their mean over the fitted records).
    log_space : bool
        Whether y = ln|L − z| (a bounded feature) or y = z.
    """

    terms: tuple[tuple[str, str], ...]
    coefficients: FloatArray
    centres: FloatArray
    log_space: bool = True

    def __post_init__(self) -> None:
        terms = tuple((str(t), str(c)) for t, c in self.terms)
        bad = [t for t, _ in terms if t not in COVARIATE_TRANSFORMS]
        if bad or not terms:
            raise InputError(
                "covariate_terms", bad or terms, f"transforms in {COVARIATE_TRANSFORMS}"
            )
        beta = np.asarray(self.coefficients, dtype=float)
        centres = np.asarray(self.centres, dtype=float)
        if beta.shape != (len(terms),) or centres.shape != (len(terms),):
            raise InputError("coefficients", beta.shape, f"{len(terms)} coefficients and centres")
        if not (np.isfinite(beta).all() and np.isfinite(centres).all()):
            raise InputError("coefficients", beta.tolist(), "finite coefficients and centres")
        object.__setattr__(self, "terms", terms)
        object.__setattr__(self, "coefficients", beta)
        object.__setattr__(self, "centres", centres)

    @property
    def columns(self) -> tuple[str, ...]:
        """Record columns read by the adjustment (each once)."""
        return tuple(dict.fromkeys(c for _, c in self.terms))

    @staticmethod
    def design(data: Any, terms: Sequence[tuple[str, str]]) -> FloatArray:
        """Term matrix g_j(c) of the records in ``data`` (mapping or DataFrame), shape (N, p).

        Non-positive values under a logarithm give NaN (the record is then left unadjusted)."""
        cols = []
        for transform, name in terms:
            c = _column(data, name)
            if transform == "linear":
                cols.append(c)
                continue
            with np.errstate(divide="ignore", invalid="ignore"):
                lc = np.where(c > 0, np.log(np.where(c > 0, c, 1.0)), np.nan)
            cols.append(lc if transform == "log" else lc * lc)
        return np.column_stack(cols) if cols else np.empty((0, 0))

    def shift(self, data: Any) -> FloatArray:
        """Σ β_j (g_j(c) − ḡ_j) of each record [unit of y]; 0 where a term is not finite.

        For :class:`RecordConditions` made with this adjustment, the shifts they carry (computed
        beforehand, the same numbers) are returned as they are (read-only)."""
        if isinstance(data, RecordConditions) and data.adjustment is self:
            return data.shift
        x = self.design(data, self.terms) - self.centres
        out = x @ self.coefficients
        return np.where(np.isfinite(out), out, 0.0)

    def shifts(self, data: Any, cuts: Any) -> list[FloatArray]:
        """:meth:`shift` of each part of the records of ``data`` cut before the indices ``cuts``
        (as ``np.split``) [unit of y]: the terms of all records in one call (elementwise), the
        sum over the terms part by part, so each part gets the numbers one :meth:`shift` call on
        its own records gives, bit for bit (a matrix-vector product may sum one record's terms
        in another order than several records')."""
        x = self.design(data, self.terms) - self.centres
        out: list[FloatArray] = []
        for part in np.split(x, cuts):
            s = part.copy() @ self.coefficients  # a fresh (m, p) array, as in shift()
            out.append(np.where(np.isfinite(s), s, 0.0))
        return out

    @classmethod
    def fit(
        cls,
        y: Any,
        level_index: Any,
        data: Any,
        terms: Sequence[tuple[str, str]],
        log_space: bool = True,
    ) -> CovariateAdjustment:
        """Least squares of y on the terms with level fixed effects (within-level deviations)."""
        y = np.asarray(y, dtype=float)
        lev = np.asarray(level_index)
        x = cls.design(data, terms)
        ok = np.isfinite(y) & np.isfinite(x).all(axis=1)
        if ok.sum() <= x.shape[1] + 2:
            raise InputError("covariates", int(ok.sum()), "enough records with finite covariates")
        y, x, lev = y[ok], x[ok], lev[ok]
        _, inv, counts = np.unique(lev, return_inverse=True, return_counts=True)
        ybar = np.bincount(inv, weights=y) / counts
        xbar = np.stack([np.bincount(inv, weights=x[:, j]) / counts for j in range(x.shape[1])], 1)
        dy, dx = y - ybar[inv], x - xbar[inv]
        scale = dx.std(axis=0)
        scale = np.where(scale > 0, scale, 1.0)
        beta = np.linalg.lstsq(dx / scale, dy, rcond=None)[0] / scale
        return cls(tuple(terms), beta, x.mean(axis=0), log_space)

    def to_dict(self) -> dict[str, Any]:
        """A JSON-ready dictionary."""
        return {
            "terms": [list(t) for t in self.terms],
            "coefficients": self.coefficients.tolist(),
            "centres": self.centres.tolist(),
            "log_space": bool(self.log_space),
        }

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> CovariateAdjustment:
        """Inverse of :meth:`to_dict`."""
        try:
            return cls(
                tuple((str(t), str(c)) for t, c in data["terms"]),
                np.asarray(data["coefficients"], float),
                np.asarray(data["centres"], float),
                bool(data.get("log_space", True)),
            )
        except (KeyError, TypeError, ValueError) as exc:
            raise InputError(
                "measurement_model.covariates", f"bad entry ({exc})", "terms/coefficients/centres"
            ) from None


class RecordConditions(Mapping[str, FloatArray]):
    """The covariate columns of the records of one time, with their condition shifts.

    A read-only mapping column → values (m,) [SI unit of the column], used as a model's inputs u
    like a plain ``dict``; it also carries ``shift`` (m,), Σ β_j (g_j(c) − ḡ_j) of each record by
    ``adjustment`` [unit of y], which :meth:`CovariateAdjustment.shift` returns instead of
    recomputing it (the filter asks for it several times a step). :meth:`split` computes the
    shifts of every record of a history in one call: a record's shift depends on its own
    covariates only, so the shifts of a time read no record of a later time (causal).
    """

    __slots__ = ("_columns", "adjustment", "shift")

    def __init__(
        self, columns: Mapping[str, FloatArray], adjustment: CovariateAdjustment, shift: FloatArray
    ) -> None:
        self._columns = dict(columns)
        self.adjustment = adjustment
        self.shift = shift

    def __getitem__(self, name: str) -> FloatArray:
        return self._columns[name]

    def __iter__(self) -> Iterator[str]:
        return iter(self._columns)

    def __len__(self) -> int:
        return len(self._columns)

    @classmethod
    def split(
        cls, columns: Mapping[str, FloatArray], adjustment: CovariateAdjustment, cuts: Any
    ) -> list[RecordConditions]:
        """The records of ``columns`` (each (N,), records in time order) cut before the indices
        ``cuts`` (as ``np.split``), each part with its records' shifts by ``adjustment``
        (:meth:`CovariateAdjustment.shifts`: the terms of all N records in one call, the same
        numbers as one :meth:`CovariateAdjustment.shift` call per part)."""
        cols = {c: np.asarray(v, dtype=float) for c, v in columns.items()}
        shifts = adjustment.shifts(cols, cuts)
        parts = {c: np.split(v, cuts) for c, v in cols.items()}
        out = []
        for i, s in enumerate(shifts):
            s.flags.writeable = False  # shared by every caller of shift(): never changed
            out.append(cls({c: parts[c][i] for c in cols}, adjustment, s))
        return out
