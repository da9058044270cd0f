"""A history's degradation path from its unit's random streams: the unit drawn, its hour-by-hour
occlusion (a conditions fleet) or its flight log (a mission fleet), its end of life and the hours
its history reads.
"""

from __future__ import annotations

import math
from collections.abc import Callable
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
    occlusion_from_debris,
)
from pcm_phm.scenarios.debris_sources import (
    default_debris_sources,
    draw_unit_debris,
    effective_diameter,
    film_factor,
    source_transport,
)
from pcm_phm.scenarios.uncertainty import perturb_fluid, perturb_params
from pcm_phm.scenarios.usage import Servicing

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
) -> tuple[Any, Any, np.ndarray, float, np.ndarray]:
    """A mission fleet's unit (``[testing] usage = "missions"``): (its usage, its
    :class:`~pcm_phm.scenarios.usage.FlightLog`, the occlusion at the log's knots, its end of
    life [h], the first time the occlusion reaches ``phi_crit`` (NaN if never), and its
    deposit's Sauter mean diameter at the knots [m]). Its debris comes from the pump, the
    actuators and the servicing fluid (:mod:`pcm_phm.scenarios.debris_sources`): the unit's own
    debris parameters drawn (:func:`~pcm_phm.scenarios.debris_sources.draw_unit_debris`), each
    phase's wear from its simulated motion, each flight's oil temperature on its lubricated
    contacts, what the HP filter captures of each source by size. The log runs to ``max_fh``
    or, sooner, as far as the unit's history reads it (:func:`_flight_stop`, at least
    ``min_fh``): the same flights, so the same history, at a fraction of the draws."""
    from pcm_phm.campaigns.debris_rates import phase_source_rates
    from pcm_phm.scenarios.missions import default_missions, draw_usage
    from pcm_phm.scenarios.usage import ThermalModel, fly

    params, conditions, unc, debris = _context()
    src = default_debris_sources()
    lib = default_missions()
    usage = draw_usage(rng, lib)
    unit_debris = draw_unit_debris(src, rng)
    k = plan.extra_manifest["wear_coefficient"] * np.asarray(unit_debris.wear_factor[:2])
    rates = phase_source_rates(unit, conditions, src, lib, usage, int(rng.integers(2**63)), k)
    capture, d32 = source_transport(src, unit_debris)
    thermal = ThermalModel() if plan.config.get("climate", True) else None
    film = _film(conditions, thermal, get_fluid(params.fluid.name), src)
    stop = _flight_stop(plan, unit, debris, phi_crit, min_fh)
    servicing = Servicing(  # the level switch reads low this far below the unit's nominal fill
        unit_debris.external_leak_m3_per_fh,
        unit.reservoir.nominal_volume_m3 - unit.sensors.oil_level_switch_m3,
        src.fluid_particle_volume_fraction,
    )  # fmt: skip
    log = fly(
        usage, lib, rates, float(plan.config["max_fh"]), rng, unc.speed_rel_std,
        thermal, stop, capture, film, servicing, d32,
    )  # fmt: skip
    assert log.generated_m3 is not None
    d_eff = effective_diameter(log.generated_m3 * capture, d32, float(d32.max()))
    if len(d_eff) > 1:
        d_eff[0] = d_eff[1]  # a new filter's deposit: what it first captures
    phi = occlusion_from_debris(log.wear_m3, unit, debris, d_eff)
    t = log.knots_fh
    above = np.nonzero(phi >= phi_crit)[0]
    eol = math.nan
    if len(above):
        j = int(above[0])
        eol = float(t[j - 1] + (phi_crit - phi[j - 1]) / (phi[j] - phi[j - 1]) * (t[j] - t[j - 1]))
    return usage, log, phi, eol, d_eff


FILM_GRID_C = (-60.0, 150.0)
"""Oil temperatures [degC] of the film factor's table (1 K steps, linear in between: within
1.2e-4 of the law, relative, from -40 degC up, 5e-4 at -60 degC; the climate's oil stays in it)."""


def _film(
    conditions: dict[str, Any], thermal: Any, fluid: FluidLaw, src: Any
) -> Callable[[Any, float, float], float]:
    """The film factor of a phase flown at an ambient temperature, ``mid_s`` into its flight
    (:func:`~pcm_phm.scenarios.debris_sources.film_factor`, the theoretical fluid law): the
    oil at the thermal model's temperature then (the condition's mean without a climate),
    from a table of the law (a flight log asks it for every phase it flies)."""
    mu_ref = float(fluid.dynamic_viscosity_pa_s(src.film_reference_c))
    lo, hi = FILM_GRID_C
    grid = np.arange(lo, hi + 0.5)
    table = film_factor(fluid.dynamic_viscosity_pa_s(grid), mu_ref, src.film_exponent).tolist()
    n = len(table) - 1

    def film(phase: Any, ambient_c: float, mid_s: float) -> float:
        op_c = conditions[phase.condition].oil_temperature_mean_c
        oil_c = (
            op_c
            if thermal is None or not math.isfinite(ambient_c)
            else thermal.oil_c(ambient_c, op_c, mid_s)
        )
        x = min(max(oil_c - lo, 0.0), float(n))
        i = min(int(x), n - 1)
        return table[i] + (table[i + 1] - table[i]) * (x - i)

    return film


def _flight_stop(
    plan: Plan, unit: PCMParams, debris: DebrisModel, phi_crit: float, min_fh: float
) -> Callable[[float, float, float], bool]:
    """When a unit's flight log holds all its history task reads (:func:`fly`'s ``stop``): at
    least ``min_fh`` flown, and ``extra_fh_after_hazard`` plus two steps past the flight in which
    the captured debris reaches the occlusion that ends a failing history (the hazard band's
    top, or ``phi_crit`` above it), at the deposit's diameter then (the debris model's when the
    log has none). Its snapshots, flights and end of life are then those of the log flown to
    ``max_fh`` (tests/test_usage.py; the 1e-9 on the occlusion covers the round-off between the
    log's running sums and its knots'). Flying to ``max_fh`` had drawn about twice the flights
    a history reads, 10 % of its time."""
    cfg = plan.config
    phi_end = _end_occlusion(plan, phi_crit) + 1e-9
    after_fh = float(cfg.get("extra_fh_after_hazard", 0.0)) + 2.0 * float(cfg["step_fh"])
    reached_fh = [math.inf]

    def stop(t_fh: float, wear_m3: float, diameter_m: float) -> bool:
        if reached_fh[0] == math.inf:
            d = diameter_m if math.isfinite(diameter_m) else None
            if float(occlusion_from_debris(wear_m3, unit, debris, d)) >= phi_end:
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
    a mission log covers at least ``min_fh``; a mission fleet's usage is (usage, log, the
    deposit's diameter at the log's knots) and its diameter the last)."""
    rng = np.random.default_rng(s_traj)
    if plan.config.get("usage", "conditions") == "missions":
        usage, log, phi, eol, d_eff = mission_trajectory(plan, unit, rng, phi_crit, min_fh)
        return (usage, log, d_eff), log.knots_fh, phi, [], eol, float(d_eff[-1])
    t_h, phi_h, cond_h, eol = history_trajectory(plan, unit_index, unit, rng, phi_crit)
    return None, t_h, phi_h, cond_h, eol, _context()[3].particle_diameter_m


def history_life(plan: Plan, unit_index: int) -> dict[str, Any]:
    """A testing plan's unit ``unit_index`` without its snapshots: its ``eol_fh`` (NaN if not
    reached by ``max_fh``) and ``phi_crit``, from the same random streams as its history task
    (the life the database's history of that index has); a mission fleet's also its
    ``particle_diameter_m`` (the deposit's Sauter mean at its end of life, else at the end of
    its log), ``mission_mix``, ``pilot_intensity`` and
    ``environment_intensity``."""
    unit, _, phi_crit, streams = _unit(plan, unit_index)
    flown, _, _, _, eol, d_unit = _trajectory(plan, unit_index, unit, streams[3], phi_crit)
    out: dict[str, Any] = {"eol_fh": eol, "phi_crit": phi_crit}
    if flown is not None:
        usage, log, d_eff = flown
        at = eol if math.isfinite(eol) else float(log.knots_fh[-1])  # the deposit then
        d_unit = float(np.interp(at, log.knots_fh, d_eff))
        out.update(particle_diameter_m=d_unit, mission_mix=usage.mission_mix,
                   pilot_intensity=usage.pilot_intensity,
                   environment_intensity=usage.environment_intensity)  # fmt: skip
    return out
