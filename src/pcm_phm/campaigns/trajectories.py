"""A history's degradation path from its unit's random streams: the unit drawn, its hour-by-hour
occlusion (a conditions fleet) or its flight log (a mission fleet), its end of life and the hours
its history reads.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import replace
from typing import TYPE_CHECKING, Any

import numpy as np

from pcm_phm.campaigns.calibration import unit_critical_occlusion
from pcm_phm.campaigns.debris_rates import simulated_rate_table
from pcm_phm.campaigns.plan_config import _context
from pcm_phm.physics.fluid import FluidLaw, get_fluid
from pcm_phm.physics.params import PCMParams
from pcm_phm.scenarios.debris import (
    DebrisModel,
    captured_debris_rate,
    debris_for_occlusion,
    occlusion_from_debris,
)
from pcm_phm.scenarios.uncertainty import perturb_fluid, perturb_params

if TYPE_CHECKING:
    from pcm_phm.campaigns.tasks import Plan


def history_trajectory(
    plan: Plan,
    history_id: int,
    unit: PCMParams,
    rng: np.random.Generator,
    phi_crit: float | None = None,
) -> tuple[np.ndarray, np.ndarray, list[str], float]:
    """Hour-by-hour occlusion of one history: (time_fh, occlusion, condition per hour, eol_fh).

    The end of life is the first time the occlusion reaches ``phi_crit``, the unit's own critical
    occlusion (:func:`unit_critical_occlusion`; default the nominal filter's)."""
    params, conditions, unc, debris = _context()
    cfg = plan.config
    names = list(conditions)
    shares = np.array([conditions[c].share for c in names])
    n_h = int(cfg["max_fh"])
    hours = rng.choice(len(names), size=n_h, p=shares / shares.sum())
    k_unit = plan.extra_manifest["wear_coefficient"] * math.exp(
        debris.wear_rel_std * rng.standard_normal()
    )
    if cfg.get("debris_source", "closed_form") == "simulated":  # this unit's own motion
        table = simulated_rate_table(
            conditions, unit, debris, int(rng.integers(2**63)), 1, 1.0, k_unit
        )
        rates = np.array([table[c] for c in names])
    else:
        rates = np.array([captured_debris_rate(conditions[c], unit, debris, k_unit) for c in names])
    noise = np.clip(1.0 + unc.speed_rel_std * rng.standard_normal(n_h), 0.0, None)
    vol = np.concatenate([[0.0], np.cumsum(rates[hours] * noise)])
    t = np.arange(n_h + 1, dtype=float)
    phi = occlusion_from_debris(vol, unit, debris)
    if phi_crit is None:
        phi_crit = float(plan.extra_manifest["phi_crit"])
    above = np.nonzero(phi >= phi_crit)[0]
    if len(above):
        j = int(above[0])
        eol = float(t[j - 1] + (phi_crit - phi[j - 1]) / (phi[j] - phi[j - 1])) if j > 0 else 0.0
    else:
        eol = math.nan
    return t, phi, [names[h] for h in hours], eol


def mission_trajectory(
    plan: Plan, unit: PCMParams, rng: np.random.Generator, phi_crit: float, min_fh: float = 0.0
) -> tuple[Any, Any, np.ndarray, float, float]:
    """A mission fleet's unit (``[testing] usage = "missions"``): (its usage, its
    :class:`~pcm_phm.scenarios.usage.FlightLog`, the occlusion at the log's knots, its end of
    life [h], the first time the occlusion reaches ``phi_crit`` (NaN if never), and its
    debris' mean particle diameter [m]: the debris model's, times a lognormal unit factor of
    spread ``[testing] particle_size_rel_std``). The log runs to ``max_fh`` or, sooner, as far
    as the unit's history reads it (:func:`_flight_stop`, at least ``min_fh``): the same
    flights, so the same history, at a fraction of the draws."""
    from pcm_phm.campaigns.debris_rates import phase_rate_table
    from pcm_phm.scenarios.missions import default_missions, draw_usage
    from pcm_phm.scenarios.usage import ThermalModel, fly

    _, conditions, unc, debris = _context()
    lib = default_missions()
    usage = draw_usage(rng, lib)
    k_unit = plan.extra_manifest["wear_coefficient"] * math.exp(
        debris.wear_rel_std * rng.standard_normal()
    )
    rates = phase_rate_table(
        unit, conditions, debris, lib, usage, int(rng.integers(2**63)), 1, 1.0, k_unit
    )
    d_unit = debris.particle_diameter_m * math.exp(
        float(plan.config.get("particle_size_rel_std", 0.0)) * rng.standard_normal()
    )
    thermal = ThermalModel() if plan.config.get("climate", True) else None
    debris_unit = replace(debris, particle_diameter_m=d_unit)
    stop = _flight_stop(plan, unit, debris_unit, phi_crit, min_fh)
    log = fly(
        usage, lib, rates, float(plan.config["max_fh"]), rng, unc.speed_rel_std, thermal, stop
    )
    phi = occlusion_from_debris(log.wear_m3, unit, debris_unit)
    t = log.knots_fh
    above = np.nonzero(phi >= phi_crit)[0]
    eol = math.nan
    if len(above):
        j = int(above[0])
        eol = float(t[j - 1] + (phi_crit - phi[j - 1]) / (phi[j] - phi[j - 1]) * (t[j] - t[j - 1]))
    return usage, log, phi, eol, d_unit


def _flight_stop(
    plan: Plan, unit: PCMParams, debris: DebrisModel, phi_crit: float, min_fh: float
) -> Callable[[float, float], bool]:
    """When a unit's flight log holds all its history task reads (:func:`fly`'s ``stop``): at
    least ``min_fh`` flown, and ``extra_fh_after_hazard`` plus two steps past the flight in which
    the captured debris reaches the occlusion that ends a failing history (the hazard band's
    top, or ``phi_crit`` above it). Its snapshots, flights and end of life are then those of
    the log flown to ``max_fh`` (tests/test_usage.py; the margin on ``v_end`` covers the
    inverse's round-off). Flying to ``max_fh`` had drawn about twice the flights a history
    reads, 10 % of its time."""
    cfg = plan.config
    v_end = debris_for_occlusion(_end_occlusion(plan, phi_crit), unit, debris) * (1.0 - 1e-9)
    after_fh = float(cfg.get("extra_fh_after_hazard", 0.0)) + 2.0 * float(cfg["step_fh"])
    reached_fh = [math.inf]

    def stop(t_fh: float, wear_m3: float) -> bool:
        if wear_m3 >= v_end and reached_fh[0] == math.inf:
            reached_fh[0] = t_fh
        return t_fh >= min_fh and t_fh >= reached_fh[0] + after_fh

    return stop


def _end_occlusion(plan: Plan, phi_crit: float) -> float:
    """The occlusion past which a failing history ends [-]: the hazard band's top, or the
    unit's own ``phi_crit`` when that is higher."""
    return max(float(plan.extra_manifest["hazard_phi"][1]), phi_crit)


def _healthy_end_fh(cfg: dict[str, Any], debris: DebrisModel) -> float:
    """A healthy history's last hour [h]: ``max_fh``, 1.3 design lives or ``healthy_max_fh``,
    the least."""
    t_end = min(float(cfg["max_fh"]), 1.3 * debris.target_eol_fh)
    return min(t_end, float(cfg.get("healthy_max_fh", t_end)))


def _unit(
    plan: Plan, unit_index: int
) -> tuple[PCMParams, FluidLaw, float, list[np.random.SeedSequence]]:
    """A testing/fault plan's unit ``unit_index``: its perturbed parameters, its true fluid law,
    its own critical occlusion and its five random streams (parameters, fluid, sensor offsets,
    trajectory, snapshots), as its history task draws them."""
    params, _, unc, _ = _context()
    streams = plan._rng_streams(unit_index, 5)
    unit = perturb_params(params, unc, np.random.default_rng(streams[0]))
    fluid = perturb_fluid(get_fluid(params.fluid.name), unc, np.random.default_rng(streams[1]))
    return unit, fluid, unit_critical_occlusion(unit, fluid), streams


def _trajectory(
    plan: Plan,
    unit_index: int,
    unit: PCMParams,
    s_traj: np.random.SeedSequence,
    phi_crit: float,
    min_fh: float = 0.0,
) -> tuple[Any, np.ndarray, np.ndarray, list[str], float, float]:
    """A unit's degradation path: (its mission usage or None, knot times [h], occlusion at
    them, condition per hour (a conditions fleet's), end of life [h], particle diameter [m]);
    a mission log covers at least ``min_fh``."""
    rng = np.random.default_rng(s_traj)
    if plan.config.get("usage", "conditions") == "missions":
        usage, log, phi, eol, d_unit = mission_trajectory(plan, unit, rng, phi_crit, min_fh)
        return (usage, log), log.knots_fh, phi, [], eol, d_unit
    t_h, phi_h, cond_h, eol = history_trajectory(plan, unit_index, unit, rng, phi_crit)
    return None, t_h, phi_h, cond_h, eol, _context()[3].particle_diameter_m


def history_life(plan: Plan, unit_index: int) -> dict[str, Any]:
    """A testing plan's unit ``unit_index`` without its snapshots: its ``eol_fh`` (NaN if not
    reached by ``max_fh``) and ``phi_crit``, from the same random streams as its history task
    (the life the database's history of that index has); a mission fleet's also its
    ``particle_diameter_m``, ``mission_mix``, ``pilot_intensity`` and
    ``environment_intensity``."""
    unit, _, phi_crit, streams = _unit(plan, unit_index)
    flown, _, _, _, eol, d_unit = _trajectory(plan, unit_index, unit, streams[3], phi_crit)
    out: dict[str, Any] = {"eol_fh": eol, "phi_crit": phi_crit}
    if flown is not None:
        usage = flown[0]
        out.update(particle_diameter_m=d_unit, mission_mix=usage.mission_mix,
                   pilot_intensity=usage.pilot_intensity,
                   environment_intensity=usage.environment_intensity)  # fmt: skip
    return out
