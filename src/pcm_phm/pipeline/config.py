"""The chain's settings, declared once: :class:`PipelineConfig`.

Each field carries its description, unit, command-line flag and study-configuration key as
dataclass field metadata (:func:`setting`), and every front end reads them from here: the
``pcm-phm prognose`` flags (:mod:`pcm_phm.cli.prognose`), the parameters' documentation of
:func:`pcm_phm.api.prognose` (:func:`settings_doc`), the keys the study's TOML accepts for the
chain (``[detection] detector``, ``[prognosis] particles, method, model``, ``[study] seed``:
:func:`study_keys`, :meth:`PipelineConfig.from_study`) and their checks (the dataclass's own).

This module imports no numpy: the API and the command line read it at their start-up.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import Field, dataclass, field, fields
from typing import Any

from pcm_phm.errors import InputError, is_integer, is_number

PREDICTION_METHODS = ("first_passage", "orchard")
POPULATION_WEIGHT = 0.25
"""Default weight of the population (similarity) posterior in the pooled RUL prediction [-].
Chosen on the development fleet only, each history left out of its own training set
(``python bench/population_weight.py --dir study-output``): RA at the λ points 0.898 / 0.906 /
0.893 / 0.886 / 0.884 for F_co and 0.879 / 0.904 / 0.908 / – / 0.887 for F_AS at
w = 0 / 0.25 / 0.5 / 0.75 / 1; 0.25 has the best mean over the two features (0.905)."""
RUL_POOL = 0.5
"""Default weight β of the previous pooled prediction in each reported RUL distribution [-]
(:class:`~pcm_phm.prognosis.smoothing.TemporalPool`). Chosen on the development fleet only,
each history left out of its own training set (``python bench/rul_pooling.py --dir
study-output --betas 0 0.3 0.5 0.7``): ra_lambda 0.905 / 0.905 / 0.905 / 0.904 (F_co) and
0.905 / 0.906 / 0.906 / 0.905 (F_AS), median steps above 10 x the step that the degradation
estimate does not explain 17 / 7 / 5 / 5 (F_co) and 1 / 0 / 0 / 0 (F_AS); 0.5 is the largest β
within 0.001 of the best mean ra_lambda."""
RUL_MAX_STEP = 10.0
"""Default bound K of the reported median's move at a step the data do not explain, as a
multiple of the step [-] (:meth:`~pcm_phm.prognosis.smoothing.TemporalPool.update`'s
``max_step`` = K x Δt when the degradation estimate moved by at most its previous std); 0 = off.
Chosen on the development fleet only, each history left out of its own training set (``python
bench/rul_pooling.py --dir study-output --betas 0.5 --multiples 5 10 20``): ra_lambda 0.905 at
K = off / 5 / 10 / 20 (F_co) and 0.906 (F_AS), coverage and α-λ unchanged to 0.001; F_co steps
above 10 x Δt that the estimate does not explain 5 / 0 / 0 / 7 (F_AS 0 throughout); 10 is the
largest K with none, the smallest multiple the smoothness figures count."""
RUL_SPREAD = 0.8
"""Default factor on the reported RUL distribution's spread about its median [-]
(:meth:`~pcm_phm.prognosis.rul.RULDistribution.spread`: the calibration of the intervals'
width; the median, so every RA, does not move). Chosen on the development fleet only (``python
bench/rul_spread.py --dir study-output --factors 1.0 0.9 0.8 0.7 0.6``, on the study's
development predictions made with the factor 1): with the debris sources, the 6000 fh life and
the physics prior's clogging law at the deposit's diameter (2026-12-20), 90 % coverage 0.961 /
0.949 / 0.926 / 0.887 / 0.817 (F_co) and 0.961 / 0.927 / 0.890 / 0.850 / 0.793 (F_AS) at 1 /
0.9 / 0.8 / 0.7 / 0.6: 0.8 is nearest 0.90 (0.908). The same grid chose 0.8 on the former world
(one debris source, 3000 fh: 0.920), and 1.0 on the new world with the prior's law still at the
former 5 µm debris (0.914; that method's evaluation seed 6600)."""
THRESHOLDS = ("critical", "zone")
DEFAULT_MODEL = "occlusion"  # pcm_phm.pcm.models.DEFAULT_MODEL (not imported: numba)


def _detector_names() -> list[str]:
    # lazy: the detector registry imports numpy; the CLI and the API read the settings at start-up
    from pcm_phm.detection.detectors import DETECTORS

    return sorted(DETECTORS)


def setting(
    default: Any,
    help: str,
    *,
    unit: str = "",
    flag: str | None = None,
    study: tuple[str, str] | None = None,
    choices: Sequence[str] | None = None,
    names: Callable[[], Sequence[str]] | None = None,
    minimum: int | None = None,
    doc: str = "",
) -> Any:
    """A :class:`PipelineConfig` field with its declaration as metadata.

    Parameters
    ----------
    default
        The default value (chosen on the development fleet, never on the evaluation fleet).
    help : str
        One line, plain text (the command line's help and the documentation).
    unit : str
        Unit of the value (``"degC"``; ``""`` for a name or a count).
    flag : str, optional
        The ``pcm-phm prognose`` flag (``--no-NAME`` for a setting on by default); None: not a
        command-line setting.
    study : (section, key), optional
        Where the study's TOML configuration sets it.
    choices : sequence of str, optional
        The fixed values allowed.
    names : callable, optional
        The registered names allowed (a registry, read when asked).
    minimum : int, optional
        Least value of an integer setting.
    doc : str
        More for the documentation only (references).
    """
    meta = {
        "help": help, "unit": unit, "flag": flag, "study": study, "choices": choices,
        "names": names, "minimum": minimum, "doc": doc,
    }  # fmt: skip
    return field(default=default, metadata=meta)


@dataclass(frozen=True)
class PipelineConfig:
    """Typed settings of the chain; every default chosen on the development testing database.

    Attributes
    ----------
    {settings}
    """

    detector: str = setting(
        "ninety_ninety", "fault detector (its alarm starts the prognosis)", flag="--detector",
        study=("detection", "detector"), names=_detector_names,
        doc="A name of :data:`pcm_phm.detection.DETECTORS` (:func:`~pcm_phm.detection."
        "register_detector`).",
    )  # fmt: skip
    particles: int = setting(
        1000, "particles of the filter", flag="--particles", study=("prognosis", "particles"),
        minimum=2,
    )  # fmt: skip
    seed: int = setting(
        0, "master seed: each history's random stream comes from SeedSequence([seed, history_id]), "
        "the figures' bootstrap intervals from it too", flag="--seed", study=("study", "seed"),
        minimum=0,
    )  # fmt: skip
    method: str = setting(
        "first_passage", "RUL from the first passage of each particle's projection over the "
        "threshold, or Orchard's hazard-zone probability of failure", flag="--method",
        study=("prognosis", "method"), choices=PREDICTION_METHODS,
    )  # fmt: skip
    threshold: str = setting(
        "critical", "failure threshold: the critical occlusion (d = 1, the scored event), or "
        "drawn from the hazard zone for each particle", flag="--threshold", choices=THRESHOLDS,
    )  # fmt: skip
    tune_noise: bool = setting(
        True, "tune the growth random-walk std from the innovations (inflation only)",
        flag="--no-tune-noise",
    )  # fmt: skip
    covariates: bool = setting(
        True, "measurement model with the operating-condition covariates (the model's inputs)",
        flag="--no-covariates",
    )  # fmt: skip
    detector_options: tuple[tuple[str, Any], ...] = setting(
        (), "detector options other than its defaults (window, persistence, reference_records "
        "...), as (name, value) pairs",
        doc="Checked by :func:`pcm_phm.detection.run_detection`.",
    )  # fmt: skip
    oil_temperature_window_c: tuple[float, float] | None = setting(
        (0.0, 90.0), "records whose oil temperature t_oil_c lies outside this window are locked "
        "out of detection and prognosis; None keeps every record", unit="degC",
        doc="The features' validity window, :data:`pcm_phm.studies.envelope_study."
        "VALID_OIL_TEMPERATURE_C`, from the envelope sweep.",
    )  # fmt: skip
    population_weight: float = setting(
        POPULATION_WEIGHT, "weight w of the training fleet's similarity posterior in the pooled "
        "prediction (1 - w for the particle filter), used when the chain runs with a training "
        "fleet; 0 gives the particle filter alone", unit="-",
        doc=":class:`~pcm_phm.pcm.baselines.PopulationModel`.",
    )  # fmt: skip
    rul_pool: float = setting(
        RUL_POOL, "weight beta of the previous pooled prediction in each reported RUL "
        "distribution (the exponentially weighted pool of the history's predictions, each "
        "conditioned on the unit running now); 0 reports each prediction as it is", unit="-",
        doc=":class:`~pcm_phm.prognosis.smoothing.TemporalPool`; the particle filter's own rows "
        "are not pooled.",
    )  # fmt: skip
    rul_max_step: float = setting(
        RUL_MAX_STEP, "largest move of the reported median RUL, as a multiple of the prediction "
        "step, at a step where the degradation estimate moved by less than its std (the "
        "previous prediction's weight is raised until it holds); 0 = no bound", unit="-",
        doc=":meth:`~pcm_phm.prognosis.smoothing.TemporalPool.update` (``max_step``); only with "
        "``rul_pool`` > 0.",
    )  # fmt: skip
    rul_spread: float = setting(
        RUL_SPREAD, "factor on each reported RUL distribution's spread about its median (the "
        "calibration of the intervals' width; the median does not move); 1 reports the "
        "intervals as predicted", unit="-",
        doc=":meth:`~pcm_phm.prognosis.rul.RULDistribution.spread`; the particle filter's own "
        "rows keep theirs.",
    )  # fmt: skip
    model: str = setting(
        DEFAULT_MODEL, "degradation model of the prognosis (built in: occlusion, the filter's "
        "clogging model; a plug-in registers others)", flag="--model",
        study=("prognosis", "model"),
        doc="A name of :data:`pcm_phm.pcm.MODELS` (:func:`~pcm_phm.pcm.register_model`), checked "
        "when the chain first needs the prognosis (:meth:`Pipeline.fit`, :meth:`Pipeline.run`; "
        "detection alone never imports the prognosis).",
    )  # fmt: skip

    def __post_init__(self) -> None:
        # lazy: the detector registry (numpy): this module is read at the CLI's start-up
        from pcm_phm.detection.detectors import get_detector

        p = self.particles
        if not is_integer(p) or p < 2:
            raise InputError("particles", p, "an integer >= 2")
        if not is_integer(self.seed) or self.seed < 0:
            raise InputError("seed", self.seed, "an integer >= 0")
        if self.method not in PREDICTION_METHODS:
            raise InputError("method", self.method, f"one of {list(PREDICTION_METHODS)}")
        if self.threshold not in THRESHOLDS:
            raise InputError("threshold", self.threshold, f"one of {list(THRESHOLDS)}")
        get_detector(self.detector)
        pw = self.population_weight
        if not is_number(pw) or not 0.0 <= pw <= 1.0:
            raise InputError("population_weight", pw, "a weight in [0, 1]")
        if not is_number(self.rul_pool) or not 0.0 <= self.rul_pool < 1.0:
            raise InputError("rul_pool", self.rul_pool, "a weight in [0, 1)")
        if not is_number(self.rul_max_step) or not self.rul_max_step >= 0.0:
            raise InputError("rul_max_step", self.rul_max_step, "a multiple of the step >= 0")
        sp = self.rul_spread
        if not is_number(sp) or not (math.isfinite(sp) and sp > 0.0):
            raise InputError("rul_spread", sp, "a spread factor > 0 (1: as predicted)")
        w = self.oil_temperature_window_c
        if w is not None and not (len(w) == 2 and float(w[0]) < float(w[1])):
            raise InputError(
                "oil_temperature_window_c", w, "None or (low, high) in degC, low < high"
            )
        for name in ("tune_noise", "covariates"):
            if getattr(self, name) not in (True, False):
                raise InputError(name, getattr(self, name), "True or False")
        if not isinstance(self.model, str) or not self.model:
            raise InputError("model", self.model, "the name of a registered degradation model")

    @classmethod
    def from_study(cls, cfg: Mapping[str, Any]) -> PipelineConfig:
        """The chain's settings from a study configuration: every field with a study key
        (:func:`study_keys`: ``[study] seed``, ``[detection] detector``, ``[prognosis]
        particles, method, model``) that the configuration holds; an error names the key
        (``config.prognosis.method``)."""
        values = {}
        for f in fields(cls):
            key = f.metadata.get("study")
            if key is not None and key[1] in cfg.get(key[0], {}):
                values[f.name] = cfg[key[0]][key[1]]
        try:
            return cls(**values)
        except InputError as exc:
            key = STUDY_KEYS.get(exc.field)
            if key is None:
                raise
            raise InputError(f"config.{key[0]}.{key[1]}", exc.value, exc.allowed) from None


def settings(flagged: bool = False) -> Iterator[Field[Any]]:
    """The fields of :class:`PipelineConfig` (with a command-line flag only, ``flagged``)."""
    for f in fields(PipelineConfig):
        if not flagged or f.metadata.get("flag"):
            yield f


def study_keys() -> dict[str, tuple[str, str]]:
    """Field → its (section, key) in the study's configuration."""
    return {f.name: f.metadata["study"] for f in settings() if f.metadata.get("study")}


STUDY_KEYS = study_keys()


def describe(f: Field[Any], markup: bool = True) -> str:
    """A setting's text: its help, allowed values and unit (and, with ``markup``, its ``doc``)."""
    meta = f.metadata
    text = meta["help"][0].upper() + meta["help"][1:]
    if meta.get("choices"):
        text += ": " + " or ".join(f'"{c}"' for c in meta["choices"])
    if meta.get("minimum") is not None:
        text += f" (>= {meta['minimum']})"
    if meta.get("unit"):
        text += f" [{meta['unit']}]"
    text += "."
    if markup and meta.get("doc"):
        text += " " + meta["doc"]
    return text


def settings_doc(names: Sequence[str] | None = None, indent: int = 4) -> str:
    """Numpydoc entries (``name : type, default value`` and the text) of the settings
    ``names`` (default: every field), indented by ``indent`` spaces: the documentation of
    :class:`PipelineConfig` and of :func:`pcm_phm.api.prognose`'s chain settings."""
    pad, body = " " * indent, " " * (indent + 4)
    by_name = {f.name: f for f in settings()}
    lines = []
    for name in names if names is not None else list(by_name):
        f = by_name[name]
        lines.append(f"{pad}{name} : {f.type}, default {f.default!r}")
        words, line = describe(f).split(), body
        for word in words:
            if len(line) + len(word) + 1 > 96 and line.strip():
                lines.append(line.rstrip())
                line = body
            line += word + " "
        lines.append(line.rstrip())
    return "\n".join(lines) + "\n"


def with_settings(names: Sequence[str] | None = None) -> Callable[[Any], Any]:
    """Decorator: the ``{settings}`` line of the object's docstring replaced by
    :func:`settings_doc` of ``names`` (a docstring completed at import: the docs build reads
    the runtime one, ``docs/griffe_docstrings.py``)."""

    def deco(obj: Any) -> Any:
        if obj.__doc__:
            obj.__doc__ = obj.__doc__.replace("    {settings}\n", settings_doc(names))
        return obj

    return deco


PipelineConfig.__doc__ = with_settings()(PipelineConfig).__doc__
