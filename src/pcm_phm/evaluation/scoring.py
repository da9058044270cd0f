"""Scores of RUL predictions against the truth: one prediction, one history, a fleet.

A prediction made at t with true RUL r* is scored by its relative accuracy on the RUL median,
its α-mass (the RUL distribution's mass within (1 ± α)·r*) and its prognostic-horizon mass
(within ± α_PH·EoL of r*) (:func:`score_prediction`). A history's predictions give the Saxena
metrics (:func:`history_metrics`): RA, CRA, α-λ (α = 0.2, λ = 0.5, β = 0.5), prognostic horizon,
convergence of |r* − r̂| and the 50 %/90 % interval coverage, and the λ-point figures of
:mod:`pcm_phm.evaluation.lambdas` (``ra_lambda``, the headline); :func:`summarise` aggregates them
over a fleet with 95 % intervals (:mod:`pcm_phm.evaluation.summary`). This module only scores:
producing the predictions is the prognosis' job (:mod:`pcm_phm.pcm.prognosis`).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, Protocol

import numpy as np
import pandas as pd

from pcm_phm.evaluation import metrics as M
from pcm_phm.evaluation.lambdas import score_unit
from pcm_phm.evaluation.summary import prognosis_summary
from pcm_phm.prognosis.rul import RULDistribution


class ScoringSettings(Protocol):
    """What the scores read of the prognosis' settings
    (:class:`pcm_phm.pcm.prognosis.PrognosisSettings`): the feature, Saxena's α, λ, β, the
    prognostic horizon's α and the bootstrap seed; ``summarise`` keeps its ``__dict__``."""

    @property
    def feature(self) -> str: ...
    @property
    def alpha(self) -> float: ...
    @property
    def lam(self) -> float: ...
    @property
    def beta(self) -> float: ...
    @property
    def alpha_ph(self) -> float: ...
    @property
    def ci_seed(self) -> int: ...


LAMBDA_FIGURES = ("ra_lambda", "alpha_lambda_pass_", "ra_mean_0.9", "mae_fh")
"""Per-history figures taken from :func:`pcm_phm.evaluation.lambdas.score_unit` (its
``ra_mean`` and ``coverage_90`` are this module's own, computed the same way)."""


def score_prediction(
    dist: RULDistribution, r_true: float, eol: float, alpha: float, alpha_ph: float
) -> dict[str, float]:
    """``ra`` (on the median), ``alpha_mass`` and ``ph_mass`` of one prediction (module docstring)."""
    ph_lo, ph_hi = M.ph_bounds(r_true, eol, alpha_ph)
    return {
        "ra": float(M.relative_accuracy(r_true, float(dist.median))),
        "alpha_mass": dist.prob_in(r_true * (1 - alpha), r_true * (1 + alpha)),
        "ph_mass": dist.prob_in(float(ph_lo), float(ph_hi)),
    }


def history_metrics(pred: pd.DataFrame, settings: ScoringSettings) -> dict[str, Any]:
    """Saxena metrics of one history's predictions (rows sorted by time)."""
    t = pred["time_fh"].to_numpy(float)
    rt = pred["rul_true_fh"].to_numpy(float)
    rp = pred["rul_median_fh"].to_numpy(float)
    t_p = float(pred["detection_time_fh"].iloc[0])
    eol = float(pred["eol_fh"].iloc[0])
    mass = pred["alpha_mass"].to_numpy(float)
    al = M.alpha_lambda(t, mass, t_p, eol, settings.lam, settings.beta)
    at_lambdas = score_unit(
        t, rt, rp, t_p, eol, alpha_mass=mass, lower=pred["rul_p05_fh"], upper=pred["rul_p95_fh"],
        beta=settings.beta, alpha=settings.alpha,
    )  # fmt: skip
    return {
        "history_id": int(pred["history_id"].iloc[0]),
        "detection_time_fh": t_p,
        "eol_fh": eol,
        "n_predictions": int(t.size),
        "ra_mean": M.mean_relative_accuracy(t, rt, rp, t_p),
        "cra": M.cumulative_relative_accuracy(t, rt, rp, t_p, eol),
        "alpha_lambda_pass": al.passed,
        "alpha_lambda_mass": al.mass,
        "ph_fh": M.prognostic_horizon(t, pred["ph_mass"].to_numpy(float), eol, settings.beta),
        "convergence_fh": M.convergence(t, np.abs(rt - rp), t_p),
        "coverage_50": M.coverage(rt, pred["rul_p25_fh"], pred["rul_p75_fh"]),
        "coverage_90": M.coverage(rt, pred["rul_p05_fh"], pred["rul_p95_fh"]),
        **{k: v for k, v in at_lambdas.items() if k.startswith(LAMBDA_FIGURES)},
    }


def summarise(
    predictions: pd.DataFrame,
    settings: ScoringSettings,
    failing: Sequence[int],
    undetected: Sequence[int] = (),
    n_faulty: int | None = None,
) -> dict[str, Any]:
    """Aggregate metrics over histories, each with its 95 % interval (``<metric>_ci``).

    ``failing``: every failing history with a known end of life; ``undetected``: those not
    detected before it; ``n_faulty``: all faulty histories, also those whose filter never reached
    φ_crit (censored: no RUL to score; default ``len(failing)``). Definitions (an undetected history fails α-λ and is uncovered; RA, CRA
    and PH are over the prognosed histories) in :mod:`pcm_phm.evaluation.summary`; the bootstrap
    seed is ``settings.ci_seed``.
    """
    per = [history_metrics(g, settings) for _, g in predictions.groupby("history_id", sort=True)]
    fleet = prognosis_summary(per, predictions, failing, undetected, seed=settings.ci_seed)
    return {
        "feature": settings.feature,
        "n_histories_faulty": int(len(failing) if n_faulty is None else n_faulty),
        **fleet,
        "n_predictions": int(len(predictions)),
        "alpha": settings.alpha,
        "lambda": settings.lam,
        "beta": settings.beta,
        "ph_alpha": settings.alpha_ph,
        "settings": settings.__dict__,
        "histories": per,
    }
