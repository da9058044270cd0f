"""Debris rates of simulated snapshots: what the database plans calibrate the wear on.

Archard's law on a snapshot's own simulated motion per operating condition
(:func:`simulated_rate_table`, the hour-by-hour plans with the seed model's one source,
:func:`pcm_phm.scenarios.debris.simulated_debris_rate`) or per source and mission phase of one
unit (:func:`phase_source_rates`, ``[testing] usage = "missions"``: the pump and the actuators,
:mod:`pcm_phm.scenarios.debris_sources`; :mod:`pcm_phm.scenarios.usage`).
They run the simulator, so they sit above :mod:`pcm_phm.simulation`, which reads the scenarios.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import NDArray

from pcm_phm.physics.params import PCMParams
from pcm_phm.scenarios.conditions import ACTUATORS, Condition
from pcm_phm.scenarios.debris import SECONDS_PER_HOUR, DebrisModel, simulated_debris_rate
from pcm_phm.scenarios.debris_sources import (
    DebrisSources,
    actuator_wear_rate,
    nrev_slip_speed_m_s,
    pump_wear_rate,
)
from pcm_phm.scenarios.missions import MissionLibrary, UnitUsage
from pcm_phm.scenarios.usage import phase_dynamics
from pcm_phm.simulation import simulate


def simulated_rate_table(
    conditions: dict[str, Condition],
    params: PCMParams,
    model: DebrisModel,
    seed: int | np.random.SeedSequence,
    snapshots: int = 1,
    duration_s: float = 1.0,
    wear_coefficient: float = 1.0,
) -> dict[str, float]:
    """Condition -> captured debris per flight hour [m^3/h] of the PCM ``params`` from
    ``snapshots`` simulated snapshots of ``duration_s`` each
    (:func:`~pcm_phm.scenarios.debris.simulated_debris_rate`, averaged), a new filter, the condition's mean oil temperature. One 1-s snapshot's rate
    scatters by 3-6 % (coefficient of variation over 8 seeds, nominal unit)."""
    seq = seed if isinstance(seed, np.random.SeedSequence) else np.random.SeedSequence(seed)
    kids = seq.spawn(len(conditions) * snapshots)
    out = {}
    for j, (name, cond) in enumerate(conditions.items()):
        rates = [
            simulated_debris_rate(
                simulate(0.0, cond, duration_s, kids[j * snapshots + r], params),
                cond,
                params,
                model,
                wear_coefficient,
            )  # fmt: skip
            for r in range(snapshots)
        ]
        out[name] = float(np.mean(rates))
    return out


def snapshot_source_rates(
    result: Any, condition: Condition, unit: PCMParams, src: DebrisSources
) -> NDArray[np.float64]:
    """Wear of one simulated snapshot per hour at unit Archard coefficient, per wear source
    (:data:`~pcm_phm.scenarios.debris_sources.WEAR_SOURCES`: pump, actuators) [m^3/h], at the
    film reference (the flight's oil temperature scales it later,
    :func:`~pcm_phm.scenarios.debris_sources.film_factor`): the pump's pairs on the simulated
    outlet pressure and swash angle, the seals on the simulated speeds and supply pressure with
    the condition's n/rev micro-slip."""
    tr = result.truth
    pump = unit.pump
    area = math.pi / 4.0 * pump.piston_diameter_m**2
    rate_pump = pump_wear_rate(
        tr["true_p_pump_pa"], tr["true_theta_rad"], pump.n_pistons, area, pump.pitch_radius_m,
        pump.speed_rad_s, src,
    )  # fmt: skip
    rate_act = actuator_wear_rate(
        tr["true_p_supply_pa"], [tr[f"true_v_{a}_m_s"] for a in ACTUATORS],
        condition.load_pressure_pa, unit.actuators.area_m2,
        nrev_slip_speed_m_s(condition.name, src), src,
    )  # fmt: skip
    return np.array([rate_pump, rate_act]) * SECONDS_PER_HOUR


def phase_source_rates(
    unit: PCMParams,
    conditions: dict[str, Condition],
    src: DebrisSources,
    library: MissionLibrary,
    usage: UnitUsage,
    seed: int | np.random.SeedSequence,
    wear_coefficients: NDArray[np.float64],
    snapshots: int = 1,
    duration_s: float = 1.0,
) -> dict[tuple[str, str], NDArray[np.float64]]:
    """(mission, phase) -> wear generated per hour of that phase per wear source [m^3/h] at the
    film reference, with the wear coefficients ``wear_coefficients`` (pump, actuators): the mean
    of :func:`snapshot_source_rates` over ``snapshots`` simulated snapshots of every phase the
    unit flies (new filter, the phase's condition at its mean oil temperature, the unit's
    intensities); phases of the same dynamics (:func:`~pcm_phm.scenarios.usage.phase_dynamics`:
    a ground run, take-off or shutdown flown alike in several missions) share their snapshots:
    29 simulated for the library's 38 phases."""
    seq = seed if isinstance(seed, np.random.SeedSequence) else np.random.SeedSequence(seed)
    groups: dict[tuple[Any, ...], list[tuple[str, str]]] = {}
    for m in sorted(usage.mission_mix):
        if usage.mission_mix[m] > 0:
            for p in sorted(library.mission(m).phases):
                groups.setdefault(phase_dynamics(library.mission(m).phases[p]), []).append((m, p))
    kids = seq.spawn(len(groups) * snapshots)
    k = np.asarray(wear_coefficients, dtype=float)
    out: dict[tuple[str, str], NDArray[np.float64]] = {}
    for j, keys in enumerate(groups.values()):
        m, p = keys[0]
        cond = conditions[library.mission(m).phases[p].condition]
        rates = [
            snapshot_source_rates(
                simulate(
                    0.0, cond, duration_s, kids[j * snapshots + r], unit, mission=m, phase=p,
                    pilot_intensity=usage.pilot_intensity,
                    environment_intensity=usage.environment_intensity,
                ),
                cond, unit, src,
            )
            for r in range(snapshots)
        ]  # fmt: skip
        mean = np.mean(rates, axis=0) * k
        out.update({key: mean for key in keys})
    return out
