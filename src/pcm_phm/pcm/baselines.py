"""The baselines of a fleet's prognosis: the same prediction times, the same scoring.

The method's predictions (:func:`pcm_phm.pcm.prognosis.prognose_database`) are made at each
detected history's measurement times from its detection to its end of life. Every baseline of
:mod:`pcm_phm.prognosis.baselines` predicts at exactly those (history, time) rows, from the
same records (the ones the chain keeps: inside the oil-temperature window, trusted), and is
scored by the same :func:`pcm_phm.evaluation.scoring.summarise` (λ-point headline, α-λ,
coverage where the baseline issues an interval). The training set is a run-to-failure fleet:
the development fleet for the evaluation fleet, and the development fleet itself, leaving each
history out of its own training set, for the development figures.

The health indicator every baseline reads is the degradation the feature says, d̂(t): the
records of a time brought to the reference operating condition by the measurement model's
covariates (sensor readings only), averaged, and inverted through the feature-selection
database's mean curve μ(d) (:meth:`~pcm_phm.prognosis.MeasurementModel.invert`); failure is
d̂ = 1 (the critical occlusion).

- ``population_mean`` / ``population_median``: the training lives' mean / median minus the age;
- ``similarity``: the training histories' d̂ curves as templates (Bayesian similarity, its RUL
  distribution the posterior over template and speed), noise σ² = σ_a² + (σ_rel·d̂)² fitted on
  the training residuals about their templates (:func:`fit_indicator_noise`);
- ``exponential``: d̂(t) so far fitted by a + b·exp(c t) and extrapolated to 1.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import pandas as pd

from pcm_phm.errors import InputError
from pcm_phm.evaluation import metrics as M
from pcm_phm.evaluation.scoring import summarise
from pcm_phm.parallel import fork_map
from pcm_phm.prognosis import MeasurementModel
from pcm_phm.prognosis.baselines import (
    CurveTemplates,
    SimilarityFilter,
    exponential_rul,
    population_rul,
    predict_along,
)
from pcm_phm.prognosis.rul import RULDistribution

BASELINES: tuple[str, ...] = ("population_mean", "population_median", "similarity", "exponential")
"""The fleet baselines, in the tables' order."""

NOISE_NU = 4.0
"""Student-t ν of the similarity likelihood [-]: heavy tails for the snapshots whose operating
condition the covariates explain badly (the PHME20 HI model's value; not tuned)."""

PREDICTION_COLUMNS: tuple[str, ...] = (
    "history_id", "time_fh", "rul_true_fh", "rul_median_fh", "rul_p05_fh", "rul_p25_fh",
    "rul_p75_fh", "rul_p95_fh", "ra", "alpha_mass", "ph_mass", "detection_time_fh", "eol_fh",
)  # fmt: skip
"""Columns of a baseline's prediction table (the method's scoring columns; the bounds are NaN
for a point predictor, which issues no interval)."""


def indicator(records: pd.DataFrame, feature: str, mm: MeasurementModel) -> pd.DataFrame:
    """d̂ per (history, time): the records' feature values at the reference condition, averaged
    per time and inverted through μ(d) (module docstring). Columns ``history_id``, ``time_fh``,
    ``hi``; rows sorted by history and time; records with a non-finite feature left out."""
    z = records[feature].to_numpy(dtype=float)
    keep = np.isfinite(z)
    rec = records.loc[keep]
    if mm.covariates is not None:
        missing = [c for c in mm.covariates.columns if c not in rec.columns]
        if missing:
            raise InputError("records", f"missing covariate columns {missing}", "testing columns")
        z_ref = mm.adjust(z[keep], rec[list(mm.covariates.columns)])
    else:
        z_ref = z[keep]
    frame = pd.DataFrame(
        {"history_id": rec["history_id"].to_numpy(), "time_fh": rec["time_fh"].to_numpy(float),
         "z": z_ref}
    )  # fmt: skip
    g = frame.groupby(["history_id", "time_fh"], sort=True)["z"].mean().reset_index()
    g["hi"] = mm.invert(g["z"].to_numpy(dtype=float))
    return g[["history_id", "time_fh", "hi"]]


@dataclass(frozen=True)
class TrainingSet:
    """The run-to-failure histories a baseline learns from: each one's d̂ curve and life."""

    ids: np.ndarray  # (K,)
    curves: tuple[tuple[np.ndarray, np.ndarray, float], ...]  # (age [fh], d̂ [-], life [fh])

    @classmethod
    def from_records(cls, records: pd.DataFrame, feature: str, mm: MeasurementModel) -> TrainingSet:
        """The failing histories of ``records`` with a known end of life (``eol_fh`` finite)."""
        faulty = records.loc[~records["healthy"].astype(bool)]
        eol = faulty.groupby("history_id", sort=True)["eol_fh"].first()
        eol = eol[np.isfinite(eol.to_numpy(dtype=float))]
        hi = indicator(faulty[faulty["history_id"].isin(eol.index)], feature, mm)
        curves = []
        ids = []
        for _, g in hi.groupby("history_id", sort=True):
            hid = int(g["history_id"].iloc[0])
            ids.append(hid)
            curves.append(
                (g["time_fh"].to_numpy(float), g["hi"].to_numpy(float), float(eol.loc[hid]))
            )
        if not curves:
            raise InputError("training", "no failing history", "a run-to-failure fleet")
        return cls(np.asarray(ids), tuple(curves))

    def without(self, history_id: int) -> TrainingSet:
        """The set without ``history_id`` (leave one out); itself if it is not in the set."""
        keep = self.ids != int(history_id)
        if keep.all():
            return self
        return TrainingSet(
            self.ids[keep], tuple(c for c, k in zip(self.curves, keep, strict=True) if k)
        )

    @property
    def lives(self) -> np.ndarray:
        return np.array([c[2] for c in self.curves])


def fit_indicator_noise(templates: CurveTemplates, training: TrainingSet) -> tuple[float, float]:
    """(σ_a, σ_rel) of d̂ about the templates: least squares of the squared residuals on
    σ_a² + σ_rel²·Y² over the training histories' points before their end of life (each on its
    own template); both ≥ 0, σ_a at least 1e-3 [-].

    Successive residuals of one history are correlated (its operating conditions, its own shape
    about the smoothed curve), so the independent-noise likelihood would count them as more
    evidence than they are: both scales are inflated by √((1 + ρ)/(1 − ρ)), ρ the pooled lag-1
    autocorrelation of the residuals (the variance of a mean of AR(1) noise; ρ clipped to
    [0, 0.9])."""
    return noise_from_stats(noise_stats(templates, training))


def noise_stats(templates: CurveTemplates, training: TrainingSet) -> np.ndarray:
    """Per training history, the sums the noise fit needs (:func:`noise_from_stats`): n, Σy²,
    Σy⁴, Σe², Σe²y², Σr², Σr_j·r_(j−1) (e the residual, y the template, r the residual less
    its mean); leaving a history out is dropping its row."""
    rows = []
    for k, (age, hi, life) in enumerate(training.curves):
        pre = (age < life) & np.isfinite(hi)
        y = templates.level(np.full(int(pre.sum()), k, dtype=np.intp), age[pre])
        e = hi[pre] - y
        r = e - float(np.mean(e)) if e.size else e
        y2, e2 = y**2, e**2
        rows.append([e.size, y2.sum(), (y2**2).sum(), e2.sum(), (e2 * y2).sum(),
                     (r * r).sum(), (r[1:] * r[:-1]).sum()])  # fmt: skip
    return np.asarray(rows, dtype=float)


def noise_from_stats(stats: np.ndarray) -> tuple[float, float]:
    """(σ_a, σ_rel) from the summed :func:`noise_stats` (see :func:`fit_indicator_noise`)."""
    n, sy2, sy4, se2, se2y2, lag0, lag1 = stats.sum(axis=0)
    rho = min(max(lag1 / lag0, 0.0), 0.9) if lag0 > 0 else 0.0
    inflation = math.sqrt((1.0 + rho) / (1.0 - rho))
    det = n * sy4 - sy2**2
    if det > 1e-12 * max(n * sy4, 1e-300):  # normal equations of e² ≈ a + b·y²
        s_a2 = (sy4 * se2 - sy2 * se2y2) / det
        s_r2 = (n * se2y2 - sy2 * se2) / det
    else:
        s_a2, s_r2 = se2 / max(n, 1.0), 0.0
    s_a2, s_r2 = max(float(s_a2), 0.0), max(float(s_r2), 0.0)
    if s_a2 == 0.0 and s_r2 == 0.0:
        s_a2 = float(se2 / max(n, 1.0))
    return max(inflation * math.sqrt(s_a2), 1e-3), inflation * math.sqrt(s_r2)


def _distribution_row(d: RULDistribution, r_true: float, eol: float, alpha: float,
                      alpha_ph: float) -> dict[str, float]:  # fmt: skip
    p05, p25, p50, p75, p95 = d.percentile([5.0, 25.0, 50.0, 75.0, 95.0])
    return {
        "rul_median_fh": float(p50), "rul_p05_fh": float(p05), "rul_p25_fh": float(p25),
        "rul_p75_fh": float(p75), "rul_p95_fh": float(p95),
        "alpha_mass": d.prob_in(r_true * (1 - alpha), r_true * (1 + alpha)),
        "ph_mass": d.prob_in(r_true - alpha_ph * eol, r_true + alpha_ph * eol),
    }  # fmt: skip


def _point_row(r_pred: float, r_true: float, eol: float, alpha: float,
               alpha_ph: float) -> dict[str, float]:  # fmt: skip
    nan = float("nan")
    inside = r_true * (1 - alpha) <= r_pred <= r_true * (1 + alpha)
    near = abs(r_pred - r_true) <= alpha_ph * eol
    return {
        "rul_median_fh": float(r_pred), "rul_p05_fh": nan, "rul_p25_fh": nan, "rul_p75_fh": nan,
        "rul_p95_fh": nan, "alpha_mass": float(inside), "ph_mass": float(near),
    }  # fmt: skip


def fleet_baselines(
    predictions: pd.DataFrame,
    records: pd.DataFrame,
    training: TrainingSet,
    feature: str,
    mm: MeasurementModel,
    *,
    horizon_fh: float,
    alpha: float = 0.2,
    alpha_ph: float = 0.1,
    leave_one_out: bool = False,
    names: Sequence[str] = BASELINES,
    workers: int = 1,
) -> dict[str, pd.DataFrame]:
    """Each baseline's prediction table (:data:`PREDICTION_COLUMNS`) at the method's rows.

    Parameters
    ----------
    predictions : DataFrame
        The method's predictions (``history_id``, ``time_fh``, ``rul_true_fh``,
        ``detection_time_fh``, ``eol_fh``): the rows every baseline predicts.
    records : DataFrame
        The fleet's records the chain keeps (the feature and covariate columns).
    training : TrainingSet
        The run-to-failure histories the baselines learn from.
    horizon_fh : float
        Longest RUL [fh]; later failures are censored (the method's horizon).
    leave_one_out : bool
        ``training`` holds the fleet itself: each history is left out of its own training set.
    workers : int
        Histories in this many processes (the tables do not depend on it).
    """
    unknown = [n for n in names if n not in BASELINES]
    if unknown:
        raise InputError("names", unknown, f"baselines among {list(BASELINES)}")
    if not len(predictions):
        return {n: pd.DataFrame(columns=list(PREDICTION_COLUMNS)) for n in names}
    hi = indicator(records[records["history_id"].isin(predictions["history_id"].unique())],
                   feature, mm)  # fmt: skip
    his = {int(g["history_id"].iloc[0]): g for _, g in hi.groupby("history_id", sort=True)}
    everyone = _Learnt.learn(training)
    jobs = [g for _, g in predictions.groupby("history_id", sort=True)]

    def one(rows: pd.DataFrame) -> dict[str, list[dict[str, Any]]]:
        hid = int(rows["history_id"].iloc[0])
        learnt = everyone.without(hid) if leave_one_out else everyone
        return _history_baselines(rows, his.get(hid), learnt, names, horizon_fh, alpha, alpha_ph)

    out: dict[str, list[dict[str, Any]]] = {n: [] for n in names}
    for part in fork_map(one, jobs, workers):  # each history alone: the same in any workers
        for n in names:
            out[n] += part[n]
    tables = {n: pd.DataFrame(out[n], columns=list(PREDICTION_COLUMNS)) for n in names}
    for t in tables.values():
        t["ra"] = M.relative_accuracy(t["rul_true_fh"].to_numpy(float),
                                      t["rul_median_fh"].to_numpy(float))  # fmt: skip
    return tables


def _history_baselines(
    rows: pd.DataFrame,
    g: pd.DataFrame | None,
    learnt: _Learnt,
    names: Sequence[str],
    horizon_fh: float,
    alpha: float,
    alpha_ph: float,
) -> dict[str, list[dict[str, Any]]]:
    """The baselines' rows of one history (``rows``: its prediction rows; ``g``: its d̂)."""
    hid = int(rows["history_id"].iloc[0])
    t_obs = g["time_fh"].to_numpy(float) if g is not None else np.zeros(0)
    z_obs = g["hi"].to_numpy(float) if g is not None else np.zeros(0)
    t_pred = rows["time_fh"].to_numpy(float)
    r_true = rows["rul_true_fh"].to_numpy(float)
    eol = float(rows["eol_fh"].iloc[0])
    keys = {"history_id": hid, "detection_time_fh": float(rows["detection_time_fh"].iloc[0]),
            "eol_fh": eol}  # fmt: skip
    out: dict[str, list[dict[str, Any]]] = {n: [] for n in names}
    sims: list[RULDistribution] = []
    if "similarity" in names:
        sims = predict_along(learnt.filter(horizon_fh), t_obs, z_obs, t_pred)
    population = {
        n: population_rul(learnt.lives, t_pred, n.removeprefix("population_"))
        for n in names
        if n.startswith("population_")
    }
    for i, (tp, rt) in enumerate(zip(t_pred, r_true, strict=True)):
        base = {**keys, "time_fh": float(tp), "rul_true_fh": float(rt)}
        for name in names:
            if name == "similarity":
                row = _distribution_row(sims[i], rt, eol, alpha, alpha_ph)
            elif name == "exponential":
                r = exponential_rul(t_obs, z_obs, float(tp), 1.0, horizon_fh)
                row = _point_row(r, rt, eol, alpha, alpha_ph)
            else:
                row = _point_row(float(population[name][i]), rt, eol, alpha, alpha_ph)
            out[name].append({**base, **row})
    return out


class _Learnt:
    """What the baselines learn from a training set: lives, templates, noise, speed prior.

    Built once; :meth:`without` leaves one history out by dropping its template row and its
    noise sums (the same numbers as learning from the others, without smoothing them again)."""

    def __init__(self, ids: np.ndarray, templates: CurveTemplates, stats: np.ndarray) -> None:
        self.ids = ids
        self.templates = templates
        self.stats = stats
        self.lives = templates.lives
        self.noise = noise_from_stats(stats)
        spread = float(np.std(np.log(self.lives))) if self.lives.size > 1 else 0.3
        self.log_speed_std = max(spread, 0.05)

    @classmethod
    def learn(cls, training: TrainingSet) -> _Learnt:
        """Templates and noise sums of every history of ``training``."""
        templates = CurveTemplates.from_curves(training.curves, failure=1.0)
        return cls(training.ids, templates, noise_stats(templates, training))

    def without(self, history_id: int) -> _Learnt:
        """The same learning without ``history_id`` (itself if it is not in the set)."""
        keep = self.ids != int(history_id)
        if keep.all():
            return self
        tpl = self.templates
        dropped = CurveTemplates(tpl.du, tpl.values[keep], tpl.lives[keep])
        return _Learnt(self.ids[keep], dropped, self.stats[keep])

    def filter(self, horizon_fh: float) -> SimilarityFilter:
        """A new unit's similarity filter (age 0 at time 0: a new element)."""
        return SimilarityFilter(
            self.templates.level, self.templates.lives, 0.0, sigma_a=self.noise[0],
            sigma_rel=self.noise[1], nu=NOISE_NU, log_speed_std=self.log_speed_std,
            horizon=horizon_fh,
        )  # fmt: skip


class PopulationModel:
    """The population side of the pooled prognosis: the training fleet's similarity posterior.

    :func:`pcm_phm.pcm.prognosis.prognose_history` pools it with the particle filter,
    p = (1 − w)·p_PF + w·p_similarity (a linear pool of the two RUL distributions; Stone 1961,
    and the stacking of predictive distributions of Yao, Vehtari, Simpson & Gelman, Bayesian
    Analysis 13, 2018, with the weight chosen by cross-validation on the training data:
    :data:`pcm_phm.pipeline.POPULATION_WEIGHT`). With ``leave_one_out`` each history is left out
    of its own training set (the development fleet pooled with itself).
    """

    def __init__(self, training: TrainingSet, weight: float, leave_one_out: bool = False) -> None:
        if isinstance(weight, bool) or not 0.0 <= float(weight) <= 1.0:
            raise InputError("population_weight", weight, "a weight in [0, 1]")
        self.training = training
        self.weight = float(weight)
        self.leave_one_out = bool(leave_one_out)
        self._learnt = _Learnt.learn(training)

    def filter(self, history_id: int, horizon_fh: float) -> SimilarityFilter:
        """A new similarity filter for history ``history_id``."""
        learnt = self._learnt.without(history_id) if self.leave_one_out else self._learnt
        return learnt.filter(horizon_fh)


def baseline_summaries(
    tables: Mapping[str, pd.DataFrame],
    settings: Any,
    failing: Sequence[int],
    undetected: Sequence[int],
    n_faulty: int,
) -> dict[str, dict[str, Any]]:
    """Each baseline's fleet figures, by the method's own scoring
    (:func:`pcm_phm.evaluation.scoring.summarise`; without its ``settings`` and per-history
    lists)."""
    out = {}
    for name, table in tables.items():
        s = summarise(table, settings, failing, undetected, n_faulty)
        out[name] = {k: v for k, v in s.items() if k not in ("settings", "histories")}
    return out
