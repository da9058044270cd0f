"""What a fleet prognosis gives: its settings, its result (predictions, tracks, metrics), the
look-aheads of its end-of-life probabilities, and two readers of a testing database's outputs
(detection times, the units' critical spread). :func:`pcm_phm.pcm.prognosis.prognose_database`
produces a :class:`PrognosisResult`; the maintenance decisions and the figures read it."""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pandas as pd

from pcm_phm.io import atomic_path, write_json_atomic
from pcm_phm.prognosis import RULDistribution
from pcm_phm.reprs import short_repr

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
RUL distribution (``RULDistribution.cdf``): what a replacement decision needs (the decisions,
:mod:`pcm_phm.maintenance` interpolates between them). Not tuned: the snapshot step (50 fh) and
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
    critical_spread: tuple[float, float] = (1.0, 0.0)
    rul_pool: float = 0.0
    rul_max_step: float = 0.0
    rul_spread: float = 1.0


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
    components : dict
        With a population model, ``{"particle_filter": the physics filter's own predictions}``
        (same columns as ``predictions``, same rows), scored beside the pooled prediction.
    """

    __repr__ = short_repr

    predictions: pd.DataFrame
    tracks: pd.DataFrame
    metrics: dict[str, Any]
    distributions: dict[tuple[int, float], RULDistribution] = field(default_factory=dict)
    components: dict[str, pd.DataFrame] = field(default_factory=dict)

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
        # lazy: matplotlib, only when the figures are drawn
        from pcm_phm.pcm.plots import prognosis_figures, save_figures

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


def critical_spread(manifest: dict[str, Any]) -> tuple[float, float]:
    """(mean, std) of a unit's critical degradation from a testing manifest (``(1, 0)``: a sharp
    threshold, for databases built before the units had their own critical occlusion)."""
    value = manifest.get("critical_degradation")
    if isinstance(value, list | tuple) and len(value) == 2:
        return float(value[0]), float(value[1])
    return 1.0, 0.0
