"""The fault library: faults of the PCM's users, pump, valves, LP filter, fluid and sensors.

Each fault has a kind (:data:`FAULT_KINDS`), a place where the kind has several (an actuator
or a sensor) and a severity in physical units, 0 = healthy, with an allowed range that ends
where the fault itself would need maintenance. Every kind states its unit, range and source
("estimate" where no document gives it).

Physics faults are changes of the network's own parameters, so the compiled model simulates
them (their effects on flows, pressures and the filter dP follow from the network's laws,
nothing is added to its outputs):

* ``actuator_leak`` (mra1, mra2, mra3, tra): servovalve/piston internal leakage growth, an added
  laminar conductance supply -> return [m^3/(s Pa)] at the reference viscosity (scaled by
  mu_ref/mu like the unit's own Hagen-Poiseuille leakage);
* ``pump_case_leak``: pump wear, an added laminar delivery -> case conductance [m^3/(s Pa)]
  (volumetric-efficiency loss; the compensator strokes up to cover it while it can);
* ``compensator_drift``: the compensator's set point shifted [Pa] (cracking and full-off
  pressures move together);
* ``relief_leak``, ``check_leak``: seat leakage, an added leakage area of the seated poppet
  [m^2] (the valves' orifice law with its Reynolds-dependent discharge coefficient);
* ``lp_filter_clog``: the LP return filter's dP at rated flow and 40 degC raised by the
  severity [Pa] (both coefficients of dP = a mu Q + b rho Q|Q| scaled), up to its bypass;
* ``air``: entrained air, an added air volume fraction at atmospheric pressure [-] in the
  fluid's effective bulk modulus (``1/beta_eff = (1 - eps)/beta_l + eps/(n p)``, the
  Merritt 1967 / Jelali & Kroll 2003 law of :mod:`pcm_phm.physics.fluid`).

Sensor faults (``sensor_*``, on every sensor the features use) happen in the sensor model
(:func:`pcm_phm.physics.sensors.measure`): bias, drift (per second), gain error, stuck-at,
noise burst, dropout (NaN) and spikes; their random parts (burst and spike times, dropped
samples) come from an explicit generator seeded by the simulation's seed.

A fault is a :class:`Fault` or a string ``KIND[:WHERE]:SEVERITY`` (:func:`parse_fault`);
:func:`resolve_faults` checks a list of them and raises :class:`~pcm_phm.errors.InputError`
naming the field, the value and what is allowed (with "did you mean" for a near-miss name).
"""

from __future__ import annotations

import difflib
import math
from collections.abc import Iterable
from dataclasses import dataclass, replace
from typing import Any

from pcm_phm.errors import InputError, is_number
from pcm_phm.physics.fluid import FluidLaw, get_fluid
from pcm_phm.physics.params import PCMParams, SensorSpec, default_params
from pcm_phm.physics.sensor_registry import simulated_places

ACTUATOR_PLACES = ("mra1", "mra2", "mra3", "tra")
SENSOR_PLACES = (
    "supply_pressure", "dp_hp_filter", "dp_orifice", "oil_temperature",
    "lvdt_mra1", "lvdt_mra2", "lvdt_mra3", "lvdt_tra",
)  # fmt: skip
SENSOR_COLUMNS = {
    "supply_pressure": "p_supply_pa",
    "dp_hp_filter": "dp_hp_filter_pa",
    "dp_orifice": "dp_orifice_pa",
    "oil_temperature": "t_oil_c",
    "lvdt_mra1": "x_mra1_m",
    "lvdt_mra2": "x_mra2_m",
    "lvdt_mra3": "x_mra3_m",
    "lvdt_tra": "x_tra_m",
}
"""Sensor place -> the column of :func:`pcm_phm.simulate`'s table it feeds."""
STEP_ONLY = ("sensor_stuck", "sensor_noise_burst", "sensor_dropout", "sensor_spikes")
"""Kinds that cannot grow (:attr:`Fault.ramp_fh`): a stuck value, bursts, dropouts and spikes
are there or not."""
LP_RATED_TEMPERATURE_C = 40.0  # temperature of the LP filter's rated dP [degC]


@dataclass(frozen=True)
class FaultKind:
    """One kind of fault: its places, severity unit and allowed range, and where these come from.

    ``scale`` says how ``low``/``high`` read: ``"absolute"`` (in ``unit``), ``"span"``
    (multiples of the sensor's full scale, in the sensor signal's unit), ``"sensor_range"`` (the
    sensor's calibrated range) or ``"lp_bypass"`` (0 up to the LP filter's bypass cracking dP
    less its clean dP at rated flow and 40 degC).
    """

    name: str
    component: str
    places: tuple[str, ...]  # () = the kind has one place (no WHERE)
    unit: str
    low: float
    high: float
    scale: str
    source: str
    description: str


_SPAN_NOTE = "x the sensor's span, in its signal's unit"
FAULT_KINDS: dict[str, FaultKind] = {
    k.name: k
    for k in (
        FaultKind(
            "actuator_leak",
            "actuator",
            ACTUATOR_PLACES,
            "m^3/(s Pa)",
            0.0,
            2.0e-12,
            "absolute",
            "estimate: up to 10 x the new unit's 2e-13 m^3/(s Pa), i.e. about 2.5 L/min more "
            "at 207 bar and 40 degC; a servo control above its component internal-leakage limit "
            "is replaced (internal-leakage check of the hydraulic sections)",
            "servovalve/piston internal leakage growth: added laminar conductance supply -> "
            "return at the reference viscosity (40 degC)",
        ),
        FaultKind(
            "pump_case_leak",
            "pump",
            (),
            "m^3/(s Pa)",
            0.0,
            2.0e-12,
            "absolute",
            "estimate: +2.5 L/min case drain at 207 bar, 40 degC (3 L/min in all, 15 % of the "
            "20 L/min full-stroke flow: volumetric efficiency about 85 %, a pump to overhaul)",
            "pump wear: added delivery -> case laminar leakage conductance at the reference "
            "viscosity (volumetric-efficiency loss)",
        ),
        FaultKind(
            "compensator_drift",
            "pump",
            (),
            "Pa",
            -1.0e6,
            1.0e6,
            "absolute",
            "estimate: +/- 10 bar (about 5 % of 207 bar) before the supply pressure is out of "
            "its tolerance; +10 bar keeps full-off (219.5 bar) below the relief cracking (230 bar)",
            "pressure-compensator set-point drift: cracking and full-off pressures shifted",
        ),
        FaultKind(
            "relief_leak",
            "relief_valve",
            (),
            "m^2",
            0.0,
            2.5e-7,
            "absolute",
            "estimate: an equivalent seat-leak area passing about 1.6 L/min at 207 bar and 40 degC "
            "(the valve's orifice law with its low-Reynolds Cd), 8 % of the pump's flow",
            "relief-valve seat leakage: added leakage area of the seated poppet (supply -> return)",
        ),
        FaultKind(
            "check_leak",
            "check_valve",
            (),
            "m^2",
            0.0,
            2.5e-7,
            "absolute",
            "estimate: same seat-leak area as the relief valve's limit (about 1.1 L/min reverse "
            "flow at 207 bar, 40 degC); it only shows when the valve closes (pump stopped), not "
            "in flight",
            "check-valve seat leakage: added leakage area of the seated poppet (reverse flow)",
        ),
        FaultKind(
            "lp_filter_clog",
            "lp_filter",
            (),
            "Pa",
            0.0,
            1.0,
            "lp_bypass",
            "100 psid bypass (design basis, docs/references.md): at the upper bound the bypass "
            "cracks at rated flow and 40 degC, the element must be changed",
            "LP return-filter clogging: rise of its dP at rated flow (15 L/min) and 40 degC "
            "(both coefficients of dP = a mu Q + b rho Q|Q| scaled)",
        ),
        FaultKind(
            "air",
            "fluid",
            (),
            "-",
            0.0,
            0.05,
            "absolute",
            "estimate: a bled system holds well under 1 % free air (default 0.5 %); 5 % more "
            "is gross aeration (spongy controls, the system must be bled)",
            "entrained air: added air volume fraction at atmospheric pressure in the effective "
            "bulk modulus (Merritt 1967; Jelali & Kroll 2003 §3.3)",
        ),
        FaultKind(
            "sensor_bias",
            "sensor",
            SENSOR_PLACES,
            "signal unit",
            -0.1,
            0.1,
            "span",
            f"estimate: +/- 10 % of full scale ({_SPAN_NOTE}), 20-100 x the accuracy class",
            "a constant added to the reading",
        ),
        FaultKind(
            "sensor_drift",
            "sensor",
            SENSOR_PLACES,
            "signal unit/s",
            -0.01,
            0.01,
            "span",
            f"estimate: +/- 1 % of full scale per second ({_SPAN_NOTE}/s)",
            "an offset growing linearly from the start of the record",
        ),
        FaultKind(
            "sensor_gain",
            "sensor",
            SENSOR_PLACES,
            "-",
            -0.2,
            0.2,
            "absolute",
            "estimate: +/- 20 % scale-factor error",
            "relative gain error: the sensed signal is (1 + g) x the true one",
        ),
        FaultKind(
            "sensor_stuck",
            "sensor",
            SENSOR_PLACES,
            "signal unit",
            0.0,
            1.0,
            "sensor_range",
            "the sensor's calibrated range (params.toml [sensors])",
            "stuck-at: the reading is this constant value",
        ),
        FaultKind(
            "sensor_noise_burst",
            "sensor",
            SENSOR_PLACES,
            "signal unit",
            0.0,
            0.05,
            "span",
            f"estimate: bursts up to 5 % of full scale std ({_SPAN_NOTE}); 2 bursts/s of 50 ms "
            "(estimate: EMI, loose connector)",
            "white-noise bursts of this std at random times (Poisson)",
        ),
        FaultKind(
            "sensor_dropout",
            "sensor",
            SENSOR_PLACES,
            "-",
            0.0,
            1.0,
            "absolute",
            "a fraction of samples (1 = dead sensor)",
            "each sample lost (NaN) with this probability",
        ),
        FaultKind(
            "sensor_spikes",
            "sensor",
            SENSOR_PLACES,
            "signal unit",
            0.0,
            0.5,
            "span",
            f"estimate: spikes up to half the full scale ({_SPAN_NOTE}); 5 spikes/s",
            "single-sample spikes of this amplitude and random sign at random times (Poisson)",
        ),
    )
}
"""The fault kinds by name."""


@dataclass(frozen=True)
class Fault:
    """One fault: ``kind`` (:data:`FAULT_KINDS`), ``severity`` in the kind's unit (0 = healthy)
    and ``where`` (an actuator or sensor place; None for a kind with one place).

    ``ramp_fh`` [flight hours]: a fault that **grows** — a leak that widens, a wear that
    deepens, a sensor's zero that drifts over its service — rises linearly from 0 at its onset
    to ``severity`` ``ramp_fh`` flight hours later and stays there (:meth:`at`); 0 (default) is
    a step at the onset. In a fault database the simulation of a snapshot ``t`` flight hours
    after the onset carries ``at(t)``: a ``sensor_bias`` with a ramp is a zero drift over flight
    hours (``sensor_drift`` is one within a snapshot, per second)."""

    kind: str
    severity: float
    where: str | None = None
    ramp_fh: float = 0.0

    def __str__(self) -> str:
        where = f"{self.where}:" if self.where is not None else ""
        ramp = f"@{self.ramp_fh:g}fh" if self.ramp_fh > 0 else ""
        return f"{self.kind}:{where}{self.severity:g}{ramp}"

    def at(self, since_onset_fh: float) -> Fault:
        """The fault ``since_onset_fh`` flight hours after its onset (itself for a step; before
        the onset a ramp is at 0)."""
        if self.ramp_fh <= 0:
            return self
        share = min(max(float(since_onset_fh) / self.ramp_fh, 0.0), 1.0)
        return replace(self, severity=self.severity * share)


def _names(names: Iterable[str]) -> str:
    return "one of [" + ", ".join(repr(n) for n in names) + "]"


def _suggest(value: str, names: Iterable[str]) -> str:
    close = difflib.get_close_matches(value, list(names), n=1, cutoff=0.6)
    return f" (did you mean {close[0]!r}?)" if close else ""


def parse_fault(text: str, field: str = "faults") -> Fault:
    """A :class:`Fault` from ``KIND[:WHERE]:SEVERITY[@RAMPfh]``, e.g.
    ``"actuator_leak:mra2:5e-13"`` (a step at the onset) or ``"actuator_leak:mra2:5e-13@1000fh"``
    (growing over 1000 flight hours from the onset, :attr:`Fault.ramp_fh`).

    >>> parse_fault("compensator_drift:-2e5")
    Fault(kind='compensator_drift', severity=-200000.0, where=None, ramp_fh=0.0)
    >>> parse_fault("sensor_bias:dp_hp_filter:2e4@1500fh").ramp_fh
    1500.0
    """
    parts = text.strip().split(":") if isinstance(text, str) else []
    if len(parts) not in (2, 3) or not all(parts):
        raise InputError(
            field, text, "KIND[:WHERE]:SEVERITY[@RAMPfh], e.g. actuator_leak:mra1:5e-13@1000fh"
        )
    value, at, ramp_text = parts[-1].partition("@")
    try:
        severity = float(value)
    except ValueError:
        raise InputError(field, value, f"a number as the severity of {text}") from None
    ramp = 0.0
    if at:
        try:
            ramp = float(ramp_text.removesuffix("fh"))
        except ValueError:
            ramp = math.nan
        if not ramp_text.endswith("fh") or not math.isfinite(ramp) or ramp <= 0:
            raise InputError(
                field, ramp_text, f"flight hours > 0 as the ramp of {text}, e.g. @1000fh"
            )
    return Fault(parts[0], severity, parts[1] if len(parts) == 3 else None, ramp)


def severity_range(kind: FaultKind, where: str | None, params: PCMParams) -> tuple[float, float]:
    """Allowed severity ``(low, high)`` of ``kind`` at ``where`` [the kind's unit]."""
    if kind.scale == "absolute":
        return kind.low, kind.high
    if kind.scale == "lp_bypass":
        return 0.0, params.lp_filter.bypass_crack_pa - lp_filter_clean_dp_pa(params)
    spec = sensor_spec(params, str(where))
    if kind.scale == "span":
        return kind.low * spec.span, kind.high * spec.span
    return spec.range_lo, spec.range_hi  # sensor_range


def sensor_spec(params: PCMParams, place: str) -> SensorSpec:
    """The specification of the sensor at ``place`` (:data:`SENSOR_PLACES`, or a place of a
    registered simulated sensor, :func:`pcm_phm.physics.sensor_registry.simulated_places`)."""
    extra = simulated_places().get(place)
    if extra is not None:
        return extra[0].simulated_spec(params)
    s = params.sensors
    return s.lvdt if place.startswith("lvdt_") else getattr(s, place)  # type: ignore[no-any-return]


def places_of(kind: FaultKind) -> tuple[str, ...]:
    """The places of ``kind``: a sensor fault's also those of the registered simulated sensors."""
    if kind.component == "sensor":
        return kind.places + tuple(simulated_places())
    return kind.places


def sensor_column(place: str) -> str:
    """The column of :func:`pcm_phm.simulate`'s sensor table the sensor at ``place`` feeds."""
    extra = simulated_places().get(place)
    return extra[1] if extra is not None else SENSOR_COLUMNS[place]


def lp_filter_clean_dp_pa(params: PCMParams) -> float:
    """Clean LP-filter dP [Pa] at the rated flow (the HP filter's, 15 L/min) and 40 degC with
    the theoretical fluid law: ``a mu Q + b rho Q^2``."""
    fluid = get_fluid(params.fluid.name)
    mu = float(fluid.dynamic_viscosity_pa_s(LP_RATED_TEMPERATURE_C))
    rho = float(fluid.density_kg_m3(LP_RATED_TEMPERATURE_C))
    q = params.hp_filter.rated_flow_m3_s
    lp = params.lp_filter
    return lp.laminar_coeff_1_m3 * mu * q + lp.turb_coeff_1_m4 * rho * q * q


def resolve_faults(faults: Iterable[Fault | str], params: PCMParams) -> tuple[Fault, ...]:
    """Check ``faults`` (:class:`Fault` objects or ``KIND[:WHERE]:SEVERITY`` strings) against
    :data:`FAULT_KINDS` and ``params``: known kind and place, finite severity in range, no kind
    twice at one place. Raises :class:`~pcm_phm.errors.InputError` (field ``faults``)."""
    if isinstance(faults, str | Fault):
        faults = [faults]
    out: list[Fault] = []
    seen: set[tuple[str, str | None]] = set()
    for item in faults:
        f = parse_fault(item) if isinstance(item, str) else item
        if not isinstance(f, Fault):
            raise InputError("faults", item, "a Fault or a string KIND[:WHERE]:SEVERITY")
        kind = FAULT_KINDS.get(f.kind)
        if kind is None:
            raise InputError(
                "faults", f.kind,
                f"a fault kind, {_names(FAULT_KINDS)}{_suggest(f.kind, FAULT_KINDS)}",
            )  # fmt: skip
        places = places_of(kind)
        if places and f.where not in places:
            got = "(missing)" if f.where is None else f.where
            raise InputError(
                "faults", got,
                f"a place of {f.kind} (KIND:WHERE:SEVERITY), {_names(places)}"
                f"{_suggest(str(f.where), places)}",
            )  # fmt: skip
        if not kind.places and f.where is not None:
            raise InputError("faults", f.where, f"no place for {f.kind} (KIND:SEVERITY)")
        sev = f.severity
        lo, hi = severity_range(kind, f.where, params)
        if not is_number(sev) or not math.isfinite(sev):
            raise InputError("faults", sev, f"a finite severity of {f.kind} [{kind.unit}]")
        if not lo <= sev <= hi:
            at = f"{f.kind}:{f.where}" if f.where else f.kind
            raise InputError(
                "faults", sev,
                f"a severity of {at} in [{lo:g}, {hi:g}] [{kind.unit}] ({kind.source})",
            )  # fmt: skip
        ramp = f.ramp_fh
        if not is_number(ramp) or not math.isfinite(ramp) or ramp < 0:
            raise InputError("faults", ramp, f"flight hours >= 0 as the ramp of {f.kind}")
        if ramp > 0 and f.kind in STEP_ONLY:
            raise InputError(
                "faults",
                str(f),
                f"no ramp for {f.kind}: a step (drop @...fh; {list(STEP_ONLY)} cannot grow)",
            )
        key = (f.kind, f.where)
        if key in seen:
            raise InputError("faults", str(f), f"each kind once per place ({key} given twice)")
        seen.add(key)
        out.append(replace(f, severity=float(sev)))
    return tuple(out)


def faulted_params(params: PCMParams, faults: Iterable[Fault]) -> PCMParams:
    """``params`` with the physics faults among ``faults`` (resolved) applied to the network's
    parameters; sensor and fluid faults leave them unchanged."""
    p = params
    for f in faults:
        s = f.severity
        if f.kind == "actuator_leak":
            i = ACTUATOR_PLACES.index(str(f.where))
            leak = list(p.actuators.leak_laminar_m3_s_pa)
            leak[i] += s
            p = p.replace("actuators", leak_laminar_m3_s_pa=tuple(leak))
        elif f.kind == "pump_case_leak":
            p = p.replace("pump", leak_conductance_m3_s_pa=p.pump.leak_conductance_m3_s_pa + s)
        elif f.kind == "compensator_drift":
            c = p.compensator
            p = p.replace(
                "compensator",
                crack_pressure_pa=c.crack_pressure_pa + s,
                full_off_pressure_pa=c.full_off_pressure_pa + s,
            )
        elif f.kind == "relief_leak":
            p = p.replace("relief_valve", leak_area_m2=p.relief_valve.leak_area_m2 + s)
        elif f.kind == "check_leak":
            p = p.replace("check_valve", leak_area_m2=p.check_valve.leak_area_m2 + s)
        elif f.kind == "lp_filter_clog":
            k = 1.0 + s / lp_filter_clean_dp_pa(params)
            lp = p.lp_filter
            p = p.replace(
                "lp_filter",
                laminar_coeff_1_m3=lp.laminar_coeff_1_m3 * k,
                turb_coeff_1_m4=lp.turb_coeff_1_m4 * k,
            )
    return p


def faulted_fluid(fluid: FluidLaw, faults: Iterable[Fault]) -> FluidLaw:
    """The true fluid law with the ``air`` fault's entrained air added."""
    for f in faults:
        if f.kind == "air":
            fluid = replace(fluid, air_fraction=fluid.air_fraction + f.severity)
    return fluid


def sensor_faults(faults: Iterable[Fault]) -> dict[str, list[tuple[str, float]]]:
    """Output column -> ``[(kind without "sensor_", severity), ...]`` of the sensor faults."""
    out: dict[str, list[tuple[str, float]]] = {}
    for f in faults:
        if f.kind.startswith("sensor_"):
            col = sensor_column(str(f.where))
            out.setdefault(col, []).append((f.kind.removeprefix("sensor_"), f.severity))
    return out


def fault_table(params: PCMParams | None = None) -> list[dict[str, Any]]:
    """One row per kind: name, component, places, unit, allowed range (at ``params``'s first
    place for per-sensor ranges), source and description (README, ``--help``)."""
    p = default_params() if params is None else params
    rows = []
    for k in FAULT_KINDS.values():
        lo, hi = severity_range(k, k.places[0] if k.places else None, p)
        rows.append({
            "kind": k.name, "component": k.component, "places": list(k.places), "unit": k.unit,
            "low": lo, "high": hi, "source": k.source, "description": k.description,
        })  # fmt: skip
    return rows
