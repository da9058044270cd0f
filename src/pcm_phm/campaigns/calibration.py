"""Fleet calibration from the nominal unit and the uncertainty model: the mission fleet's wear
coefficient, the spread of a unit's critical degradation and a unit's own critical occlusion.
"""

from __future__ import annotations

import functools
from dataclasses import replace

import numpy as np

from pcm_phm.campaigns.plan_config import _context
from pcm_phm.physics.fluid import FluidLaw, get_fluid
from pcm_phm.physics.hp_filter import critical_occlusion
from pcm_phm.physics.params import PCMParams
from pcm_phm.scenarios.debris import debris_for_occlusion
from pcm_phm.scenarios.uncertainty import perturb_fluid, perturb_params

NOMINAL_PHASE_SNAPSHOTS = 4  # the nominal unit's snapshots per phase (mission calibration)
NOMINAL_RATE_SEED = 20261216  # seed of the nominal unit's simulated rate table (calibration)
NOMINAL_SNAPSHOTS = 8  # its snapshots per condition (the table's scatter then about 1-2 %)


def _mission_wear_coefficient(phi_crit: float) -> float:
    """The mission fleet's Archard coefficient [-] (:func:`_mission_calibration`)."""
    return _mission_calibration(phi_crit)[0]


def nominal_deposit_diameter(phi_crit: float) -> float:
    """The Sauter mean diameter [m] of the deposit with which the nominal unit of a mission
    fleet reaches ``phi_crit`` (:func:`_mission_calibration`): the diameter of the clogging law
    the prognosis's physics prior uses (:func:`pcm_phm.pcm.models.physics_clogging_law`)."""
    return _mission_calibration(phi_crit)[1]


@functools.lru_cache(maxsize=4)
def _mission_calibration(phi_crit: float) -> tuple[float, float]:
    """(Archard coefficient [-], deposit diameter [m]) with which the nominal unit (nominal parameters and debris
    parameters, pilot and environment intensities 1, every phase at its condition's mean oil
    temperature) flying the fleet's nominal mission mix reaches ``phi_crit`` at the debris
    model's ``target_eol_fh``: its phases' simulated wear per source at k = 1
    (:data:`NOMINAL_PHASE_SNAPSHOTS` snapshots each, seed :data:`NOMINAL_RATE_SEED`), what the HP
    filter captures of it and of the servicing fluid's particles
    (:mod:`pcm_phm.scenarios.debris_sources`). The deposit's diameter depends on the sources'
    shares, so on k: three fixed-point steps from the single-size start (each shrinks the error
    about six-fold; the coefficient is then within 0.3 % of the fixed point, a small part of the
    estimate the nominal life is; more steps would move every database's lives by as much)."""
    from pcm_phm.campaigns.debris_rates import phase_source_rates
    from pcm_phm.scenarios.debris_sources import (
        default_debris_sources,
        effective_diameter,
        film_factor,
        source_transport,
    )
    from pcm_phm.scenarios.missions import UnitUsage, default_missions
    from pcm_phm.scenarios.usage import nominal_mission_rate

    params, conditions, _, debris = _context()
    src = default_debris_sources()
    lib = default_missions()
    nominal = UnitUsage(dict(lib.fleet.mission_mix), 1.0, 1.0)
    raw = phase_source_rates(
        params, conditions, src, lib, nominal, NOMINAL_RATE_SEED, np.ones(2),
        NOMINAL_PHASE_SNAPSHOTS,
    )  # fmt: skip
    fluid = get_fluid(params.fluid.name)
    mu_ref = float(fluid.dynamic_viscosity_pa_s(src.film_reference_c))
    rates = {}
    for (m, p), r in raw.items():
        t_c = conditions[lib.mission(m).phases[p].condition].oil_temperature_mean_c
        mu = float(fluid.dynamic_viscosity_pa_s(t_c))
        rates[(m, p)] = r * float(film_factor(mu, mu_ref, src.film_exponent))
    wear_per_fh = np.asarray(nominal_mission_rate(lib, rates, nominal.mission_mix))  # type: ignore[arg-type]
    capture, d32 = source_transport(src)
    ingress_per_fh = src.external_leak_m3_per_fh * src.fluid_particle_volume_fraction
    target = debris.target_eol_fh
    k = debris_for_occlusion(phi_crit, params, debris) / (float(capture[:2] @ wear_per_fh) * target)
    for _ in range(3):
        captured = capture * np.append(k * wear_per_fh, ingress_per_fh)
        d = float(effective_diameter(captured, d32, float(d32.max())))
        v_crit = debris_for_occlusion(phi_crit, params, replace(debris, particle_diameter_m=d))
        k = (v_crit / target - captured[2]) / float(capture[:2] @ wear_per_fh)
    return float(k), d


CRITICAL_SPREAD_UNITS = 400
CRITICAL_SPREAD_SEED = 20_261_215


def critical_degradation_spread(params: PCMParams, phi_crit: float) -> list[float]:
    """[mean, std] of a unit's critical degradation φ_crit,unit/φ_crit [-] over
    :data:`CRITICAL_SPREAD_UNITS` units drawn from the uncertainty model (parameters and fluid law
    as the histories draw them, a fixed seed): what the monitor knows of a unit's threshold
    before seeing it (no history involved). Default tables: mean 0.9995, std 0.0089."""
    _, _, unc, _ = _context()
    fluid_th = get_fluid(params.fluid.name)
    ss = np.random.SeedSequence(CRITICAL_SPREAD_SEED)
    ratios = []
    for s_par, s_fluid in (s.spawn(2) for s in ss.spawn(CRITICAL_SPREAD_UNITS)):
        unit = perturb_params(params, unc, np.random.default_rng(s_par))
        fluid = perturb_fluid(fluid_th, unc, np.random.default_rng(s_fluid))
        ratios.append(unit_critical_occlusion(unit, fluid) / phi_crit)
    r = np.asarray(ratios)
    return [float(r.mean()), float(r.std(ddof=1))]


def unit_critical_occlusion(unit: PCMParams, fluid: FluidLaw) -> float:
    """The unit's own critical occlusion [-]: the occlusion at which its (perturbed) HP filter, with
    its true fluid law, reaches the indicator setting (70 psid) at rated flow and 40 °C — the ΔP
    indicator of that unit trips there, so its end of life is there (docs/missions.md). Across units
    of the default uncertainty table: mean 0.909, std 0.007, range 0.886–0.925 (200 units), against
    the nominal filter's 0.910."""
    return float(critical_occlusion(unit.hp_filter, fluid))
