"""The three database designs as plans: :func:`feature_selection_plan`, :func:`testing_plan` and
:func:`fault_plan` (docs/faults.md), each configuration checked and its tasks listed (described in
:mod:`pcm_phm.campaigns.plans`).
"""

from __future__ import annotations

import hashlib
import math
from dataclasses import asdict
from importlib import resources
from typing import Any

import numpy as np

from pcm_phm._version import __version__
from pcm_phm.campaigns.calibration import (
    NOMINAL_RATE_SEED,
    NOMINAL_SNAPSHOTS,
    _mission_wear_coefficient,
    critical_degradation_spread,
)
from pcm_phm.campaigns.debris_rates import simulated_rate_table
from pcm_phm.campaigns.plan_config import (
    DEBRIS_SOURCES,
    FAULT_DEFAULTS,
    FS_DEFAULTS,
    KIND_FAULT,
    KIND_FS,
    KIND_TEST,
    MISSION_MAX_FH,
    MONITORING_POINTS,
    TEST_DEFAULTS,
    USAGES,
    _check_int,
    _check_shares,
    _context,
    _fleet_constants,
    _section_config,
    _tables_digest,
)
from pcm_phm.campaigns.tasks import Plan, Task
from pcm_phm.errors import InputError
from pcm_phm.physics.params import default_params
from pcm_phm.scenarios.conditions import Condition
from pcm_phm.scenarios.debris import calibrate_wear_coefficient
from pcm_phm.scenarios.debris_sources import default_debris_sources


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
    ``condition_shares`` [-]: 5, or fewer so that the floors take at most half the level (at least
    1). The fault diagnosis fits an intercept per condition on the healthy level (the fault study,
    docs/faults.md): a monitor's mix of 5/6 ground runs would leave take-off, hover and manoeuvre
    2-3 simulations of 200."""
    return max(1, min(5, per_level // (2 * n_conditions)))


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
        if "particle_size_rel_std" in cfg:  # the debris sources' own spread replaced it
            raise InputError(
                "config.testing.particle_size_rel_std", cfg["particle_size_rel_std"],
                "nothing: a unit's debris sizes vary by the debris-source table's [spread] "
                "size_rel_std (pcm_phm/scenarios/debris_sources.toml)",
            )  # fmt: skip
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
        "end_of_life": "unit critical occlusion",  # since the missions (earlier: the nominal one)
        "tables": _tables_digest(),
        "package_version": __version__,
        "debris": asdict(debris),
    }
    if usage == "missions":
        full["debris_sources"] = asdict(default_debris_sources())
    if usage == "missions":
        full["missions_table"] = hashlib.sha256(
            resources.files("pcm_phm.scenarios").joinpath("missions.toml").read_bytes()
        ).hexdigest()[:16]
    extra = {**consts, "wear_coefficient": k_wear,
             "critical_degradation": critical_degradation_spread(params, consts["phi_crit"])}  # fmt: skip
    return Plan(KIND_TEST, full, seed, tasks, extra)


def fault_plan(
    faults: list[str],
    histories_per_fault: int = 4,
    seed: int = 0,
    config: dict[str, Any] | None = None,
    clogging: bool = False,
) -> Plan:
    """Plan of a fault database (docs/faults.md): for each fault ``KIND[:WHERE]:SEVERITY`` (and one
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
