"""Debris generation and HP-filter clogging growth (design basis, docs/references.md).

The one-source model of the paper (the hour-by-hour ``usage = "conditions"`` fleets); a mission
fleet's debris comes from several sources with capture by size
(:mod:`pcm_phm.scenarios.debris_sources`), through the same clogging law below.

* Archard's law per actuator: wear volume rate ``dV/dt = k F |v| / H`` with the seal contact
  force ``F = f_seal (p_s + p_load) A`` (pressures and speeds are model inputs) and hardness H.
* Transport: a share ``lp_pass`` of the debris passes the LP return filter and reaches the HP
  filter, which captures it with efficiency ``eta`` (beta_5 = 200 -> 0.995).
* Clogging of layer 1 (Hermia's complete blocking): a captured volume V_b plugs open area at
  ``dA/dV_b = -(1.5 chi / d_p) (A/A_0)`` so ``phi_b = 1 - exp(-sigma V_b)``,
  ``sigma = 1.5 chi / (d_p A_open,0)``.
* The rest forms a deposit over the open area; its resistance by Carman-Kozeny
  ``dP = 180 mu (1 - eps)^2 h v / (d_p^2 eps^3)`` (Carman 1937; Ergun 1952's viscous term),
  with thickness ``h = V_c / ((1 - eps) A_open)``. The deposit and the open-area loss are
  combined into the equivalent occlusion of the layer-1 cells (the dominant resistance):
  ``1 - phi = (1 - phi_b) / (1 + R_cake / R_cells)``.
* The wear coefficient ``k`` is calibrated so that the nominal mission mix reaches the
  critical occlusion at ``target_eol_fh`` flight hours: :data:`NOMINAL_LIFE_FH`, set so that
  :data:`CLOG_SHARE` of a mission fleet clogs by the sourced replacement interval
  :data:`INTERVAL_FH` (an estimate for this PCM).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np
from scipy.optimize import brentq

from pcm_phm.physics.params import PCMParams
from pcm_phm.scenarios.conditions import ACTUATORS, NOMINAL_SUPPLY_PA, Condition

SECONDS_PER_HOUR = 3600.0
INTERVAL_FH = 3000.0
"""The replacement interval of the HP element [fh]: FAA AC 43.13-1B §9-28's recommended service
life of hydraulic pressure-filter elements "in the absence of specific replacement instructions"
(3000 h; return filters 1500 h, case-drain filters 600 h). A replacement interval, not a time to
clog: a scheduled replacement at it is meant to come before all but a few elements clog."""
CLOG_SHARE = 0.05
"""The share of elements that clog by :data:`INTERVAL_FH` [-] (estimate): a generic interval set
for a fleet without type data is conservative, but not so much that it never meets a clogged
element; with the ΔP indicator as the back-up, a few percent is the usual reading of such a
figure (an element that reaches its indicator is replaced at that pre-flight check). The
sensitivity over it: :data:`CLOG_SHARES`."""
CLOG_SHARES = (0.01, 0.05, 0.10)
"""The shares the calibration and the maintenance study's sensitivity read [-]."""
NOMINAL_LIFE_FH = 6000.0
"""The nominal unit's life [fh] (the nominal unit flying the nominal mix reaches its critical
occlusion then; the Archard coefficient follows, :mod:`pcm_phm.campaigns.calibration`), set so
that :data:`CLOG_SHARE` of a mission fleet clogs by :data:`INTERVAL_FH`: ``python
bench/calibrate_interval.py`` (120 units, seed 20261220) at 6400 h gave lives of median 6236 h,
cv 0.39, 8/120 clogged by 3000 h, and a lognormal fit whose 5 % quantile sits at 3000 h with a
nominal life of 6067 h; rounded to 6000 h, twice the former 3000 h, so that every time setting
scaled to the life doubles (docs/missions.md). Until 2026-12-20 the nominal life was set to the
interval itself, which let about half the elements clog before it."""


@dataclass(frozen=True)
class DebrisModel:
    """Debris and clogging parameters (estimates; no type data available).

    Attributes: ``hardness_pa`` [Pa]; ``seal_area_fraction`` [-] of the piston area carrying
    the seal contact force; ``lp_pass_fraction`` [-]; ``capture_efficiency`` [-];
    ``particle_diameter_m`` [m]; ``blocking_fraction`` [-] of captured volume plugging pores;
    ``shape_factor`` [-]; ``cake_porosity`` [-]; ``target_eol_fh`` [h];
    ``wear_rel_std`` [-] lognormal spread of the wear coefficient between units.
    """

    hardness_pa: float = 1.0e9
    seal_area_fraction: float = 0.02
    lp_pass_fraction: float = 0.3
    capture_efficiency: float = 0.995
    particle_diameter_m: float = 5.0e-6
    blocking_fraction: float = 0.6
    shape_factor: float = 1.0
    cake_porosity: float = 0.4
    target_eol_fh: float = NOMINAL_LIFE_FH
    wear_rel_std: float = 0.25


def captured_debris_rate(
    condition: Condition,
    params: PCMParams,
    model: DebrisModel,
    wear_coefficient: float = 1.0,
    speed_scale: tuple[float, ...] = (1.0, 1.0, 1.0, 1.0),
    load_scale: float = 1.0,
) -> float:
    """Debris volume captured by the HP filter per flight hour [m^3/h] in ``condition``."""
    total = 0.0
    for i, area in enumerate(params.actuators.area_m2):
        mean_speed = condition.speed_rms_m_s[i] * speed_scale[i] * math.sqrt(2.0 / math.pi)
        force = (
            model.seal_area_fraction
            * (NOMINAL_SUPPLY_PA + condition.load_pressure_pa[i] * load_scale)
            * area
        )
        total += wear_coefficient * force * mean_speed / model.hardness_pa
    return total * SECONDS_PER_HOUR * model.lp_pass_fraction * model.capture_efficiency


class SimulatedMotion(Protocol):
    """What :func:`simulated_debris_rate` reads of a snapshot
    (a :class:`~pcm_phm.simulation.SimulationResult`): its ``truth`` columns."""

    @property
    def truth(self) -> Mapping[str, Any]: ...


def simulated_debris_rate(
    result: SimulatedMotion,
    condition: Condition,
    params: PCMParams,
    model: DebrisModel,
    wear_coefficient: float = 1.0,
    load_scale: float = 1.0,
) -> float:
    """Debris volume captured by the HP filter per flight hour [m^3/h] from a simulated snapshot:
    Archard's law on the snapshot's own motion, the time mean of
    ``k f_seal (p_s(t) + p_load) A_i |v_i(t)| / H`` over its samples, with the simulated actuator
    speeds ``true_v_<a>_m_s`` and supply pressure ``true_p_supply_pa`` (the load pressure is the
    condition's, scaled by ``load_scale``), then through the LP stage and the HP filter's capture
    as :func:`captured_debris_rate`, which uses the condition table's RMS speeds instead."""
    tr = result.truth
    p_s = np.asarray(tr["true_p_supply_pa"], dtype=float)
    total = 0.0
    for i, (name, area) in enumerate(zip(ACTUATORS, params.actuators.area_m2, strict=True)):
        v = np.abs(np.asarray(tr[f"true_v_{name}_m_s"], dtype=float))
        force = model.seal_area_fraction * (p_s + condition.load_pressure_pa[i] * load_scale) * area
        total += wear_coefficient * float(np.mean(force * v)) / model.hardness_pa
    return total * SECONDS_PER_HOUR * model.lp_pass_fraction * model.capture_efficiency


def occlusion_from_debris(
    volume_m3: float | np.ndarray,
    params: PCMParams,
    model: DebrisModel,
    diameter_m: float | np.ndarray | None = None,
) -> np.ndarray:
    """Equivalent layer-1 occlusion [-] after capturing ``volume_m3`` [m^3] of debris of
    (Sauter mean) diameter ``diameter_m`` [m] (default the model's ``particle_diameter_m``;
    an array: the deposit's diameter at each volume)."""
    v = np.asarray(volume_m3, dtype=float)
    hp = params.hp_filter
    a_open0 = hp.layer_open_fraction[0] * hp.frontal_area_m2
    d = model.particle_diameter_m if diameter_m is None else np.asarray(diameter_m, dtype=float)
    sigma = 1.5 * model.shape_factor / (d * a_open0)
    phi_b = 1.0 - np.exp(-sigma * model.blocking_fraction * v)
    eps = model.cake_porosity
    a_open = a_open0 * np.maximum(1.0 - phi_b, 1e-12)
    h = (1.0 - model.blocking_fraction) * v / ((1.0 - eps) * a_open)
    r_cake = 180.0 * (1.0 - eps) ** 2 * h / (d * d * eps**3)  # per unit mu and velocity [1/m]
    w, t = hp.layer_cell_width_m[0], hp.layer_thickness_m[0]
    r_cells = 0.5 * hp.cell_f_re * t / (w * w)
    return np.asarray(1.0 - (1.0 - phi_b) / (1.0 + r_cake / r_cells))


def debris_for_occlusion(phi: float, params: PCMParams, model: DebrisModel) -> float:
    """Captured debris volume [m^3] giving occlusion ``phi`` (inverse of occlusion_from_debris)."""
    hi = 1e-9
    while float(occlusion_from_debris(hi, params, model)) < phi:
        hi *= 2.0
    return float(
        brentq(lambda v: float(occlusion_from_debris(v, params, model)) - phi, 0.0, hi, xtol=1e-18)
    )


def nominal_debris_rate(
    conditions: dict[str, Condition], params: PCMParams, model: DebrisModel
) -> float:
    """Captured debris per flight hour of the nominal mission mix at unit wear coefficient [m^3/h]."""
    return sum(c.share * captured_debris_rate(c, params, model) for c in conditions.values())


def calibrate_wear_coefficient(
    conditions: dict[str, Condition],
    params: PCMParams,
    model: DebrisModel,
    phi_crit: float,
    rates: dict[str, float] | None = None,
) -> float:
    """Archard wear coefficient k [-] so that the nominal mix reaches ``phi_crit`` at the target.
    ``rates``: the nominal unit's rate per condition at k = 1 [m^3/h] (default the closed form,
    :func:`captured_debris_rate`; :func:`pcm_phm.campaigns.debris_rates.simulated_rate_table`
    for the simulated motion)."""
    v_crit = debris_for_occlusion(phi_crit, params, model)
    if rates is None:
        per_fh = nominal_debris_rate(conditions, params, model)
    else:
        per_fh = sum(c.share * rates[name] for name, c in conditions.items())
    return v_crit / (per_fh * model.target_eol_fh)
