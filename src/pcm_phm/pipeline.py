"""The monitoring chain as one object: measurement model → detection → prognosis on a fleet.

The study (:mod:`pcm_phm.study`, on the development and the evaluation fleet) and the
``pcm-phm prognose`` command (:func:`pcm_phm.api.prognose`) run the same :class:`Pipeline`:
its named steps (:data:`Pipeline.STEPS`) are fitted on the feature-selection database only and
then applied, unchanged, to a fleet's feature table; :class:`FleetResult` is the one results
object (what ``metrics.json`` and the report read: :meth:`FleetResult.summary`).
"""

from __future__ import annotations

import os
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field, replace
from functools import cached_property
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import pandas as pd

from pcm_phm.detection import get_detector, run_detection
from pcm_phm.detection.run import DetectionResult
from pcm_phm.errors import InputError, is_integer, is_number
from pcm_phm.io import atomic_path, write_json_atomic
from pcm_phm.reprs import short_repr

if TYPE_CHECKING:  # pragma: no cover
    from pcm_phm.pcm.baselines import PopulationModel, TrainingSet
    from pcm_phm.pcm.diagnosis import Diagnoser
    from pcm_phm.pcm.prognosis import PrognosisResult
    from pcm_phm.prognosis import MeasurementModel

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
THRESHOLDS = ("critical", "zone")


@dataclass(frozen=True)
class PipelineConfig:
    """Typed settings of the chain; every default chosen on the development testing database.

    Attributes
    ----------
    detector : str
        Detector that starts the prognosis (:data:`pcm_phm.detection.DETECTORS`).
    particles : int
        Particles of the filter (≥ 2).
    seed : int
        Master seed; each history's stream comes from ``SeedSequence([seed, history_id])``, and
        the bootstrap intervals of the figures use it too.
    method : str
        ``"first_passage"`` or ``"orchard"``.
    threshold : str
        ``"critical"`` (d = 1, the scored event) or ``"zone"`` (drawn from the hazard zone).
    tune_noise : bool
        Innovation-based inflation of the growth random-walk std.
    covariates : bool
        Measurement model with the operating-condition covariates (the model's inputs).
    detector_options : tuple of (name, value)
        Detector options other than its defaults (``window``, ``persistence``,
        ``reference_records`` …; checked by :func:`pcm_phm.detection.run_detection`).
    oil_temperature_window_c : (float, float) or None
        Records whose oil temperature ``t_oil_c`` lies outside this window [degC] are locked out
        of detection and prognosis (the features' validity window,
        :data:`pcm_phm.features.envelope.VALID_OIL_TEMPERATURE_C`, from the envelope sweep);
        ``None`` keeps every record.
    population_weight : float
        Weight w of the training fleet's similarity posterior in the pooled prediction
        (1 − w for the particle filter; :class:`~pcm_phm.pcm.baselines.PopulationModel`), used
        when the chain runs with a training fleet; 0 gives the particle filter alone.
    rul_pool : float
        Weight β of the previous pooled prediction in each reported RUL distribution
        (:class:`~pcm_phm.prognosis.smoothing.TemporalPool`, in [0, 1)); 0 reports each
        prediction as it is.
    """

    detector: str = "ninety_ninety"
    particles: int = 1000
    seed: int = 0
    method: str = "first_passage"
    threshold: str = "critical"
    tune_noise: bool = True
    covariates: bool = True
    detector_options: tuple[tuple[str, Any], ...] = ()
    oil_temperature_window_c: tuple[float, float] | None = (0.0, 90.0)
    population_weight: float = POPULATION_WEIGHT
    rul_pool: float = RUL_POOL

    def __post_init__(self) -> None:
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
        w = self.oil_temperature_window_c
        if w is not None and not (len(w) == 2 and float(w[0]) < float(w[1])):
            raise InputError(
                "oil_temperature_window_c", w, "None or (low, high) in degC, low < high"
            )

    @classmethod
    def from_study(cls, cfg: Mapping[str, Any]) -> PipelineConfig:
        """The chain's settings from a study configuration (``[study] seed``, ``[detection]
        detector``, ``[prognosis] particles, method``)."""
        return cls(
            detector=str(cfg["detection"]["detector"]),
            particles=int(cfg["prognosis"]["particles"]),
            seed=int(cfg["study"]["seed"]),
            method=str(cfg["prognosis"]["method"]),
        )


@dataclass(frozen=True)
class FleetResult:
    """One feature's chain on one fleet.

    Attributes
    ----------
    feature : str
        The monitored feature.
    measurement_model : MeasurementModel
        Fitted on the feature-selection database.
    detection : DetectionResult
        Detection on the fleet.
    detection_summary : dict
        Detection figures with their intervals (:func:`pcm_phm.evaluation.summary.detection_summary`).
    prognosis : PrognosisResult
        Predictions, tracks and metrics.
    hazard : (float, float)
        The hazard zone on the degradation [-].
    """

    __repr__ = short_repr

    feature: str
    measurement_model: MeasurementModel
    detection: DetectionResult
    detection_summary: dict[str, Any]
    prognosis: PrognosisResult
    hazard: tuple[float, float]
    baselines: Mapping[str, Mapping[str, Any]] = field(default_factory=dict)
    baseline_predictions: Mapping[str, pd.DataFrame] = field(default_factory=dict, repr=False)

    def summary(self) -> dict[str, Any]:
        """The feature's figures on the fleet: prognosis metrics and detection, each with
        ``_ci``, and the baselines' figures on the same predictions under ``baselines.<name>``
        (when the chain ran with a training fleet)."""
        m = {k: v for k, v in self.prognosis.metrics.items() if k not in ("settings", "histories")}
        out = {**m, **self.detection_summary}
        if self.baselines:
            out["baselines"] = {k: dict(v) for k, v in self.baselines.items()}
        return out

    def write(self, out: str | os.PathLike[str], figures: str | os.PathLike[str]) -> None:
        """The study layout: ``out/detection_<F>.json``, ``out/prognosis_<F>/`` (predictions,
        tracks, metrics, measurement model) and the figures under ``figures``."""
        from pcm_phm.pcm.plots import prognosis_figures, save_figures  # lazy: matplotlib

        f, out_p, figs = self.feature, Path(out), Path(figures)
        out_p.mkdir(parents=True, exist_ok=True)
        write_json_atomic(
            out_p / f"detection_{f}.json", {**self.detection.to_json(), **self.detection_summary}
        )
        per = self.detection.per_history
        faulty = per[~per["healthy"].astype(bool)]
        hid = int(faulty["history_id"].iloc[0]) if len(faulty) else None
        figs.mkdir(parents=True, exist_ok=True)
        self.detection.plot(str(figs / f"detection_{f}.png"), history_id=hid)
        pdir = self.prognosis.to_dir(out_p / f"prognosis_{f}")
        self.measurement_model.save(pdir / "measurement_model.json")
        if self.baseline_predictions:
            with atomic_path(pdir / "baselines.parquet") as tmp:
                baseline_table(self.baseline_predictions).to_parquet(tmp, index=False)
            pf = self.baseline_predictions.get("particle_filter")
            if pf is not None:  # the physics filter alone, with every column of predictions
                with atomic_path(pdir / "particle_filter.parquet") as tmp:
                    pf.to_parquet(tmp, index=False)
        names = {
            "ra_vs_time": f"ra_time_{f}.png",
            "alpha_lambda": f"alpha_lambda_{f}.png",
            "prognosis": f"prognosis_{f}.png",
        }
        save_figures(prognosis_figures(self.prognosis, self.hazard, f), names, figs)


BASELINE_COLUMNS = (
    "baseline", "history_id", "time_fh", "rul_true_fh", "rul_median_fh", "rul_p05_fh",
    "rul_p25_fh", "rul_p75_fh", "rul_p95_fh", "ra", "alpha_mass", "ph_mass", "detection_time_fh",
    "eol_fh",
)  # fmt: skip
"""Columns of ``baselines.parquet``: what every predictor defines. A point predictor's
percentiles are its point (a point prediction is a distribution with all its mass there)."""


def baseline_table(tables: Mapping[str, pd.DataFrame]) -> pd.DataFrame:
    """Every predictor's rows in one long table (column ``baseline``), no NaN: the
    :data:`BASELINE_COLUMNS` (a point predictor's percentiles filled with its point).

    >>> t = pd.DataFrame({"history_id": [1], "time_fh": [10.0], "rul_true_fh": [90.0],
    ...                   "rul_median_fh": [80.0], "ra": [0.89], "alpha_mass": [1.0],
    ...                   "ph_mass": [1.0], "detection_time_fh": [10.0], "eol_fh": [100.0]})
    >>> baseline_table({"population_mean": t})[["rul_p05_fh", "rul_p95_fh"]].values.tolist()
    [[80.0, 80.0]]
    """
    parts = []
    for name, t in tables.items():
        t = t.assign(baseline=name)
        for c in ("rul_p05_fh", "rul_p25_fh", "rul_p75_fh", "rul_p95_fh"):
            t[c] = t[c].fillna(t["rul_median_fh"]) if c in t else t["rul_median_fh"]
        parts.append(t[list(BASELINE_COLUMNS)])
    return pd.concat(parts, ignore_index=True)


class Pipeline:
    """The chain for one feature, fitted on the feature-selection database (module docstring).

    Parameters
    ----------
    fs_features : DataFrame
        Feature-selection records with the feature column (and ``degradation``, ``occlusion``,
        ``sim_id``, the covariate columns).
    feature : str
        The monitored feature (e.g. ``"F_co"``).
    hazard : (float, float) or None
        Hazard zone on the degradation [-] (the testing manifest's); needed for the prognosis.
    phi_crit : float, optional
        Critical occlusion of the fleet [-]; default the nominal filter's.
    config : PipelineConfig
        The chain's settings.
    critical_spread : (float, float)
        Mean and std of a unit's critical degradation (the testing manifest's
        ``critical_degradation``; :func:`pcm_phm.pcm.prognosis.prognose_database`).
    validator : Diagnoser, optional
        Sensor validation before use (:meth:`pcm_phm.pcm.diagnosis.Diagnoser.untrusted`): the
        records the feature must not use (a missing, out-of-range or stuck reading of one of its
        sensors; a history from the time a fault of one of its sensors is isolated) are kept
        out of detection and prognosis, like the records outside the temperature window.
    """

    STEPS = ("measurement_model", "detection", "prognosis", "baselines")

    def __init__(
        self,
        fs_features: pd.DataFrame,
        feature: str,
        hazard: tuple[float, float] | None = None,
        phi_crit: float | None = None,
        config: PipelineConfig = PipelineConfig(),
        critical_spread: tuple[float, float] = (1.0, 0.0),
        validator: Diagnoser | None = None,
    ) -> None:
        if feature not in fs_features.columns:
            raise InputError(
                "feature", feature, f"a column of the features: {sorted(fs_features.columns)}"
            )
        self.fs_features = fs_features
        self.feature = feature
        self.hazard = (1.0, 1.0) if hazard is None else (float(hazard[0]), float(hazard[1]))
        self._has_hazard = hazard is not None
        self.phi_crit = phi_crit
        self.config = config
        self.critical_spread = (float(critical_spread[0]), float(critical_spread[1]))
        self.validator = validator

    @cached_property
    def measurement_model(self) -> MeasurementModel:
        """Step ``measurement_model``: the feature's table fitted on the feature-selection
        database (on first use; detection alone does not need it)."""
        # lazy: the prognosis (numba, scipy; about 1 s): `pcm-phm detect` runs detection alone
        from pcm_phm.pcm.prognosis import fit_measurement_model

        return fit_measurement_model(self.fs_features, self.feature, self.config.covariates)

    def locked_out(self, fleet: pd.DataFrame) -> Any:
        """Mask of the records outside the oil-temperature window (none without ``t_oil_c``)
        and, with a ``validator``, of the records the feature must not use."""
        return self._temperature_locked(fleet) | self.untrusted(fleet)

    def _diagnose(self, fleet: pd.DataFrame) -> pd.DataFrame | None:
        """The validator's diagnosis of ``fleet`` (None without a validator or records), computed
        once per step and shared by the record mask and the alarm check."""
        if self.validator is None or not len(fleet):
            return None
        return self.validator.diagnose(fleet)

    def _temperature_locked(self, fleet: pd.DataFrame) -> Any:
        w = self.config.oil_temperature_window_c
        if w is None or "t_oil_c" not in fleet.columns:
            return np.zeros(len(fleet), dtype=bool)
        t = fleet["t_oil_c"].to_numpy(dtype=float)
        return ~((t >= float(w[0])) & (t <= float(w[1])))

    def untrusted(self, fleet: pd.DataFrame, diagnosis: pd.DataFrame | None = None) -> Any:
        """Mask of the records the ``validator`` does not trust for this feature (all False
        without one); ``diagnosis``: :meth:`_diagnose` of ``fleet`` (computed when omitted)."""
        if self.validator is None or not len(fleet):
            return np.zeros(len(fleet), dtype=bool)
        return self.validator.untrusted(fleet, self.feature, diagnosis)

    def detect(self, fleet: pd.DataFrame) -> DetectionResult:
        """Step ``detection``: the configured detector over every history of ``fleet`` (records
        inside the oil-temperature window and trusted by the ``validator``; with a validator,
        each alarm checked by the diagnosis, :meth:`~pcm_phm.pcm.diagnosis.Diagnoser.confirm`)."""
        diag = self._diagnose(fleet)
        kept = fleet[~(self._temperature_locked(fleet) | self.untrusted(fleet, diag))]
        return self._detect(kept, fleet, diag)

    def _detect(
        self, kept: pd.DataFrame, fleet: pd.DataFrame, diagnosis: pd.DataFrame | None = None
    ) -> DetectionResult:
        c = self.config
        det = run_detection(
            self.fs_features, kept, self.feature, c.detector, **dict(c.detector_options)
        )
        if self.validator is None:
            return det
        return replace(
            det,
            per_history=self.validator.confirm(det.per_history, fleet, self.feature, diagnosis),
        )

    def prognose(
        self,
        fleet: pd.DataFrame,
        detection: DetectionResult,
        progress: bool = False,
        workers: int = 1,
        population: PopulationModel | None = None,
    ) -> PrognosisResult:
        """Step ``prognosis``: every detected faulty history of ``fleet`` prognosed and scored
        (in ``workers`` processes; the result does not depend on it), pooled with the
        ``population`` model when one is given."""
        kept = fleet[~self.locked_out(fleet)]
        return self._prognose(kept, detection, progress, workers, population)

    def _prognose(
        self,
        kept: pd.DataFrame,
        detection: DetectionResult,
        progress: bool,
        workers: int = 1,
        population: PopulationModel | None = None,
    ) -> PrognosisResult:
        from pcm_phm.pcm.prognosis import detection_times, prognose_database  # lazy: as above

        if not self._has_hazard:
            raise InputError("hazard", None, "the hazard zone on the degradation, for a prognosis")
        c = self.config
        return prognose_database(
            kept, self.feature, self.measurement_model, detection_times(detection.per_history),
            hazard_degradation=self.hazard, phi_crit=self.phi_crit, n_particles=c.particles,
            seed=c.seed, method=c.method, threshold=c.threshold, tune_noise=c.tune_noise,
            critical_spread=self.critical_spread, progress=progress, workers=workers,
            population=population, rul_pool=c.rul_pool,
        )  # fmt: skip

    def training_set(self, training: pd.DataFrame) -> TrainingSet:
        """The run-to-failure histories of ``training`` as the baselines and the population
        model learn them (the records this chain keeps)."""
        from pcm_phm.pcm.baselines import TrainingSet  # lazy: the prognosis, as above

        kept = training[~self.locked_out(training)]
        return TrainingSet.from_records(kept, self.feature, self.measurement_model)

    def baselines(
        self,
        fleet: pd.DataFrame,
        prognosis: PrognosisResult,
        training: TrainingSet,
        leave_one_out: bool = False,
        workers: int = 1,
    ) -> tuple[dict[str, Any], dict[str, Any]]:
        """Step ``baselines``: (figures, prediction tables) of every baseline of
        :mod:`pcm_phm.pcm.baselines` at the prognosis' prediction rows, learnt on the
        run-to-failure ``training`` set (each history left out of its own training set with
        ``leave_one_out``: the fleet is its own training set), and of the particle filter alone
        when the prognosis pooled it with the population (``particle_filter``)."""
        from pcm_phm.pcm.baselines import baseline_summaries, fleet_baselines  # lazy: as above
        from pcm_phm.pcm.prognosis import PrognosisSettings  # lazy: as above

        mm = self.measurement_model
        kept = fleet[~self.locked_out(fleet)]
        train = training
        st = prognosis.metrics["settings"]
        tables = fleet_baselines(
            prognosis.predictions, kept, train, self.feature, mm, horizon_fh=st["horizon_fh"],
            alpha=st["alpha"], alpha_ph=st["alpha_ph"], leave_one_out=leave_one_out,
            workers=workers,
        )  # fmt: skip
        m = prognosis.metrics
        failing = sorted(
            {int(h["history_id"]) for h in m["histories"]} | set(m["unprognosed_histories"])
        )
        settings = PrognosisSettings(**st)
        tables = {**tables, **prognosis.components}
        summaries = baseline_summaries(
            tables, settings, failing, m["undetected_histories"], m["n_histories_faulty"]
        )
        return summaries, tables

    def run(
        self,
        fleet: pd.DataFrame,
        progress: bool = False,
        step: Callable[[str, Callable[[], Any]], Any] | None = None,
        workers: int = 1,
        training: pd.DataFrame | None = None,
        leave_one_out: bool = False,
    ) -> FleetResult:
        """The steps ``detection``, ``prognosis`` and (with a ``training`` fleet) ``baselines``
        on ``fleet`` (a testing feature table).

        ``step(name, fn)`` runs each step's ``fn`` and returns its result (e.g. to time it); by
        default the steps just run. The prognosis runs in ``workers`` processes (the result
        does not depend on it). ``training``: the run-to-failure fleet the baselines learn
        from (``leave_one_out``: it is ``fleet`` itself; :meth:`baselines`)."""
        # lazy: the evaluation package imports the prognosis (numba; about 1 s), see above
        from pcm_phm.evaluation.summary import detection_summary

        def plain(name: str, fn: Callable[[], Any]) -> Any:
            return fn()

        run = step if step is not None else plain
        diag = self._diagnose(fleet)
        untrusted = self.untrusted(fleet, diag)
        locked = self._temperature_locked(fleet) | untrusted
        kept = fleet[~locked]  # gated once here
        det = run("detection", lambda: self._detect(kept, fleet, diag))
        summary = detection_summary(det.per_history, seed=self.config.seed)
        train = self.training_set(training) if training is not None else None
        population = None
        if train is not None and self.config.population_weight > 0:
            from pcm_phm.pcm.baselines import PopulationModel  # lazy: as above

            population = PopulationModel(train, self.config.population_weight, leave_one_out)
        res = run("prognosis", lambda: self._prognose(kept, det, progress, workers, population))
        summary["records_locked_out"] = int(locked.sum())
        if self.validator is not None:
            summary["records_untrusted"] = int(untrusted.sum())
        figures: dict[str, Any] = {}
        tables: dict[str, Any] = {}
        if train is not None:
            figures, tables = run(
                "baselines", lambda: self.baselines(fleet, res, train, leave_one_out, workers)
            )
        return FleetResult(
            self.feature, self.measurement_model, det, summary, res, self.hazard, figures, tables
        )
