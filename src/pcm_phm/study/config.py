"""The study's configuration: defaults, the quick study, the TOML schema, early checks.

:data:`DEFAULT_CONFIG` holds every section and its defaults (where each default was chosen is said
beside it); :data:`QUICK_OVERRIDES` the smoke-test sizes; :func:`load_config` merges a user's TOML
file over them, refusing an unknown section or key with the allowed names, and checks every value
a late stage needs before minutes of database builds (:func:`_check_values`).
"""

from __future__ import annotations

import os
import tomllib
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from pcm_phm.campaigns.plans import MONITORING_POINTS, TEST_DEFAULTS
from pcm_phm.detection.detectors import get_detector
from pcm_phm.errors import InputError, is_integer, is_number
from pcm_phm.features.definitions import get_feature
from pcm_phm.maintenance.fleet import FleetSpec
from pcm_phm.pcm.models import get_model
from pcm_phm.physics.sensor_classes import load_sensor_classes
from pcm_phm.pipeline import PipelineConfig
from pcm_phm.pipeline.config import study_keys
from pcm_phm.registry import load_plugins
from pcm_phm.scenarios.conditions import default_conditions
from pcm_phm.scenarios.missions import default_missions
from pcm_phm.scenarios.usage import monitoring_condition_shares
from pcm_phm.studies.sensor_study import DP_SENSOR, parse_procedure

DEFAULT_CONFIG: dict[str, Any] = {
    "study": {"seed": 0, "features": ["F_co", "F_AS"], "phme20_data": None},
    "feature_selection": {
        "levels": 21,
        "per_level": 200,
        "duration_s": 2.0,
        "windows": 4,
        "hazard_levels": 4,
        # the monitor's oil window (studies.envelope_study.VALID_OIL_TEMPERATURE_C), uniformly: the
        # mission fleets' records span cold ground runs to hot days (docs/missions.md)
        "oil_temperature_c": [0.0, 90.0],
    },  # fmt: skip
    # The development fleet (master seed = study seed + 1). It flies missions (docs/missions.md,
    # pcm_phm.scenarios.usage): each unit its mission mix, pilot and turbulence, its wear from
    # the simulated motion of every phase it flies, climate and warm-up; a monitoring snapshot
    # of the pre-flight ground run every step_fh and of an airborne instant every
    # in_flight_step_fh (a fifth of the steps, which keeps the study in its time budget; chosen
    # for cost, before any result). The time settings scale with the 6000 fh design life
    # (pcm_phm.scenarios.debris.NOMINAL_LIFE_FH): ~120 ground runs a life.
    "testing": {
        "histories": 50,
        "healthy_histories": 25,
        "step_fh": 50.0,
        "duration_s": 1.0,
        "windows": 2,
        "usage": "missions",
        "monitoring_points": ["ground_run", "in_flight"],
        "in_flight_step_fh": 250.0,
    },
    # The evaluation fleet: the [testing] design (step_fh, duration_s, windows) with its own
    # histories and seed. seed None = study seed + EVALUATION_SEED_OFFSET. 60 healthy histories:
    # >= 59, so that 0 false alarms bound the rate by <= 5 % (one-sided 95 % Clopper-Pearson,
    # evaluation.intervals.units_for_upper_bound(0.05)). healthy_max_fh None: healthy histories
    # as long as the development ones (7800 fh); a number shortens them (cheaper, the false-alarm
    # rate is then per healthy_max_fh of service).
    "evaluation": {"seed": None, "histories": 50, "healthy_histories": 60, "healthy_max_fh": None},
    "detection": {"detector": "ninety_ninety"},  # chosen on the development DB (detection.run)
    "prognosis": {"particles": 1000, "method": "first_passage"},  # development DB
    # Maintenance decisions (pcm_phm.maintenance): fleet of the policy comparison;
    # feature None = the first of [study] features. Costs: maintenance/costs.toml. 25 years (an
    # airframe's service life, estimate) at 600 fh a year: 2.5 design lives of 6000 fh each.
    "maintenance": {
        "helicopters": 100,
        "years": 25.0,
        "utilisation_fh_per_year": 600.0,
        "inspection_interval_fh": 100.0,
        "feature": None,
    },
    # Sensor study (pcm_phm.studies.sensor_study): the chain on the development fleet with
    # filter dP sensors of these accuracy classes [fraction of full scale] (at the databases'
    # 0-10 bar range) and these classes of transducer that can be bought
    # (physics/sensor_classes.toml, datasheet terms with sources) at these full scales [Pa]:
    # 0-6 bar covers the hazard zone (60-80 psid at rated flow) with a margin (0-10 bar, the
    # databases', was worse for every class: docs/results.md), read by these procedures
    # (studies.sensor_study.parse_procedure): both monitoring points, with and without a zero
    # trim before each flight, and the trimmed ground run alone. Particles: 300 keep the RA's
    # Monte-Carlo noise (≈ 0.005, development DB) below its 95 % interval. Sizes chosen for cost
    # (24 runs of the chain), before the results of the design table.
    "sensor_study": {
        "accuracies_fs": [0.001],
        "classes": ["hydraulic_0p25", "hydraulic_0p5", "process_dp"],
        "ranges_pa": [6.0e5],
        "procedures": ["all", "all+zero_trim", "ground_run+zero_trim"],
        "particles": 300,
    },
    # Fault study (docs/faults.md, pcm_phm.api.run_fault_study): filter false alarms of healthy filters
    # under faults of the users, pump and sensors, their diagnosis (filter_histories clogging
    # histories of the filter class, training and held-out each; 0 = no diagnosis), into
    # faults/. Off by default: several minutes on top of the study (pcm-phm study --faults).
    "fault_study": {"enabled": False, "histories": 4, "filter_histories": 8},
}
QUICK_OVERRIDES: dict[str, Any] = {
    "feature_selection": {
        "levels": 6,
        "per_level": 12,
        "duration_s": 0.5,
        "windows": 2,
        "hazard_levels": 0,
    },  # fmt: skip
    "testing": {
        "histories": 4,
        "healthy_histories": 3,
        "step_fh": 250.0,
        "duration_s": 0.4,
        "windows": 2,
    },
    "evaluation": {"histories": 4, "healthy_histories": 3},
    # the study's 1000 particles: at 300 one quick history's filter collapsed (degradation std
    # 0.006 at an error of 0.2) once the prior's law moved to the deposit's diameter; 1000 cost
    # the quick study nothing measurable (93 s either way)
    "maintenance": {"helicopters": 20, "years": 5.0},
    "sensor_study": {
        "accuracies_fs": [0.001, 0.01],
        "classes": ["hydraulic_0p5"],
        "ranges_pa": [6.0e5, 1.0e6],
        "procedures": ["all", "ground_run+zero_trim"],
        "particles": 100,
    },
    # the smallest sizes: 1 history per default fault (its fault database ≈ 15 s on 2 cores,
    # 30 s when busy), no diagnosis (its databases of run-to-failure filter histories: > 1 min)
    "fault_study": {"enabled": True, "histories": 1, "filter_histories": 0},
}
EVALUATION_SEED_OFFSET = 7700
"""Default evaluation-fleet master seed = study seed + 7700; the development fleet uses study
seed + 1, so the two never share a seed (an explicit ``[evaluation] seed`` must differ too).
Until the pooled prognosis was frozen the offset was 1000: that fleet (seed 1000) was read for
the published figures of seven studies; seed 2200 was read once for the pooled prognosis; seed
3300 once for the temporal pooling of the reported RUL (``rul_pool``); with the bound on the
median's unexplained steps (``rul_max_step``) seed 4400, and with the calibrated width of the
reported intervals (``rul_spread``) seed 5500, and with the debris sources and the life
calibrated to the replacement interval (a changed world, 2026-12-20) seed 6600, and with the
physics prior's clogging law at the deposit's diameter and the width re-chosen seed 7700, each a
seed no exploration had used. Every evaluation seed and what was read of it: ``docs/results.md``."""
_ALLOWED = {k: set(v) for k, v in DEFAULT_CONFIG.items()}
# testing-database options a study may set beyond its defaults (pcm_phm.campaigns.plans):
# the debris source of a conditions fleet, a mission fleet's climate and longest history
_ALLOWED["testing"] |= {"debris_source", "climate", "max_fh"}
_ALLOWED["feature_selection"] |= {"condition_shares"}  # default: the monitor's (_monitor_shares)
# the chain's settings a study may set beyond its defaults: every PipelineConfig field with a
# study key (pcm_phm.pipeline.config; [prognosis] model), and the plug-ins to import first
for _section, _key in study_keys().values():
    _ALLOWED.setdefault(_section, set()).add(_key)
_ALLOWED["study"] |= {"plugins"}
MISSION_ONLY = ("monitoring_points", "in_flight_step_fh", "climate")
"""[testing] options of a mission fleet: dropped when a study's config sets usage = "conditions"
(the fleet of every study before the missions, one flight condition per hour)."""


def _merge(base: dict[str, Any], over: dict[str, Any]) -> dict[str, Any]:
    out = {k: dict(v) for k, v in base.items()}
    for sec, table in over.items():
        out.setdefault(sec, {}).update(table)
    return out


def load_config(path: str | os.PathLike[str] | None = None, quick: bool = False) -> dict[str, Any]:
    """Study configuration: defaults, then ``--quick`` overrides, then the user's TOML file."""
    cfg = _merge(DEFAULT_CONFIG, QUICK_OVERRIDES) if quick else _merge(DEFAULT_CONFIG, {})
    user: dict[str, Any] = {}
    if path is not None:
        p = Path(path)
        if not p.is_file():
            raise InputError("config", str(path), "an existing TOML file")
        try:
            user = tomllib.loads(p.read_text())
        except tomllib.TOMLDecodeError as exc:
            raise InputError("config", str(path), f"valid TOML ({exc})") from None
        for sec, table in user.items():
            if sec not in _ALLOWED or not isinstance(table, dict):
                raise InputError(f"config.{sec}", "(unknown section)", f"one of {sorted(_ALLOWED)}")
            for key in table:
                if key not in _ALLOWED[sec]:
                    raise InputError(
                        f"config.{sec}.{key}", table[key], f"one of {sorted(_ALLOWED[sec])}"
                    )
        cfg = _merge(cfg, user)
    _load_plugins(cfg)
    if cfg["testing"].get("usage") == "conditions":  # the study before the missions:
        for key in MISSION_ONLY:  # no mission options, the conditions' own oil temperatures
            cfg["testing"].pop(key, None)
        cfg["feature_selection"].pop("oil_temperature_c", None)
    elif cfg["feature_selection"].get("condition_shares") is None:
        cfg["feature_selection"]["condition_shares"] = _monitor_shares(cfg["testing"])
    if not _has_ambient(cfg["testing"]) and "procedures" not in user.get("sensor_study", {}):
        # no flight's ambient to trim at: the default procedures without a zero trim
        scfg = cfg["sensor_study"]
        kept = [p for p in scfg["procedures"] if "+" not in str(p)]
        scfg["procedures"] = [
            p if "conditions" != cfg["testing"].get("usage") else "all" for p in kept
        ]
        scfg["procedures"] = list(dict.fromkeys(scfg["procedures"])) or ["all"]
    _check_values(cfg)
    cfg["quick"] = bool(quick)
    return cfg


def _has_ambient(testing: Mapping[str, Any]) -> bool:
    """Whether a testing fleet's records hold a flight's ambient (a zero trim's temperature): a
    mission fleet with its climate, not a conditions fleet."""
    return testing.get("usage") != "conditions" and testing.get("climate", True) is not False


def _load_plugins(cfg: dict[str, Any]) -> None:
    """Import ``[study] plugins`` (and those of the environment and the installed entry points,
    :func:`pcm_phm.registry.load_plugins`) before any name of the configuration is checked."""
    modules = cfg["study"].get("plugins", [])
    if not isinstance(modules, list) or not all(isinstance(m, str) for m in modules):
        raise InputError("config.study.plugins", modules, "a list of module names")
    load_plugins(modules, field="config.study.plugins")


def _monitor_shares(testing: dict[str, Any]) -> dict[str, float] | None:
    """The feature-selection database's condition mix for a mission fleet's monitor: the share
    of its records each condition has (``pcm_phm.scenarios.usage.monitoring_condition_shares``;
    ground runs every step, in flight every ``in_flight_step_fh``), rounded to 1e-6; None
    (the time shares) if the options are not a mission fleet's valid ones (the testing plan
    then names the error)."""
    points = testing.get("monitoring_points", list(MONITORING_POINTS))
    step, every = testing.get("step_fh", TEST_DEFAULTS["step_fh"]), testing.get("in_flight_step_fh")
    try:
        ratio = 1 if every is None else max(1, round(float(every) / float(step)))
        valid = bool(points) and set(points) <= set(MONITORING_POINTS)
    except (TypeError, ValueError):
        return None
    if not valid:
        return None
    shares = monitoring_condition_shares(
        default_missions(), list(default_conditions()), list(points), ratio
    )
    return {c: round(v, 6) for c, v in shares.items()}


def _check_values(cfg: dict[str, Any]) -> None:
    """Check the values a late stage needs now, before minutes of database builds."""
    get_detector(cfg["detection"]["detector"], field="config.detection.detector")
    feats = cfg["study"]["features"]
    if not isinstance(feats, list) or not feats:
        raise InputError("config.study.features", feats, "a non-empty list of feature names")
    for f in feats:
        get_feature(f)
    n = cfg["prognosis"]["particles"]
    if not is_integer(n) or n < 10:  # the study's own least (the config's is 2)
        raise InputError("config.prognosis.particles", n, "an integer >= 10")
    pcfg = PipelineConfig.from_study(cfg)  # every chain setting the configuration holds
    get_model(pcfg.model, field="config.prognosis.model")
    seed = cfg["study"]["seed"]
    ev = cfg["evaluation"]
    ev_seed = ev["seed"]
    if ev_seed is not None and (not is_integer(ev_seed) or ev_seed < 0):
        raise InputError("config.evaluation.seed", ev_seed, "an integer >= 0")
    if evaluation_seed(cfg) == seed + 1:
        raise InputError(
            "config.evaluation.seed",
            ev_seed,
            f"an integer other than {seed + 1} (the development fleet's seed, study seed + 1)",
        )
    for key in ("histories", "healthy_histories"):
        n = ev[key]
        if not is_integer(n) or n < 0:
            raise InputError(f"config.evaluation.{key}", n, "an integer >= 0")
    if ev["histories"] + ev["healthy_histories"] < 1:
        raise InputError("config.evaluation.histories", ev["histories"], "at least one history")
    scfg = cfg["sensor_study"]
    acc = scfg["accuracies_fs"]
    if not isinstance(acc, list) or any(not is_number(a) or not 0 < a <= 1 for a in acc):
        raise InputError(
            "config.sensor_study.accuracies_fs", acc, "a list of fractions of full scale in (0, 1]"
        )
    names = scfg["classes"]
    known = load_sensor_classes().get(DP_SENSOR, {})
    if not isinstance(names, list) or any(c not in known for c in names):
        raise InputError(
            "config.sensor_study.classes", names, f"a list of classes of {sorted(known)}"
        )
    if not acc and not names:
        raise InputError("config.sensor_study.accuracies_fs", acc, "a class, or classes")
    ranges = scfg["ranges_pa"]
    if not isinstance(ranges, list) or any(not is_number(r) or not r > 0 for r in ranges):
        raise InputError("config.sensor_study.ranges_pa", ranges, "a list of full scales [Pa] > 0")
    procs = scfg["procedures"]
    if not isinstance(procs, list) or not procs:
        raise InputError("config.sensor_study.procedures", procs, "a list of procedures")
    # a conditions fleet has neither monitoring points nor a flight's ambient to trim at, a
    # mission fleet without climate no ambient
    mission = cfg["testing"].get("usage") != "conditions"
    points = set(cfg["testing"].get("monitoring_points", MONITORING_POINTS)) if mission else set()
    trimmable = _has_ambient(cfg["testing"])
    parsed = []
    for proc in procs:
        if not isinstance(proc, str):
            raise InputError("config.sensor_study.procedures", proc, "a procedure (a string)")
        point, trim = parse_procedure(proc, points, field="config.sensor_study.procedures")
        if trim and not trimmable:
            why = "a conditions fleet flies no flights" if not mission else "climate is off"
            raise InputError(
                "config.sensor_study.procedures", proc,
                f"'all' or a monitoring point without '+zero_trim' (no ambient to trim at: {why})",
            )  # fmt: skip
        parsed.append((point, trim))
    if len(set(parsed)) < len(parsed):
        raise InputError("config.sensor_study.procedures", procs, "each procedure once")
    n = scfg["particles"]
    if not is_integer(n) or n < 10:
        raise InputError("config.sensor_study.particles", n, "an integer >= 10")
    fcfg = cfg["fault_study"]
    if not isinstance(fcfg["enabled"], bool):
        raise InputError("config.fault_study.enabled", fcfg["enabled"], "true or false")
    for key, least in (("histories", 1), ("filter_histories", 0)):
        n = fcfg[key]
        if not is_integer(n) or n < least:
            raise InputError(f"config.fault_study.{key}", n, f"an integer >= {least}")
    mcfg = cfg["maintenance"]
    if mcfg["feature"] is not None and mcfg["feature"] not in feats:
        raise InputError(
            "config.maintenance.feature", mcfg["feature"], f"one of [study] features {feats}"
        )

    try:
        FleetSpec(
            helicopters=mcfg["helicopters"], years=mcfg["years"],
            utilisation_fh_per_year=mcfg["utilisation_fh_per_year"],
            inspection_interval_fh=mcfg["inspection_interval_fh"],
        )  # fmt: skip
    except InputError as exc:
        raise InputError(f"config.maintenance.{exc.field}", exc.value, exc.allowed) from None
    h = ev["healthy_max_fh"]
    step = cfg["testing"]["step_fh"]
    step = float(step) if isinstance(step, int | float) and not isinstance(step, bool) else 0.0
    if h is not None and (not is_number(h) or not h >= step):
        raise InputError(
            "config.evaluation.healthy_max_fh", h, f"a number of flight hours >= step_fh ({step})"
        )


def evaluation_seed(cfg: Mapping[str, Any]) -> int:
    """Master seed of the evaluation fleet: ``[evaluation] seed``, else study seed +
    :data:`EVALUATION_SEED_OFFSET`."""
    ev_seed = cfg["evaluation"]["seed"]
    return int(cfg["study"]["seed"]) + EVALUATION_SEED_OFFSET if ev_seed is None else int(ev_seed)
