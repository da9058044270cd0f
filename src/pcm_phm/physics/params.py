"""The PCM parameter table: typed, validated, documented.

The default table ``params.toml`` ships with the package. Every entry is
``{ value = ..., unit = "...", source = "..." }``; :func:`load_params` checks that each one is
present, finite, of the right type and inside its allowed range, and returns a frozen
:class:`PCMParams`. A malformed file raises :class:`pcm_phm.errors.InputError` naming the field.
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import MISSING, dataclass, field, fields, replace
from importlib import resources
from pathlib import Path
from typing import Any, get_type_hints

from pcm_phm.errors import InputError, is_integer, is_number
from pcm_phm.physics.units import si_factor


@dataclass(frozen=True)
class FluidParams:
    name: str  # fluid name: MIL-PRF-5606 or MIL-PRF-83282 [-]


@dataclass(frozen=True)
class PumpParams:
    n_pistons: int  # number of pistons [-]
    speed_rad_s: float  # shaft speed [rad/s]
    piston_diameter_m: float  # [m]
    pitch_radius_m: float  # piston pitch radius R [m]
    theta_max_rad: float  # full-stroke swashplate angle [rad]
    leak_conductance_m3_s_pa: (
        float  # laminar leakage to case at the reference viscosity [m^3/(s Pa)]
    )
    leak_ref_viscosity_pa_s: float  # viscosity of the leakage conductance [Pa s]
    outlet_volume_m3: float  # pump outlet volume [m^3]
    port_smoothing: float  # relative width of the port transition [-]


@dataclass(frozen=True)
class CompensatorParams:
    crack_pressure_pa: float  # outlet pressure where destroking starts (gauge) [Pa]
    full_off_pressure_pa: float  # outlet pressure of zero stroke (gauge) [Pa]
    natural_frequency_rad_s: float  # swashplate natural frequency [rad/s]
    damping_ratio: float  # [-]
    enabled: bool  # False: swashplate held at full stroke [-]


@dataclass(frozen=True)
class PoppetValveParams:
    seat_diameter_m: float  # [m]
    mass_kg: float  # poppet mass [kg]
    damping_n_s_m: float  # viscous friction [N s/m]
    stiffness_n_m: float  # spring rate [N/m]
    crack_pressure_pa: float  # spring preload / seat area [Pa]
    max_lift_m: float  # lift limit [m]
    cd_max: float  # turbulent discharge coefficient [-]
    flow_number_crit: float  # critical flow number of Cd(lambda) [-]
    jet_angle_rad: float  # jet angle of the steady flow force [rad]
    leak_area_m2: float  # leakage floor when seated [m^2]
    downstream_volume_m3: float = 0.0  # volume downstream of the valve (check valve only) [m^3]


@dataclass(frozen=True)
class HPFilterParams:
    rated_flow_m3_s: float  # [m^3/s]
    housing_volume_m3: float  # [m^3]
    outlet_volume_m3: float  # [m^3]
    port_diameter_m: float  # inlet/outlet port diameter [m]
    inlet_k_turb: float  # [-]
    outlet_k_turb: float  # [-]
    port_a_re: float  # laminar coefficient A of zeta = A/Re + K [-]
    frontal_area_m2: float  # element frontal area [m^2]
    layer_cell_width_m: tuple[float, ...]  # square cell side per layer [m]
    layer_thickness_m: tuple[float, ...]  # per layer [m]
    layer_open_fraction: tuple[float, ...]  # open area / frontal area per layer [-]
    cell_f_re: float  # Darcy f Re of the cells [-]
    cell_a_re: float  # laminar grid loss coefficient [-]
    residual_open_fraction: float  # open area left at complete jamming, relative [-]
    indicator_dp_pa: float  # clogging indicator setting [Pa]
    indicator_tolerance_pa: float  # +/- tolerance of the indicator (hazard band) [Pa]


@dataclass(frozen=True)
class OrificeParams:
    diameter_m: float  # [m]
    cd_max: float  # [-]
    flow_number_crit: float  # [-]
    volume_m3: float  # supply manifold volume [m^3]


@dataclass(frozen=True)
class LineParams:
    length_m: float  # [m]
    diameter_m: float  # [m]
    k_local: float  # sum of localized loss coefficients [-]
    end_volume_m3: float  # volume at the downstream end [m^3]
    head_volume_m3: float = 0.0  # volume at the upstream end (return line) [m^3]


@dataclass(frozen=True)
class ShutoffValveParams:
    circuit_gain: (
        float  # circuit shut-off valve (3a) on the flight-control users, 0 closed .. 1 open [-]
    )
    utility_gain: float  # utility shut-off valve (3b) on the accessory line, 0 closed .. 1 open [-]
    utility_area_m2: float  # equivalent orifice area of the accessory consumers [m^2]


@dataclass(frozen=True)
class LPFilterParams:
    laminar_coeff_1_m3: float  # a of dP = a mu Q [1/m^3]
    turb_coeff_1_m4: float  # b of dP = b rho Q|Q| [1/m^4]
    bypass_crack_pa: float  # [Pa]
    bypass_conductance_m3_s_pa: float  # [m^3/(s Pa)]


@dataclass(frozen=True)
class ReservoirParams:
    precharge_pa: float  # gauge pressure at the nominal volume [Pa]
    spring_rate_pa_m3: float  # [Pa/m^3]
    nominal_volume_m3: float  # [m^3]
    capacity_m3: float  # [m^3]


@dataclass(frozen=True)
class ActuatorParams:
    names: tuple[str, ...]  # [-]
    area_m2: tuple[float, ...]  # piston area [m^2]
    max_valve_area_m2: tuple[float, ...]  # regulated resistance full opening [m^2]
    valve_cd: float  # [-]
    leak_laminar_m3_s_pa: tuple[float, ...]  # at the pump's reference viscosity [m^3/(s Pa)]
    leak_turb_area_m2: tuple[float, ...]  # [m^2]
    stroke_m: tuple[float, ...]  # [m]


SENSOR_FIELDS = (
    "range", "accuracy_fs", "noise_std", "offset_std", "resolution", "bandwidth_hz", "rate_hz",
)  # fmt: skip
DATASHEET_FIELDS = (
    "span_error", "thermal_zero_fs_per_c", "thermal_span_per_c", "drift_fs_per_1000h",
    "nonlinearity_fs", "hysteresis_fs",
)  # fmt: skip
"""The datasheet error terms a [sensors] entry may add (each 0 when absent; :class:`SensorSpec`)."""
REFERENCE_TEMPERATURE_C = 25.0
"""Temperature [degC] of a transducer's calibration: its thermal shifts are zero there."""
TEB_RANGE_C = (-40.0, 90.0)
"""The oil-temperature range [degC] over which the total error band is stated (cold start to hot
day, :mod:`pcm_phm.studies.envelope_study`)."""
OFFSET_FROM_ACCURACY = 0.5
"""offset_std = OFFSET_FROM_ACCURACY · accuracy_fs · span: the ± accuracy band taken as ±2σ of
the unit's offset (accuracy: combined linearity, hysteresis and repeatability as ± % of full-scale
output, e.g. Taber Industries, "Performance accuracy")."""


@dataclass(frozen=True)
class SensorSpec:
    """One sensor's specification (``params.toml`` [sensors]); units of the measured signal.

    Attributes: ``range_lo``, ``range_hi`` the calibrated range (full scale = span); ``accuracy_fs``
    the ± accuracy as a fraction of the span [-]; ``noise_std`` white noise per sample;
    ``offset_std`` the per-unit offset std (= :data:`OFFSET_FROM_ACCURACY` · accuracy · span,
    checked); ``resolution`` the quantisation step (≤ the noise); ``bandwidth_hz`` [Hz] (≥ half
    the sample rate: the model holds each sample's mean, ideal anti-aliasing); ``rate_hz`` [Hz].

    The datasheet terms (:data:`DATASHEET_FIELDS`, each a ± bound as a datasheet states it, 0 =
    absent; a unit's own value is drawn once, ±bound as ±2σ like the offset, and kept for its
    life in a testing database; :class:`pcm_phm.physics.sensors.UnitErrors`):
    ``span_error`` the gain error [fraction of reading]; ``thermal_zero_fs_per_c`` the thermal
    zero shift [fraction of FS per °C from :data:`REFERENCE_TEMPERATURE_C`];
    ``thermal_span_per_c`` the thermal span shift [fraction of reading per °C];
    ``drift_fs_per_1000h`` the long-term drift [fraction of FS per √(1000 h)]: a per-unit random
    walk in flight hours, whose ±2σ after 1000 h is this; ``nonlinearity_fs`` the largest
    deviation from the best straight line [fraction of FS] (a bow, largest mid-range);
    ``hysteresis_fs`` the full width of the hysteresis loop [fraction of FS] (half of it added in
    the direction the signal last moved).
    """

    range_lo: float
    range_hi: float
    accuracy_fs: float
    noise_std: float
    offset_std: float
    resolution: float
    bandwidth_hz: float
    rate_hz: float
    span_error: float = 0.0
    thermal_zero_fs_per_c: float = 0.0
    thermal_span_per_c: float = 0.0
    drift_fs_per_1000h: float = 0.0
    nonlinearity_fs: float = 0.0
    hysteresis_fs: float = 0.0

    @property
    def has_datasheet_terms(self) -> bool:
        """Whether any datasheet term (:data:`DATASHEET_FIELDS`) is set."""
        return any(getattr(self, k) > 0 for k in DATASHEET_FIELDS)

    def total_error_band_fs(self, range_c: tuple[float, float] = TEB_RANGE_C) -> float:
        """The total error band [fraction of FS] over ``range_c`` [degC], as datasheets sum it:
        accuracy (linearity, hysteresis, repeatability) + non-linearity and hysteresis given
        apart + span error + the thermal zero and span shifts at the range's farthest
        temperature from :data:`REFERENCE_TEMPERATURE_C` (a reading at full scale; the span
        terms are fractions of it). Long-term drift is not part of it (a datasheet states it
        apart).

        >>> s = SensorSpec(0.0, 1.0e6, 0.0025, 300.0, 1250.0, 10.0, 1000.0, 1000.0,
        ...                thermal_zero_fs_per_c=1.5e-4, thermal_span_per_c=1.5e-4)
        >>> round(s.total_error_band_fs(), 4)   # 0.25 % + 65 K x 0.03 %/K
        0.022
        """
        dt = max(abs(t - REFERENCE_TEMPERATURE_C) for t in range_c)
        return float(
            self.accuracy_fs + self.nonlinearity_fs + 0.5 * self.hysteresis_fs + self.span_error
            + dt * (self.thermal_zero_fs_per_c + self.thermal_span_per_c)
        )  # fmt: skip

    @property
    def span(self) -> float:
        """Full scale, range_hi − range_lo [unit]."""
        return self.range_hi - self.range_lo

    @property
    def quantum(self) -> float:
        """Quantisation step [unit] (the resolution)."""
        return self.resolution

    def with_accuracy(self, accuracy_fs: float) -> SensorSpec:
        """The same sensor in another accuracy class (its offset follows the accuracy)."""
        if not 0 < accuracy_fs <= 1:
            raise InputError("accuracy_fs", accuracy_fs, "a fraction of full scale in (0, 1]")
        return replace(
            self, accuracy_fs=float(accuracy_fs),
            offset_std=OFFSET_FROM_ACCURACY * float(accuracy_fs) * self.span,
        )  # fmt: skip


@dataclass(frozen=True)
class SensorParams:
    supply_pressure: SensorSpec
    dp_hp_filter: SensorSpec
    dp_orifice: SensorSpec
    oil_temperature: SensorSpec
    lvdt: SensorSpec
    reservoir_level: SensorSpec
    pressure_switch_pa: float  # low-pressure switch threshold (gauge) [Pa]
    lp_indicator_dp_pa: float  # LP filter pop-up dP indicator setting [Pa]
    lp_indicator_lockout_c: float  # its thermal lockout: no indication below [degC]
    oil_level_switch_m3: float  # the on/off level switch reads low below this volume [m^3]


@dataclass(frozen=True)
class NumericsParams:
    time_step_s: float  # [s]
    newton_tol_pa: float  # [Pa]
    newton_max_iter: int  # [-]
    stop_stiffness_n_m: float  # [N/m]
    stop_width_m: float  # [m]


@dataclass(frozen=True)
class PCMParams:
    """All parameters of the PCM model (one frozen object; :func:`dataclasses.replace` to vary)."""

    fluid: FluidParams
    pump: PumpParams
    compensator: CompensatorParams
    check_valve: PoppetValveParams
    relief_valve: PoppetValveParams
    hp_filter: HPFilterParams
    orifice: OrificeParams
    supply_line: LineParams
    return_line: LineParams
    shutoff_valves: ShutoffValveParams
    lp_filter: LPFilterParams
    reservoir: ReservoirParams
    actuators: ActuatorParams
    sensors: SensorParams
    numerics: NumericsParams
    sources: dict[str, str] = field(default_factory=dict, compare=False, repr=False)

    def replace(self, section: str, **changes: Any) -> PCMParams:
        """A copy with fields of one section changed, e.g. ``p.replace("pump", speed_rad_s=400)``."""
        return replace(self, **{section: replace(getattr(self, section), **changes)})


# Fields that may be zero or negative; every other number must be strictly positive.
_MAY_BE_ZERO = {
    "downstream_volume_m3",
    "head_volume_m3",
    "offset_std",
    "noise_std",
    "quantum",
    "resolution",
    "circuit_gain",
    "utility_gain",
}
_FRACTIONS = {
    "accuracy_fs",
    "layer_open_fraction",
    "residual_open_fraction",
    "cd_max",
    "valve_cd",
    "damping_ratio",
    "port_smoothing",
    "circuit_gain",
    "utility_gain",
}


def _check_number(path: str, value: Any, name: str) -> float:
    if not is_number(value) or not math.isfinite(value):
        raise InputError(path, value, "a finite number")
    if name in _MAY_BE_ZERO:
        if value < 0:
            raise InputError(path, value, "a number >= 0")
    elif value <= 0:
        raise InputError(path, value, "a number > 0")
    if name in _FRACTIONS and value > 1:
        raise InputError(path, value, "a fraction in (0, 1]")
    return float(value)


def _convert(path: str, name: str, hint: Any, value: Any) -> Any:
    if hint is bool:
        if not isinstance(value, bool):
            raise InputError(path, value, "true or false")
        return value
    if hint is int:
        if not is_integer(value) or value <= 0:
            raise InputError(path, value, "a positive integer")
        return value
    if hint is str:
        if not isinstance(value, str):
            raise InputError(path, value, "a string")
        return value
    if hint is float:
        return _check_number(path, value, name)
    if hint in (tuple[float, ...], tuple[str, ...]):
        if not isinstance(value, list) or not value:
            raise InputError(path, value, "a non-empty list")
        if hint == tuple[str, ...]:
            return tuple(_convert(f"{path}[{i}]", name, str, v) for i, v in enumerate(value))
        return tuple(_check_number(f"{path}[{i}]", v, name) for i, v in enumerate(value))
    raise TypeError(f"unsupported field type {hint} for {path}")  # pragma: no cover


def _build(cls: type, table: Any, prefix: str, sources: dict[str, str]) -> Any:
    if not isinstance(table, dict):
        raise InputError(prefix, table, "a table of parameters")
    hints = get_type_hints(cls)
    kwargs: dict[str, Any] = {}
    known = {f.name for f in fields(cls)}
    for key in table:
        if key not in known:
            raise InputError(f"{prefix}.{key}", "(unknown)", f"one of {sorted(known)}")
    for f in fields(cls):
        path = f"{prefix}.{f.name}"
        if f.name not in table:
            if f.default is not MISSING:
                continue
            raise InputError(
                path, "(missing)", "an entry { value = ..., unit = ..., source = ... }"
            )
        entry = table[f.name]
        if not isinstance(entry, dict) or not {"value", "unit", "source"} <= set(entry):
            raise InputError(path, entry, "an entry { value = ..., unit = ..., source = ... }")
        hint = hints[f.name]
        si_unit = reference_units().get(path)
        factor = 1.0 if si_unit is None else si_factor(path, entry["unit"], si_unit)
        value = entry["value"] if factor == 1.0 else _scaled(path, entry["value"], factor)
        if hint is SensorSpec:
            kwargs[f.name] = _sensor_spec(path, value)
        else:
            kwargs[f.name] = _convert(path, f.name, hint, value)
        unit = entry["unit"] if factor == 1.0 else f"{si_unit} (from {entry['unit']})"
        sources[path] = f"{unit} | {entry['source']}"
    return cls(**kwargs)


_REFERENCE_UNITS: dict[str, str] = {}


def reference_units() -> dict[str, str]:
    """Each entry's unit in the packaged ``params.toml`` (``"pump.speed_rad_s"`` → ``"rad/s"``):
    the SI unit a user file's entries are converted to (:func:`pcm_phm.physics.units.si_factor`).
    """
    if not _REFERENCE_UNITS:
        text = resources.files("pcm_phm.physics").joinpath("params.toml").read_text()
        for section, table in tomllib.loads(text).items():
            for key, entry in table.items():
                if isinstance(entry, dict) and isinstance(entry.get("unit"), str):
                    _REFERENCE_UNITS[f"{section}.{key}"] = entry["unit"]
    return _REFERENCE_UNITS


def _scaled(path: str, value: Any, factor: float) -> Any:
    """``value`` (a number or a list of numbers) times ``factor``; other values are refused."""
    if is_number(value):
        return float(value) * factor
    if isinstance(value, list) and value and all(is_number(v) for v in value):
        return [float(v) * factor for v in value]
    raise InputError(path, value, "a number or a list of numbers (its unit converts)")


def _sensor_spec(path: str, raw: Any) -> SensorSpec:
    """A [sensors] entry's value table, checked for consistency (:class:`SensorSpec`)."""
    if (
        not isinstance(raw, dict)
        or not set(SENSOR_FIELDS) <= set(raw)
        or not set(raw) <= set(SENSOR_FIELDS) | set(DATASHEET_FIELDS)
    ):
        got = sorted(raw) if isinstance(raw, dict) else raw
        raise InputError(
            path, got,
            f"a table with {list(SENSOR_FIELDS)} and any of {list(DATASHEET_FIELDS)}",
        )  # fmt: skip
    rng = raw["range"]
    if not (isinstance(rng, list) and len(rng) == 2):
        raise InputError(f"{path}.range", rng, "[low, high] in the signal's unit")
    lo, hi = (_check_any(f"{path}.range[{i}]", v) for i, v in enumerate(rng))
    if not hi > lo:
        raise InputError(f"{path}.range", rng, "low < high")
    vals = {k: _check_number(f"{path}.{k}", raw[k], k) for k in SENSOR_FIELDS if k != "range"}
    for k in DATASHEET_FIELDS:
        if k in raw:
            v = raw[k]
            if not is_number(v) or not math.isfinite(v) or v < 0 or v >= 1:
                raise InputError(f"{path}.{k}", v, "a bound >= 0 and < 1 (a fraction)")
            vals[k] = float(v)
    spec = SensorSpec(lo, hi, **vals)
    expected = OFFSET_FROM_ACCURACY * spec.accuracy_fs * spec.span
    if not math.isclose(spec.offset_std, expected, rel_tol=1e-9):
        raise InputError(
            f"{path}.offset_std", spec.offset_std,
            f"{expected:.6g} = {OFFSET_FROM_ACCURACY} x accuracy_fs x span (the accuracy band)",
        )  # fmt: skip
    if spec.noise_std > spec.accuracy_fs * spec.span:
        raise InputError(f"{path}.noise_std", spec.noise_std, "at most accuracy_fs x span")
    if spec.resolution > spec.noise_std:
        raise InputError(
            f"{path}.resolution", spec.resolution, f"at most noise_std = {spec.noise_std}"
        )
    if spec.bandwidth_hz < 0.5 * spec.rate_hz:
        raise InputError(
            f"{path}.bandwidth_hz", spec.bandwidth_hz,
            f">= rate_hz / 2 = {0.5 * spec.rate_hz} (a slower sensor is not modelled)",
        )  # fmt: skip
    return spec


def _check_any(path: str, value: Any) -> float:
    if not is_number(value) or not math.isfinite(value):
        raise InputError(path, value, "a finite number")
    return float(value)


_SECTIONS: dict[str, type] = {f.name: f.type for f in fields(PCMParams) if f.name != "sources"}  # type: ignore[misc]


def params_from_dict(data: dict[str, Any]) -> PCMParams:
    """Build and validate :class:`PCMParams` from a parsed parameter table."""
    hints = get_type_hints(PCMParams)
    sources: dict[str, str] = {}
    for key in data:
        if key not in _SECTIONS:
            raise InputError(key, "(unknown section)", f"one of {sorted(_SECTIONS)}")
    sections: dict[str, Any] = {}
    for name in _SECTIONS:
        if name not in data:
            raise InputError(name, "(missing section)", "every section of the default table")
        sections[name] = _build(hints[name], data[name], name, sources)
    p = PCMParams(**sections, sources=sources)
    _check_consistency(p)
    return p


def _check_consistency(p: PCMParams) -> None:
    f = p.hp_filter
    n = len(f.layer_cell_width_m)
    if not (len(f.layer_thickness_m) == len(f.layer_open_fraction) == n):
        raise InputError(
            "hp_filter.layer_*",
            (len(f.layer_cell_width_m), len(f.layer_thickness_m), len(f.layer_open_fraction)),
            "three lists of the same length",
        )
    a = p.actuators
    lengths = {
        len(a.names),
        len(a.area_m2),
        len(a.max_valve_area_m2),
        len(a.leak_laminar_m3_s_pa),
        len(a.leak_turb_area_m2),
        len(a.stroke_m),
    }
    if lengths != {4}:
        raise InputError(
            "actuators.*", sorted(lengths), "lists of 4 entries (mra1, mra2, mra3, tra)"
        )
    c = p.compensator
    if c.full_off_pressure_pa <= c.crack_pressure_pa:
        raise InputError(
            "compensator.full_off_pressure_pa",
            c.full_off_pressure_pa,
            f"greater than crack_pressure_pa ({c.crack_pressure_pa})",
        )
    if p.fluid.name not in ("MIL-PRF-5606", "MIL-PRF-83282"):
        raise InputError("fluid.name", p.fluid.name, "MIL-PRF-5606 or MIL-PRF-83282")


def load_params(path: str | Path | None = None) -> PCMParams:
    """Load the parameter table: the packaged default, or a user TOML file at ``path``."""
    if path is None:
        text = resources.files("pcm_phm.physics").joinpath("params.toml").read_text()
        origin = "params.toml"
    else:
        p = Path(path)
        if not p.is_file():
            raise InputError("params", str(path), "an existing TOML parameter file")
        text = p.read_text()
        origin = str(p)
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise InputError("params", origin, f"valid TOML ({exc})") from None
    return params_from_dict(data)


_DEFAULT: PCMParams | None = None


def default_params() -> PCMParams:
    """The packaged default parameters (cached)."""
    global _DEFAULT
    if _DEFAULT is None:
        _DEFAULT = load_params()
    return _DEFAULT
