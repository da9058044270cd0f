"""The user-facing simulator: one PCM snapshot under an operating condition.

``simulate`` composes the physics (:mod:`pcm_phm.physics`) with an operating condition
(:mod:`pcm_phm.scenarios.conditions`): it synthesises the demanded actuator speeds, runs the
compiled integrator (after a short settling period that is discarded), applies the sensor
models and returns a :class:`SimulationResult` with ``to_pandas()`` and ``plot()``.
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from numpy.typing import NDArray

from pcm_phm.errors import InputError, is_number
from pcm_phm.io import save_figure_atomic
from pcm_phm.physics import network as nw
from pcm_phm.physics.faults import (
    Fault,
    faulted_fluid,
    faulted_params,
    resolve_faults,
    sensor_faults,
)
from pcm_phm.physics.fluid import P_ATM_PA, FluidLaw, get_fluid
from pcm_phm.physics.model import Snapshot, initial_state, pack_parameters, run_snapshot
from pcm_phm.physics.params import PCMParams, default_params
from pcm_phm.physics.sensor_registry import simulated_sensors
from pcm_phm.physics.sensors import UnitErrors, draw_unit_errors, measure
from pcm_phm.reprs import short_repr
from pcm_phm.scenarios.conditions import ACTUATORS, Condition, demanded_speeds, get_condition
from pcm_phm.scenarios.missions import default_missions, get_mission
from pcm_phm.scenarios.pilot import phase_speed_demands

T_MIN_C, T_MAX_C = -54.0, 135.0  # operating range of MIL-PRF-5606 / -83282 systems [degC]
SENSOR_COLUMNS = (
    "p_supply_pa",
    "dp_hp_filter_pa",
    "dp_orifice_pa",
    "t_oil_c",
    "x_mra1_m",
    "x_mra2_m",
    "x_mra3_m",
    "x_tra_m",
    "reservoir_level_m3",
    "low_pressure_switch",
    "lp_filter_indicator",
    "oil_level_switch",
)
TRUTH_COLUMNS = (
    "true_q_pump_m3s",
    "true_q_hp_filter_m3s",
    "true_dp_hp_filter_pa",
    "true_mu_pa_s",
    "true_occlusion",
    "true_p_supply_pa",
    "true_p_pump_pa",
    "true_q_users_m3s",
    "true_q_leak_m3s",
    "true_q_relief_m3s",
    "true_theta_rad",
    "true_v_mra1_m_s",
    "true_v_mra2_m_s",
    "true_v_mra3_m_s",
    "true_v_tra_m_s",
)


def lp_indicator(
    dp_lp_pa: NDArray[np.float64], oil_c: float, setting_pa: float, lockout_c: float
) -> NDArray[np.bool_]:
    """The LP filter's pop-up dP indicator over a record: it pops at the first sample whose dP
    ``dp_lp_pa`` [Pa] exceeds ``setting_pa`` with the oil at or above ``lockout_c`` (its thermal
    lockout holds it below) and stays popped (a latched button, reset by hand)."""
    tripped = (np.asarray(dp_lp_pa) > setting_pa) & (oil_c >= lockout_c)
    return np.asarray(np.maximum.accumulate(tripped), dtype=bool)


@dataclass(frozen=True)
class SimulationResult:
    """One simulated snapshot: sensor readings and truths on the output grid.

    Attributes: ``time_s`` [s]; ``sensors`` and ``truth`` (name -> array, units in the names);
    ``occlusion`` [-]; ``condition``; ``temperature_c`` [degC]; ``seed``; ``snapshot`` (the
    integrator-rate record, kept only with ``keep_raw``); ``info`` (run metadata).
    """

    __repr__ = short_repr

    time_s: NDArray[np.float64]
    sensors: dict[str, NDArray[Any]]
    truth: dict[str, NDArray[np.float64]]
    occlusion: float
    condition: str
    temperature_c: float
    seed: int | None
    snapshot: Snapshot | None = None
    info: dict[str, Any] = field(default_factory=dict)

    def to_pandas(self) -> pd.DataFrame:
        """Sensor and truth columns, one row per output sample."""
        data: dict[str, Any] = {"time_s": self.time_s}
        data.update(self.sensors)
        data.update(self.truth)
        return pd.DataFrame(data)

    def plot(self, path: str | Path | None = None) -> Any:
        """Figure of pressures, filter dP, flows and actuator positions; saved if ``path``."""
        # lazy: matplotlib (about 0.3 s) only when a figure is drawn (pyplot after the Agg backend)
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        t = self.time_s
        fig, ax = plt.subplots(4, 1, figsize=(9, 10), sharex=True)
        ax[0].plot(t, self.sensors["p_supply_pa"] / 1e5, lw=0.6, label="supply sensor")
        ax[0].plot(t, self.truth["true_p_pump_pa"] / 1e5, lw=0.8, label="pump outlet (truth)")
        ax[0].set_ylabel("pressure [bar]")
        ax[0].legend(loc="lower right", fontsize=8)
        ax[1].plot(t, self.sensors["dp_hp_filter_pa"] / 1e5, lw=0.6, label="HP filter dP sensor")
        ax[1].plot(t, self.truth["true_dp_hp_filter_pa"] / 1e5, lw=0.8, label="truth")
        ax[1].plot(t, self.sensors["dp_orifice_pa"] / 1e5, lw=0.6, label="orifice dP sensor")
        ax[1].set_ylabel("dP [bar]")
        ax[1].legend(loc="upper right", fontsize=8)
        lpm = 6.0e4
        ax[2].plot(t, self.truth["true_q_pump_m3s"] * lpm, lw=0.6, label="pump")
        ax[2].plot(t, self.truth["true_q_hp_filter_m3s"] * lpm, lw=0.8, label="HP filter")
        ax[2].plot(t, self.truth["true_q_users_m3s"] * lpm, lw=0.8, label="actuators")
        ax[2].set_ylabel("flow [L/min]")
        ax[2].legend(loc="upper right", fontsize=8)
        for name in ACTUATORS:
            ax[3].plot(t, self.sensors[f"x_{name}_m"] * 1e3, lw=0.8, label=name.upper())
        ax[3].set_ylabel("LVDT position [mm]")
        ax[3].set_xlabel("time [s]")
        ax[3].legend(loc="upper right", fontsize=8, ncol=4)
        fig.suptitle(
            f"PCM snapshot: {self.condition}, occlusion {self.occlusion:.2f}, "
            f"{self.temperature_c:.1f} degC"
        )
        fig.tight_layout()
        if path is not None:
            save_figure_atomic(fig, path)  # and closes it
        return fig


def _validate(occlusion: Any, duration: Any) -> tuple[float, float]:
    if not is_number(occlusion) or not math.isfinite(occlusion) or not 0.0 <= occlusion <= 1.0:
        raise InputError("occlusion", occlusion, "a number in [0, 1]")
    if not is_number(duration) or not math.isfinite(duration) or duration <= 0:
        raise InputError("duration", duration, "a number of seconds > 0")
    return float(occlusion), float(duration)


# Bytes per integrator step: the demanded speeds (4 actuators, float64) and about three
# temporaries of the command synthesis; the decimated outputs (~40 channels) come on top.
_BYTES_PER_STEP = 4 * 8 * 4
_BYTES_PER_OUTPUT = 40 * 8 * 3


def _available_memory_bytes() -> float:
    """Physical memory available now [B] (Linux ``sysconf``; +inf where unknown)."""
    try:
        return float(os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE"))
    except (ValueError, OSError, AttributeError):
        return math.inf


def _check_memory(duration: Any, n_steps: int, decim: int) -> None:
    """Refuse a snapshot whose arrays would not fit in half the available memory (instead of a
    MemoryError deep in the integrator)."""
    need = n_steps * _BYTES_PER_STEP + (n_steps // decim) * _BYTES_PER_OUTPUT
    avail = 0.5 * _available_memory_bytes()
    if need > avail:
        per_s = need / float(duration)
        raise InputError(
            "duration", duration,
            f"at most {avail / per_s:.4g} s on this machine (a snapshot needs about "
            f"{per_s / 2**20:.3g} MiB per simulated second; simulate a long record as several "
            "snapshots with consecutive seeds)",
        )  # fmt: skip


def _mission_phase(mission: str | None, phase: str | None) -> tuple[Any, Any] | None:
    """The (Mission, Phase) named, None without a mission; InputErrors name the parameter."""
    if mission is None:
        if phase is not None:
            raise InputError("phase", phase, "a phase together with mission=NAME")
        return None

    m = get_mission(mission)
    if phase is None:
        raise InputError("phase", None, f"one of {sorted(m.phases)} (the phases of {m.name})")
    return m, m.phase(phase)


FAULT_STREAM = 1_000_003
"""Spawn-key entry of the sensor faults' random streams (outside the simulation's own
children, so injecting a fault changes no other draw)."""


def sensor_columns() -> tuple[str, ...]:
    """The columns of :func:`simulate`'s sensor table: :data:`SENSOR_COLUMNS`, then those of
    the registered simulated sensors (:func:`pcm_phm.physics.sensor_registry.simulated_sensors`)
    in registration order."""
    return SENSOR_COLUMNS + tuple(c for info in simulated_sensors() for c in info.columns)


def _fault_rng(ss: np.random.SeedSequence, column: str) -> np.random.Generator:
    """The random stream of the sensor faults of ``column`` (its position in
    :func:`sensor_columns`), derived from the seed."""
    key = sensor_columns().index(column)
    return np.random.default_rng(
        np.random.SeedSequence(ss.entropy, spawn_key=(*ss.spawn_key, FAULT_STREAM, key))
    )


def output_rate_hz(params: Any) -> float:
    """Sample rate of a simulation's output table [Hz]: the fastest of the sensors it records
    (the simulated sensors registered beyond the simulator's own included)."""
    sens = params.sensors
    specs = [sens.supply_pressure, sens.dp_hp_filter, sens.dp_orifice, sens.lvdt]
    specs += [info.simulated_spec(params) for info in simulated_sensors()]
    return float(max(s.rate_hz for s in specs))


def simulate(
    occlusion: float = 0.0,
    condition: str | Condition = "cruise",
    duration: float = 2.0,
    seed: int | np.random.SeedSequence | None = 0,
    params: PCMParams | None = None,
    *,
    temperature_c: float | None = None,
    fluid_true: FluidLaw | None = None,
    speed_scale: tuple[float, float, float, float] = (1.0, 1.0, 1.0, 1.0),
    load_scale: float = 1.0,
    demands_m_s: NDArray[np.float64] | None = None,
    sensor_offsets: dict[str, float] | None = None,
    sensor_errors: Mapping[str, UnitErrors] | None = None,
    settle_s: float = 0.1,
    keep_raw: bool = False,
    mission: str | None = None,
    phase: str | None = None,
    pilot_intensity: float = 1.0,
    environment_intensity: float = 1.0,
    faults: Sequence[Fault | str] | None = None,
) -> SimulationResult:
    """Simulate the PCM for ``duration`` [s] at HP-filter ``occlusion`` [-] in ``condition``.

    ``seed`` fixes the commands and sensor noise (same seed, same output). ``temperature_c``
    [degC] defaults to the condition's mean oil temperature; ``fluid_true`` is the true fluid
    law (default: the theoretical law of ``params.fluid.name``). ``demands_m_s`` (n_steps + 1, 4)
    overrides the synthesised demanded speeds (on the integrator grid, settling included).
    With ``mission`` and ``phase`` (names of ``scenarios/missions.toml``) the snapshot is one of
    that phase: its condition replaces ``condition`` and the demanded speeds are the phase's
    pilot and gust-stabilisation commands (:mod:`pcm_phm.scenarios.pilot`), scaled by the
    unit's ``pilot_intensity`` and ``environment_intensity`` [-]. ``faults`` (:class:`Fault`
    objects or ``KIND[:WHERE]:SEVERITY`` strings, :mod:`pcm_phm.physics.faults`) are injected:
    physics faults into the network's parameters and the fluid law, sensor faults into the
    sensor models (their random parts seeded by ``seed``); none leaves every output unchanged.
    """
    occ, dur = _validate(occlusion, duration)
    if temperature_c is not None and (
        not is_number(temperature_c)
        or not math.isfinite(temperature_c)
        or not T_MIN_C <= temperature_c <= T_MAX_C
    ):
        raise InputError(
            "temperature_c", temperature_c, f"a temperature in [{T_MIN_C}, {T_MAX_C}] degC"
        )
    p = default_params() if params is None else params
    active = resolve_faults(faults, p) if faults else ()
    if active:
        p = faulted_params(p, active)
    mission_phase = _mission_phase(mission, phase)
    if mission_phase is not None:
        condition = mission_phase[1].condition
    cond = get_condition(condition) if isinstance(condition, str) else condition
    fluid_th = get_fluid(p.fluid.name)
    fluid = fluid_th if fluid_true is None else fluid_true
    if active:
        fluid = faulted_fluid(fluid, active)
    temp = cond.oil_temperature_mean_c if temperature_c is None else float(temperature_c)
    ss = seed if isinstance(seed, np.random.SeedSequence) else np.random.SeedSequence(seed)
    rng_cmd, rng_noise, rng_off = (np.random.default_rng(s) for s in ss.spawn(3))

    dt = p.numerics.time_step_s
    rate = output_rate_hz(p)
    decim = max(1, int(round(1.0 / (rate * dt))))
    n_settle = int(round(settle_s / (dt * decim))) * decim
    n_main = int(round(dur / (dt * decim))) * decim
    if n_main < decim:
        raise InputError("duration", duration, f"at least one output sample ({dt * decim:g} s)")
    n_total = n_settle + n_main
    _check_memory(duration, n_total, decim)
    if demands_m_s is None and mission_phase is not None:
        m, ph = mission_phase
        vd = phase_speed_demands(
            m, ph, default_missions().model, n_total * dt, dt, rng_cmd,
            pilot_intensity, environment_intensity,
        )  # fmt: skip
    elif demands_m_s is None:
        vd = demanded_speeds(cond, n_total * dt, dt, rng_cmd, speed_scale)
    else:
        vd = np.asarray(demands_m_s, dtype=float)
        if vd.shape != (n_total + 1, 4):
            raise InputError("demands_m_s", vd.shape, f"an array of shape ({n_total + 1}, 4)")
    loads = tuple(lp * load_scale for lp in cond.load_pressure_pa)
    P = pack_parameters(p, fluid, temp, occ, loads)  # type: ignore[arg-type]
    q0 = float(np.sum(np.abs(vd[0]) * np.asarray(p.actuators.area_m2)))
    y0 = initial_state(p, P, q0 + 2.5e-5)
    snap = run_snapshot(P, y0, vd, dt, decim if not keep_raw else 1)
    k0 = n_settle // (decim if not keep_raw else 1)
    if keep_raw:  # recompute output-grid means from the raw record
        raw = snap.channels
        ch = np.asarray(
            raw[n_settle:].reshape(-1, decim, raw.shape[1]).mean(axis=1), dtype=np.float64
        )
    else:
        ch = snap.channels[k0:]
    t: NDArray[np.float64] = np.asarray(
        (np.arange(ch.shape[0]) + 0.5) * dt * decim, dtype=np.float64
    )

    def c(name: str) -> NDArray[np.float64]:
        return np.asarray(ch[:, nw.CHANNELS.index(name)])

    mu = float(fluid.dynamic_viscosity_pa_s(temp))
    truth = {
        "true_q_pump_m3s": c("q_pump_m3s"),
        "true_q_hp_filter_m3s": c("q_hp_filter_m3s"),
        "true_dp_hp_filter_pa": c("p2_pa") - c("p3_pa"),
        "true_mu_pa_s": np.full(t.shape, mu),
        "true_occlusion": np.full(t.shape, occ),
        "true_p_supply_pa": c("p4_pa") - P_ATM_PA,
        "true_p_pump_pa": c("p1_pa") - P_ATM_PA,
        "true_q_users_m3s": c("q_users_m3s"),
        "true_q_leak_m3s": c("q_leak_m3s"),
        "true_q_relief_m3s": c("q_relief_m3s"),
        "true_theta_rad": c("theta_rad"),
    }
    for a in ACTUATORS:
        truth[f"true_v_{a}_m_s"] = c(f"v_{a}_m_s")
    s = p.sensors
    off = dict(sensor_offsets or {})
    by_sensor = sensor_faults(active)

    errs = dict(sensor_errors or {})

    def read(key: str, x: NDArray[np.float64], spec: Any) -> NDArray[np.float64]:
        offset = off.get(key, float(rng_off.normal(0.0, spec.offset_std)))
        unit = errs[key] if key in errs else draw_unit_errors(spec, rng_off)  # None: no terms
        if key not in by_sensor:
            return measure(x, spec, rate, rng_noise, offset, unit=unit, temperature_c=temp)
        return measure(
            x, spec, rate, rng_noise, offset, by_sensor[key], _fault_rng(ss, key), unit=unit,
            temperature_c=temp,
        )  # fmt: skip

    sensors: dict[str, NDArray[Any]] = {
        "p_supply_pa": read("p_supply_pa", truth["true_p_supply_pa"], s.supply_pressure),
        "dp_hp_filter_pa": read("dp_hp_filter_pa", truth["true_dp_hp_filter_pa"], s.dp_hp_filter),
        "dp_orifice_pa": read("dp_orifice_pa", c("p3_pa") - c("p4_pa"), s.dp_orifice),
        "t_oil_c": read("t_oil_c", np.full(t.shape, temp), s.oil_temperature),
    }
    for a in ACTUATORS:
        sensors[f"x_{a}_m"] = read(f"x_{a}_m", c(f"x_{a}_m"), s.lvdt)
    sensors["reservoir_level_m3"] = read(
        "reservoir_level_m3", c("v_reservoir_m3"), s.reservoir_level
    )
    sensors["low_pressure_switch"] = truth["true_p_supply_pa"] < s.pressure_switch_pa
    sensors["lp_filter_indicator"] = lp_indicator(
        c("p7_pa") - c("p_reservoir_pa"), temp, s.lp_indicator_dp_pa, s.lp_indicator_lockout_c
    )
    sensors["oil_level_switch"] = c("v_reservoir_m3") < s.oil_level_switch_m3
    extra = simulated_sensors()  # after the simulator's own: their draws come after theirs
    if extra:
        signals = {**truth, **{name: c(name) for name in nw.CHANNELS}, "time_s": t}
        for sensor in extra:
            spec = sensor.simulated_spec(p)
            for col, sig in zip(sensor.columns, sensor.signals, strict=True):
                x = sig(signals) if callable(sig) else signals.get(sig)
                if x is None:
                    raise InputError(
                        f"sensor {sensor.name}.signals", sig,
                        "a truth column of simulate, a network channel (physics.network."
                        "CHANNELS) or a function of them",
                    )  # fmt: skip
                sensors[col] = read(col, np.broadcast_to(np.asarray(x, dtype=float), t.shape), spec)
    info = {
        "dt_s": dt,
        "decim": decim,
        "newton_iterations": snap.newton_iterations,
        "n_steps": n_total,
        "load_pressure_pa": loads,
    }
    if active:
        info["faults"] = [str(f) for f in active]
    if mission_phase is not None:
        info["mission"], info["phase"] = mission_phase[0].name, mission_phase[1].name
    return SimulationResult(
        t,
        sensors,
        truth,
        occ,
        cond.name,
        temp,
        int(seed) if isinstance(seed, int | np.integer) else None,
        snap if keep_raw else None,
        info,
    )
