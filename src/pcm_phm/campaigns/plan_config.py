"""A plan's configuration: the database kinds, their defaults and options, the default tables
every draw comes from (parameters, conditions, uncertainty, debris) and the checks of a
``config`` section.
"""

from __future__ import annotations

import hashlib
import json
import tomllib
from importlib import resources
from typing import Any

from pcm_phm.errors import InputError
from pcm_phm.physics.fluid import get_fluid
from pcm_phm.physics.hp_filter import critical_occlusion, hazard_occlusions
from pcm_phm.physics.params import PCMParams, default_params
from pcm_phm.physics.sensor_registry import simulated_sensors_digest
from pcm_phm.scenarios.conditions import Condition, default_conditions
from pcm_phm.scenarios.debris import DebrisModel
from pcm_phm.scenarios.uncertainty import default_uncertainty

KIND_FS = "feature-selection"
KIND_TEST = "testing"
KIND_FAULT = "fault"
_KIND_KEY = {KIND_FS: 1, KIND_TEST: 2, KIND_FAULT: 3}

FS_DEFAULTS: dict[str, Any] = {
    "levels": 21,
    "per_level": 200,
    "duration_s": 2.0,
    "windows": 4,
    # Extra levels evenly across the hazard band [phi_lo, phi_hi] (since the missions: the 21 even
    # levels put one, 0.90, in the band where the prognosis' threshold and end of life are): the
    # measurement model's table near critical then rests on 5 levels of 200 simulations each.
    "hazard_levels": 4,
}
# [feature_selection] condition_shares = {condition = share, ...} (missions, optional): the
# simulations of each level split across the conditions by these shares instead of the time
# shares. A study whose fleets fly missions sets its monitor's record mix
# (pcm_phm.scenarios.usage.monitoring_condition_shares): mostly ground runs.
# [feature_selection] oil_temperature_c = [low, high] (missions, optional): each simulation's oil
# temperature drawn uniformly in that band [degC] (its own stream) instead of from its
# condition's (35-55 degC); the other draws are unchanged. The study, whose fleets fly missions,
# sets the monitor's oil window (pcm_phm.studies.envelope_study.VALID_OIL_TEMPERATURE_C, 0-90 degC):
# its records span the climate's cold ground runs and hot days, so the healthy baseline and the
# measurement model must cover every temperature the monitor accepts.
# The time settings of a history are in proportion to the design life (DebrisModel.target_eol_fh,
# 6000 fh): a snapshot every 50 fh is ~120 snapshots a life, as the paper's scale (1200 fh, every
# 10 fh) had; max_fh 2.5 design lives; two steps past the hazard band (each doubled with the
# 3000 -> 6000 fh calibration of 2026-12-20, as they had moved x 2.5 with 1200 -> 3000 fh).
TEST_DEFAULTS: dict[str, Any] = {
    "histories": 50,
    "healthy_histories": 25,
    "step_fh": 50.0,
    "duration_s": 1.0,
    "windows": 2,
    "max_fh": 15000.0,
    "extra_fh_after_hazard": 100.0,
}
DEBRIS_SOURCES = ("closed_form", "simulated")
"""``[testing] debris_source`` (the missions' first step, docs/missions.md): ``"closed_form"``
(default) is Archard's law on the condition table's RMS speeds
(:func:`~pcm_phm.scenarios.debris.captured_debris_rate`); ``"simulated"`` on each unit's own
simulated motion, one 1-s snapshot per condition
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
MISSION_MAX_FH = 30000.0
"""A mission fleet's longest history [h] unless ``max_fh`` is given (5 design lives): its lives
spread further than the conditions fleet's (0.3-3 design lives over 100 units,
``bench/fleet_life.py``), and a unit still flying at ``max_fh`` has no end of life to predict."""
FAULT_DEFAULTS: dict[str, Any] = {
    "step_fh": 50.0,  # the testing database's step
    "duration_s": 1.0,
    "windows": 2,
    "healthy_max_fh": 1500.0,  # a history: 1500 fh (30 snapshots) of a healthy filter
    "onset_fh": 500.0,  # the fault appears after the detector's reference records (docs/faults.md)
}


def _design_values(table: Any) -> Any:
    """A parsed parameter table without its ``source`` strings: what the simulation reads."""
    if isinstance(table, dict):
        return {k: _design_values(v) for k, v in table.items() if k != "source"}
    if isinstance(table, list):
        return [_design_values(v) for v in table]
    return table


def _tables_digest() -> str:
    """Digest of the packaged parameter tables' values and units (``params.toml``, the operating
    conditions, the uncertainty, the missions) and of the registered simulated sensors: a
    database's configuration holds it, so a changed value rebuilds the database, while a reworded
    source or comment does not."""
    h = hashlib.sha256()
    for pkg, name in (
        ("pcm_phm.physics", "params.toml"),
        ("pcm_phm.scenarios", "conditions.toml"),
        ("pcm_phm.scenarios", "uncertainty.toml"),
        ("pcm_phm.scenarios", "missions.toml"),
        ("pcm_phm.scenarios", "debris_sources.toml"),
    ):
        table = tomllib.loads(resources.files(pkg).joinpath(name).read_text(encoding="utf-8"))
        h.update(name.encode())
        h.update(json.dumps(_design_values(table), sort_keys=True).encode())
    extra = simulated_sensors_digest()  # a registered simulated sensor is part of the design
    if extra is not None:
        h.update(extra["digest"].encode())
    return h.hexdigest()[:16]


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
