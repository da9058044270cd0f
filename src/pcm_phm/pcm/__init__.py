"""The PCM side of the prognosis: covariates, priors with their sources, the fleet run.

:mod:`pcm_phm.prognosis` knows nothing of the PCM's columns; this package links the PCM's
features and testing databases to it (:mod:`.prognosis`); the fleet chain's degradation models
by name (:mod:`.models`: :func:`register_model`, ``"occlusion"`` by default).
"""

from __future__ import annotations

from pcm_phm.pcm.models import (
    DEFAULT_MODEL,
    MODELS,
    FunctionFactory,
    ModelFactory,
    OcclusionFactory,
    get_model,
    register_model,
)
from pcm_phm.pcm.prognosis import (
    COVARIATE_TERMS,
    EOL_HORIZONS_FH,
    OcclusionPriors,
    PrognosisResult,
    PrognosisSettings,
    detection_times,
    eol_probability_column,
    fit_measurement_model,
    history_measurements,
    pcm_model,
    physics_clogging_law,
    prognose_database,
    prognose_history,
)

__all__ = [
    "COVARIATE_TERMS",
    "DEFAULT_MODEL",
    "EOL_HORIZONS_FH",
    "MODELS",
    "FunctionFactory",
    "ModelFactory",
    "OcclusionFactory",
    "OcclusionPriors",
    "PrognosisResult",
    "PrognosisSettings",
    "detection_times",
    "eol_probability_column",
    "fit_measurement_model",
    "get_model",
    "history_measurements",
    "pcm_model",
    "physics_clogging_law",
    "prognose_database",
    "prognose_history",
    "register_model",
]
