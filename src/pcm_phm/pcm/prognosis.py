"""The PCM side of the prognosis: priors, the link from features to measurements, the fleet run.

:mod:`pcm_phm.prognosis` is generic; what makes it the PCM's HP-filter prognosis is here:

- the operating-condition covariates of the features (:data:`COVARIATE_TERMS`: sensor readings
  only) and the measurement model fitted on the feature-selection database
  (:func:`fit_measurement_model`);
- the degradation model by name (:mod:`pcm_phm.pcm.models`: :func:`register_model`), by default
  the occlusion model with the nominal parameter table's growth law
  (:func:`physics_clogging_law`) and its priors and noises from ``priors.toml`` with their
  sources (:class:`OcclusionPriors`, :func:`pcm_model`);
- a testing-database history as measurement times, records and inputs
  (:func:`history_measurements`, with the covariates and the measurement model in
  :mod:`pcm_phm.pcm.measurements`), and the prognosis of every detected faulty history of a
  testing database (:func:`prognose_database`, here), scored by :mod:`pcm_phm.evaluation.scoring`
  into a :class:`~pcm_phm.pcm.results.PrognosisResult` (:mod:`pcm_phm.pcm.results`: settings,
  result, end-of-life look-aheads). The names of both are re-exported here.

For each faulty history that was detected, the particle filter runs on the history's feature
values (records of one time are one measurement, each compared with the prediction at its own
operating condition, the model's inputs), from the installation of the filter (d ≈ 0, the
default) or from detection; from the detection time on, every measurement time with a positive
true RUL gets a long-term prediction (first passage to the threshold). The first-passage
threshold is by default the critical degradation d = 1 (the scored event); ``threshold="zone"``
draws it from the hazard-zone pdf instead.
"""

from __future__ import annotations

import math
import sys
from collections.abc import Mapping
from typing import Any

import numpy as np
import pandas as pd
from tqdm import tqdm

from pcm_phm.errors import InputError, is_number
from pcm_phm.evaluation.scoring import score_prediction, summarise
from pcm_phm.parallel import fork_map
from pcm_phm.pcm.baselines import PopulationModel, indicator
from pcm_phm.pcm.measurements import (
    COVARIATE_TERMS,
    fit_measurement_model,
    history_measurements,
)
from pcm_phm.pcm.models import (
    DEFAULT_MODEL,
    PRIORS_FILE,
    ModelFactory,
    OcclusionFactory,
    OcclusionPriors,
    get_model,
    pcm_model,
    physics_clogging_law,
)
from pcm_phm.pcm.results import (
    EOL_HORIZONS_FH,
    PrognosisResult,
    PrognosisSettings,
    critical_spread,
    detection_times,
    eol_probability_column,
)
from pcm_phm.prognosis import (
    DegradationModel,
    HazardZone,
    InnovationNoiseTuner,
    KernelRandom,
    MeasurementModel,
    OcclusionModel,
    RULDistribution,
)
from pcm_phm.prognosis.run import FilterSettings, run_history
from pcm_phm.prognosis.smoothing import TemporalPool
from pcm_phm.prognosis.tuning import snapshot_noise_fraction

__all__ = [  # the priors and the occlusion model's construction live in pcm_phm.pcm.models
    "COVARIATE_TERMS",
    "EOL_HORIZONS_FH",
    "PRIORS_FILE",
    "OcclusionPriors",
    "PrognosisResult",
    "PrognosisSettings",
    "critical_spread",
    "detection_times",
    "eol_probability_column",
    "fit_measurement_model",
    "history_measurements",
    "pcm_model",
    "physics_clogging_law",
    "prognose_database",
    "prognose_history",
]

TUNER_BOUNDS = (1.0, 10.0)  # the growth-noise std stays in [1, 10] x its prior (inflation only)
# chosen on the development testing DB (coverage figures in prognose_database's docstring)
REQUIRED_COLUMNS = ("history_id", "time_fh", "healthy", "degradation", "eol_fh", "rul_fh")


def _history_rng(seed: int, history_id: int) -> KernelRandom:
    return KernelRandom(np.random.SeedSequence([int(seed), int(history_id)]))


def prognose_history(
    history: pd.DataFrame,
    feature: str,
    model: DegradationModel,
    detection_time_fh: float,
    settings: PrognosisSettings,
    keep_distributions: bool = False,
    population: PopulationModel | None = None,
    *,
    factory: ModelFactory | None = None,
    measurement: MeasurementModel | None = None,
) -> tuple[
    list[dict[str, Any]], list[dict[str, Any]], dict[float, RULDistribution], list[dict[str, Any]]
]:
    """Run the filter on one history; returns prediction rows, track rows, kept distributions
    and the physics filter's own prediction rows.

    ``factory`` (default: the registered ``"occlusion"``, :mod:`pcm_phm.pcm.models`) adapts
    ``model`` to the history: its start at detection (``settings.start``), its snapshot noise
    (``settings.estimate_noise``), the field the tuner scales and the state reported as the growth
    rate. ``measurement``: the feature's measurement model (default ``model.measurement`` of an
    :class:`~pcm_phm.prognosis.OcclusionModel`).

    With a ``population`` model the prediction is the linear pool of the particle filter's RUL
    distribution (weight 1 − w) and the population's similarity posterior given the history's
    records up to the prediction time (weight w, :class:`~pcm_phm.pcm.baselines.PopulationModel`);
    the particle filter's own rows are returned beside (empty without a population)."""
    fac = get_model(DEFAULT_MODEL) if factory is None else factory
    if measurement is not None:
        mm = measurement
    elif isinstance(model, OcclusionModel):
        mm = model.measurement
    else:
        raise InputError("measurement", None, f"the measurement model of {type(model).__name__}")
    hm = history_measurements(history, feature, model.inputs, mm.covariates)
    if hm.times.size == 0:
        return [], [], {}, []
    if settings.start == "detection":
        i0 = min(int(np.searchsorted(hm.times, detection_time_fh)), hm.times.size - 1)
        z0 = mm.adjust(hm.records[i0], hm.inputs[i0])
        d_guess = float(np.clip(mm.invert(np.mean(z0)), 0.0, None))
        model = fac.start_at(model, d_guess)
        hm = hm.since(i0)
    prior_noise = fac.noise_fraction(model) if settings.estimate_noise else None
    if prior_noise is not None:
        # the inputs carry their records' shifts, computed for the whole history at once
        # (history_measurements); each record's adjustment reads its own covariates only, so
        # the estimate below still uses the records up to detection alone
        at_reference = [mm.adjust(z, u) for z, u in zip(hm.records, hm.inputs, strict=True)]
        s_e = snapshot_noise_fraction(
            mm, hm.times, at_reference, detection_time_fh, default=prior_noise
        )
        model = fac.with_noise_fraction(model, s_e)
    eol = hm.eol_fh
    fset = FilterSettings(
        settings.n_particles, settings.resampler, settings.ess_threshold, settings.method,
        settings.prediction_dt_fh, settings.horizon_fh,
    )  # fmt: skip
    keep_every = 10 if keep_distributions else 0
    fset = FilterSettings(**{**fset.__dict__, "save_every": keep_every})
    tuner = (
        InnovationNoiseTuner(fac.tuned_field, bounds=TUNER_BOUNDS)
        if settings.tune_noise and fac.tuned_field is not None
        else None
    )

    def scored(t: float) -> bool:
        return t >= detection_time_fh - 1e-9 and eol - t > 0

    preds: list[dict[str, Any]] = []
    physics: list[dict[str, Any]] = []
    tracks: list[dict[str, Any]] = []
    kept: dict[float, RULDistribution] = {}
    sim = population.filter(hm.history_id, settings.horizon_fh) if population else None
    pool = TemporalPool(settings.rul_pool) if settings.rul_pool > 0 else None
    k_step = settings.rul_max_step
    last: tuple[float, float, float] | None = (
        None  # (t, degradation est, std) of the last prediction
    )
    if sim is not None:
        hi = indicator(history, feature, mm)
        hi_t, hi_z = hi["time_fh"].to_numpy(float), hi["hi"].to_numpy(float)
    j_hi = 0
    steps = run_history(
        model, hm.times, hm.records, hm.inputs, settings=fset,
        rng=_history_rng(settings.seed, hm.history_id), predict=scored, tuner=tuner,
    )  # fmt: skip
    for step, z, dtrue in zip(steps, hm.records, hm.degradation_true, strict=True):
        t = step.time
        growth, growth_std = fac.rate(step.estimate)
        tracks.append(
            {
                "history_id": hm.history_id,
                "time_fh": t,
                "feature_mean": float(np.mean(z)),
                "degradation_true": float(dtrue),
                "degradation_est": step.degradation_mean,
                "degradation_std": step.degradation_std,
                "growth_est_per_fh": growth,
                "growth_noise_std": fac.tuned_value(step.model),
            }
        )
        if sim is not None:  # the similarity posterior sees the records up to t only
            while j_hi < hi_t.size and hi_t[j_hi] <= t + 1e-9:
                sim.update(float(hi_t[j_hi]), float(hi_z[j_hi]))
                j_hi += 1
        dist = step.prediction
        if dist is None:
            continue
        r_true = eol - t
        common = {
            "degradation_true": float(dtrue),
            "degradation_est": step.degradation_mean,
            "degradation_std": step.degradation_std,
            "growth_est_per_fh": growth,
            "growth_std_per_fh": growth_std,
        }
        if sim is not None and population is not None:
            physics.append(_prediction_row(dist, hm.history_id, t, r_true, eol,
                                           detection_time_fh, settings, common))  # fmt: skip
            w = population.weight
            dist = RULDistribution.mixture([dist, sim.predict(t)], [1.0 - w, w])
        if pool is not None:  # the reported distribution moves smoothly unless the data jump
            bound = None  # a step the data do not explain moves the median by <= K x dt
            still = last is not None and abs(step.degradation_mean - last[1]) <= last[2]
            if k_step > 0 and last is not None and t > last[0] and still:
                bound = k_step * (t - last[0])
            dist = pool.update(dist, max_step=bound)
        # the reported interval's width, calibrated on the development fleet (the pool keeps
        # the uncalibrated distribution: the median and its smoothing do not change)
        dist = dist.spread(settings.rul_spread)
        last = (t, step.degradation_mean, step.degradation_std)
        preds.append(
            _prediction_row(
                dist, hm.history_id, t, r_true, eol, detection_time_fh, settings, common
            )
        )
        if keep_distributions:
            kept[t] = dist
    return preds, tracks, kept, physics


def _prediction_row(
    dist: RULDistribution,
    history_id: int,
    t: float,
    r_true: float,
    eol: float,
    detection_time_fh: float,
    settings: PrognosisSettings,
    common: Mapping[str, float],
) -> dict[str, Any]:
    """One prediction row (:attr:`PrognosisResult.predictions`) from its RUL distribution.

    The part of the distribution censored at the prediction horizon (no failure within
    ``settings.horizon_fh``) is reported at the horizon: the mean and the percentiles are
    finite, lower bounds of the uncensored ones when ``censored_fraction`` > 0."""
    cap = float(settings.horizon_fh)
    p05, p25, p50, p75, p95 = np.minimum(dist.percentile([5.0, 25.0, 50.0, 75.0, 95.0]), cap)
    return {
        "history_id": history_id,
        "time_fh": t,
        "rul_true_fh": r_true,
        "rul_mean_fh": float(np.dot(dist.weights, np.minimum(dist.samples, cap))),
        "rul_median_fh": float(p50),
        "rul_p05_fh": float(p05),
        "rul_p25_fh": float(p25),
        "rul_p75_fh": float(p75),
        "rul_p95_fh": float(p95),
        **common,
        **score_prediction(dist, r_true, eol, settings.alpha, settings.alpha_ph),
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


def prognose_database(
    test_features: pd.DataFrame,
    feature: str,
    measurement_model: MeasurementModel,
    detections: Mapping[int, float | None],
    *,
    hazard_degradation: tuple[float, float] = (0.9, 1.1),  # the manifest's band is passed in
    hazard_median: float | None = 1.0,  # definition: d = 1 is φ_crit (the scored event)
    threshold: str = "critical",  # development DB: "zone" over-covered (see below)
    critical_spread: tuple[float, float] = (1.0, 0.0),  # the testing manifest's, from the units
    phi_crit: float | None = None,  # the manifest's, else the nominal filter (physics table)
    n_particles: int = 1000,  # study config [prognosis] particles
    seed: int = 0,
    model: OcclusionModel | None = None,  # default pcm_model: priors.toml gives each source
    factory: str | ModelFactory = DEFAULT_MODEL,  # the occlusion model (pcm_phm.pcm.models)
    resampler: str = "systematic",  # standard SIR choice (Douc & Cappé 2005), not tuned
    ess_threshold: float | None = None,  # resample every step (plain SIR), not tuned
    method: str = "first_passage",  # study config [prognosis] method
    prediction_dt_fh: float = 25.0,  # numerical step [fh], half the 50 fh snapshot step; not tuned
    horizon_fh: float = 50_000.0,  # > 8 x the 6000 fh design life (debris model); not tuned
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
    workers: int = 1,
    population: PopulationModel | None = None,
    rul_pool: float = 0.0,
    rul_max_step: float = 0.0,
    rul_spread: float = 1.0,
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
    critical_spread : (float, float)
        Mean and std of a unit's critical degradation φ_crit,unit/φ_crit [-] over the fleet's
        units (the testing manifest's ``critical_degradation``: sampled from the uncertainty
        model, no history involved). Each unit fails at its own critical occlusion, unknown to the
        monitor: with a std > 0 the ``"critical"`` threshold is uniform with that mean and std
        (a sharp threshold at 1 otherwise).
    n_particles, seed, resampler, ess_threshold
        Particle-filter settings; each history's generator comes from SeedSequence([seed, id]).
    phi_crit : float, optional
        Critical occlusion of the fleet [-] (the testing manifest's ``phi_crit``); default from the
        nominal filter model (:func:`physics_clogging_law`).
    model : OcclusionModel, optional
        Template for the occlusion model (priors, noises, growth shape); its measurement model
        and hazard zone are replaced by the arguments. Default :func:`pcm_model`.
    factory : str or ModelFactory
        The degradation model: a name registered with :func:`~pcm_phm.pcm.models.register_model`
        (default ``"occlusion"``, the PCM's :class:`~pcm_phm.prognosis.OcclusionModel`) or a
        :class:`~pcm_phm.pcm.models.ModelFactory`; it builds the model from
        ``measurement_model``, the hazard zone and ``phi_crit`` and adapts it to each history.
        A ``model`` template goes with the occlusion model only.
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
    workers : int
        Histories prognosed in this many processes (default 1: this one); the results do not
        depend on it.
    population : PopulationModel, optional
        The training fleet's similarity posterior to pool with the particle filter
        (:func:`prognose_history`); the particle filter's own predictions are then in
        ``components["particle_filter"]``.
    rul_pool : float
        Weight β of the previous pooled prediction in the reported one
        (:class:`~pcm_phm.prognosis.smoothing.TemporalPool`: the exponentially weighted pool of
        the history's predictions so far, each conditioned on the unit running at t); 0 reports
        each prediction as it is. The particle filter's own rows are not pooled.
    rul_max_step : float
        Bound K of the reported median's unexplained move, a multiple of the step
        (:meth:`~pcm_phm.prognosis.smoothing.TemporalPool.update`); 0 = off.
    rul_spread : float
        Factor on each reported distribution's spread about its median
        (:meth:`~pcm_phm.prognosis.rul.RULDistribution.spread`): the calibration of the
        intervals' width; 1 reports them as predicted. The particle filter's own rows keep
        theirs.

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
    if not is_number(rul_pool) or not 0.0 <= rul_pool < 1.0:
        raise InputError("rul_pool", rul_pool, "a weight in [0, 1)")
    if not is_number(rul_max_step) or not rul_max_step >= 0.0:
        raise InputError("rul_max_step", rul_max_step, "a multiple of the step >= 0 (0: off)")
    if not is_number(rul_spread) or not (math.isfinite(rul_spread) and rul_spread > 0.0):
        raise InputError("rul_spread", rul_spread, "a spread factor > 0 (1: as predicted)")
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
        mean, sd = (float(v) for v in critical_spread)
        half = math.sqrt(3.0) * sd  # a uniform threshold with the units' mean and std
        hz = HazardZone(mean - half, mean + half) if sd > 0 else HazardZone(hz.centre, hz.centre)
    fac = get_model(factory)
    if model is not None:
        if not isinstance(fac, OcclusionFactory):
            raise InputError("model", type(model).__name__, "no template with another factory")
        fac = OcclusionFactory(fac.priors, template=model)
    occl = fac.build(measurement_model, hz, phi_crit)
    settings = PrognosisSettings(
        feature, (hz.lo, hz.hi), int(n_particles), int(seed), resampler, ess_threshold, method,
        float(prediction_dt_fh), float(horizon_fh), start, bool(tune_noise), bool(estimate_noise),
        alpha, lam, beta, alpha_ph, threshold, int(seed if ci_seed is None else ci_seed),
        (float(critical_spread[0]), float(critical_spread[1])), float(rul_pool),
        float(rul_max_step), float(rul_spread),
    )  # fmt: skip

    faulty = test_features.loc[~test_features["healthy"].astype(bool)]
    missing = [c for c in occl.inputs if c not in faulty.columns]
    if missing:  # the model's inputs: each record's operating condition
        raise InputError(
            "test_features", f"missing covariate columns {missing}", "the testing-database columns"
        )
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
    jobs: list[tuple[pd.DataFrame, float]] = []  # the detected histories, in id order
    for _, hist in groups:
        hid = int(hist["history_id"].iloc[0])
        eol = float(hist["eol_fh"].iloc[0])
        (failing if math.isfinite(eol) else censored).append(hid)
        t_det = detections.get(hid)
        if t_det is None or not np.isfinite(float(t_det)):
            bar.update(1)
            if math.isfinite(eol):
                undetected.append(hid)
            continue
        if math.isfinite(eol) and float(t_det) >= eol:
            undetected.append(hid)  # alarmed at or after the end of life: too late
        jobs.append((hist, float(t_det)))

    def one(item: tuple[int, tuple[pd.DataFrame, float]]) -> Any:
        i, (hist, t_det) = item  # the first ones keep their distributions (costly to save)
        return prognose_history(
            hist, feature, occl, t_det, settings, i < keep_distributions, population,
            factory=fac, measurement=measurement_model,
        )  # fmt: skip

    # in ``workers`` processes; each history draws from its own seed (seed, history id), so the
    # results do not depend on ``workers``
    results = fork_map(one, list(enumerate(jobs)), workers)
    physics_rows: list[dict[str, Any]] = []
    for i, ((hist, t_det), (p, tr, dists, ph)) in enumerate(zip(jobs, results, strict=True)):
        bar.update(1)
        if i >= keep_distributions and n_kept < keep_distributions:  # an earlier one had none:
            p, tr, dists, ph = prognose_history(  # this one keeps its own, as the serial loop did
                hist, feature, occl, t_det, settings, True, population, factory=fac,
                measurement=measurement_model,
            )  # fmt: skip
        pred_rows += p
        physics_rows += ph
        track_rows += tr
        if n_kept < keep_distributions and dists:
            n_kept += 1
            hid = int(hist["history_id"].iloc[0])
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
    if population is not None:
        metrics["population_weight"] = population.weight
    components = (
        {"particle_filter": pd.DataFrame(physics_rows, columns=columns)}
        if population is not None
        else {}
    )
    return PrognosisResult(predictions, tracks, metrics, kept, components)
