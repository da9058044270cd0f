"""The chain's steps as objects, each chosen from a registry by the chain's settings.

As in scikit-learn's ``Pipeline([(name, estimator), ...])``, a step is an object with a
``fit``/``run`` method, and :meth:`pcm_phm.pipeline.Pipeline.steps` lists them by name:

- ``measurement_model`` (:class:`MeasurementStep`): the feature's measurement model, fitted on
  the feature-selection database;
- ``detection`` (:class:`DetectionStep`): a detector of :data:`pcm_phm.detection.DETECTORS`;
- ``prognosis`` (:class:`PrognosisStep`): a degradation model of :data:`pcm_phm.pcm.MODELS`
  (its factory) and the particle filter's settings.

Registering a detector or a model (:func:`pcm_phm.detection.register_detector`,
:func:`pcm_phm.pcm.register_model`) is how a user brings one; no step needs an edit.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import pandas as pd

from pcm_phm.detection import run_detection
from pcm_phm.detection.detectors import DetectorSpec, get_detector
from pcm_phm.detection.run import DetectionResult
from pcm_phm.pipeline.config import PipelineConfig

if TYPE_CHECKING:  # pragma: no cover
    from pcm_phm.pcm.baselines import PopulationModel
    from pcm_phm.pcm.models import ModelFactory
    from pcm_phm.pcm.results import PrognosisResult
    from pcm_phm.prognosis import MeasurementModel


@dataclass(frozen=True)
class MeasurementStep:
    """Step ``measurement_model``: feature versus degradation, fitted on the feature-selection
    database (:func:`pcm_phm.pcm.prognosis.fit_measurement_model`).

    Attributes
    ----------
    covariates : bool
        With the operating-condition covariates (the model's inputs).
    """

    covariates: bool = True

    def fit(self, fs_features: pd.DataFrame, feature: str) -> MeasurementModel:
        """The measurement model of ``feature`` on the feature-selection records."""
        # lazy: the prognosis (numba, scipy; about 1 s): `pcm-phm detect` runs detection alone
        from pcm_phm.pcm.measurements import fit_measurement_model

        return fit_measurement_model(fs_features, feature, self.covariates)


@dataclass(frozen=True)
class DetectionStep:
    """Step ``detection``: a registered detector and its options over every history of a fleet
    (the healthy baseline from the feature-selection database).

    Attributes
    ----------
    detector : DetectorSpec
        From :data:`pcm_phm.detection.DETECTORS`.
    options : tuple of (name, value)
        Options other than the detector's defaults (checked by
        :func:`pcm_phm.detection.run_detection`).
    """

    detector: DetectorSpec
    options: tuple[tuple[str, Any], ...] = ()

    @classmethod
    def from_config(cls, config: PipelineConfig) -> DetectionStep:
        """The step ``config.detector`` names, with ``config.detector_options``."""
        return cls(get_detector(config.detector), tuple(config.detector_options))

    def run(self, fs_features: pd.DataFrame, fleet: pd.DataFrame, feature: str) -> DetectionResult:
        """Detection with ``feature`` on every history of ``fleet``."""
        return run_detection(fs_features, fleet, feature, self.detector.name, **dict(self.options))


@dataclass(frozen=True)
class PrognosisStep:
    """Step ``prognosis``: a registered degradation model and the filter's settings over every
    detected faulty history (:func:`pcm_phm.pcm.prognose_database`).

    Attributes
    ----------
    factory : ModelFactory
        The degradation model's factory (:data:`pcm_phm.pcm.MODELS`).
    particles, seed, method, threshold, tune_noise, rul_pool, rul_max_step, rul_spread
        The filter's settings (:class:`~pcm_phm.pipeline.PipelineConfig`).
    """

    factory: ModelFactory
    particles: int = 1000
    seed: int = 0
    method: str = "first_passage"
    threshold: str = "critical"
    tune_noise: bool = True
    rul_pool: float = 0.0
    rul_max_step: float = 0.0
    rul_spread: float = 1.0

    @classmethod
    def from_config(cls, config: PipelineConfig) -> PrognosisStep:
        """The step of the model ``config.model`` names (:class:`~pcm_phm.errors.InputError`
        ``model`` for an unknown name), with the filter's settings of ``config``."""
        # lazy: the prognosis (numba, scipy; about 1 s): `pcm-phm detect` runs detection alone
        from pcm_phm.pcm.models import get_model

        c = config
        return cls(
            get_model(c.model), c.particles, c.seed, c.method, c.threshold, c.tune_noise,
            c.rul_pool, c.rul_max_step, c.rul_spread,
        )  # fmt: skip

    def run(
        self,
        fleet: pd.DataFrame,
        feature: str,
        measurement_model: MeasurementModel,
        detection: DetectionResult,
        hazard: tuple[float, float],
        phi_crit: float | None,
        critical_spread: tuple[float, float],
        progress: bool = False,
        workers: int = 1,
        population: PopulationModel | None = None,
    ) -> PrognosisResult:
        """Every detected faulty history of ``fleet`` (the records the chain keeps) prognosed
        and scored."""
        # lazy: the prognosis (numba, scipy; about 1 s), as above
        from pcm_phm.pcm.prognosis import detection_times, prognose_database

        return prognose_database(
            fleet, feature, measurement_model, detection_times(detection.per_history),
            hazard_degradation=hazard, phi_crit=phi_crit, n_particles=self.particles,
            seed=self.seed, method=self.method, threshold=self.threshold,
            tune_noise=self.tune_noise, critical_spread=critical_spread, progress=progress,
            workers=workers, population=population, factory=self.factory, rul_pool=self.rul_pool,
            rul_max_step=self.rul_max_step, rul_spread=self.rul_spread,
        )  # fmt: skip
