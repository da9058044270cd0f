"""Sensor study: detection and RUL accuracy versus the accuracy class of the filter ΔP sensor.

The paper's question "add sensors or use IVHM?" needs the price of a worse (cheaper) sensor in
numbers. The databases are simulated with the filter ΔP sensor of ``params.toml`` (0.1 % FS); a
sensor of accuracy class a differs from it by its offset, whose std follows the accuracy
(σ_off = 0.5·a·span, :class:`~pcm_phm.physics.params.SensorSpec`), the white noise and the
resolution staying those of the transducer. Each record holds the window mean of the reading
and of the true ΔP, so its error e = reading − truth = offset + mean noise; the offset of a unit
(one ``history_id`` of a testing database, one ``sim_id`` of the feature-selection database:
drawn once per unit) is the mean error over its records, ō. The same unit with a class-a sensor
reads

    ΔP_a = ΔP_true + ō·(a/a₀) + (e − ō),

the same draw scaled (so every class sees the same units, conditions and noise: the
differences between classes are the sensor's alone). Both databases are re-read with the class-a
sensor, the feature model, detector baseline and measurement model are refitted on the
feature-selection database, and the whole chain (:class:`pcm_phm.pipeline.Pipeline`) runs on the
development fleet: settings stay those chosen with the base sensor, and the evaluation fleet is
not read. Reported per class and feature: the detection point (median degradation at the alarm),
the false-alarm rate and its one-sided 95 % upper bound, the RUL accuracy at the λ points (the
headline ``ra_lambda``) and over every prediction, and the 90 % interval coverage, each with its
95 % interval.

A **class of transducer that can be bought** (:mod:`pcm_phm.physics.sensor_classes`: its
accuracy and datasheet terms, each sourced) is the class-a sensor above with, on top, each
unit's own datasheet errors (:func:`pcm_phm.physics.sensors.draw_unit_errors`, seeded by the
study seed and the unit) applied to the true window-mean ΔP at the record's oil temperature:
span error, thermal zero and span shifts, non-linearity, and the drift a random walk over the
unit's flight hours (a testing history's ``time_fh``; a feature-selection simulation is a new
sensor: no drift). The hysteresis of a window mean is not modelled (it averages over the
window's moves). Each row names its sensor and its total error band over −40…90 °C
(:meth:`~pcm_phm.physics.params.SensorSpec.total_error_band_fs`), by which classes are compared.

A **procedure** (:func:`parse_procedure`) says how the sensor is read: the monitoring point whose
records the chain reads, and whether a **zero trim** before each flight (:data:`ZERO_TRIM`,
:func:`with_datasheet_terms`) subtracts the unit's reading at zero ΔP with the pump off. The
study's rows are every sensor × range × procedure × feature; :func:`cheapest_meeting_goals`
recommends one per feature on the development fleet and :func:`held_out_check` runs each
recommendation once on the evaluation fleet.
"""

from __future__ import annotations

import math
import os
import time
from collections.abc import Collection, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from pcm_phm.campaigns.plans import MONITORING_POINTS
from pcm_phm.errors import InputError, is_number
from pcm_phm.features import FeatureModel
from pcm_phm.features.model import with_features
from pcm_phm.io import save_figure_atomic
from pcm_phm.parallel import fork_map
from pcm_phm.physics.params import OFFSET_FROM_ACCURACY, SensorSpec, default_params
from pcm_phm.physics.sensor_classes import SensorClass, get_sensor_class, load_sensor_classes
from pcm_phm.physics.sensors import UnitErrors, datasheet_errors, draw_unit_errors, drift_walk
from pcm_phm.pipeline import PipelineConfig
from pcm_phm.pipeline.chain import Pipeline
from pcm_phm.reprs import short_repr

DP_SENSOR = "dp_hp_filter"
"""The sensor the study varies (its entry in ``params.toml`` and ``sensor_classes.toml``)."""
DP_COLUMN = "dp_hp_filter_pa"
TRUE_COLUMN = "true_dp_hp_filter_pa"
DEFAULT_ACCURACIES_FS = (0.001, 0.0025, 0.005, 0.01)
"""The classes compared [fraction of full scale]: 0.1, 0.25, 0.5 and 1 % FS."""
DEFAULT_CLASSES = ("hydraulic_0p25", "hydraulic_0p5", "process_dp")
"""The classes of transducer compared by default (``sensor_classes.toml``)."""
TEMPERATURE_COLUMN = "t_oil_c"
"""The records' oil temperature [degC]: the transducer's temperature on the manifold."""
ZERO_TRIM = {"testing": "ambient_c", "feature_selection": TEMPERATURE_COLUMN}
"""The zero trim before a flight: with the pump off (rotor stopped) the filter ΔP is zero, and
the transducer's reading then is its zero error, subtracted from the flight's readings. The
oil starts a flight at the ambient (:mod:`pcm_phm.scenarios.usage`), so a testing record's trim
temperature is its flight's ``ambient_c``; a feature-selection simulation is a bench test at a
steady oil temperature, trimmed at it."""
TRIM_DURATION_S = 1.0
"""Samples averaged by the zero trim [s] (estimate: a second before the pump starts)."""
FIGURES = (
    "detection_degradation_median",
    "false_alarm_rate",
    "false_alarm_rate_upper95",
    "ra_lambda",
    "ra_mean",
    "coverage_90",
    "alpha_lambda_pass_rate",
)


SENSOR_GOALS = {"detection_degradation_median": 0.40, "ra_lambda": 0.80}
"""What a filter ΔP sensor must give on the development fleet to be recommended: detection below
0.40 of critical (the paper's claim) and RA at the λ points of at least 0.80 (the sensors'
goal). The false-alarm goal (upper 95 % ≤ 0.05) needs ≥ 59 healthy histories: the rows report it,
the recommendation does not rest on it when the fleet has fewer."""


def range_spec(base: SensorSpec, range_pa: float) -> SensorSpec:
    """``base`` with the calibrated range [0, ``range_pa``]: its offset, noise and resolution,
    stated as fractions of full scale, scale with the span."""
    if not is_number(range_pa) or not range_pa > base.range_lo:
        raise InputError("ranges_pa", range_pa, f"a full scale above {base.range_lo} Pa")
    k = (float(range_pa) - base.range_lo) / base.span
    return replace(
        base, range_hi=float(range_pa), offset_std=base.offset_std * k,
        noise_std=base.noise_std * k, resolution=base.resolution * k,
    )  # fmt: skip


def with_dp_sensor(
    records: pd.DataFrame,
    spec: SensorSpec,
    base: SensorSpec,
    unit_column: str,
    zero_trim: bool = False,
) -> pd.DataFrame:
    """``records`` (simulated with the ``base`` filter ΔP sensor) read with the sensor ``spec``:
    each unit's offset scaled by the offset stds' ratio (removed by a ``zero_trim``), the rest
    of each record's error (the window's noise) by the spans' ratio, and the reading clipped to
    ``spec``'s range (a window mean of readings that saturate). Returns a copy; the ΔP column
    only changes."""
    clip = None if spec.span == base.span and spec.range_lo == base.range_lo else spec
    scale = 0.0 if zero_trim else spec.offset_std / base.offset_std
    return _reread(records, unit_column, scale, spec.span / base.span, clip)


def _reread(
    records: pd.DataFrame,
    unit_column: str,
    offset_scale: float,
    noise_scale: float,
    clip: SensorSpec | None = None,
) -> pd.DataFrame:
    """``records`` with each unit's offset (its mean error) times ``offset_scale``, the rest of
    each record's error times ``noise_scale``, the reading clipped to ``clip``'s range."""
    for col in (DP_COLUMN, TRUE_COLUMN, unit_column):
        if col not in records.columns:
            raise InputError("records", f"no column '{col}'", "database records with true values")
    err = records[DP_COLUMN].to_numpy(float) - records[TRUE_COLUMN].to_numpy(float)
    offset = pd.Series(err, index=records.index).groupby(records[unit_column]).transform("mean")
    off = offset.to_numpy(float)
    dp = records[TRUE_COLUMN].to_numpy(float) + off * offset_scale + (err - off) * noise_scale
    if clip is not None:
        dp = np.clip(dp, clip.range_lo, clip.range_hi)
    return records.assign(**{DP_COLUMN: dp})


def cheapest_meeting_goals(rows: Sequence[dict[str, Any]], feature: str) -> dict[str, Any]:
    """The recommendation for ``feature``: the row of the largest total error band (the cheapest
    sensor; at a tie the larger range) that meets :data:`SENSOR_GOALS`, or, when none does, the
    row nearest to them and by how much each goal is missed. Only classes of transducer that can
    be bought are recommended when the rows hold any (an accuracy class is a hypothesis)."""
    mine = [r for r in rows if r["feature"] == feature]
    if any(r.get("sensor_class") for r in mine):
        mine = [r for r in mine if r.get("sensor_class")]

    def misses(r: dict[str, Any]) -> dict[str, float]:
        out: dict[str, float] = {}
        det, ra = r.get("detection_degradation_median"), r.get("ra_lambda")
        limit_det, limit_ra = (
            SENSOR_GOALS["detection_degradation_median"],
            SENSOR_GOALS["ra_lambda"],
        )
        finite_det = isinstance(det, int | float) and math.isfinite(det)
        finite_ra = isinstance(ra, int | float) and math.isfinite(ra)
        out["detection_degradation_median"] = (
            max(0.0, float(det) - limit_det) if finite_det else math.inf  # type: ignore[arg-type]
        )
        out["ra_lambda"] = (
            max(0.0, limit_ra - float(ra)) if finite_ra else math.inf  # type: ignore[arg-type]
        )
        return out

    meeting = [r for r in mine if not any(misses(r).values())]
    if meeting:  # the cheapest sensor; at a tie the simplest procedure (no trim), the larger range
        best = max(
            meeting,
            key=lambda r: (r["teb_fs"], not r.get("zero_trim", False), r.get("range_pa", 0.0)),
        )
        return {"feature": feature, "meets_goals": True, "sensor": best["sensor"],
                "range_pa": best.get("range_pa"), "teb_pct_fs": best["teb_pct_fs"],
                "procedure": best.get("procedure", "all"),
                "goals": dict(SENSOR_GOALS)}  # fmt: skip
    if not mine:
        return {
            "feature": feature,
            "meets_goals": False,
            "sensor": None,
            "goals": dict(SENSOR_GOALS),
        }
    near = min(mine, key=lambda r: sum(misses(r).values()))
    return {"feature": feature, "meets_goals": False, "sensor": near["sensor"],
            "range_pa": near.get("range_pa"), "teb_pct_fs": near["teb_pct_fs"],
            "procedure": near.get("procedure", "all"),
            "missed_by": {k: v for k, v in misses(near).items() if v > 0},
            "goals": dict(SENSOR_GOALS)}  # fmt: skip


def with_dp_accuracy(
    records: pd.DataFrame, accuracy_fs: float, base_accuracy_fs: float, unit_column: str
) -> pd.DataFrame:
    """``records`` read with a filter ΔP sensor of class ``accuracy_fs`` (module docstring).

    ``base_accuracy_fs`` is the class the records were simulated with; ``unit_column`` names the
    column whose value identifies a unit (one offset draw). Returns a copy; the ΔP column only
    changes.
    """
    if not (0 < accuracy_fs <= 1 and 0 < base_accuracy_fs <= 1):
        raise InputError("accuracy_fs", (accuracy_fs, base_accuracy_fs), "fractions in (0, 1]")
    return _reread(records, unit_column, accuracy_fs / base_accuracy_fs, 1.0)


def with_datasheet_terms(
    records: pd.DataFrame, spec: SensorSpec, unit_column: str, seed: int,
    hours_column: str | None = None, stream: int = 0, trim_column: str | None = None,
) -> pd.DataFrame:  # fmt: skip
    """``records`` with each unit's datasheet errors of ``spec`` added to the ΔP column (module
    docstring): the unit (``unit_column``) draws its errors from a generator seeded by
    ``(seed, stream, unit)`` (``stream``: one per database, so that simulation k and history k
    are not the same unit); with ``hours_column`` its drift is a random walk over those flight
    hours. The reading is then clipped to the sensor's range (it saturates). Returns a copy;
    without datasheet terms and zero trim, ``records`` itself.

    ``trim_column``: the records were read after a **zero trim** (:data:`ZERO_TRIM`) at the
    temperature [degC] of this column: the unit's reading at zero ΔP at that temperature and
    age is subtracted (its thermal zero at the trim and its drift cancel; the thermal zero
    between the trim and the record stays), with the trim's own noise, a mean of
    :data:`TRIM_DURATION_S` of samples. The trim leaves the accuracy band's non-linearity:
    each unit gets a bow of ±``accuracy_fs`` (±2σ, zero at both ends of the range) unless the
    class states its own non-linearity. The offset the trim removes is removed by the caller
    (:func:`with_dp_sensor` with ``zero_trim``)."""
    trim = trim_column is not None
    if not spec.has_datasheet_terms and not trim:
        return records
    need = (
        DP_COLUMN,
        TRUE_COLUMN,
        TEMPERATURE_COLUMN,
        unit_column,
        *([trim_column] if trim else []),
    )
    for col in need:
        if col not in records.columns:
            raise InputError("records", f"no column '{col}'", "database records with true values")
    true = records[TRUE_COLUMN].to_numpy(float)
    temp = records[TEMPERATURE_COLUMN].to_numpy(float)
    t_trim = records[trim_column].to_numpy(float) if trim else temp
    if trim and not np.all(np.isfinite(t_trim)):
        raise InputError(
            f"records.{trim_column}", "not finite (a fleet without climate)",
            "a trim temperature [degC] for every record",
        )  # fmt: skip
    still = replace(spec, hysteresis_fs=0.0)  # a window mean averages the loop out
    trim_std = spec.noise_std / math.sqrt(max(1.0, spec.rate_hz * TRIM_DURATION_S))
    add = np.zeros(len(records))
    for unit_id, where in records.groupby(unit_column, sort=True).indices.items():
        idx = np.asarray(where, dtype=np.intp)
        key = int(unit_id)  # type: ignore[call-overload]  # a unit id column holds integers
        rng = np.random.default_rng(np.random.SeedSequence([int(seed), 7, int(stream), key]))
        unit = draw_unit_errors(spec, rng) if spec.has_datasheet_terms else None
        # the unit's flight hours (one snapshot, one flight); without them a bench test of its own
        times, flight = (
            np.unique(records[hours_column].to_numpy(float)[idx], return_inverse=True)
            if hours_column is not None
            else (np.zeros(1), np.zeros(idx.size, dtype=np.intp))
        )
        drift = np.zeros(idx.size)
        if hours_column is not None and spec.drift_fs_per_1000h > 0:
            drift = drift_walk(spec, times, rng)[flight]
        x = true[idx]  # each record at its own temperature and age
        if trim:  # own stream: the unit's other terms as without the trim
            g = np.random.default_rng(np.random.SeedSequence([int(seed), 8, int(stream), key]))
            unit = unit or UnitErrors()
            if spec.nonlinearity_fs == 0:  # the accuracy band stays as a bow
                bow = float(g.normal(0.0, OFFSET_FROM_ACCURACY * spec.accuracy_fs))
                unit = replace(unit, nonlinearity_fs=bow)
            trim_noise = g.normal(0.0, trim_std, size=times.size)[flight]  # one trim a flight
        assert unit is not None  # the spec has terms, or the trim made one
        shifted = datasheet_errors(x, still, unit, temp[idx]) + drift
        if trim:
            zero = datasheet_errors(np.zeros(idx.size), still, unit, t_trim[idx]) + drift
            shifted = shifted - zero - trim_noise
        add[idx] = shifted - x
    dp = np.clip(records[DP_COLUMN].to_numpy(float) + add, spec.range_lo, spec.range_hi)
    return records.assign(**{DP_COLUMN: dp})


def parse_procedure(
    text: str, known: Collection[str] | None = None, field: str = "procedures"
) -> tuple[str | None, bool]:
    """``"ground_run+zero_trim"`` → ``("ground_run", True)``; ``"all"`` → ``(None, False)``:
    the monitoring point whose records are read (None: every one) and whether the sensor is
    zero-trimmed before each flight. ``known``: the points a fleet has (default: a mission
    fleet's, :data:`pcm_phm.campaigns.plans.MONITORING_POINTS`)."""
    point, plus, trim = str(text).partition("+")
    allowed = sorted(MONITORING_POINTS if known is None else known)
    if (plus and trim != "zero_trim") or (point != "all" and point not in allowed):
        raise InputError(
            field,
            text,
            f"all or a monitoring point of {allowed}, each optionally followed by +zero_trim",
        )
    return (None if point == "all" else point), trim == "zero_trim"


def procedure_label(monitoring_point: str | None, zero_trim: bool) -> str:
    """The inverse of :func:`parse_procedure`."""
    return (monitoring_point or "all") + ("+zero_trim" if zero_trim else "")


def sensor_label(sensor: float | SensorClass) -> str:
    """``"0.5 % FS"`` for an accuracy class, the class name for a class of transducer."""
    return sensor.name if isinstance(sensor, SensorClass) else f"{100.0 * sensor:g} % FS"


@dataclass(frozen=True)
class SensorStudyResult:
    """Rows (one per accuracy class and feature) of the sensor study.

    Attributes
    ----------
    rows : list of dict
        ``sensor`` (an accuracy class or a class of transducer), ``sensor_class`` (its name or
        None), ``accuracy_fs`` [-], ``accuracy_pct_fs`` [%], ``offset_std_pa`` [Pa],
        ``teb_fs`` / ``teb_pct_fs`` (total error band over −40…90 °C), ``feature`` and the
        figures of :data:`FIGURES` with their ``_ci`` intervals.
    base_accuracy_fs : float
        The class the databases were simulated with.
    fleet : str
        The fleet the chain ran on (``"development"``).
    particles : int
        Particles of the filter.
    """

    __repr__ = short_repr

    rows: list[dict[str, Any]]
    base_accuracy_fs: float
    fleet: str = "development"
    particles: int = 0
    timings_s: dict[str, float] = field(default_factory=dict)

    @property
    def recommendations(self) -> list[dict[str, Any]]:
        """Per feature, :func:`cheapest_meeting_goals`."""
        return [
            cheapest_meeting_goals(self.rows, f) for f in sorted({r["feature"] for r in self.rows})
        ]

    def to_pandas(self) -> pd.DataFrame:
        """The rows as a table."""
        return pd.DataFrame(self.rows)

    def to_json(self) -> dict[str, Any]:
        """A JSON-ready summary."""
        return {
            "base_accuracy_fs": self.base_accuracy_fs,
            "fleet": self.fleet,
            "particles": self.particles,
            "rows": self.rows,
            "recommendations": self.recommendations,
        }

    def plot(self, path: str | os.PathLike[str]) -> Path:
        """Detection point and RUL accuracy versus the ΔP sensor's class (PNG, atomically)."""
        # lazy: matplotlib (about 0.3 s) only when a figure is drawn
        from matplotlib.figure import Figure

        fig = Figure(figsize=(10, 3.8), layout="constrained")
        axes = fig.subplots(1, 2)
        panels = (
            ("detection_degradation_median", "degradation at detection [-] (lower is earlier)"),
            ("ra_lambda", "RA at the λ points [-] (▼: below −1, value written)"),
        )
        ra_floor = -1.0  # RA below it (a class whose predictions fail) is drawn on the floor
        for ax, (key, label) in zip(axes, panels, strict=True):
            groups = sorted(
                {(r["feature"], r.get("range_bar"), r.get("procedure", "all")) for r in self.rows},
                key=str,
            )
            for feat, rbar, proc in groups:
                rows = sorted(
                    (
                        r
                        for r in self.rows
                        if r["feature"] == feat
                        and r.get("range_bar") == rbar
                        and r.get("procedure", "all") == proc
                    ),
                    key=lambda r: r["teb_fs"],
                )
                x = np.array([r["teb_pct_fs"] for r in rows])
                y = np.array([np.nan if r[key] is None else r[key] for r in rows], dtype=float)
                ci = np.array(
                    [r.get(f"{key}_ci") or (np.nan, np.nan) for r in rows], dtype=float
                ).reshape(-1, 2)
                if key == "ra_lambda":
                    low = y < ra_floor
                    y, ci = np.maximum(y, ra_floor), np.maximum(ci, ra_floor)
                yerr = np.abs(np.vstack([y - ci[:, 0], ci[:, 1] - y]))
                name = feat
                if len({g[1] for g in groups}) > 1:
                    name += f", 0–{rbar:g} bar"
                if len({g[2] for g in groups}) > 1:
                    name += f", {proc}"
                line = ax.errorbar(x, y, yerr=yerr, marker="o", capsize=3, label=name)
                if key == "ra_lambda" and low.any():
                    ax.plot(x[low], y[low], "v", ms=10, color=line[0].get_color())
                    for i in np.flatnonzero(low):
                        ax.annotate(f"{rows[i][key]:.1f}", (x[i], ra_floor), textcoords="offset points",
                                    xytext=(4, 6), fontsize=8)  # fmt: skip
            if key == "ra_lambda":
                ax.set_ylim(ra_floor - 0.1, 1.05)
            ax.set_xscale("log")
            ticks = sorted({round(r["teb_pct_fs"], 3) for r in self.rows})
            ax.set_xticks(ticks)
            ax.set_xticklabels([f"{t:g}" for t in ticks], rotation=45)
            ax.set_xlabel("filter ΔP sensor: total error band, −40…90 °C [% FS]")
            ax.set_ylabel(label)
            ax.grid(alpha=0.3)
            ax.legend(fontsize=7)
        fig.suptitle(f"Sensor study ({self.fleet} fleet, 95 % intervals)")
        return save_figure_atomic(fig, path)


def _one_row(
    sensor: float | SensorClass,
    range_pa: float | None,
    feat: str,
    fs_records: pd.DataFrame,
    fleet_records: pd.DataFrame,
    hazard: tuple[float, float],
    phi_crit: float | None,
    config: Any,
    critical_spread: tuple[float, float],
    zero_trim: bool = False,
    monitoring_point: str | None = None,
    fleet_stream: int = 1,
) -> tuple[dict[str, Any], float]:
    """The chain with the ΔP sensor ``sensor`` (of range ``range_pa``; None: the databases')
    on feature ``feat``, read after a zero trim or not, on the records of ``monitoring_point``
    (None: every one): its row and its seconds."""
    t0 = time.perf_counter()
    base = default_params().sensors.dp_hp_filter
    spec = _spec(sensor, range_pa)
    a = spec.accuracy_fs
    if monitoring_point is not None:
        fleet_records = fleet_records[fleet_records["monitoring_point"] == monitoring_point]
    fs_a = with_dp_sensor(fs_records, spec, base, "sim_id", zero_trim)
    fleet_a = with_dp_sensor(fleet_records, spec, base, "history_id", zero_trim)
    seed = int(config.seed)
    trims = ZERO_TRIM if zero_trim else {}
    fs_a = with_datasheet_terms(
        fs_a, spec, "sim_id", seed, stream=0, trim_column=trims.get("feature_selection")
    )
    fleet_a = with_datasheet_terms(
        fleet_a, spec, "history_id", seed, hours_column="time_fh", stream=fleet_stream,
        trim_column=trims.get("testing"),
    )  # fmt: skip
    fm = FeatureModel.fit(fs_a)
    fs_feat, fleet_feat = with_features(fs_a, fm), with_features(fleet_a, fm)
    pipe = Pipeline(fs_feat, feat, hazard, phi_crit, config, critical_spread)
    summary = pipe.run(fleet_feat).summary()
    teb = spec.total_error_band_fs()
    row: dict[str, Any] = {
        "sensor": sensor_label(sensor),
        "sensor_class": sensor.name if isinstance(sensor, SensorClass) else None,
        "accuracy_fs": a,
        "accuracy_pct_fs": round(100.0 * a, 6),
        "range_pa": spec.range_hi,
        "range_bar": round(spec.range_hi / 1e5, 6),
        "offset_std_pa": 0.0 if zero_trim else spec.offset_std,  # the trim removes it
        "teb_fs": teb,
        "teb_pct_fs": round(100.0 * teb, 6),
        "feature": feat,
        "procedure": procedure_label(monitoring_point, zero_trim),
        "zero_trim": bool(zero_trim),
        "monitoring_point": monitoring_point or "all",
    }
    for key in FIGURES:
        row[key] = summary.get(key)
        if f"{key}_ci" in summary:
            row[f"{key}_ci"] = summary[f"{key}_ci"]
    return row, time.perf_counter() - t0


def sensor_study(
    fs_records: pd.DataFrame,
    fleet_records: pd.DataFrame,
    features: Sequence[str],
    hazard: tuple[float, float],
    phi_crit: float | None,
    accuracies_fs: Sequence[float] = DEFAULT_ACCURACIES_FS,
    particles: int = 300,  # MC noise of RA ≈ 0.005 at 300 (development DB): below the CIs
    seed: int = 0,
    detector: str = "ninety_ninety",
    workers: int | None = None,
    critical_spread: tuple[float, float] = (1.0, 0.0),
    model: str = "occlusion",
    classes: Sequence[str | SensorClass] = (),
    ranges_pa: Sequence[float] = (),
    procedures: Sequence[str] = ("all",),
) -> SensorStudyResult:
    """Run the chain for every ΔP sensor class (module docstring).

    Parameters
    ----------
    fs_records, fleet_records : DataFrame
        Records of the feature-selection database and of the (development) testing database, as
        simulated (with ``true_dp_hp_filter_pa``).
    features : sequence of str
        Monitored features (e.g. ``("F_co", "F_AS")``).
    hazard : (float, float)
        Hazard zone on the degradation [-]; ``phi_crit`` the fleet's critical occlusion.
    accuracies_fs : sequence of float
        The accuracy classes [fraction of full scale].
    classes : sequence of str or SensorClass
        Classes of transducer by name (``sensor_classes.toml``, e.g. :data:`DEFAULT_CLASSES`) or
        given whole (``bench/sensor_terms.py``: one error term at a time).
    ranges_pa : sequence of float
        Full scales [Pa] the classes of transducer are run at (:func:`range_spec`); () = the
        databases' own only. The accuracy classes run at the databases' own range.
    procedures : sequence of str
        How the sensor is read (:func:`parse_procedure`): the monitoring point whose records
        the chain reads (``"all"``, ``"ground_run"``, ``"in_flight"``), with ``"+zero_trim"``
        after a zero trim before each flight (:data:`ZERO_TRIM`). Rows: every sensor x range x
        procedure x feature.
    particles, seed, detector, model
        Chain settings (:class:`pcm_phm.pipeline.PipelineConfig`; ``model`` the degradation
        model's registered name).
    critical_spread : (float, float)
        The testing manifest's ``critical_degradation`` (:class:`pcm_phm.pipeline.Pipeline`).
    workers : int, optional
        Classes run in this many processes (default: the machine's cores, at most the number of
        classes); the results do not depend on it (every class has its own seeds).
    """
    accuracies = sorted(float(v) for v in accuracies_fs)
    if any(not 0 < a <= 1 for a in accuracies):
        raise InputError("accuracies_fs", list(accuracies_fs), "fractions of full scale in (0, 1]")
    bought = [
        c if isinstance(c, SensorClass) else get_sensor_class(DP_SENSOR, str(c)) for c in classes
    ]
    sensors: list[float | SensorClass] = [*accuracies, *bought]
    if not sensors:
        raise InputError("accuracies_fs", list(accuracies_fs), "at least one class (or classes)")
    config = PipelineConfig(
        detector=detector, particles=int(particles), seed=int(seed), model=model
    )
    # one task per class and feature, the noisiest class first: its particles' first passages
    # run longest (the 1 % FS class took 85 s of the study's 97 s with F_co and F_AS together)
    ranges: list[float | None] = [float(r) for r in ranges_pa] or [None]
    base_spec = default_params().sensors.dp_hp_filter
    for r in ranges:
        if r is not None:
            range_spec(base_spec, r)  # checks the value
    known = set(fleet_records["monitoring_point"]) if "monitoring_point" in fleet_records else set()
    procs = [parse_procedure(p, known) for p in procedures] or [(None, False)]
    if len(set(procs)) < len(procs):
        raise InputError("procedures", list(procedures), "each procedure once")
    combos = [
        (i, r, t, mp)
        for i in range(len(sensors))
        for r in (ranges if isinstance(sensors[i], SensorClass) else [None])
        for mp, t in procs
    ]
    # the noisiest first: its particles' first passages run longest
    order = sorted(combos, key=lambda c: -_spec(sensors[c[0]], c[1]).total_error_band_fs())
    tasks = [(c, f) for c in order for f in features]
    n_workers = min(len(tasks), workers if workers is not None else (os.cpu_count() or 1))
    args = (fs_records, fleet_records, hazard, phi_crit, config, critical_spread)
    results = fork_map(
        lambda t: _one_row(sensors[t[0][0]], t[0][1], t[1], *args, t[0][2], t[0][3]),
        tasks, n_workers,
    )  # fmt: skip
    done = dict(zip(tasks, results, strict=True))
    rows = [done[(c, f)][0] for c in combos for f in features]

    def label(c: tuple[int, float | None, bool, str | None]) -> str:
        i, r, t, mp = c
        rng = _spec(sensors[i], r).range_hi / 1e5
        return f"{sensor_label(sensors[i])} {rng:g} bar {procedure_label(mp, t)}"

    timings = {label(c): round(sum(done[(c, f)][1] for f in features), 3) for c in combos}
    base = default_params().sensors.dp_hp_filter.accuracy_fs
    return SensorStudyResult(rows, base, "development", int(particles), timings)


def held_out_check(
    fs_records: pd.DataFrame,
    evaluation_records: pd.DataFrame,
    recommendations: Sequence[dict[str, Any]],
    hazard: tuple[float, float],
    phi_crit: float | None,
    particles: int = 300,
    seed: int = 0,
    detector: str = "ninety_ninety",
    critical_spread: tuple[float, float] = (1.0, 0.0),
    model: str = "occlusion",
    workers: int | None = None,
) -> list[dict[str, Any]]:
    """Each feature's recommended sensor (:func:`cheapest_meeting_goals`, chosen on the
    development fleet) with its range and procedure, run once on the held-out evaluation fleet:
    a row per feature with the figures of :data:`FIGURES` (the units' datasheet errors from
    their own stream, not the development fleet's). A recommendation of a sensor that is not a
    class of transducer (an accuracy class: a hypothesis) is not checked."""
    tasks = []
    points = (
        set(evaluation_records["monitoring_point"])
        if "monitoring_point" in evaluation_records
        else set()
    )
    known = load_sensor_classes().get(DP_SENSOR, {})
    for rec in recommendations:
        name = rec.get("sensor")
        if name is None or rec.get("range_pa") is None:
            continue
        if name not in known:
            continue
        point, trim = parse_procedure(str(rec.get("procedure", "all")), points)
        tasks.append((known[name], float(rec["range_pa"]), str(rec["feature"]), trim, point))
    config = PipelineConfig(
        detector=detector, particles=int(particles), seed=int(seed), model=model
    )
    n_workers = min(len(tasks), workers if workers is not None else (os.cpu_count() or 1))
    args = (fs_records, evaluation_records, hazard, phi_crit, config, critical_spread)
    out = fork_map(
        lambda t: _one_row(t[0], t[1], t[2], *args, t[3], t[4], fleet_stream=2), tasks,
        max(1, n_workers),
    )  # fmt: skip
    return [{**row, "fleet": "evaluation", "seconds": round(sec, 3)} for row, sec in out]


def _spec(sensor: float | SensorClass, range_pa: float | None) -> SensorSpec:
    """The filter ΔP sensor of accuracy class or class of transducer ``sensor`` at ``range_pa``."""
    base = default_params().sensors.dp_hp_filter
    if range_pa is not None:
        base = range_spec(base, range_pa)
    return sensor.apply(base) if isinstance(sensor, SensorClass) else base.with_accuracy(sensor)
