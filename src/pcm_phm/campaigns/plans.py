"""The two simulation databases as plans of independent, seeded tasks (seed §5, DESIGN §6).

* :func:`feature_selection_plan`: occlusion from 0 to complete jamming in ``levels`` fixed
  steps; ``per_level`` simulations per level split across the operating conditions in
  proportion to their share of operating time (largest-remainder rounding); each simulation
  is a different plausible PCM (all parameters, property laws and operating point perturbed)
  and gives ``windows`` records.
* :func:`testing_plan`: run-to-failure histories in flight hours. One history is one PCM (its
  parameters, true fluid law, sensor offsets and wear coefficient drawn once); every hour of
  operation is spent in a condition drawn with the shares; the captured debris (Archard) makes
  the occlusion grow; a snapshot is simulated every ``step_fh`` from a new filter until past
  the hazard band. Healthy histories have no debris growth (for false-alarm rates) and run
  ``min(max_fh, 1.3 x the design life)`` (3900 fh), longer than a failing one; the optional
  ``healthy_max_fh`` shortens them (a cheaper false-alarm fleet, whose rate is then per
  ``healthy_max_fh`` of service rather than per filter life).

Every draw comes from ``numpy.random.SeedSequence(master_seed, spawn_key=(kind, index))``,
so records do not depend on the executor or the number of workers.
"""

from __future__ import annotations

import functools
import hashlib
import json
import math
from collections.abc import Callable
from dataclasses import asdict, dataclass, field, replace
from importlib import resources
from typing import Any

import numpy as np
import pandas as pd

from pcm_phm import __version__
from pcm_phm.campaigns.records import window_records
from pcm_phm.errors import InputError
from pcm_phm.physics.fluid import FluidLaw, get_fluid
from pcm_phm.physics.hp_filter import critical_occlusion, hazard_occlusions
from pcm_phm.physics.params import PCMParams, default_params
from pcm_phm.scenarios.conditions import Condition, default_conditions
from pcm_phm.scenarios.debris import (
    DebrisModel,
    calibrate_wear_coefficient,
    captured_debris_rate,
    debris_for_occlusion,
    occlusion_from_debris,
    simulated_rate_table,
)
from pcm_phm.scenarios.uncertainty import (
    UncertaintyModel,
    default_uncertainty,
    perturb_fluid,
    perturb_params,
    sample_operating_point,
)
from pcm_phm.simulation import SimulationResult, simulate

KIND_FS = "feature-selection"
KIND_TEST = "testing"
KIND_FAULT = "fault"
_KIND_KEY = {KIND_FS: 1, KIND_TEST: 2, KIND_FAULT: 3}

FS_DEFAULTS: dict[str, Any] = {
    "levels": 21,
    "per_level": 200,
    "duration_s": 2.0,
    "windows": 4,
    # Extra levels evenly across the hazard band [phi_lo, phi_hi] (issue 10: the 21 even levels
    # put one, 0.90, in the band where the prognosis' threshold and end of life are): the
    # measurement model's table near critical then rests on 5 levels of 200 simulations each.
    "hazard_levels": 4,
}
# [feature_selection] condition_shares = {condition = share, ...} (issue 10, optional): the
# simulations of each level split across the conditions by these shares instead of the time
# shares. A study whose fleets fly missions sets its monitor's record mix
# (pcm_phm.scenarios.usage.monitoring_condition_shares): mostly ground runs.
# [feature_selection] oil_temperature_c = [low, high] (issue 10, optional): each simulation's oil
# temperature drawn uniformly in that band [degC] (its own stream) instead of from its
# condition's (35-55 degC); the other draws are unchanged. The study, whose fleets fly missions,
# sets the monitor's oil window (pcm_phm.features.envelope.VALID_OIL_TEMPERATURE_C, 0-90 degC):
# its records span the climate's cold ground runs and hot days, so the healthy baseline and the
# measurement model must cover every temperature the monitor accepts.
# The time settings of a history are in proportion to the design life (DebrisModel.target_eol_fh,
# 3000 fh): a snapshot every 25 fh is ~120 snapshots a life, as the paper's scale (1200 fh, every
# 10 fh) had; max_fh 2.5 design lives; two steps past the hazard band.
TEST_DEFAULTS: dict[str, Any] = {
    "histories": 50,
    "healthy_histories": 25,
    "step_fh": 25.0,
    "duration_s": 1.0,
    "windows": 2,
    "max_fh": 7500.0,
    "extra_fh_after_hazard": 50.0,
}
DEBRIS_SOURCES = ("closed_form", "simulated")
"""``[testing] debris_source`` (issue 10, first step): ``"closed_form"`` (default) is Archard's
law on the condition table's RMS speeds (:func:`~pcm_phm.scenarios.debris.captured_debris_rate`);
``"simulated"`` on each unit's own simulated motion, one 1-s snapshot per condition
(:func:`~pcm_phm.scenarios.debris.simulated_rate_table`), the wear coefficient calibrated on the
nominal unit's simulated rates. Not the default until the study is re-balanced on it."""
USAGES = ("conditions", "missions")
"""``[testing] usage``: ``"conditions"`` (default) draws an independent flight condition for every
hour; ``"missions"`` flies each unit's missions, its wear from the simulated motion of every
phase (:mod:`pcm_phm.scenarios.usage`), monitoring snapshots at ``monitoring_points``; with
``climate`` (default true) each flight's oil starts at its ambient temperature (-40 to 49 degC)
and warms up (:class:`~pcm_phm.scenarios.usage.ThermalModel`)."""
MONITORING_POINTS = ("ground_run", "in_flight")
"""Where a mission fleet's monitoring snapshots are taken, each step (all by default):
``ground_run``, the flight's pre-flight ground run (a repeatable condition, what a real
monitor would use); ``in_flight``, an airborne phase at a random instant of the flight. With
``[testing] in_flight_step_fh`` (a whole multiple of ``step_fh``) the in-flight snapshot is
taken only every that many flight hours (the ground run still every step); the draws of every
snapshot are those of the every-step database."""
PARTICLE_SIZE_REL_STD = 0.2
"""A mission fleet's unit-to-unit lognormal spread of its debris' mean particle diameter [-]
(estimate: the wear mechanism and the LP filter's cut differ between units; the layer-1 blocking
scales as 1/d and the deposit's Carman-Kozeny resistance as 1/d^2, so the life depends on it)."""
MISSION_MAX_FH = 15000.0
"""A mission fleet's longest history [h] unless ``max_fh`` is given (5 design lives): its lives
spread further than the conditions fleet's (0.3-3 design lives over 100 units,
``bench/fleet_life.py``), and a unit still flying at ``max_fh`` has no end of life to predict."""
NOMINAL_PHASE_SNAPSHOTS = 4  # the nominal unit's snapshots per phase (mission calibration)
NOMINAL_RATE_SEED = 20261216  # seed of the nominal unit's simulated rate table (calibration)
NOMINAL_SNAPSHOTS = 8  # its snapshots per condition (the table's scatter then about 1-2 %)
FAULT_DEFAULTS: dict[str, Any] = {
    "step_fh": 25.0,  # the testing database's step
    "duration_s": 1.0,
    "windows": 2,
    "healthy_max_fh": 750.0,  # a history: 750 fh (30 snapshots) of a healthy filter
    "onset_fh": 250.0,  # the fault appears after the detector's reference records (issue 11)
}


@dataclass(frozen=True)
class Task:
    """One unit of work: a simulation (feature selection) or a whole history (testing)."""

    index: int
    kind: str
    payload: dict[str, Any]


def _tables_digest() -> str:
    h = hashlib.sha256()
    for pkg, name in (
        ("pcm_phm.physics", "params.toml"),
        ("pcm_phm.scenarios", "conditions.toml"),
        ("pcm_phm.scenarios", "uncertainty.toml"),
    ):
        h.update(resources.files(pkg).joinpath(name).read_bytes())
    return h.hexdigest()[:16]


def condition_counts(
    conditions: dict[str, Condition],
    n: int,
    shares: dict[str, float] | None = None,
    floor: int = 0,
) -> dict[str, int]:
    """Split ``n`` simulations across conditions in proportion to their time shares, or to
    ``shares`` (condition -> share, summing to 1) when given (largest remainder), each
    condition first given ``floor`` of them (``floor`` x conditions <= ``n``)."""
    names = list(conditions)
    rest = n - floor * len(names)
    exact = np.array([(conditions[c].share if shares is None else shares[c]) * rest for c in names])
    counts = np.floor(exact).astype(int)
    order = np.argsort(-(exact - counts), kind="stable")
    for i in order[: rest - int(counts.sum())]:
        counts[i] += 1
    return {c: int(k) + floor for c, k in zip(names, counts, strict=True)}


def condition_floor(per_level: int, n_conditions: int) -> int:
    """Simulations every condition has in a level of a feature-selection database with
    ``condition_shares`` [-]: 5, or fewer so that the floors take at most half the level (at
    least 1). The fault diagnosis fits an intercept per condition on the healthy level (issue
    11): a monitor's mix of 5/6 ground runs would leave take-off, hover and manoeuvre 2-3
    simulations of 200."""
    return max(1, min(5, per_level // (2 * n_conditions)))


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


def _context() -> tuple[PCMParams, dict[str, Condition], Any, DebrisModel]:
    return default_params(), default_conditions(), default_uncertainty(), DebrisModel()


def _fleet_constants(params: PCMParams) -> dict[str, Any]:
    fluid = get_fluid(params.fluid.name)
    phi_crit = critical_occlusion(params.hp_filter, fluid)
    lo, hi = hazard_occlusions(params.hp_filter, fluid)
    return {
        "phi_crit": phi_crit,
        "hazard_phi": [lo, hi],
        "fluid": fluid.name,
        "rated_flow_m3s": params.hp_filter.rated_flow_m3_s,
        "hazard_degradation": [lo / phi_crit, hi / phi_crit],
    }


def _check_int(name: str, value: Any, lo: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or value < lo:
        raise InputError(name, value, f"an integer >= {lo}")
    return value


def _check_snapshot(section: str, cfg: dict[str, Any]) -> None:
    """Snapshot length and windows: every window must hold at least 50 samples (50 ms)."""
    d = cfg["duration_s"]
    if isinstance(d, bool) or not isinstance(d, int | float) or not 0.1 <= d <= 60.0:
        raise InputError(f"config.{section}.duration_s", d, "a snapshot length in [0.1, 60] s")
    w = _check_int(f"config.{section}.windows", cfg["windows"], 1)
    if d / w < 0.05:
        raise InputError(
            f"config.{section}.windows", w, f"at most {int(d / 0.05)} windows of >= 50 ms"
        )
    if section == "testing":
        step = cfg["step_fh"]
        if isinstance(step, bool) or not isinstance(step, int | float) or step <= 0:
            raise InputError("config.testing.step_fh", step, "a positive number of flight hours")


def _section_config(
    section: str,
    defaults: dict[str, Any],
    config: dict[str, Any] | None,
    seed: Any,
    **counts: tuple[Any, int],
) -> dict[str, Any]:
    """A plan's configuration: ``defaults`` updated with ``config[section]``, its snapshot
    checked, then each count ``name=(value, minimum)`` checked and set, and the seed checked."""
    cfg = {**defaults, **((config or {}).get(section, {}))}
    _check_snapshot(section, cfg)
    for name, (value, lo) in counts.items():
        cfg[name] = _check_int(name, value, lo)
    _check_int("seed", seed, 0)
    return cfg


def feature_selection_plan(
    levels: int = 21, per_level: int = 200, seed: int = 0, config: dict[str, Any] | None = None
) -> Plan:
    """Plan of the feature-selection database: ``levels`` occlusions evenly from 0 to 1 and
    ``hazard_levels`` (config) more evenly across the hazard band, ``per_level`` simulations
    each. The refined levels come after the even ones (level index ``levels``...), so the even
    levels' tasks and seeds are those of a plan without them."""
    cfg = _section_config(
        "feature_selection", FS_DEFAULTS, config, seed, levels=(levels, 2), per_level=(per_level, 1)
    )
    cfg["hazard_levels"] = _check_int(
        "config.feature_selection.hazard_levels", cfg.get("hazard_levels", 0), 0
    )
    if cfg.get("oil_temperature_c") is None:  # absent and None alike: each condition's own
        cfg.pop("oil_temperature_c", None)  # (kept out of the config: its hash is unchanged)
    else:
        band = cfg["oil_temperature_c"]
        if (
            not isinstance(band, list | tuple) or len(band) != 2
            or any(isinstance(v, bool) or not isinstance(v, int | float) for v in band)
            or not -60.0 <= band[0] < band[1] <= 150.0
        ):  # fmt: skip
            raise InputError(
                "config.feature_selection.oil_temperature_c", band,
                "[low, high] oil temperatures in degC, -60 <= low < high <= 150",
            )  # fmt: skip
        cfg["oil_temperature_c"] = [float(band[0]), float(band[1])]
    params, conditions, _, _ = _context()
    if cfg.get("condition_shares") is None:  # absent and None alike: the time shares
        cfg.pop("condition_shares", None)
    else:
        cfg["condition_shares"] = _check_shares(cfg["condition_shares"], list(conditions))
    shares = cfg.get("condition_shares")
    floor = 0 if shares is None else condition_floor(cfg["per_level"], len(conditions))
    counts = condition_counts(conditions, cfg["per_level"], shares, floor)
    occlusions = [lev / (cfg["levels"] - 1) for lev in range(cfg["levels"])]
    if cfg["hazard_levels"]:
        lo, hi = _fleet_constants(params)["hazard_phi"]
        occlusions += [float(x) for x in np.linspace(lo, hi, cfg["hazard_levels"])]
    tasks = []
    for lev, occ in enumerate(occlusions):  # the refined levels follow the even ones
        k = 0
        for cname, cnt in counts.items():
            for _ in range(cnt):
                idx = lev * cfg["per_level"] + k
                tasks.append(
                    Task(
                        idx,
                        KIND_FS,
                        {"sim_id": idx, "level": lev, "occlusion": occ, "condition": cname},
                    )
                )
                k += 1
    full = {"kind": KIND_FS, **cfg, "tables": _tables_digest(), "package_version": __version__}
    extra = {**_fleet_constants(params), "condition_counts": counts}
    return Plan(KIND_FS, full, seed, tasks, extra)


def _check_shares(shares: Any, names: list[str]) -> dict[str, float]:
    """``[feature_selection] condition_shares``: a table condition -> share >= 0 over known
    conditions, not all zero; returned over every condition, normalised to sum 1."""
    ok = (
        isinstance(shares, dict)
        and set(shares) <= set(names)
        and all(
            not isinstance(v, bool) and isinstance(v, int | float) and v >= 0
            for v in shares.values()
        )
    )
    total = sum(shares.values()) if ok else 0.0
    if not ok or not total > 0:
        raise InputError(
            "config.feature_selection.condition_shares", shares,
            f"a table of shares >= 0 (not all 0) of conditions {names}",
        )  # fmt: skip
    return {c: float(shares.get(c, 0.0)) / total for c in names}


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


def testing_plan(
    histories: int = 50,
    healthy_histories: int = 25,
    seed: int = 0,
    config: dict[str, Any] | None = None,
) -> Plan:
    """Plan of the testing database: ``histories`` run-to-failure + ``healthy_histories``."""
    cfg = _section_config(
        "testing",
        TEST_DEFAULTS,
        config,
        seed,
        histories=(histories, 0),
        healthy_histories=(healthy_histories, 0),
    )
    if cfg["histories"] + cfg["healthy_histories"] < 1:
        raise InputError("histories", histories, "at least one history in all")
    if cfg.get("healthy_max_fh", 0) is None:  # absent and None alike: the default length
        cfg.pop("healthy_max_fh")  # (kept out of the config, so the config hash is unchanged)
    if "healthy_max_fh" in cfg:
        h = cfg["healthy_max_fh"]
        if isinstance(h, bool) or not isinstance(h, int | float) or not h >= cfg["step_fh"]:
            raise InputError(
                "config.testing.healthy_max_fh", h, "a number of flight hours >= step_fh"
            )
    source = cfg.get("debris_source", "closed_form")
    if source not in DEBRIS_SOURCES:
        raise InputError("config.testing.debris_source", source, f"one of {list(DEBRIS_SOURCES)}")
    usage = cfg.get("usage", "conditions")
    if usage not in USAGES:
        raise InputError("config.testing.usage", usage, f"one of {list(USAGES)}")
    params, conditions, _, debris = _context()
    consts = _fleet_constants(params)
    if usage == "missions":
        if "max_fh" not in ((config or {}).get("testing") or {}):
            cfg["max_fh"] = MISSION_MAX_FH
        points = cfg.setdefault("monitoring_points", list(MONITORING_POINTS))
        if (
            not isinstance(points, list | tuple) or not points
            or len(set(points)) != len(points) or not set(points) <= set(MONITORING_POINTS)
        ):  # fmt: skip
            raise InputError(
                "config.testing.monitoring_points", points,
                f"a non-empty list of distinct points of {list(MONITORING_POINTS)}",
            )  # fmt: skip
        cfg["monitoring_points"] = list(points)
        if "in_flight_step_fh" in cfg:
            every = cfg["in_flight_step_fh"]
            ratio = every / cfg["step_fh"] if isinstance(every, int | float) else math.nan
            if isinstance(every, bool) or not (ratio >= 1 and abs(ratio - round(ratio)) < 1e-9):
                raise InputError(
                    "config.testing.in_flight_step_fh", every,
                    f"a whole multiple of step_fh ({cfg['step_fh']} fh)",
                )  # fmt: skip
        psd = cfg.setdefault("particle_size_rel_std", PARTICLE_SIZE_REL_STD)
        if isinstance(psd, bool) or not isinstance(psd, int | float) or not 0.0 <= psd <= 1.0:
            raise InputError("config.testing.particle_size_rel_std", psd, "a number in [0, 1]")
        climate = cfg.setdefault("climate", True)
        if not isinstance(climate, bool):
            raise InputError("config.testing.climate", climate, "true or false")
        k_wear = _mission_wear_coefficient(float(consts["phi_crit"]))
    else:
        nominal = (
            simulated_rate_table(conditions, params, debris, NOMINAL_RATE_SEED, NOMINAL_SNAPSHOTS)
            if source == "simulated" else None
        )  # fmt: skip
        k_wear = calibrate_wear_coefficient(conditions, params, debris, consts["phi_crit"], nominal)
    tasks = [
        Task(i, KIND_TEST, {"history_id": i, "healthy": i >= cfg["histories"]})
        for i in range(cfg["histories"] + cfg["healthy_histories"])
    ]
    full = {
        "kind": KIND_TEST,
        **cfg,
        "end_of_life": "unit critical occlusion",  # since issue 10 (earlier: the nominal one)
        "tables": _tables_digest(),
        "package_version": __version__,
        "debris": asdict(debris),
    }
    if usage == "missions":
        full["missions_table"] = hashlib.sha256(
            resources.files("pcm_phm.scenarios").joinpath("missions.toml").read_bytes()
        ).hexdigest()[:16]
    extra = {**consts, "wear_coefficient": k_wear,
             "critical_degradation": critical_degradation_spread(params, consts["phi_crit"])}  # fmt: skip
    return Plan(KIND_TEST, full, seed, tasks, extra)


@functools.lru_cache(maxsize=4)
def _mission_wear_coefficient(phi_crit: float) -> float:
    """Archard coefficient [-] with which the nominal unit (nominal parameters, pilot and
    environment intensities 1) flying the fleet's nominal mission mix reaches ``phi_crit`` at
    the debris model's ``target_eol_fh``: its phases' simulated rates at k = 1
    (:data:`NOMINAL_PHASE_SNAPSHOTS` snapshots each, seed :data:`NOMINAL_RATE_SEED`)."""
    from pcm_phm.scenarios.missions import UnitUsage, default_missions
    from pcm_phm.scenarios.usage import nominal_mission_rate, phase_rate_table

    params, conditions, _, debris = _context()
    lib = default_missions()
    nominal = UnitUsage(dict(lib.fleet.mission_mix), 1.0, 1.0)
    rates = phase_rate_table(
        params, conditions, debris, lib, nominal, NOMINAL_RATE_SEED, NOMINAL_PHASE_SNAPSHOTS
    )
    per_fh = nominal_mission_rate(lib, rates, nominal.mission_mix)
    return debris_for_occlusion(phi_crit, params, debris) / (per_fh * debris.target_eol_fh)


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


def fault_plan(
    faults: list[str],
    histories_per_fault: int = 4,
    seed: int = 0,
    config: dict[str, Any] | None = None,
    clogging: bool = False,
) -> Plan:
    """Plan of a fault database (issue 11): for each fault ``KIND[:WHERE]:SEVERITY`` (and one
    fault-free reference, ``"none"``), ``histories_per_fault`` histories on their own units, the
    fault present from ``onset_fh`` on: of a healthy filter (no clogging, ``healthy_max_fh``
    long), or with ``clogging`` run-to-failure histories as in the testing database (the RUL
    accuracy under each fault). Same engine and records as the testing database, plus ``fault``,
    ``fault_applied`` and ``fault_active``. With ``clogging`` an empty ``faults`` gives the
    fault-free clogging histories alone (the diagnosis' filter class)."""
    from pcm_phm.physics.faults import resolve_faults

    cfg = _section_config(
        "fault", FAULT_DEFAULTS, config, seed, histories_per_fault=(histories_per_fault, 1)
    )
    if not isinstance(faults, list) or not (faults or clogging):
        raise InputError(
            "faults", faults,
            "a non-empty list of KIND[:WHERE]:SEVERITY (empty only with clogging: the "
            "fault-free clogging histories)",
        )  # fmt: skip
    params = default_params()
    specs = list(dict.fromkeys(str(resolve_faults([f], params)[0]) for f in faults))
    if not (0.0 <= float(cfg["onset_fh"]) < float(cfg["healthy_max_fh"])):
        raise InputError("config.fault.onset_fh", cfg["onset_fh"], "in [0, healthy_max_fh)")
    cfg["faults"] = specs
    extra: dict[str, Any] = _fleet_constants(params)
    if clogging:  # run-to-failure histories: the testing database's history length and wear
        cfg.update(
            clogging=True, max_fh=TEST_DEFAULTS["max_fh"],
            extra_fh_after_hazard=TEST_DEFAULTS["extra_fh_after_hazard"],
            end_of_life="unit critical occlusion",
        )  # fmt: skip
        _, conditions, _, debris = _context()
        extra["wear_coefficient"] = calibrate_wear_coefficient(
            conditions, params, debris, extra["phi_crit"]
        )
        extra["critical_degradation"] = critical_degradation_spread(params, extra["phi_crit"])
    else:
        cfg["max_fh"] = float(cfg["healthy_max_fh"])
        extra["wear_coefficient"] = 0.0
    # Paired design: the j-th history of every fault (and of "none") is the same unit with the
    # same operating points and noise (its streams come from j), so a difference between faults
    # is the fault's, not the unit's.
    n_h = cfg["histories_per_fault"]
    tasks = [
        Task(i, KIND_FAULT, {"history_id": i, "healthy": not clogging, "fault": spec, "unit": i % n_h})
        for i, spec in enumerate(spec for spec in ["none", *specs] for _ in range(n_h))
    ]  # fmt: skip
    full = {"kind": KIND_FAULT, **cfg, "tables": _tables_digest(), "package_version": __version__}
    return Plan(KIND_FAULT, full, seed, tasks, extra)


def _fault_for_unit(spec: str, unit: PCMParams) -> Any:
    """The :class:`~pcm_phm.physics.faults.Fault` of ``spec`` with its severity clipped to the
    unit's own range (a range may depend on the unit's parameters, e.g. the LP filter's bypass
    margin over its clean dP). The object, not its text, goes to the simulation: the text rounds
    the severity to 6 digits, possibly past the range."""
    from pcm_phm.physics.faults import FAULT_KINDS, Fault, parse_fault, severity_range

    f = parse_fault(spec)
    lo, hi = severity_range(FAULT_KINDS[f.kind], f.where, unit)
    return Fault(f.kind, min(max(f.severity, lo), hi), f.where)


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
    from pcm_phm.scenarios.missions import default_missions, draw_usage
    from pcm_phm.scenarios.usage import ThermalModel, fly, phase_rate_table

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


def unit_critical_occlusion(unit: PCMParams, fluid: FluidLaw) -> float:
    """The unit's own critical occlusion [-]: the occlusion at which its (perturbed) HP filter, with
    its true fluid law, reaches the indicator setting (70 psid) at rated flow and 40 °C — the ΔP
    indicator of that unit trips there, so its end of life is there (issue 10). Across units of the
    default uncertainty table: mean 0.909, std 0.007, range 0.886–0.925 (200 units), against the
    nominal filter's 0.910."""
    return float(critical_occlusion(unit.hp_filter, fluid))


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
    offsets = {
        k: float(rng_off.normal(0.0, spec.offset_std))
        for k, spec in (
            ("p_supply_pa", sp.supply_pressure),
            ("dp_hp_filter_pa", sp.dp_hp_filter),
            ("dp_orifice_pa", sp.dp_orifice),
            ("t_oil_c", sp.oil_temperature),
        )
    }
    step = float(cfg["step_fh"])
    healthy_end_fh = _healthy_end_fh(cfg, debris)
    flown, t_h, phi_h, cond_h, eol, d_unit = _trajectory(
        plan, hid, unit, s_traj, phi_crit, healthy_end_fh + 2.0 * step if healthy else 0.0
    )
    missions = flown is not None
    if missions:
        from pcm_phm.scenarios.usage import ThermalModel, monitoring_instant

        usage, log = flown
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
    rows: list[dict[str, Any]] = []
    fault = task.payload.get("fault")  # a fault database's history (issue 11)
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
                    "particle_diameter_m": d_unit, "flight": flight,
                    "flight_activity": float(log.activity[flight]),
                }  # fmt: skip
            else:
                cond = conditions[cond_h[min(int(tk), len(cond_h) - 1)]]
            res = _snapshot(
                min(occ, 1.0), cond, cfg["duration_s"], s_op, s_sim, unit, fluid, unc, offsets,
                [applied] if active else None, mission_kw, t_oil,
            )  # fmt: skip
            rows.extend(
                _history_rows(res, cfg, params, fluid_th, hid, healthy, k, tk, cond, occ,
                              phi_crit, eol, s_sim, fault, applied, active, extra)
            )  # fmt: skip
    return pd.DataFrame(rows)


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
