"""Particle-filter prognosis: a declared model interface, a generic SIR filter, models, RUL.

Split by concern, and knowing nothing of the PCM (its columns, priors and the link from features
to measurements live in :mod:`pcm_phm.pcm`):

- :mod:`.interface` — :class:`DegradationModel` (states, inputs, outputs, events as data;
  ``next_state``, ``output``, ``log_likelihood``, ``event_state``, ``hazard``/``threshold_met``;
  default propagation, first passage and filter step built on ``next_state``);
- :mod:`.rng` — the one random stream (:class:`KernelRandom`); :mod:`.resampling` — one compiled
  implementation per scheme;
- :mod:`.filter` — :class:`ParticleFilter`; :mod:`.prediction` — long-term prediction;
  :mod:`.rul` — :class:`RULDistribution`;
- :mod:`.models` — :class:`OcclusionModel`, :class:`HIDegradationModel`,
  :class:`ExponentialHIModel`; :mod:`.measurement` — :class:`MeasurementModel`;
  :mod:`.hazard` — :class:`HazardZone`; :mod:`.tuning` — :class:`InnovationNoiseTuner`;
- :mod:`.run` — a model run over a history (filtering, then predictions from a time on);
- :mod:`.progpy` (extra ``[progpy]``) — NASA ProgPy interoperability.
"""

from __future__ import annotations

from pcm_phm.prognosis.covariates import CovariateAdjustment, RecordConditions
from pcm_phm.prognosis.filter import ParticleFilter, StateEstimate
from pcm_phm.prognosis.hazard import HazardZone
from pcm_phm.prognosis.interface import DegradationModel, Inputs, StepResult
from pcm_phm.prognosis.measurement import MeasurementModel
from pcm_phm.prognosis.models import (
    ExponentialHIModel,
    HIDegradationModel,
    HIPrior,
    OcclusionModel,
    Templates,
)
from pcm_phm.prognosis.prediction import predict_time_of_event
from pcm_phm.prognosis.resampling import RESAMPLERS, get_resampler
from pcm_phm.prognosis.rng import KernelRandom
from pcm_phm.prognosis.rul import RULDistribution, weighted_quantile
from pcm_phm.prognosis.table_fit import isotonic
from pcm_phm.prognosis.tuning import InnovationNoiseTuner

__all__ = [
    "RESAMPLERS",
    "CovariateAdjustment",
    "DegradationModel",
    "ExponentialHIModel",
    "HIDegradationModel",
    "HIPrior",
    "HazardZone",
    "InnovationNoiseTuner",
    "Inputs",
    "KernelRandom",
    "MeasurementModel",
    "OcclusionModel",
    "ParticleFilter",
    "RULDistribution",
    "RecordConditions",
    "StateEstimate",
    "StepResult",
    "Templates",
    "get_resampler",
    "isotonic",
    "predict_time_of_event",
    "weighted_quantile",
]
