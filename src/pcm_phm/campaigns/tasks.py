"""A plan of independent, seeded tasks and what running one task does: a feature-selection
simulation, or a testing/fault history snapshot by snapshot, as records.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pandas as pd

from pcm_phm.campaigns.plan_config import _KIND_KEY, KIND_FS, _context
from pcm_phm.campaigns.records import window_records
from pcm_phm.campaigns.trajectories import _end_occlusion, _healthy_end_fh, _trajectory, _unit
from pcm_phm.physics.fluid import FluidLaw, get_fluid
from pcm_phm.physics.params import PCMParams
from pcm_phm.physics.sensor_registry import simulated_sensors
from pcm_phm.physics.sensors import UnitErrors, draw_unit_errors, drift_walk
from pcm_phm.scenarios.conditions import Condition
from pcm_phm.scenarios.uncertainty import (
    UncertaintyModel,
    perturb_fluid,
    perturb_params,
    sample_operating_point,
)
from pcm_phm.simulation import SimulationResult, simulate


@dataclass(frozen=True)
class Task:
    """One unit of work: a simulation (feature selection) or a whole history (testing)."""

    index: int
    kind: str
    payload: dict[str, Any]


@dataclass
class Plan:
    """Everything needed to build a database; :meth:`run_task` is pure given the task."""

    kind: str
    config: dict[str, Any]
    master_seed: int
    tasks: list[Task]
    extra_manifest: dict[str, Any] = field(default_factory=dict)

    def _rng_streams(self, index: int, n: int) -> list[np.random.SeedSequence]:
        return np.random.SeedSequence(
            self.master_seed, spawn_key=(_KIND_KEY[self.kind], index)
        ).spawn(n)

    def run_task(self, task: Task) -> pd.DataFrame:
        if task.kind == KIND_FS:
            return _run_fs_task(self, task)
        return _run_history_task(self, task)


def _snapshot(
    occlusion: float,
    cond: Condition,
    duration_s: float,
    s_op: np.random.SeedSequence,
    s_sim: np.random.SeedSequence,
    unit: PCMParams,
    fluid: FluidLaw,
    unc: UncertaintyModel,
    sensor_offsets: dict[str, float] | None = None,
    faults: list[Any] | None = None,
    mission: dict[str, Any] | None = None,
    temperature_c: float | None = None,
    sensor_errors: dict[str, UnitErrors] | None = None,
) -> SimulationResult:
    """One snapshot of the PCM ``unit`` with the true fluid law ``fluid`` in ``cond``: its
    operating point (oil temperature, speed and load scales) drawn from ``s_op``, the commands
    and sensor noise from ``s_sim``. ``mission``: ``mission``, ``phase``, ``pilot_intensity``
    and ``environment_intensity`` of a mission fleet's snapshot (``cond`` is then the phase's)."""
    op = sample_operating_point(cond, unc, np.random.default_rng(s_op))
    return simulate(
        occlusion,
        cond,
        duration_s,
        s_sim,
        unit,
        temperature_c=op.temperature_c if temperature_c is None else temperature_c,
        fluid_true=fluid,
        speed_scale=op.speed_scale,
        load_scale=op.load_scale,
        sensor_offsets=sensor_offsets,
        sensor_errors=sensor_errors,
        faults=faults,
        **(mission or {}),
    )


def _run_fs_task(plan: Plan, task: Task) -> pd.DataFrame:
    params, conditions, unc, _ = _context()
    pl = task.payload
    s_par, s_fluid, s_op, s_sim, s_temp = plan._rng_streams(task.index, 5)
    unit = perturb_params(params, unc, np.random.default_rng(s_par))
    fluid_th = get_fluid(params.fluid.name)
    fluid = perturb_fluid(fluid_th, unc, np.random.default_rng(s_fluid))
    cond = conditions[pl["condition"]]
    band = plan.config.get("oil_temperature_c")  # uniform over it (its own stream), if given
    t_oil = None if band is None else float(np.random.default_rng(s_temp).uniform(*band))
    res = _snapshot(
        pl["occlusion"], cond, plan.config["duration_s"], s_op, s_sim, unit, fluid, unc,
        temperature_c=t_oil,
    )  # fmt: skip
    phi_crit = plan.extra_manifest["phi_crit"]
    rows = window_records(res, plan.config["windows"], params, fluid_th)
    seed_int = int(s_sim.generate_state(1)[0])
    for r in rows:
        r.update(
            {
                "sim_id": pl["sim_id"],
                "level": pl["level"],
                "condition": cond.name,
                "occlusion": pl["occlusion"],
                "degradation": pl["occlusion"] / phi_crit,
                "seed": seed_int,
            }
        )
    return pd.DataFrame(rows)


def _fault_for_unit(spec: str, unit: PCMParams) -> Any:
    """The :class:`~pcm_phm.physics.faults.Fault` of ``spec`` with its severity clipped to the
    unit's own range (a range may depend on the unit's parameters, e.g. the LP filter's bypass
    margin over its clean dP). The object, not its text, goes to the simulation: the text rounds
    the severity to 6 digits, possibly past the range."""
    from pcm_phm.physics.faults import FAULT_KINDS, Fault, parse_fault, severity_range

    f = parse_fault(spec)
    lo, hi = severity_range(FAULT_KINDS[f.kind], f.where, unit)
    return Fault(f.kind, min(max(f.severity, lo), hi), f.where, f.ramp_fh)


def _run_history_task(plan: Plan, task: Task) -> pd.DataFrame:
    params, conditions, unc, debris = _context()
    cfg = plan.config
    hid = task.payload["history_id"]
    healthy = bool(task.payload["healthy"])
    unit_index = int(task.payload.get("unit", task.index))  # fault databases pair their units
    unit, fluid, phi_crit, (_, _, s_off, s_traj, s_snap) = _unit(plan, unit_index)
    fluid_th = get_fluid(params.fluid.name)
    rng_off = np.random.default_rng(s_off)
    sp = params.sensors
    unit_sensors = (
        ("p_supply_pa", sp.supply_pressure),
        ("dp_hp_filter_pa", sp.dp_hp_filter),
        ("dp_orifice_pa", sp.dp_orifice),
        ("t_oil_c", sp.oil_temperature),
        # a registered simulated sensor keeps its offset for life too (drawn after these)
        *((c, info.simulated_spec(params)) for info in simulated_sensors() for c in info.columns),
    )
    offsets = {k: float(rng_off.normal(0.0, spec.offset_std)) for k, spec in unit_sensors}
    # the datasheet terms of these sensors are the unit's for life too (drawn after the offsets,
    # none without terms: a database of sensors without them is unchanged)
    unit_errors = {k: e for k, spec in unit_sensors if (e := draw_unit_errors(spec, rng_off))}
    step = float(cfg["step_fh"])
    healthy_end_fh = _healthy_end_fh(cfg, debris)
    flown, t_h, phi_h, cond_h, eol, _ = _trajectory(
        plan, hid, unit, s_traj, phi_crit, healthy_end_fh + 2.0 * step if healthy else 0.0
    )
    missions = flown is not None
    if missions:
        from pcm_phm.scenarios.usage import ThermalModel, monitoring_instant

        usage, log, d_eff = flown
        thermal = ThermalModel()
    hazard_hi = _end_occlusion(plan, phi_crit)
    if healthy:
        phi_h = np.zeros_like(phi_h)
        eol = math.nan
        t_end = healthy_end_fh
    else:
        past = np.nonzero(phi_h > hazard_hi)[0]
        t_end = (
            float(t_h[past[0]]) + float(cfg["extra_fh_after_hazard"])
            if len(past)
            else float(cfg["max_fh"])
        )
        t_end = min(t_end, float(cfg["max_fh"]))
    times = np.arange(
        0.0, math.ceil(t_end / step - 1e-9) * step + 1e-9, step
    )  # first snapshot >= t_end
    snap_seeds = s_snap.spawn(len(times))
    drifts = {  # each sensor's drift, a random walk over the unit's flight hours
        k: drift_walk(spec, times, rng_off)
        for k, spec in unit_sensors
        if k in unit_errors and spec.drift_fs_per_1000h > 0
    }
    rows: list[dict[str, Any]] = []
    fault = task.payload.get("fault")  # a fault database's history (docs/faults.md)
    applied = fault if fault in (None, "none") else _fault_for_unit(str(fault), unit)
    points = list(cfg.get("monitoring_points", [])) if missions else [None]
    in_flight_every = round(float(cfg.get("in_flight_step_fh", step)) / step)
    for k, (tk, ss) in enumerate(zip(times, snap_seeds, strict=True)):
        occ = float(np.interp(tk, t_h, phi_h))
        active = fault is not None and fault != "none" and tk >= float(cfg["onset_fh"])
        # a conditions fleet's snapshot spawns its two streams from the step's own seed (as it
        # always has: the same seed gives the same database); a mission fleet's, per point
        for point, ps in zip(points, ss.spawn(len(points)) if missions else [ss], strict=True):
            if point == "in_flight" and k % in_flight_every:
                continue  # (its seed was spawned all the same: the other draws stay put)
            s_op, s_sim = ps.spawn(2)
            extra: dict[str, Any] = {}
            mission_kw = None
            t_oil = None
            if missions:
                flight = log.flight_at(float(tk))
                rng_pt = np.random.default_rng(s_op)
                fp, since_s = monitoring_instant(log, flight, str(point), rng_pt)
                cond = conditions[fp.phase.condition]
                amb = float(log.ambient_c[flight])
                if math.isfinite(amb):  # the climate: ambient start, warm-up, hot day
                    op_c = cond.oil_temperature_mean_c
                    op_c += cond.oil_temperature_std_c * float(rng_pt.standard_normal())
                    t_oil = thermal.oil_c(amb, op_c, since_s)
                mission_kw = {
                    "mission": log.mission[flight], "phase": fp.phase.name,
                    # the flight's activity scales its wear and its pilot's inputs alike
                    "pilot_intensity": usage.pilot_intensity * float(log.activity[flight]),
                    "environment_intensity": usage.environment_intensity,
                }  # fmt: skip
                extra = {
                    "mission": log.mission[flight], "phase": fp.phase.name,
                    "monitoring_point": str(point),
                    "wear_volume_m3": 0.0 if healthy else float(log.wear_at(float(tk))),
                    "ambient_c": amb, "since_flight_start_s": since_s,
                    "particle_diameter_m": float(np.interp(tk, log.knots_fh, d_eff)),
                    "flight": flight, "flight_activity": float(log.activity[flight]),
                    **_source_volumes(log, float(tk), healthy),
                }  # fmt: skip
            else:
                cond = conditions[cond_h[min(int(tk), len(cond_h) - 1)]]
            errors = {
                c: e.aged(float(drifts[c][k])) if c in drifts else e for c, e in unit_errors.items()
            }
            # a growing fault at its size this many flight hours after the onset
            now = applied.at(float(tk) - float(cfg["onset_fh"])) if active and applied else None
            res = _snapshot(
                min(occ, 1.0), cond, cfg["duration_s"], s_op, s_sim, unit, fluid, unc, offsets,
                [now] if active else None, mission_kw, t_oil, errors or None,
            )  # fmt: skip
            rows.extend(
                _history_rows(res, cfg, params, fluid_th, hid, healthy, k, tk, cond, occ,
                              phi_crit, eol, s_sim, fault, now if active else applied, active,
                              extra)
            )  # fmt: skip
    return pd.DataFrame(rows)


def _source_volumes(log: Any, t_fh: float, healthy: bool) -> dict[str, float]:
    """``wear_volume_<source>_m3``: the debris of each source the HP filter has captured by
    ``t_fh`` [m^3] (they sum to ``wear_volume_m3``; 0 for a healthy filter's history)."""
    from pcm_phm.scenarios.debris_sources import SOURCES

    v = np.zeros(len(SOURCES)) if healthy else log.captured_at(t_fh)
    return {f"wear_volume_{s}_m3": float(x) for s, x in zip(SOURCES, v, strict=True)}


def _history_rows(
    res: SimulationResult, cfg: dict[str, Any], params: PCMParams, fluid_th: FluidLaw,
    hid: int, healthy: bool, k: int, tk: float, cond: Condition, occ: float, phi_crit: float,
    eol: float, s_sim: np.random.SeedSequence, fault: Any, applied: Any, active: Any,
    extra: dict[str, Any],
) -> list[dict[str, Any]]:  # fmt: skip
    """The records of one testing/fault-database snapshot: its windows with the history's
    columns (and a mission fleet's ``extra``)."""
    rows = []
    for r in window_records(res, cfg["windows"], params, fluid_th):
        r.update(
            {
                "history_id": hid,
                "healthy": healthy,
                "snapshot": k,
                "time_fh": float(tk),
                "condition": cond.name,
                "occlusion": occ,
                "degradation": occ / phi_crit,
                "phi_crit": phi_crit,
                "eol_fh": eol,
                "rul_fh": eol - float(tk),
                "seed": int(s_sim.generate_state(1)[0]),
            }
        )
        if fault is not None:
            r.update({"fault": fault, "fault_applied": str(applied), "fault_active": active})
        r.update(extra)
        rows.append(r)
    return rows


def plan_summary(plan: Plan) -> str:
    """One line describing a plan."""
    return f"{plan.kind}: {len(plan.tasks)} tasks, seed {plan.master_seed}, config {json.dumps(plan.config)[:120]}"
