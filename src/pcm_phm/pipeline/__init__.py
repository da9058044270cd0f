"""The monitoring chain: measurement model → detection → prognosis on a fleet.

- :mod:`.config` -- :class:`PipelineConfig`, the chain's settings declared once (the
  ``prognose`` flags, the API's documentation and the study's keys come from its fields);
- :mod:`.steps` -- the steps as objects chosen from the registries (a detector, a degradation
  model);
- :mod:`.chain` -- :class:`Pipeline` (``Pipeline(config, feature).fit(fs_records).run(fleet)``)
  and :class:`FleetResult`.

``PipelineConfig`` is imported at once (no numpy: the CLI and the API read its fields at their
start-up); the chain and its steps on first use.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from pcm_phm.pipeline.config import (
    POPULATION_WEIGHT,
    PREDICTION_METHODS,
    THRESHOLDS,
    PipelineConfig,
)

if TYPE_CHECKING:  # pragma: no cover
    from pcm_phm.pipeline.chain import FleetResult as FleetResult
    from pcm_phm.pipeline.chain import Pipeline as Pipeline
    from pcm_phm.pipeline.steps import DetectionStep as DetectionStep
    from pcm_phm.pipeline.steps import MeasurementStep as MeasurementStep
    from pcm_phm.pipeline.steps import PrognosisStep as PrognosisStep

_LAZY = {
    "Pipeline": "chain",
    "FleetResult": "chain",
    "DetectionStep": "steps",
    "MeasurementStep": "steps",
    "PrognosisStep": "steps",
}

__all__ = [
    "POPULATION_WEIGHT",
    "PREDICTION_METHODS",
    "THRESHOLDS",
    "DetectionStep",
    "FleetResult",
    "MeasurementStep",
    "Pipeline",
    "PipelineConfig",
    "PrognosisStep",
]


def __getattr__(name: str) -> Any:
    """Lazy exports: the chain and its steps (numpy, pandas, the detection)."""
    if name in _LAZY:
        # lazy: the chain imports numpy, pandas and the detection; the settings do not
        import importlib

        return getattr(importlib.import_module(f"pcm_phm.pipeline.{_LAZY[name]}"), name)
    raise AttributeError(f"module 'pcm_phm.pipeline' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted({*globals(), *__all__})
