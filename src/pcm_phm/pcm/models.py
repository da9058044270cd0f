"""The degradation models of the fleet chain, by name (docs/architecture.md, "Registries"):
:func:`register_model`.

The fleet chain (:func:`pcm_phm.pcm.prognose_database`, the :class:`~pcm_phm.pipeline.Pipeline`,
``pcm_phm.prognose``, the study) runs whichever degradation model its configuration names
(``PipelineConfig(model=...)``, ``[prognosis] model``, ``pcm-phm prognose --model``). A name
stands for a :class:`ModelFactory`: how the chain builds the model of one feature on one fleet
from what it fitted (the feature's measurement model, the hazard zone, the fleet's critical
occlusion) and how it adapts the model to each history (a start at detection, the history's own
snapshot noise, the field the innovation tuner scales, the state reported as the growth rate).
A plain function ``(measurement, hazard_zone, phi_crit) -> DegradationModel`` is a factory whose
per-history steps leave the model unchanged (:class:`FunctionFactory`).

``"occlusion"`` (:data:`DEFAULT_MODEL`, :class:`OcclusionFactory`) is the PCM's
:class:`~pcm_phm.prognosis.OcclusionModel`: the nominal filter's growth law
(:func:`physics_clogging_law`) with the priors and noises of ``priors.toml``
(:class:`OcclusionPriors`, each with its source; :func:`pcm_model`).
"""

from __future__ import annotations

import math
import os
import tomllib
from abc import ABC, abstractmethod
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field, fields, replace
from pathlib import Path
from typing import Any, ClassVar

from pcm_phm.errors import InputError
from pcm_phm.physics.fluid import get_fluid
from pcm_phm.physics.hp_filter import critical_occlusion
from pcm_phm.physics.params import default_params
from pcm_phm.prognosis import DegradationModel, HazardZone, MeasurementModel, OcclusionModel
from pcm_phm.prognosis.filter import StateEstimate
from pcm_phm.registry import Registry
from pcm_phm.scenarios.debris import DebrisModel, debris_for_occlusion

PRIORS_FILE = Path(__file__).with_name("priors.toml")
DEFAULT_MODEL = "occlusion"
"""The model of the fleet chain unless its configuration names another."""


def physics_clogging_law(
    phi_crit: float | None = None, diameter_m: float | None = None
) -> tuple[float, float]:
    """(φ_crit, a) of the blocking-plus-cake clogging law of the nominal HP filter.

    From the nominal parameter table (no history involved): φ_crit the occlusion at which the
    clean-filter ΔP at rated flow and 40 °C reaches the indicator setting (unless given), and
    a = σ·χ_b·V_crit, the complete-blocking exponent at the debris volume V_crit that gives
    φ_crit (:mod:`pcm_phm.scenarios.debris`); the cake term makes up the rest of −ln(1 − φ_crit).
    The deposit's diameter ``diameter_m`` [m] defaults to the nominal unit's of a mission fleet
    (:func:`pcm_phm.campaigns.calibration.nominal_deposit_diameter`: its debris sources' Sauter
    mean, 3.3 µm; until 2026-12-20 the one-source model's 5 µm, which gave a = 0.80 against the
    deposit's 0.69).
    """
    params = default_params()
    nominal_phi = float(critical_occlusion(params.hp_filter, get_fluid(params.fluid.name)))
    if phi_crit is None:
        phi_crit = nominal_phi
    if diameter_m is None:
        from pcm_phm.campaigns.calibration import nominal_deposit_diameter

        diameter_m = nominal_deposit_diameter(nominal_phi)
    debris = replace(DebrisModel(), particle_diameter_m=float(diameter_m))
    hp = params.hp_filter
    a_open0 = hp.layer_open_fraction[0] * hp.frontal_area_m2
    sigma = 1.5 * debris.shape_factor / (debris.particle_diameter_m * a_open0)
    v_crit = debris_for_occlusion(float(phi_crit), params, debris)
    return float(phi_crit), float(sigma * debris.blocking_fraction * v_crit)


@dataclass(frozen=True)
class OcclusionPriors:
    """Priors and noises of the PCM occlusion model (``priors.toml``, each with its source).

    Field meanings and units: :class:`~pcm_phm.prognosis.OcclusionModel`.
    """

    growth_shape: str
    growth_median_per_fh: float
    growth_gsd: float
    growth_noise_std: float
    degradation_noise_std: float
    d0: float
    d0_std: float
    unit_bias_std: float
    bias_noise_std: float
    noise_fraction: float
    offset_bias_std: float
    sources: Mapping[str, str] = field(default_factory=dict, compare=False, repr=False)

    @classmethod
    def load(cls, path: str | os.PathLike[str] = PRIORS_FILE) -> OcclusionPriors:
        """Read the ``[occlusion]`` table of a priors file; a missing or extra entry is an error."""
        try:
            table = tomllib.loads(Path(path).read_text(encoding="utf-8"))["occlusion"]
        except (OSError, tomllib.TOMLDecodeError, KeyError) as exc:
            raise InputError(
                "priors", str(path), f"a TOML file with an [occlusion] table ({exc})"
            ) from None
        names = [f.name for f in fields(cls) if f.name != "sources"]
        unknown = sorted(set(table) - set(names))
        missing = sorted(set(names) - set(table))
        if unknown or missing:
            raise InputError("priors.occlusion", unknown or missing, f"exactly the entries {names}")
        values: dict[str, Any] = {}
        sources: dict[str, str] = {}
        for name in names:
            entry = table[name]
            if not isinstance(entry, dict) or "value" not in entry or "source" not in entry:
                raise InputError(f"priors.occlusion.{name}", entry, "{ value, unit, source }")
            values[name] = entry["value"]
            sources[name] = str(entry["source"])
        return cls(**values, sources=sources)

    def as_model_fields(self) -> dict[str, Any]:
        """The priors as :class:`~pcm_phm.prognosis.OcclusionModel` keyword arguments."""
        return {f.name: getattr(self, f.name) for f in fields(self) if f.name != "sources"}


def pcm_model(
    measurement_model: MeasurementModel,
    hazard_zone: HazardZone,
    phi_crit: float | None = None,
    priors: OcclusionPriors | None = None,
) -> OcclusionModel:
    """The PCM degradation model: the nominal filter's growth law (:func:`physics_clogging_law`)
    with the priors and noises of ``priors`` (default ``priors.toml``)."""
    phi, a = physics_clogging_law(phi_crit)
    p = priors if priors is not None else OcclusionPriors.load()
    return OcclusionModel(
        measurement_model, hazard_zone, phi_crit=phi, blocking_exponent=a, **p.as_model_fields()
    )


class ModelFactory(ABC):
    """How the fleet chain builds a degradation model and adapts it to each history.

    Subclass it and override :meth:`build`; the per-history steps default to leaving the model
    unchanged. Register an instance with :func:`register_model`.

    Attributes
    ----------
    rate_state : int or None
        Index of the state reported as the growth rate (``growth_est_per_fh``,
        ``growth_std_per_fh`` of the predictions and tracks); None reports NaN.
    tuned_field : str or None
        The model field the innovation tuner scales when the chain tunes the noise
        (``tune_noise``, :class:`~pcm_phm.prognosis.InnovationNoiseTuner`); None: never tuned.
    """

    rate_state: ClassVar[int | None] = None
    tuned_field: ClassVar[str | None] = None

    @abstractmethod
    def build(
        self, measurement: MeasurementModel, hazard_zone: HazardZone, phi_crit: float | None
    ) -> DegradationModel:
        """The model of one feature on one fleet: ``measurement`` the feature's measurement
        model (feature versus degradation, fitted on the feature-selection database),
        ``hazard_zone`` the failure threshold on the degradation [-], ``phi_crit`` the fleet's
        critical occlusion [-] (None: the nominal filter's)."""

    def start_at(self, model: DegradationModel, degradation: float) -> DegradationModel:
        """The model of a filter run from detection (``start="detection"``), its degradation
        estimated at ``degradation`` [-] from the records then. Default: unchanged."""
        return model

    def noise_fraction(self, model: DegradationModel) -> float | None:
        """The model's snapshot noise (a fraction of the measurement spread [-]) that the
        history's own estimate replaces (``estimate_noise``); None (default): not estimated."""
        return None

    def with_noise_fraction(self, model: DegradationModel, fraction: float) -> DegradationModel:
        """The model with the snapshot noise ``fraction`` [-] (after :meth:`noise_fraction`)."""
        return model

    def tuned_value(self, model: DegradationModel) -> float:
        """The value of :attr:`tuned_field` in ``model`` (the tracks' ``growth_noise_std``);
        NaN without one."""
        if self.tuned_field is None:
            return math.nan
        return float(getattr(model, self.tuned_field))

    def rate(self, estimate: StateEstimate) -> tuple[float, float]:
        """Mean and std of the growth rate in a state estimate (:attr:`rate_state`)."""
        k = self.rate_state
        if k is None:
            return math.nan, math.nan
        return float(estimate.mean[k]), float(estimate.std[k])


class FunctionFactory(ModelFactory):
    """A function ``build(measurement, hazard_zone, phi_crit) -> DegradationModel`` as a
    :class:`ModelFactory` whose per-history steps leave the model unchanged."""

    def __init__(
        self, build: Callable[[MeasurementModel, HazardZone, float | None], DegradationModel]
    ) -> None:
        self._build = build

    def build(
        self, measurement: MeasurementModel, hazard_zone: HazardZone, phi_crit: float | None
    ) -> DegradationModel:
        model = self._build(measurement, hazard_zone, phi_crit)
        if not isinstance(model, DegradationModel):
            raise InputError("model", model, "a DegradationModel from the model's factory")
        return model

    def __repr__(self) -> str:
        return f"FunctionFactory({getattr(self._build, '__qualname__', self._build)!r})"


def _occlusion(model: DegradationModel) -> OcclusionModel:
    if not isinstance(model, OcclusionModel):
        raise InputError("model", type(model).__name__, "an OcclusionModel (OcclusionFactory)")
    return model


@dataclass(frozen=True)
class OcclusionFactory(ModelFactory):
    """The PCM's :class:`~pcm_phm.prognosis.OcclusionModel` (registered as ``"occlusion"``).

    Attributes
    ----------
    priors : OcclusionPriors, optional
        Priors and noises (default ``priors.toml``).
    template : OcclusionModel, optional
        A model whose priors, noises and growth shape are kept; its measurement model and
        hazard zone are replaced by the chain's (instead of :func:`pcm_model`).
    """

    rate_state: ClassVar[int | None] = 1  # growth_per_fh
    tuned_field: ClassVar[str | None] = "growth_noise_std"

    priors: OcclusionPriors | None = None
    template: OcclusionModel | None = None

    def build(
        self, measurement: MeasurementModel, hazard_zone: HazardZone, phi_crit: float | None
    ) -> OcclusionModel:
        """:func:`pcm_model` (or the :attr:`template`) with the chain's measurement model and
        hazard zone."""
        template = (
            self.template
            if self.template is not None
            else pcm_model(measurement, hazard_zone, phi_crit, self.priors)
        )
        return template.replace(measurement=measurement, hazard_zone=hazard_zone)

    def start_at(self, model: DegradationModel, degradation: float) -> OcclusionModel:
        """The prior centred at ``degradation``: ``d0`` = it, ``d0_std`` = max(0.1, d/2), no unit
        bias (the records up to detection calibrate it)."""
        return _occlusion(model).replace(
            d0=degradation, d0_std=max(0.1, 0.5 * degradation), unit_bias_std=0.0
        )

    def noise_fraction(self, model: DegradationModel) -> float:
        return _occlusion(model).noise_fraction

    def with_noise_fraction(self, model: DegradationModel, fraction: float) -> OcclusionModel:
        return _occlusion(model).replace(noise_fraction=fraction)


MODELS: Registry[ModelFactory] = Registry("model", "degradation models")
"""The degradation models of the fleet chain by name (:func:`register_model`)."""


def register_model(
    name: str,
    factory: ModelFactory
    | Callable[[MeasurementModel, HazardZone, float | None], DegradationModel],
) -> ModelFactory:
    """Add the degradation model ``name`` (replacing one of that name) and return its factory.

    ``factory``: a :class:`ModelFactory`, or a function ``(measurement, hazard_zone, phi_crit)
    -> DegradationModel`` (:class:`FunctionFactory`). From then on the fleet chain takes the
    name in this process (``PipelineConfig(model=name)``, ``pcm_phm.prognose(model=name)``, the
    study's ``[prognosis] model``); a fresh ``pcm-phm`` process once the module that registers
    it is a plug-in (:func:`pcm_phm.registry.load_plugins`)."""
    if not isinstance(factory, ModelFactory):
        if not callable(factory):
            raise InputError("factory", factory, "a ModelFactory or a function building a model")
        factory = FunctionFactory(factory)
    return MODELS.register(name, factory)


def get_model(name: str | ModelFactory, field: str = "model") -> ModelFactory:
    """The factory of the model ``name`` (a factory is returned as it is);
    :class:`~pcm_phm.errors.InputError` (naming ``field``) for an unknown name, with the
    registered names and a near miss."""
    if isinstance(name, ModelFactory):
        return name
    return MODELS.resolve(name, field)


register_model(DEFAULT_MODEL, OcclusionFactory())
