"""Detection and particle-filter prognosis on recorded runs (``pcm-phm assess``).

Each run is fed, as one chunk, to the causal online :class:`~pcm_phm.records.monitor.Monitor`
(blocks, healthy baseline from an initial span or the training runs, the registry detector of
:mod:`pcm_phm.detection`, the HI particle filter of :mod:`pcm_phm.records.hi_model`): a row at
time t depends only on the samples before t, never on the length or the end of the file.
Training runs (run-to-failure records, offline) give the prior: their end of life is the first
raw sample at or above the failure dP, also when that is the last sample.

Everything time-like is in the file's own time unit.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pandas as pd
from numpy.typing import NDArray

from pcm_phm.errors import InputError
from pcm_phm.prognosis.rul import RULDistribution
from pcm_phm.records.blocks import Blocks, block_means
from pcm_phm.records.hi_model import HIPrior, fit_hi_prior
from pcm_phm.records.monitor import (
    DEFAULT_BLOCK_SAMPLES,
    OUTPUT_COLUMNS,
    AssessConfig,
    Monitor,
)
from pcm_phm.records.readers import RecordedRun

FloatArray = NDArray[np.float64]
__all__ = [
    "OUTPUT_COLUMNS",
    "AssessConfig",
    "Monitor",
    "RunAssessment",
    "assess_run",
    "assess_runs",
    "learn_prior",
]


@dataclass(frozen=True)
class RunAssessment:
    """Result of :func:`assess_run` for one run, on the report grid (every ``predict_every``).

    ``rul_*`` are NaN before detection; ``rul_censored`` is the share of the RUL distribution cut
    at the horizon; ``detection_time`` is NaN if no fault was declared. ``distributions`` holds
    the RUL distribution of each prediction (None before detection), ``physics_distributions``
    the particle filter's own when the prediction is pooled with the training runs'
    similarity posterior.
    """

    name: str
    time: FloatArray
    alarm: NDArray[np.bool_]
    confidence: FloatArray
    rul_mean: FloatArray
    rul_median: FloatArray
    rul_p05: FloatArray
    rul_p95: FloatArray
    rul_censored: FloatArray
    detection_time: float
    threshold_pa: float
    distributions: tuple[RULDistribution | None, ...] = field(default=(), repr=False)
    physics_distributions: tuple[RULDistribution | None, ...] = field(default=(), repr=False)
    failed_time: float = math.nan
    flagged: dict[str, int] = field(default_factory=dict)
    blocks: Blocks | None = field(default=None, repr=False)
    hi_estimate_pa: FloatArray | None = field(default=None, repr=False)
    baseline_span: float = math.nan

    def to_pandas(self) -> pd.DataFrame:
        """The output rows (:data:`~pcm_phm.records.monitor.OUTPUT_COLUMNS`)."""
        df = pd.DataFrame({c: getattr(self, c) for c in OUTPUT_COLUMNS})
        df["alarm"] = df["alarm"].astype(bool)
        return df


def training_blocks(run: RecordedRun, config: AssessConfig, reference_flow: float | None) -> Blocks:
    """Block means of a whole training run (offline: its last block included)."""
    dt = config.block_dt
    if dt is None:
        dt = float(f"{DEFAULT_BLOCK_SAMPLES * float(np.median(np.diff(run.time))):.12g}")
    return block_means(run.time, run.dp_pa, dt, run.flow, config.min_flow_fraction, reference_flow)


def learn_prior(
    train: Sequence[RecordedRun],
    failure_dp_pa: float,
    config: AssessConfig | None = None,
    **prior_options: Any,
) -> HIPrior:
    """Fit the HI prior (templates, noise, baseline, reference flow) on run-to-failure runs.

    A training run's end of life is its first raw sample at or above ``failure_dp_pa``; a run
    that never reaches it raises :class:`InputError`. ``prior_options`` go to
    :func:`~pcm_phm.records.hi_model.fit_hi_prior` (noise inflation, clock noise, rate walk...).
    """
    config = config or AssessConfig()
    eols = []
    for r in train:
        eol = r.first_crossing(failure_dp_pa)
        if not np.isfinite(eol):
            raise InputError(
                "train", r.name, "run-to-failure runs whose dP reaches --failure-dp at some time"
            )
        eols.append(eol)
    flows = [r.flow[r.flow > 0] for r in train if r.flow is not None]
    ref = config.reference_flow
    if ref is None and flows and sum(f.size for f in flows):
        ref = float(np.median(np.concatenate(flows)))
    blocks = [training_blocks(r, config, ref) for r in train]
    return fit_hi_prior(blocks, failure_dp_pa, eols=eols, reference_flow=ref, **prior_options)


def assess_run(
    run: RecordedRun,
    failure_dp_pa: float,
    prior: HIPrior | None = None,
    config: AssessConfig | None = None,
    keep_distributions: bool = False,
) -> RunAssessment:
    """Detection and prognosis on one recorded run: the :class:`Monitor` fed the whole run.

    Parameters
    ----------
    run : RecordedRun
        The recorded run (dP in [Pa]).
    failure_dp_pa : float
        Failure threshold on the filter dP [Pa].
    prior : HIPrior, optional
        Learnt with :func:`learn_prior`; without it a weak default from the run's baseline.
    config : AssessConfig, optional
        Detector, filter and output settings.
    keep_distributions : bool
        Keep every RUL distribution in the result (for the α-λ metric).
    """
    config = config or AssessConfig()
    mon = Monitor(failure_dp_pa, prior, config, keep_distributions=keep_distributions)
    mon.update(run.time, run.dp_pa, run.flow, run.temperature_c)
    rows = mon.rows
    if len(mon.blocks.time) < config.window + 2:
        raise InputError("file", run.name, f"at least {config.window + 2} blocks of data")
    return RunAssessment(
        name=run.name,
        **{c: rows[c].to_numpy() for c in OUTPUT_COLUMNS},
        detection_time=mon.detection_time,
        threshold_pa=mon.threshold_pa,
        distributions=mon.distributions if keep_distributions else (),
        physics_distributions=mon.physics_distributions if keep_distributions else (),
        failed_time=mon.failed_time,
        flagged=mon.flagged,
        blocks=mon.blocks,
        hi_estimate_pa=mon.hi_estimate_pa,
        baseline_span=mon.baseline_span,
    )


def assess_runs(
    runs: Sequence[RecordedRun],
    failure_dp_pa: float,
    train: Sequence[RecordedRun] = (),
    config: AssessConfig | None = None,
) -> pd.DataFrame:
    """Assess several runs; one table with a ``run`` column when there are several runs."""
    config = config or AssessConfig()
    prior = learn_prior(train, failure_dp_pa, config) if len(train) else None
    frames = []
    for run in runs:
        df = assess_run(run, failure_dp_pa, prior, config).to_pandas()
        if len(runs) > 1:
            df.insert(0, "run", run.name)
        frames.append(df)
    return pd.concat(frames, ignore_index=True)
