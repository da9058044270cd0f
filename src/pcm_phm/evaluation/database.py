"""Prognosis of a testing database and its evaluation with the Saxena metrics.

For each faulty history that was detected, the particle filter of :mod:`pcm_phm.prognosis` runs on
the history's feature values (records of one time are one measurement, see
:class:`~pcm_phm.prognosis.models.MeasurementModel`), from the installation of the filter
(d ≈ 0, the default) or from detection; from the detection time on, every measurement time with a
positive true RUL gets a long-term prediction (first passage into the hazard zone). The predictions
are scored with :mod:`pcm_phm.evaluation.metrics`: RA on the RUL median, CRA, α-λ (α = 0.2,
λ = 0.5, β = 0.5) with the RUL distribution's mass, prognostic horizon, convergence of |r* − r̂|
and the 50 %/90 % interval coverage.

When the measurement model carries a covariate adjustment (operating-condition correction fitted
on the feature-selection database), every testing record is adjusted with its own sensor readings
before the filter sees it. The first-passage threshold is by default the critical degradation
d = 1 (the scored event); ``threshold="zone"`` draws it from the hazard-zone pdf instead.

This module sits downstream of ``prognosis`` (it imports it, never the reverse).
"""

from __future__ import annotations

import math
import os
import sys
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from tqdm import tqdm

from pcm_phm.errors import InputError
from pcm_phm.evaluation import metrics as M
from pcm_phm.evaluation.summary import prognosis_summary
from pcm_phm.io import atomic_path, write_json_atomic
from pcm_phm.prognosis.filter import ParticleFilter
from pcm_phm.prognosis.models import (
    HazardZone,
    InnovationNoiseTuner,
    MeasurementModel,
    OcclusionModel,
)
from pcm_phm.prognosis.rul import RULDistribution

TUNER_BOUNDS = (1.0, 10.0)  # the growth-noise std stays in [1, 10] x its prior (inflation only)
# chosen on the development testing DB (coverage figures in prognose_database's docstring)
REQUIRED_COLUMNS = ("history_id", "time_fh", "healthy", "degradation", "eol_fh", "rul_fh")
EOL_HORIZONS_FH = (
    5.0,
    10.0,
    15.0,
    20.0,
    30.0,
    50.0,
    75.0,
    100.0,
    150.0,
    200.0,
    300.0,
    400.0,
    500.0,
)
"""Look-aheads h [fh] of the ``p_eol_within_<h>fh`` prediction columns, P(RUL <= h) from the
RUL distribution (``RULDistribution.cdf``): what a replacement decision needs (issue 12:
:mod:`pcm_phm.maintenance` interpolates between them). Not tuned: the snapshot step (10 fh) and
the inspection intervals of a maintenance programme (50-300 fh)."""


def eol_probability_column(h_fh: float) -> str:
    """Name of the prediction column P(RUL <= ``h_fh``) [-].

    >>> eol_probability_column(20.0)
    'p_eol_within_20fh'
    """
    return f"p_eol_within_{h_fh:g}fh"


@dataclass(frozen=True)
class PrognosisSettings:
    """Settings of :func:`prognose_database` (kept in ``metrics.json``)."""

    feature: str
    hazard_degradation: tuple[float, float]
    n_particles: int
    seed: int
    resampler: str
    ess_threshold: float | None
    method: str
    prediction_dt_fh: float
    horizon_fh: float
    start: str
    tune_noise: bool
    estimate_noise: bool
    alpha: float
    lam: float
    beta: float
    alpha_ph: float
    threshold: str = "critical"
    ci_seed: int = 0


@dataclass
class PrognosisResult:
    """Predictions (one row per prediction), filter tracks, metrics and a few RUL distributions.

    Attributes
    ----------
    predictions : DataFrame
        ``history_id, time_fh, rul_true_fh, rul_mean_fh, rul_median_fh, rul_p05_fh, rul_p25_fh,
        rul_p75_fh, rul_p95_fh, degradation_true, degradation_est, degradation_std, growth_est_per_fh,
        growth_std_per_fh, ra, alpha_mass, ph_mass, censored_fraction, detection_time_fh, eol_fh``
        and ``p_eol_within_<h>fh`` = P(RUL <= h) [-] for h in :data:`EOL_HORIZONS_FH`.
    tracks : DataFrame
        The filter estimate at every measurement time of each prognosed history (``history_id,
        time_fh, feature_mean, degradation_true, degradation_est, degradation_std, growth_est_per_fh,
        growth_noise_std``).
    metrics : dict
        Aggregate metrics (``ra_mean``, ``cra``, ``alpha_lambda_pass_rate``, ``ph_mean_fh``,
        ``coverage_50``, ``coverage_90``, ``convergence`` …) and ``histories`` (per history).
    distributions : dict
        ``{(history_id, time_fh): RULDistribution}`` for the first ``keep_distributions`` histories.
    """

    predictions: pd.DataFrame
    tracks: pd.DataFrame
    metrics: dict[str, Any]
    distributions: dict[tuple[int, float], RULDistribution] = field(default_factory=dict)

    def to_dir(self, out: str | os.PathLike[str]) -> Path:
        """Write ``predictions.parquet``, ``tracks.parquet`` and ``metrics.json`` atomically."""
        path = Path(out)
        path.mkdir(parents=True, exist_ok=True)
        for name, df in (("predictions", self.predictions), ("tracks", self.tracks)):
            with atomic_path(path / f"{name}.parquet") as tmp:
                df.to_parquet(tmp, index=False)
        write_json_atomic(path / "metrics.json", self.metrics)
        return path

    def to_pandas(self) -> pd.DataFrame:
        """The predictions table (a copy): one row per prediction, units in the column names."""
        return self.predictions.copy()

    def plot(
        self, folder: str | os.PathLike[str], hazard: tuple[float, float] | None = None
    ) -> list[Path]:
        """Write the figures (``ra_vs_time``, ``alpha_lambda``, ``prognosis``,
        ``alpha_lambda_history``, PNG) atomically under ``folder``; returns their paths.
        ``hazard``: the band [-] drawn on the prognosis figure (default: the settings' band)."""
        from pcm_phm.evaluation.figures import prognosis_figures, save_figures

        lo, hi = hazard if hazard is not None else self.metrics["settings"]["hazard_degradation"]
        roles = ("ra_vs_time", "alpha_lambda", "prognosis", "alpha_lambda_history")
        figs = prognosis_figures(self, (float(lo), float(hi)))
        return save_figures(figs, {r: f"{r}.png" for r in roles}, folder)


def detection_times(per_history: pd.DataFrame) -> dict[int, float | None]:
    """history_id -> detection time [fh] (None when the history never alarmed), from a
    detection result's ``per_history`` table (columns ``history_id``, ``detection_time_fh``)."""
    times = per_history["detection_time_fh"].to_numpy(float)
    ids = per_history["history_id"].to_numpy()
    return {
        int(h): (float(t) if math.isfinite(t) else None) for h, t in zip(ids, times, strict=True)
    }


def _projections_in_degradation(dist: RULDistribution, model: Any) -> RULDistribution:
    """Kept projection quantiles with state 0 expressed as degradation d [-] (for the figures).

    The occlusion model's first state is the normalised clogging v and d = D(v) is monotone, so
    the quantiles of d are D of the quantiles of v."""
    q = dist.trajectory_quantiles
    to_d = getattr(model, "degradation", None)
    if q is None or to_d is None:
        return dist
    q = np.array(q, dtype=float, copy=True)
    for k in range(q.shape[0]):
        q[k, :, 0] = to_d(q[k])
    return replace(dist, trajectory_quantiles=q)


def physics_clogging_law(phi_crit: float | None = None) -> tuple[float, float]:
    """(φ_crit, a) of the blocking-plus-cake clogging law of the nominal HP filter.

    From the nominal parameter table (no history involved): φ_crit the occlusion at which the
    clean-filter ΔP at rated flow and 40 °C reaches the indicator setting (unless given), and
    a = σ·χ_b·V_crit, the complete-blocking exponent at the debris volume V_crit that gives
    φ_crit (:mod:`pcm_phm.scenarios.debris`); the cake term makes up the rest of −ln(1 − φ_crit).
    """
    from pcm_phm.physics.fluid import get_fluid
    from pcm_phm.physics.hp_filter import critical_occlusion
    from pcm_phm.physics.params import default_params
    from pcm_phm.scenarios.debris import DebrisModel, debris_for_occlusion

    params = default_params()
    debris = DebrisModel()
    if phi_crit is None:
        phi_crit = float(critical_occlusion(params.hp_filter, get_fluid(params.fluid.name)))
    hp = params.hp_filter
    a_open0 = hp.layer_open_fraction[0] * hp.frontal_area_m2
    sigma = 1.5 * debris.shape_factor / (debris.particle_diameter_m * a_open0)
    v_crit = debris_for_occlusion(float(phi_crit), params, debris)
    return float(phi_crit), float(sigma * debris.blocking_fraction * v_crit)


def pcm_model(
    measurement_model: MeasurementModel,
    hazard_zone: HazardZone,
    phi_crit: float | None = None,
    **changes: Any,
) -> OcclusionModel:
    """The default PCM degradation model: blocking-plus-cake growth, unit bias, tuned noises.

    Growth law from :func:`physics_clogging_law`; priors and noises are estimates documented in
    :class:`~pcm_phm.prognosis.models.OcclusionModel` (``changes`` overrides any field).
    """
    phi, a = physics_clogging_law(phi_crit)
    # Where each setting comes from: growth law, the physics table (no database); growth prior
    # median 1/1250 per fh, the debris model's 1200 fh design life (scenarios.debris); its GSD,
    # the noises, the unit/offset bias priors and the noise fraction, set on the development
    # testing DB (never on the evaluation fleet); d0 = 0 ± 0.01, a new filter is clean.
    base: dict[str, Any] = dict(
        growth_shape="blocking", phi_crit=phi, blocking_exponent=a,
        growth_median_per_fh=1.0 / 1250.0, growth_gsd=2.0, growth_noise_std=3e-3,
        degradation_noise_std=3e-4, d0=0.0, d0_std=0.01,
        unit_bias_std=0.9, bias_noise_std=0.0, noise_fraction=0.3, offset_bias_std=0.5,
    )  # fmt: skip
    base.update(changes)
    return OcclusionModel(measurement_model, hazard_zone, **base)


def snapshot_noise_fraction(
    model: OcclusionModel,
    times: Any,
    z_by_t: list[Any],
    until_fh: float,
    bounds: tuple[float, float] = (0.3, 1.5),  # set on the development testing DB
) -> float:
    """s_e estimated from the history's own measurements up to ``until_fh`` (the detection time).

    The trend of y_k = ln|L − z̄_k| (or z̄_k without a bound) is smooth over a few snapshots, so the
    second differences Δ²y_k = y_{k+1} − 2y_k + y_{k−1} carry only the snapshot noise:
    Var(Δ²y) = 6 s², with s = s_e·s̄ (s̄ the table's median relative spread, or its median σ).
    A robust scale (1.4826·MAD) is used. Only records already observed when the first prediction is
    made enter (no truth); ``model.noise_fraction`` is returned with fewer than 5 snapshots.
    """
    mm = model.measurement
    sel = np.asarray(times, dtype=float) <= until_fh + 1e-9
    zbar = np.array([float(np.mean(z)) for z, k in zip(z_by_t, sel, strict=True) if k])
    if zbar.size < 5:
        return float(model.noise_fraction)
    if mm.limit is not None:
        y = np.log(np.maximum(np.abs(mm.limit - zbar), 1e-300))
        scale = float(np.median(mm._rel_std))  # type: ignore[attr-defined]
    else:
        y, scale = zbar, float(np.median(mm.std))
    d2 = np.diff(y, 2)
    s = 1.4826 * float(np.median(np.abs(d2 - np.median(d2)))) / np.sqrt(6.0)
    return float(np.clip(s / scale, *bounds))


def _history_seed(seed: int, history_id: int) -> np.random.Generator:
    return np.random.default_rng(np.random.SeedSequence([int(seed), int(history_id)]))


def prognose_history(
    history: pd.DataFrame,
    feature: str,
    model: OcclusionModel,
    detection_time_fh: float,
    settings: PrognosisSettings,
    keep_distributions: bool = False,
) -> tuple[list[dict[str, Any]], list[dict[str, Any]], dict[float, RULDistribution]]:
    """Run the filter on one history; returns prediction rows, track rows and kept distributions."""
    hid = int(history["history_id"].iloc[0])
    h = history[np.isfinite(history[feature].to_numpy(dtype=float))].sort_values("time_fh")
    if h.empty:
        return [], [], {}
    eol = float(h["eol_fh"].iloc[0])
    grouped = h.groupby("time_fh", sort=True)
    times = np.array(list(grouped.groups.keys()), dtype=float)
    z_by_t = [g[feature].to_numpy(dtype=float) for _, g in grouped]
    d_true = grouped["degradation"].mean().to_numpy(dtype=float)

    t_first = times[0]
    if settings.start == "detection":
        i0 = int(np.searchsorted(times, detection_time_fh))
        i0 = min(i0, times.size - 1)
        d_guess = float(np.clip(model.measurement.invert(np.mean(z_by_t[i0])), 0.0, None))
        model = model.replace(d0=d_guess, d0_std=max(0.1, 0.5 * d_guess), unit_bias_std=0.0)
        times, z_by_t, d_true = times[i0:], z_by_t[i0:], d_true[i0:]
        t_first = times[0]

    if settings.estimate_noise:
        model = model.replace(
            noise_fraction=snapshot_noise_fraction(model, times, z_by_t, detection_time_fh)
        )
    rng = _history_seed(settings.seed, hid)
    pf = ParticleFilter(
        model,
        settings.n_particles,
        settings.resampler,
        settings.ess_threshold,
        seed=rng,
        t0=float(t_first),
        innovations=settings.tune_noise,  # without innovations the fused compiled step runs
    )
    tuner = (
        InnovationNoiseTuner("growth_noise_std", bounds=TUNER_BOUNDS)
        if settings.tune_noise
        else None
    )
    lo_a, hi_a = 1 - settings.alpha, 1 + settings.alpha
    preds: list[dict[str, Any]] = []
    tracks: list[dict[str, Any]] = []
    kept: dict[float, RULDistribution] = {}
    t_prev = float(t_first)
    deg = getattr(model, "degradation", None)
    for t, z, dtrue in zip(times, z_by_t, d_true, strict=True):
        pf.step(z, float(t) - t_prev)
        est = pf.estimate()
        if deg is not None:
            dk = np.asarray(deg(pf.particles), dtype=float)
            wk = pf.weights
            d_mean = float(wk @ dk)
            d_std = float(np.sqrt(max(float(wk @ (dk - d_mean) ** 2), 0.0)))
        else:
            d_mean, d_std = float(est.mean[0]), float(est.std[0])
        t_prev = float(t)
        if tuner is not None:
            pf.model = tuner.update(pf.model, pf.last_innovation)
        tracks.append(
            {
                "history_id": hid,
                "time_fh": float(t),
                "feature_mean": float(np.mean(z)),
                "degradation_true": float(dtrue),
                "degradation_est": d_mean,
                "degradation_std": d_std,
                "growth_est_per_fh": float(est.mean[1]),
                "growth_noise_std": float(getattr(pf.model, "growth_noise_std", np.nan)),
            }
        )
        r_true = eol - float(t)
        if t < detection_time_fh - 1e-9 or not r_true > 0:
            continue
        dist = pf.predict(
            settings.horizon_fh,
            settings.prediction_dt_fh,
            settings.method,
            save_every=10 if keep_distributions else 0,
        )
        dist = _projections_in_degradation(dist, pf.model)
        p05, p25, p50, p75, p95 = dist.percentile([5.0, 25.0, 50.0, 75.0, 95.0])
        ph_lo, ph_hi = M.ph_bounds(r_true, eol, settings.alpha_ph)
        preds.append(
            {
                "history_id": hid,
                "time_fh": float(t),
                "rul_true_fh": r_true,
                "rul_mean_fh": dist.mean,
                "rul_median_fh": float(p50),
                "rul_p05_fh": float(p05),
                "rul_p25_fh": float(p25),
                "rul_p75_fh": float(p75),
                "rul_p95_fh": float(p95),
                "degradation_true": float(dtrue),
                "degradation_est": d_mean,
                "degradation_std": d_std,
                "growth_est_per_fh": float(est.mean[1]),
                "growth_std_per_fh": float(est.std[1]),
                "ra": float(M.relative_accuracy(r_true, float(p50))),
                "alpha_mass": dist.prob_in(r_true * lo_a, r_true * hi_a),
                "ph_mass": dist.prob_in(float(ph_lo), float(ph_hi)),
                "censored_fraction": dist.censored_fraction,
                "detection_time_fh": float(detection_time_fh),
                "eol_fh": eol,
                **dict(
                    zip(
                        (eol_probability_column(h) for h in EOL_HORIZONS_FH),
                        (float(c) for c in dist.cdf(np.array(EOL_HORIZONS_FH))),
                        strict=True,
                    )
                ),
            }
        )
        if keep_distributions:
            kept[float(t)] = dist
    return preds, tracks, kept


def history_metrics(pred: pd.DataFrame, settings: PrognosisSettings) -> dict[str, Any]:
    """Saxena metrics of one history's predictions (rows sorted by time)."""
    t = pred["time_fh"].to_numpy(float)
    rt = pred["rul_true_fh"].to_numpy(float)
    rp = pred["rul_median_fh"].to_numpy(float)
    t_p = float(pred["detection_time_fh"].iloc[0])
    eol = float(pred["eol_fh"].iloc[0])
    al = M.alpha_lambda(
        t, pred["alpha_mass"].to_numpy(float), t_p, eol, settings.lam, settings.beta
    )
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
    }


def summarise(
    predictions: pd.DataFrame,
    settings: PrognosisSettings,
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


def prognose_database(
    test_features: pd.DataFrame,
    feature: str,
    measurement_model: MeasurementModel,
    detections: Mapping[int, float | None],
    *,
    hazard_degradation: tuple[float, float] = (0.9, 1.1),  # the manifest's band is passed in
    hazard_median: float | None = 1.0,  # definition: d = 1 is φ_crit (the scored event)
    threshold: str = "critical",  # development DB: "zone" over-covered (see below)
    phi_crit: float | None = None,  # the manifest's, else the nominal filter (physics table)
    n_particles: int = 1000,  # study config [prognosis] particles
    seed: int = 0,
    model: OcclusionModel | None = None,  # default pcm_model: its priors are commented there
    resampler: str = "systematic",  # standard SIR choice (Douc & Cappé 2005), not tuned
    ess_threshold: float | None = None,  # resample every step (plain SIR), not tuned
    method: str = "first_passage",  # study config [prognosis] method
    prediction_dt_fh: float = 5.0,  # numerical step [fh], half the snapshot step; not tuned
    horizon_fh: float = 10_000.0,  # > 8 x the 1200 fh design life (debris model); not tuned
    start: str = "install",  # development DB (a new filter is known to be clean)
    tune_noise: bool = True,  # development DB (figures in the docstring)
    estimate_noise: bool = True,  # development DB
    alpha: float = 0.2,  # Saxena et al. 2010 (α-λ, α = 0.2)
    lam: float = 0.5,  # Saxena et al. 2010 (λ = 0.5)
    beta: float = 0.5,  # Saxena et al. 2010 (β = 0.5)
    alpha_ph: float = 0.1,  # Saxena et al. 2010 (PH bounds ± 0.1 EoL)
    keep_distributions: int = 1,
    ci_seed: int | None = None,
    progress: bool = False,
) -> PrognosisResult:
    """Prognose every detected faulty history of a testing database and score it.

    Parameters
    ----------
    test_features : DataFrame
        Testing records with ``history_id, time_fh [fh], healthy, degradation [-], eol_fh [fh],
        rul_fh [fh]`` and the column ``feature``.
    feature : str
        Feature column used as measurement.
    measurement_model : MeasurementModel
        Feature mean/spread versus degradation (from the feature-selection database).
    detections : mapping history_id → detection time [fh] or None
        Histories without a detection are not prognosed.
    hazard_degradation : (lo, hi)
        Hazard zone on the degradation d = φ/φ_crit [-].
    hazard_median : float or None
        Median threshold [-]: 1 (d = 1 is the critical occlusion by definition), each half of the
        band holding half the mass; ``None`` (or outside the band) for a uniform band.
    threshold : str
        Failure threshold of the first-passage prediction: ``"critical"`` (default) the sharp
        threshold at the hazard zone's median, d = 1 — the event the testing database scores
        (``eol_fh``: the first time φ reaches φ_crit); ``"zone"`` a threshold drawn from the
        hazard-zone pdf for each particle (the band's uncertainty; on the paper-sized databases its
        width alone is ≈ 25 % of the RUL at mid-life, so the 90 % intervals covered the truth 99 %
        of the time). ``method="orchard"`` always uses the zone.
    n_particles, seed, resampler, ess_threshold
        Particle-filter settings; each history's generator comes from SeedSequence([seed, id]).
    phi_crit : float, optional
        Critical occlusion of the fleet [-] (the testing manifest's ``phi_crit``); default from the
        nominal filter model (:func:`physics_clogging_law`).
    model : OcclusionModel, optional
        Template for the degradation model (priors, noises, growth shape); its measurement model
        and hazard zone are replaced by the arguments. Default :func:`pcm_model`.
    method : str
        ``"first_passage"`` (default) or ``"orchard"``.
    prediction_dt_fh, horizon_fh : float
        Step and longest look-ahead of the long-term prediction [fh].
    start : str
        ``"install"`` (filter runs from the first record with d₀ ≈ 0) or ``"detection"``.
    tune_noise : bool
        Auto-tune the growth random-walk std from the innovations (:class:`InnovationNoiseTuner`,
        the outer correction loop; on by default). The tuner may only inflate the std, within
        [1, 10] x its prior: innovations larger than the model expects (normalised mean square
        > 1.5) mean the growth changes faster than assumed; innovations smaller than expected are
        left alone, because shrinking the process noise then made the 90 % intervals too narrow
        (paper-sized study: coverage 0.84 / 0.80 for F_co / F_AS with a two-sided tuner, 0.92 /
        0.92 with this one; RA 0.863 / 0.874 against 0.874 / 0.851 without tuning).
    estimate_noise : bool
        Set the snapshot noise s_e of each history from its own records up to detection
        (:func:`snapshot_noise_fraction`).
    alpha, lam, beta : float
        α-λ settings; ``alpha_ph`` the prognostic-horizon bound as a fraction of EoL.
    keep_distributions : int
        Keep the RUL distributions of this many histories (for plots).
    ci_seed : int, optional
        Seed of the bootstrap intervals of the metrics (default ``seed``).
    progress : bool
        A progress bar over the faulty histories on stderr (off by default).

    Every default above was chosen on the development testing database (the study's
    ``test-db``, or one of its design and size), on the feature-selection database, or from the
    cited source, as its comment says; none on the evaluation fleet.

    Faulty histories not detected before their end of life are listed in the metrics
    (``undetected_histories``) and count as α-λ failures and as uncovered
    (:mod:`pcm_phm.evaluation.summary`); histories whose filter never reaches φ_crit are
    ``censored_histories`` (no RUL to score).
    """
    missing = [c for c in (*REQUIRED_COLUMNS, feature) if c not in test_features.columns]
    if missing:
        raise InputError(
            "test_features", f"missing columns {missing}", "the testing-database columns"
        )
    if start not in ("install", "detection"):
        raise InputError("start", start, "'install' or 'detection'")
    if not (prediction_dt_fh > 0 and horizon_fh > prediction_dt_fh):
        raise InputError(
            "prediction_dt_fh/horizon_fh", (prediction_dt_fh, horizon_fh), "0 < dt < horizon"
        )
    lo_h, hi_h = float(hazard_degradation[0]), float(hazard_degradation[1])
    med = hazard_median if hazard_median is not None and lo_h < hazard_median < hi_h else None
    hz = HazardZone(lo_h, hi_h, med)
    if threshold not in ("critical", "zone"):
        raise InputError("threshold", threshold, "'critical' or 'zone'")
    if threshold == "critical" and method == "first_passage":
        hz = HazardZone(hz.centre, hz.centre)
    template = model if model is not None else pcm_model(measurement_model, hz, phi_crit)
    occl = template.replace(measurement=measurement_model, hazard_zone=hz)
    settings = PrognosisSettings(
        feature, (hz.lo, hz.hi), int(n_particles), int(seed), resampler, ess_threshold, method,
        float(prediction_dt_fh), float(horizon_fh), start, bool(tune_noise), bool(estimate_noise),
        alpha, lam, beta, alpha_ph, threshold, int(seed if ci_seed is None else ci_seed),
    )  # fmt: skip

    faulty = test_features.loc[~test_features["healthy"].astype(bool)]
    if measurement_model.covariates is not None:  # records brought to the reference condition
        cols = measurement_model.covariates.columns
        missing = [c for c in cols if c not in faulty.columns]
        if missing:
            raise InputError(
                "test_features",
                f"missing covariate columns {missing}",
                "the testing-database columns",
            )
        faulty = faulty.assign(**{feature: measurement_model.adjust(faulty[feature], faulty)})
    pred_rows: list[dict[str, Any]] = []
    track_rows: list[dict[str, Any]] = []
    kept: dict[tuple[int, float], RULDistribution] = {}
    failing: list[int] = []  # faulty with a known end of life
    undetected: list[int] = []  # of those, no alarm before the end of life
    censored: list[int] = []  # faulty, filter never reached φ_crit: no RUL to score
    n_kept = 0
    groups = faulty.groupby("history_id", sort=True)
    bar = tqdm(
        total=groups.ngroups, desc=f"prognose {feature}", unit="history", file=sys.stderr,
        disable=not progress, dynamic_ncols=True,
    )  # fmt: skip
    for _, hist in groups:
        bar.update(1)
        hid = int(hist["history_id"].iloc[0])
        eol = float(hist["eol_fh"].iloc[0])
        (failing if math.isfinite(eol) else censored).append(hid)
        t_det = detections.get(hid)
        if t_det is None or not np.isfinite(float(t_det)):
            if math.isfinite(eol):
                undetected.append(hid)
            continue
        if math.isfinite(eol) and float(t_det) >= eol:
            undetected.append(hid)  # alarmed at or after the end of life: too late
        keep = n_kept < keep_distributions
        p, tr, dists = prognose_history(hist, feature, occl, float(t_det), settings, keep)
        pred_rows += p
        track_rows += tr
        if keep and dists:
            n_kept += 1
            kept.update({(hid, t): d for t, d in dists.items()})
    columns = [
        "history_id", "time_fh", "rul_true_fh", "rul_mean_fh", "rul_median_fh", "rul_p05_fh",
        "rul_p25_fh", "rul_p75_fh", "rul_p95_fh", "degradation_true", "degradation_est",
        "degradation_std", "growth_est_per_fh", "growth_std_per_fh", "ra", "alpha_mass", "ph_mass",
        "censored_fraction", "detection_time_fh", "eol_fh",
        *(eol_probability_column(h) for h in EOL_HORIZONS_FH),
    ]  # fmt: skip
    bar.close()
    predictions = pd.DataFrame(pred_rows, columns=columns)
    tracks = pd.DataFrame(track_rows)
    metrics = summarise(predictions, settings, failing, undetected, len(failing) + len(censored))
    metrics["censored_histories"] = censored
    return PrognosisResult(predictions, tracks, metrics, kept)
