"""The study: the whole PHM design chain, end to end (the seed's §5-8, issues 6 and 9).

Stages, in order (each timed): feature-selection database -> development testing database ->
feature model and ranking -> detection and prognosis with each monitored feature (F_co, F_AS) on
the development fleet -> sensor study and temperature envelope -> the fault study (issue 11,
optional: ``[fault_study] enabled``, ``pcm-phm study --faults``) -> the **evaluation fleet** (a
second testing database of the same design with its own seed, built only now that every setting
is frozen) and the same frozen chain on it -> metrics -> real-data validation (PHME20) ->
maintenance decisions (issue 12: replacement policies compared in cost and risk, settings chosen
on the development fleet) -> report.

Two fleets (issue 9). Every setting of the chain (detector and its options, prognosis priors,
tuner bounds, thresholds, measurement model) is chosen on the development testing database
(``test-db``), on the feature-selection database, or from a cited source — never on the
evaluation fleet (``eval-db``), which is read once per study for the headline figures
(``metrics.json`` → ``features``); the development figures sit beside them
(``development.features``). Each figure carries its 95 % interval
(:mod:`pcm_phm.evaluation.summary`). The study folder layout is documented in
``docs/architecture.md``; :func:`run_study` writes it and returns the summary metrics.
"""

from __future__ import annotations

import os
import platform
import shutil
import time
import tomllib
from collections.abc import Callable
from functools import partial
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path
from typing import Any

import pandas as pd

from pcm_phm._version import __version__
from pcm_phm.campaigns.plans import (
    MONITORING_POINTS,
    TEST_DEFAULTS,
    feature_selection_plan,
    testing_plan,
)
from pcm_phm.campaigns.runner import build_database, load_records
from pcm_phm.detection.detectors import get_detector
from pcm_phm.errors import InputError, is_integer, is_number
from pcm_phm.features import FeatureModel
from pcm_phm.features.definitions import get_feature
from pcm_phm.features.envelope import envelope_summary, plot_temperature_sweep, temperature_sweep
from pcm_phm.features.model import with_features
from pcm_phm.features.plots import plot_ranking
from pcm_phm.features.ranking import rank_features
from pcm_phm.io import json_safe, write_json_atomic
from pcm_phm.maintenance.fleet import FleetSpec
from pcm_phm.maintenance.run import run_on_study
from pcm_phm.pcm.models import get_model
from pcm_phm.pcm.prognosis import critical_spread
from pcm_phm.physics.plots import plot_filter_curve
from pcm_phm.pipeline import PipelineConfig
from pcm_phm.pipeline.chain import Pipeline
from pcm_phm.pipeline.config import study_keys
from pcm_phm.records.phme20 import find_data_dir, plot_validation, validate_phme20
from pcm_phm.registry import load_plugins
from pcm_phm.report import render_report
from pcm_phm.scenarios.conditions import default_conditions
from pcm_phm.scenarios.missions import default_missions
from pcm_phm.scenarios.usage import monitoring_condition_shares
from pcm_phm.studies.fault_study import run_fault_study
from pcm_phm.studies.sensor_study import sensor_study

DEFAULT_CONFIG: dict[str, Any] = {
    "study": {"seed": 0, "features": ["F_co", "F_AS"], "phme20_data": None},
    "feature_selection": {
        "levels": 21,
        "per_level": 200,
        "duration_s": 2.0,
        "windows": 4,
        "hazard_levels": 4,
        # the monitor's oil window (features.envelope.VALID_OIL_TEMPERATURE_C), uniformly: the
        # mission fleets' records span cold ground runs to hot days (issue 10)
        "oil_temperature_c": [0.0, 90.0],
    },  # fmt: skip
    # The development fleet (master seed = study seed + 1). It flies missions (issue 10,
    # pcm_phm.scenarios.usage): each unit its mission mix, pilot and turbulence, its wear from
    # the simulated motion of every phase it flies, climate and warm-up; a monitoring snapshot
    # of the pre-flight ground run every step_fh and of an airborne instant every
    # in_flight_step_fh (a fifth of the steps, which keeps the study in its time budget; chosen
    # for cost, before any result). The time settings scale with the 3000 fh design life
    # (pcm_phm.scenarios.debris.NOMINAL_LIFE_FH): ~120 ground runs a life.
    "testing": {
        "histories": 50,
        "healthy_histories": 25,
        "step_fh": 25.0,
        "duration_s": 1.0,
        "windows": 2,
        "usage": "missions",
        "monitoring_points": ["ground_run", "in_flight"],
        "in_flight_step_fh": 125.0,
    },
    # The evaluation fleet: the [testing] design (step_fh, duration_s, windows) with its own
    # histories and seed. seed None = study seed + EVALUATION_SEED_OFFSET. 60 healthy histories:
    # >= 59, so that 0 false alarms bound the rate by <= 5 % (one-sided 95 % Clopper-Pearson,
    # evaluation.intervals.units_for_upper_bound(0.05)). healthy_max_fh None: healthy histories
    # as long as the development ones (3900 fh); a number shortens them (cheaper, the false-alarm
    # rate is then per healthy_max_fh of service).
    "evaluation": {"seed": None, "histories": 50, "healthy_histories": 60, "healthy_max_fh": None},
    "detection": {"detector": "ninety_ninety"},  # chosen on the development DB (detection.run)
    "prognosis": {"particles": 1000, "method": "first_passage"},  # development DB
    # Maintenance decisions (issue 12, pcm_phm.maintenance): fleet of the policy comparison;
    # feature None = the first of [study] features. Costs: maintenance/costs.toml. 25 years (an
    # airframe's service life, estimate) at 600 fh a year: five 3000 fh design lives each.
    "maintenance": {
        "helicopters": 100,
        "years": 25.0,
        "utilisation_fh_per_year": 600.0,
        "inspection_interval_fh": 100.0,
        "feature": None,
    },
    # Sensor study (issue 10, pcm_phm.studies.sensor_study): the chain on the development fleet with
    # filter dP sensors of these accuracy classes [fraction of full scale]; particles: 300 keep
    # the RA's Monte-Carlo noise (≈ 0.005, development DB) below its 95 % interval.
    "sensor_study": {"accuracies_fs": [0.001, 0.0025, 0.005, 0.01], "particles": 300},
    # Fault study (issue 11, pcm_phm.api.run_fault_study): filter false alarms of healthy filters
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
        "step_fh": 125.0,
        "duration_s": 0.4,
        "windows": 2,
    },
    "evaluation": {"histories": 4, "healthy_histories": 3},
    "prognosis": {"particles": 300},
    "maintenance": {"helicopters": 20, "years": 5.0},
    "sensor_study": {"accuracies_fs": [0.001, 0.01], "particles": 100},
    # the smallest sizes: 1 history per default fault (its fault database ≈ 15 s on 2 cores,
    # 30 s when busy), no diagnosis (its databases of run-to-failure filter histories: > 1 min)
    "fault_study": {"enabled": True, "histories": 1, "filter_histories": 0},
}
EVALUATION_SEED_OFFSET = 3300
"""Default evaluation-fleet master seed = study seed + 3300; the development fleet uses study
seed + 1, so the two never share a seed (an explicit ``[evaluation] seed`` must differ too).
Until the pooled prognosis was frozen (issue 22) the offset was 1000: that fleet (seed 1000)
was read for the published figures of seven studies; seed 2200 was read once for the pooled
prognosis; with the temporal pooling of the reported RUL (issue 27, ``rul_pool``) the
evaluation fleet got a seed no exploration had used. Every evaluation seed and what was read of
it: ``docs/results.md``."""
_ALLOWED = {k: set(v) for k, v in DEFAULT_CONFIG.items()}
# testing-database options a study may set beyond its defaults (pcm_phm.campaigns.plans):
# the debris source of a conditions fleet, a mission fleet's climate, particle-size spread and
# longest history
_ALLOWED["testing"] |= {"debris_source", "climate", "particle_size_rel_std", "max_fh"}
_ALLOWED["feature_selection"] |= {"condition_shares"}  # default: the monitor's (_monitor_shares)
# the chain's settings a study may set beyond its defaults: every PipelineConfig field with a
# study key (pcm_phm.pipeline.config; [prognosis] model), and the plug-ins to import first
for _section, _key in study_keys().values():
    _ALLOWED.setdefault(_section, set()).add(_key)
_ALLOWED["study"] |= {"plugins"}
MISSION_ONLY = ("monitoring_points", "in_flight_step_fh", "climate", "particle_size_rel_std")
"""[testing] options of a mission fleet: dropped when a study's config sets usage = "conditions"
(the fleet of every study before issue 10's missions, one flight condition per hour)."""


def _merge(base: dict[str, Any], over: dict[str, Any]) -> dict[str, Any]:
    out = {k: dict(v) for k, v in base.items()}
    for sec, table in over.items():
        out.setdefault(sec, {}).update(table)
    return out


def load_config(path: str | os.PathLike[str] | None = None, quick: bool = False) -> dict[str, Any]:
    """Study configuration: defaults, then ``--quick`` overrides, then the user's TOML file."""
    cfg = _merge(DEFAULT_CONFIG, QUICK_OVERRIDES) if quick else _merge(DEFAULT_CONFIG, {})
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
    if cfg["testing"].get("usage") == "conditions":  # the study before issue 10's missions:
        for key in MISSION_ONLY:  # no mission options, the conditions' own oil temperatures
            cfg["testing"].pop(key, None)
        cfg["feature_selection"].pop("oil_temperature_c", None)
    elif cfg["feature_selection"].get("condition_shares") is None:
        cfg["feature_selection"]["condition_shares"] = _monitor_shares(cfg["testing"])
    _check_values(cfg)
    cfg["quick"] = bool(quick)
    return cfg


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


def evaluation_seed(cfg: dict[str, Any]) -> int:
    """Master seed of the evaluation fleet: ``[evaluation] seed``, else study seed +
    :data:`EVALUATION_SEED_OFFSET`."""
    ev_seed = cfg["evaluation"]["seed"]
    return int(cfg["study"]["seed"]) + EVALUATION_SEED_OFFSET if ev_seed is None else int(ev_seed)


def _versions() -> dict[str, str]:
    out = {"pcm-phm": __version__, "python": platform.python_version()}
    for pkg in ("numpy", "scipy", "numba", "pandas", "pyarrow", "matplotlib", "distributed"):
        try:
            out[pkg] = version(pkg)
        except PackageNotFoundError:  # pragma: no cover
            out[pkg] = "not installed"
    return out


def _default_phme20_dir() -> Path | None:
    try:
        return find_data_dir(None)
    except InputError:
        return None


def _maintenance(cfg: dict[str, Any], out: Path, figs: Path) -> dict[str, Any]:
    """Policies compared on both fleets (issue 12): ``maintenance.json``, its figure; the
    summary for ``metrics.json`` (selection, savings, the chosen and reference policies)."""
    mcfg = cfg["maintenance"]
    feature = mcfg["feature"] or cfg["study"]["features"][0]
    spec = FleetSpec(
        helicopters=int(mcfg["helicopters"]), years=float(mcfg["years"]),
        utilisation_fh_per_year=float(mcfg["utilisation_fh_per_year"]),
        inspection_interval_fh=float(mcfg["inspection_interval_fh"]),
        seed=int(cfg["study"]["seed"]),
    )  # fmt: skip
    res = run_on_study(out, feature=feature, spec=spec, ci_seed=int(cfg["study"]["seed"]))
    payload = res.to_json()
    write_json_atomic(out / "maintenance.json", payload)
    res.plot(figs / "maintenance_risk_cost.png")
    keep = [
        r for r in payload["policies"]
        if r["selected"] or r["manual"] or r["parameter"] is None or r["name"] == "weibull_optimal"
    ]  # fmt: skip
    return {
        "feature": feature,
        "selection": payload["selection"],
        "savings": payload["savings"],
        "policies": keep,
        "weibull": payload["weibull"],
    }


FAULT_STUDY_DIRNAME = "faults"
"""The fault study's folder in the study folder: its databases, ``faults.json`` and figures as
:func:`pcm_phm.api.run_fault_study` writes them; the report reads the copies beside the others
(``faults.json``, ``figures/fault_false_alarms.png``, ``figures/fault_confusion.png``)."""
FAULT_FIGURES = (
    ("false_alarms.png", "fault_false_alarms.png"),
    ("confusion.png", "fault_confusion.png"),
)
"""(file of :func:`pcm_phm.api.run_fault_study`, its copy under ``figures/``)."""


def _fault_study(
    cfg: dict[str, Any],
    out: Path,
    figs: Path,
    workers: int | None,
    quiet: bool,
    scheduler: str | None = None,
) -> dict[str, Any]:
    """Faults of the users, pump and sensors (issue 11) on the study's feature-selection database:
    ``faults/`` (:func:`pcm_phm.studies.fault_study.run_fault_study`), ``faults.json`` and the
    figures; the summary for ``metrics.json``. Its databases are built like the study's (local ``workers``
    or the Dask ``scheduler``); the stage owns ``faults/`` and replaces what an earlier
    configuration left there."""
    fcfg = cfg["fault_study"]
    folder = out / FAULT_STUDY_DIRNAME
    payload = run_fault_study(
        out / "fs-db", folder, histories=int(fcfg["histories"]),
        filter_histories=int(fcfg["filter_histories"]), features=tuple(cfg["study"]["features"]),
        seed=int(cfg["study"]["seed"]), detector=str(cfg["detection"]["detector"]),
        workers=workers, scheduler=scheduler, quiet=quiet, overwrite=True,
    )  # fmt: skip
    payload = json_safe(payload)
    write_json_atomic(out / "faults.json", payload)
    with_isolation = isinstance(payload.get("isolation"), dict)
    for src, dst in FAULT_FIGURES:
        made = (folder / src).is_file() and (src != "confusion.png" or with_isolation)
        if made:  # a copy via a temporary name: never a half-written figure under figures/
            tmp = figs / f".{dst}.tmp"
            shutil.copyfile(folder / src, tmp)
            os.replace(tmp, figs / dst)
        else:  # no diagnosis this run: no stale confusion matrix of an earlier one
            (figs / dst).unlink(missing_ok=True)
    iso = payload.get("isolation") if with_isolation else {}
    return {
        "folder": FAULT_STUDY_DIRNAME,
        "file": "faults.json",
        "faults": len(payload.get("faults", {})),
        "histories_per_fault": payload.get("histories_per_fault"),
        "filter_histories": int(fcfg["filter_histories"]),
        "isolation_accuracy": iso.get("accuracy"),
        "isolation_accuracy_ci": iso.get("accuracy_ci"),
        "isolation_n": iso.get("n"),
        "timings_s": payload.get("timings_s"),
    }


def _clear_fault_outputs(out: Path, figs: Path) -> None:
    """The fault stage is off: no ``faults.json`` or figure of an earlier run stays beside this
    run's figures (the databases under ``faults/`` stay, to be reused)."""
    (out / "faults.json").unlink(missing_ok=True)
    for _, dst in FAULT_FIGURES:
        (figs / dst).unlink(missing_ok=True)


def run_study(
    out_dir: str | os.PathLike[str],
    config: dict[str, Any] | None = None,
    *,
    workers: int | None = None,
    scheduler: str | None = None,
    quiet: bool = False,
    overwrite: bool = False,
    log: Callable[[str], None] = print,
) -> dict[str, Any]:
    """Run the whole chain into ``out_dir``; returns the summary written to ``metrics.json``."""
    cfg = config if config is not None else load_config()
    seed = int(cfg["study"]["seed"])
    timings: dict[str, float] = {}

    def stage(name: str) -> Callable[[Callable[[], Any]], Any]:
        def deco(fn: Callable[[], Any]) -> Any:
            log(f"[study] {name} ...")
            t0 = time.perf_counter()
            res = fn()
            timings[name] = round(time.perf_counter() - t0, 3)
            log(f"[study] {name}: {timings[name]:.1f} s")
            return res

        return deco

    fs_cfg, te_cfg, ev_cfg = cfg["feature_selection"], cfg["testing"], cfg["evaluation"]
    fs_plan = feature_selection_plan(
        fs_cfg["levels"], fs_cfg["per_level"], seed, config={"feature_selection": fs_cfg}
    )
    te_plan = testing_plan(
        te_cfg["histories"], te_cfg["healthy_histories"], seed + 1, config={"testing": te_cfg}
    )
    ev_seed = evaluation_seed(cfg)
    ev_design = {**te_cfg, "healthy_max_fh": ev_cfg["healthy_max_fh"]}
    ev_plan = testing_plan(  # planned now (config checked), built once the settings are frozen
        ev_cfg["histories"], ev_cfg["healthy_histories"], ev_seed, config={"testing": ev_design}
    )
    out = Path(out_dir)  # created only once the plans are valid
    out.mkdir(parents=True, exist_ok=True)
    figs = out / "figures"
    figs.mkdir(exist_ok=True)
    dev_out, dev_figs = out / "development", figs / "development"

    def build(plan: Any, folder: str) -> Any:
        return build_database(
            plan,
            out / folder,
            workers=workers,
            scheduler=scheduler,
            quiet=quiet,
            overwrite=overwrite,
        )

    stage("feature_selection_database")(partial(build, fs_plan, "fs-db"))
    stage("testing_database")(partial(build, te_plan, "test-db"))

    fs_df = load_records(out / "fs-db")
    te_df = load_records(out / "test-db")
    manifest = te_plan.extra_manifest
    hazard = (float(manifest["hazard_degradation"][0]), float(manifest["hazard_degradation"][1]))
    phi_crit = float(manifest["phi_crit"])

    @stage("features_and_ranking")
    def _feat() -> tuple[Any, pd.DataFrame, pd.DataFrame, pd.DataFrame]:
        fm = FeatureModel.fit(fs_df)
        fm.to_json(out / "feature_model.json")
        fsf = with_features(fs_df, fm)
        tef = with_features(te_df, fm)
        ranking = rank_features(fsf, tef)
        write_json_atomic(out / "ranking.json", ranking.to_dict(orient="records"))
        plot_ranking(ranking, figs / "ranking.png")
        return fm, fsf, tef, ranking

    fm, fs_feat, te_feat, _ranking = _feat
    features = list(cfg["study"]["features"])
    pcfg = PipelineConfig.from_study(cfg)

    spread = critical_spread(manifest)
    pipelines = {f: Pipeline(fs_feat, f, hazard, phi_crit, pcfg, spread) for f in features}
    local_workers = workers if workers is not None else (os.cpu_count() or 1)  # the prognosis'

    def fleet(name: str, records: pd.DataFrame, folder: Path, fig_dir: Path) -> dict[str, Any]:
        """The frozen chain (feature model, detector, measurement models, prognosis) on a fleet,
        and the baselines on the same predictions, learnt on the development fleet (each of its
        histories left out of its own training set when the fleet is the development one)."""
        summary: dict[str, Any] = {}
        for feat, pipe in pipelines.items():

            def timed(step: str, fn: Callable[[], Any], feat: str = feat) -> Any:
                return stage(f"{name}_{step}_{feat}")(fn)

            res = pipe.run(
                records, step=timed, workers=local_workers, training=te_feat,
                leave_one_out=records is te_feat,
            )  # fmt: skip
            res.write(folder, fig_dir)
            summary[feat] = res.summary()
        return summary

    dev_summary = fleet("development", te_feat, dev_out, dev_figs)

    @stage("sensor_study")
    def _sensors() -> dict[str, Any]:
        scfg = cfg["sensor_study"]
        res = sensor_study(
            fs_df, te_df, features, hazard, phi_crit, accuracies_fs=scfg["accuracies_fs"],
            particles=int(scfg["particles"]), seed=seed, detector=pcfg.detector,
            critical_spread=spread, model=pcfg.model,
        )  # fmt: skip
        payload = json_safe(res.to_json())
        write_json_atomic(out / "sensor_study.json", payload)
        res.plot(figs / "sensor_study.png")
        return dict(payload)

    sensors = _sensors

    @stage("temperature_envelope")
    def _envelope() -> dict[str, Any]:
        sweep = temperature_sweep(fm)
        mms = {f: p.measurement_model for f, p in pipelines.items()}
        payload = json_safe(envelope_summary(sweep, features, mms))
        write_json_atomic(out / "temperature_envelope.json", payload)
        plot_temperature_sweep(sweep, features, figs / "features_vs_temperature.png")
        return dict(payload)

    envelope = _envelope

    faults: dict[str, Any] | None = None
    if cfg["fault_study"]["enabled"]:

        @stage("fault_study")
        def _faults() -> dict[str, Any]:
            return _fault_study(cfg, out, figs, workers, quiet, scheduler)

        faults = _faults
    else:
        _clear_fault_outputs(out, figs)

    # Every setting is frozen from here on: the evaluation fleet is built and read once.
    stage("evaluation_database")(partial(build, ev_plan, "eval-db"))
    ev_df = load_records(out / "eval-db")
    ev_feat = with_features(ev_df, fm)
    features_summary = fleet("evaluation", ev_feat, out, figs)

    @stage("filter_curve")
    def _fc() -> None:
        plot_filter_curve(figs / "filter_curve.png")

    phme20: dict[str, Any] | None = None
    data_dir = cfg["study"].get("phme20_data")
    pdir = Path(data_dir) if data_dir else _default_phme20_dir()
    if pdir is not None and pdir.is_dir():

        @stage("phme20_validation")
        def _ph() -> Any:
            # the quick study (the tests') never reads the held-out validation runs: it scores
            # leave-one-condition-out on six training runs (two conditions of each size). The
            # full study reads the validation runs only: the leave-one-condition-out search
            # that chose the settings is bench/phme20_population_weight.py's (40 s more here)
            quick = bool(cfg.get("quick"))
            res = validate_phme20(
                pdir,
                loco=quick,
                validation=not quick,
                training_samples=(1, 2, 5, 6, 33, 34) if quick else None,
                workers=local_workers,
            )
            plot_validation(res, figs / "phme20.png")
            return res

        phme20 = json_safe(_ph)
        write_json_atomic(out / "phme20.json", phme20)
    else:
        log("[study] PHME20 data not found: real-data validation skipped")

    @stage("maintenance")
    def _maint() -> dict[str, Any]:
        return _maintenance(cfg, out, figs)

    maintenance = _maint

    def fleet_info(folder: str, plan: Any, records: pd.DataFrame) -> dict[str, Any]:
        return {
            "database": folder,
            "seed": int(plan.master_seed),
            "histories": int(plan.config["histories"]),
            "healthy_histories": int(plan.config["healthy_histories"]),
            "healthy_max_fh": plan.config.get("healthy_max_fh"),
            "records": len(records),
        }

    summary = json_safe(
        {
            "features": features_summary,
            "development": {"features": dev_summary},
            "fleets": {
                "evaluation": fleet_info("eval-db", ev_plan, ev_df),
                "development": fleet_info("test-db", te_plan, te_df),
            },
            "timings_s": timings,
            "config": cfg,
            "versions": _versions(),
            "database": {
                "phi_crit": manifest["phi_crit"],
                "hazard_phi": manifest["hazard_phi"],
                "fs_records": len(fs_df),
                "testing_records": len(te_df),
                "evaluation_records": len(ev_df),
            },
            **({"phme20": phme20} if phme20 is not None else {}),
            "maintenance": maintenance,
            "sensor_study": sensors,
            "temperature_envelope": envelope,
            **({"fault_study": faults} if faults is not None else {}),
            "quick": cfg.get("quick", False),
        }
    )
    t0 = time.perf_counter()
    write_json_atomic(out / "metrics.json", summary)
    render_report(out)
    timings["report"] = round(time.perf_counter() - t0, 3)
    summary["timings_s"] = timings
    write_json_atomic(out / "metrics.json", summary)
    return summary
