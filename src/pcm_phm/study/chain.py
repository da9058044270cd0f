"""The study: the whole PHM design chain, end to end, as a declared list of stages.

:data:`STAGES`, in order: feature-selection database -> development testing database -> feature
model and ranking -> the chain's pipelines -> detection and prognosis with each monitored feature
(F_co, F_AS) on the development fleet -> sensor study -> temperature envelope -> the fault study
(optional: ``[fault_study] enabled``, ``pcm-phm study --faults``; docs/faults.md) -> the
**evaluation fleet** (a second testing database of the same design with its own seed, built only
now that every setting is frozen) and the same frozen chain on it -> the filter curve -> real-data
validation (PHME20) -> maintenance decisions (replacement policies compared in cost and risk,
settings chosen on the development fleet) -> metrics and report. Each stage names its inputs, the
configuration sections it reads and its outputs; :mod:`pcm_phm.study.stages` runs them with
timing, resuming and caching.

Two fleets. Every setting of the chain (detector and its options, prognosis priors, tuner bounds,
thresholds, measurement model) is chosen on the development testing database (``test-db``), on
the feature-selection database, or from a cited source — never on the evaluation fleet
(``eval-db``), which is read once per study for the headline figures (``metrics.json`` →
``features``); the development figures sit beside them (``development.features``). Each figure
carries its 95 % interval (:mod:`pcm_phm.evaluation.summary`). The study folder layout is
documented in ``docs/architecture.md``; :func:`run_study` writes it and returns the summary
metrics.
"""

from __future__ import annotations

import hashlib
import os
import platform
import shutil
import sys
import time
from collections.abc import Callable, Mapping, Sequence
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path
from typing import Any

import pandas as pd

from pcm_phm._version import __version__
from pcm_phm.campaigns.plans import feature_selection_plan, testing_plan
from pcm_phm.campaigns.runner import build_database, load_records
from pcm_phm.errors import InputError
from pcm_phm.features import FeatureModel
from pcm_phm.features.model import with_features
from pcm_phm.features.plots import plot_ranking
from pcm_phm.features.ranking import rank_features
from pcm_phm.io import json_safe, write_json_atomic
from pcm_phm.maintenance.fleet import FleetSpec
from pcm_phm.maintenance.run import run_on_study
from pcm_phm.pcm.results import critical_spread
from pcm_phm.physics.plots import plot_filter_curve
from pcm_phm.pipeline import PipelineConfig
from pcm_phm.pipeline.chain import Pipeline
from pcm_phm.records.phme20 import find_data_dir, plot_validation, validate_phme20
from pcm_phm.report import render_report
from pcm_phm.studies.envelope_study import (
    envelope_summary,
    plot_temperature_sweep,
    temperature_sweep,
)
from pcm_phm.studies.fault_study import run_fault_study
from pcm_phm.studies.sensor_study import held_out_check, sensor_study
from pcm_phm.study.config import DEFAULT_CONFIG, evaluation_seed, load_config
from pcm_phm.study.stages import Stage, StageContext, StagesRun, code_digest, run_stages


def _versions() -> dict[str, str]:
    out = {"pcm-phm": __version__, "python": platform.python_version()}
    for pkg in ("numpy", "scipy", "numba", "pandas", "pyarrow", "matplotlib", "distributed"):
        try:
            out[pkg] = version(pkg)
        except PackageNotFoundError:  # pragma: no cover
            out[pkg] = "not installed"
    return out


def _phme20_dir(cfg: Mapping[str, Any]) -> Path | None:
    """The PHME20 data folder: ``[study] phme20_data``, else the default one; None if absent."""
    data_dir = cfg["study"].get("phme20_data")
    if data_dir:
        pdir = Path(data_dir)
    else:
        try:
            pdir = find_data_dir(None)
        except InputError:
            return None
    return pdir if pdir.is_dir() else None


def _maintenance(ctx: StageContext) -> dict[str, Any]:
    """Policies compared on both fleets (:mod:`pcm_phm.maintenance`): ``maintenance.json``, its
    figure; the summary for ``metrics.json`` (selection, savings, the chosen and reference
    policies)."""
    cfg, out, figs = ctx.cfg, ctx.out, ctx.figs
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


def _fault_study(ctx: StageContext) -> dict[str, Any]:
    """Faults of the users, pump and sensors (docs/faults.md) on the study's feature-selection
    database: ``faults/`` (:func:`pcm_phm.studies.fault_study.run_fault_study`), ``faults.json``
    and the figures; the summary for ``metrics.json``. Its databases are built like the study's
    (local ``workers`` or the Dask ``scheduler``); the stage owns ``faults/`` and replaces what
    an earlier configuration left there."""
    cfg, out, figs = ctx.cfg, ctx.out, ctx.figs
    workers, scheduler, quiet = ctx.workers, ctx.scheduler, ctx.quiet
    fcfg = cfg["fault_study"]
    folder = out / FAULT_STUDY_DIRNAME
    payload = run_fault_study(
        out / "fs-db", folder, histories=int(fcfg["histories"]),
        filter_histories=int(fcfg["filter_histories"]), features=tuple(cfg["study"]["features"]),
        seed=int(cfg["study"]["seed"]), detector=str(cfg["detection"]["detector"]),
        workers=workers, scheduler=scheduler, quiet=quiet, overwrite=True,
        model=PipelineConfig.from_study(cfg).model,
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


def _clear_fault_outputs(ctx: StageContext) -> None:
    """The fault stage is off: no ``faults.json`` or figure of an earlier run stays beside this
    run's figures (the databases under ``faults/`` stay, to be reused)."""
    (ctx.out / "faults.json").unlink(missing_ok=True)
    for _, dst in FAULT_FIGURES:
        (ctx.figs / dst).unlink(missing_ok=True)


# --- the stages -------------------------------------------------------------------------------


def plans(cfg: Mapping[str, Any]) -> dict[str, Any]:
    """The three database plans of a configuration (``fs``, ``test``, ``eval``): every value
    checked before anything is written (the testing plans calibrate the fleet's lives: seconds)."""
    seed = int(cfg["study"]["seed"])
    fs_cfg, te_cfg, ev_cfg = cfg["feature_selection"], cfg["testing"], cfg["evaluation"]
    ev_design = {**te_cfg, "healthy_max_fh": ev_cfg["healthy_max_fh"]}
    return {
        "fs": feature_selection_plan(
            fs_cfg["levels"], fs_cfg["per_level"], seed, config={"feature_selection": fs_cfg}
        ),
        "test": testing_plan(
            te_cfg["histories"], te_cfg["healthy_histories"], seed + 1, config={"testing": te_cfg}
        ),
        "eval": testing_plan(
            ev_cfg["histories"], ev_cfg["healthy_histories"], evaluation_seed(cfg),
            config={"testing": ev_design},
        ),
    }  # fmt: skip


def _database(plan: str, folder: str) -> Callable[[StageContext], pd.DataFrame]:
    """A database stage: build (or resume) the plan's database into ``folder``; its records."""

    def build(ctx: StageContext) -> pd.DataFrame:
        build_database(
            ctx.resources["plans"][plan], ctx.out / folder, workers=ctx.workers,
            scheduler=ctx.scheduler, quiet=ctx.quiet, overwrite=ctx.overwrite,
        )  # fmt: skip
        return load_records(ctx.out / folder)

    return build


def _features(ctx: StageContext) -> dict[str, Any]:
    """The feature model (fit on the feature-selection database), both databases' feature tables,
    the ranking (``feature_model.json``, ``ranking.json``, ``figures/ranking.png``)."""
    fs_df, te_df = ctx["feature_selection_database"], ctx["testing_database"]
    fm = FeatureModel.fit(fs_df)
    fm.to_json(ctx.out / "feature_model.json")
    fsf = with_features(fs_df, fm)
    tef = with_features(te_df, fm)
    ranking = rank_features(fsf, tef)
    write_json_atomic(ctx.out / "ranking.json", ranking.to_dict(orient="records"))
    ctx.figs.mkdir(parents=True, exist_ok=True)
    plot_ranking(ranking, ctx.figs / "ranking.png")
    return {"model": fm, "fs": fsf, "test": tef}


def _pipelines(ctx: StageContext) -> dict[str, Any]:
    """One frozen chain per monitored feature (:class:`~pcm_phm.pipeline.chain.Pipeline`), with
    the development fleet's hazard band, critical occlusion and spread."""
    manifest = ctx.resources["plans"]["test"].extra_manifest
    hazard = (float(manifest["hazard_degradation"][0]), float(manifest["hazard_degradation"][1]))
    phi_crit = float(manifest["phi_crit"])
    pcfg = PipelineConfig.from_study(ctx.cfg)
    spread = critical_spread(manifest)
    fs_feat = ctx["features_and_ranking"]["fs"]
    pipes = {
        f: Pipeline(fs_feat, f, hazard, phi_crit, pcfg, spread)
        for f in ctx.cfg["study"]["features"]
    }
    return {
        "pipelines": pipes,
        "hazard": hazard,
        "phi_crit": phi_crit,
        "spread": spread,
        "config": pcfg,
    }


def _fleet(name: str, records_stage: str | None, folder: str) -> Callable[[StageContext], Any]:
    """A fleet stage: the frozen chain (feature model, detector, measurement models, prognosis)
    on the fleet, and the baselines on the same predictions, learnt on the development fleet
    (each of its histories left out of its own training set when the fleet is the development
    one); the summary per feature. Its steps are timed as ``<name>_<step>_<feature>``."""

    def run(ctx: StageContext) -> dict[str, Any]:
        feats = ctx["features_and_ranking"]
        training = feats["test"]
        if records_stage is None:
            records = training
        else:
            records = with_features(ctx[records_stage], feats["model"])
        out = ctx.out / folder
        fig_dir = ctx.figs / folder if folder else ctx.figs
        workers = ctx.workers if ctx.workers is not None else (os.cpu_count() or 1)
        summary: dict[str, Any] = {}
        for feat, pipe in ctx["pipelines"]["pipelines"].items():

            def timed(step: str, fn: Callable[[], Any], feat: str = feat) -> Any:
                return ctx.timed(f"{name}_{step}_{feat}", fn)

            res = pipe.run(
                records, step=timed, workers=workers, training=training,
                leave_one_out=records is training,
            )  # fmt: skip
            res.write(out, fig_dir)
            summary[feat] = res.summary()
        return summary

    return run


def _fleet_outputs(folder: str) -> Callable[[Mapping[str, Any]], tuple[str, ...]]:
    """What a fleet stage writes for each feature (:meth:`FleetResult.write`)."""

    def outputs(cfg: Mapping[str, Any]) -> tuple[str, ...]:
        if folder:
            return (folder, f"figures/{folder}")
        return tuple(
            path
            for f in cfg["study"]["features"]
            for path in (
                f"detection_{f}.json", f"prognosis_{f}", f"figures/detection_{f}.png",
                f"figures/ra_time_{f}.png", f"figures/alpha_lambda_{f}.png",
                f"figures/prognosis_{f}.png",
            )
        )  # fmt: skip

    return outputs


def _sensor_study(ctx: StageContext) -> dict[str, Any]:
    """The chain on the development fleet with filter ΔP sensors of each accuracy class
    (:mod:`pcm_phm.studies.sensor_study`): ``sensor_study.json`` and its figure."""
    scfg, chain = ctx.cfg["sensor_study"], ctx["pipelines"]
    res = sensor_study(
        ctx["feature_selection_database"], ctx["testing_database"], list(ctx.cfg["study"]["features"]),
        chain["hazard"], chain["phi_crit"], accuracies_fs=scfg["accuracies_fs"],
        particles=int(scfg["particles"]), seed=int(ctx.cfg["study"]["seed"]),
        detector=chain["config"].detector, critical_spread=chain["spread"],
        model=chain["config"].model, classes=list(scfg["classes"]),
        ranges_pa=[float(r) for r in scfg["ranges_pa"]], procedures=list(scfg["procedures"]),
        workers=ctx.workers,
    )  # fmt: skip
    payload = json_safe(res.to_json())
    write_json_atomic(ctx.out / "sensor_study.json", payload)
    res.plot(ctx.figs / "sensor_study.png")
    return dict(payload)


def _sensor_held_out(ctx: StageContext) -> dict[str, Any]:
    """Each feature's recommended sensor of the sensor study (chosen on the development fleet),
    run once on the evaluation fleet (:func:`pcm_phm.studies.sensor_study.held_out_check`):
    ``sensor_evaluation.json``."""
    scfg, chain = ctx.cfg["sensor_study"], ctx["pipelines"]
    rows = held_out_check(
        ctx["feature_selection_database"], ctx["evaluation_database"],
        ctx["sensor_study"]["recommendations"], chain["hazard"], chain["phi_crit"],
        particles=int(scfg["particles"]), seed=int(ctx.cfg["study"]["seed"]),
        detector=chain["config"].detector, critical_spread=chain["spread"],
        model=chain["config"].model, workers=ctx.workers,
    )  # fmt: skip
    payload = json_safe({"fleet": "evaluation", "rows": rows})
    write_json_atomic(ctx.out / "sensor_evaluation.json", payload)
    return dict(payload)


def _envelope(ctx: StageContext) -> dict[str, Any]:
    """The features across the oil-temperature envelope (:mod:`pcm_phm.studies.envelope_study`):
    ``temperature_envelope.json`` and its figure."""
    features = list(ctx.cfg["study"]["features"])
    sweep = temperature_sweep(ctx["features_and_ranking"]["model"])
    mms = {f: p.measurement_model for f, p in ctx["pipelines"]["pipelines"].items()}
    payload = json_safe(envelope_summary(sweep, features, mms))
    write_json_atomic(ctx.out / "temperature_envelope.json", payload)
    plot_temperature_sweep(sweep, features, ctx.figs / "features_vs_temperature.png")
    return dict(payload)


def _filter_curve(ctx: StageContext) -> None:
    """The HP filter's ΔP-versus-flow curves (``figures/filter_curve.png``)."""
    ctx.figs.mkdir(parents=True, exist_ok=True)
    plot_filter_curve(ctx.figs / "filter_curve.png")


def _phme20(ctx: StageContext) -> Any:
    """Real-data validation on the PHME20 runs (:mod:`pcm_phm.records.phme20`): ``phme20.json``
    and its figure.

    The quick study (the tests') never reads the held-out validation runs: it scores
    leave-one-condition-out on six training runs (two conditions of each size). The full study
    reads the validation runs only: the leave-one-condition-out search that chose the settings
    is bench/phme20_population_weight.py's (40 s more here)."""
    quick = bool(ctx.cfg.get("quick"))
    pdir = _phme20_dir(ctx.cfg)
    assert pdir is not None  # the stage runs only then (its ``when``)
    workers = ctx.workers if ctx.workers is not None else (os.cpu_count() or 1)
    res = validate_phme20(
        pdir, loco=quick, validation=not quick,
        training_samples=(1, 2, 5, 6, 33, 34) if quick else None, workers=workers,
    )  # fmt: skip
    plot_validation(res, ctx.figs / "phme20.png")
    payload = json_safe(res)
    write_json_atomic(ctx.out / "phme20.json", payload)
    return payload


def _phme20_skipped(ctx: StageContext) -> None:
    """No PHME20 data: no validation, and no ``phme20.json`` or figure of an earlier run stays."""
    ctx.log("[study] PHME20 data not found: real-data validation skipped")
    (ctx.out / "phme20.json").unlink(missing_ok=True)
    (ctx.figs / "phme20.png").unlink(missing_ok=True)


def _phme20_fingerprint(cfg: Mapping[str, Any]) -> Any:
    """The data folder the validation reads, and its files' names and sizes."""
    pdir = _phme20_dir(cfg)
    if pdir is None:
        return None
    files = sorted(
        (p.relative_to(pdir).as_posix(), p.stat().st_size) for p in pdir.rglob("*") if p.is_file()
    )
    return {"folder": str(pdir.resolve()), "files": files}


def _fleet_info(plan: Any, records: int, folder: str) -> dict[str, Any]:
    return {
        "database": folder,
        "seed": int(plan.master_seed),
        "histories": int(plan.config["histories"]),
        "healthy_histories": int(plan.config["healthy_histories"]),
        "healthy_max_fh": plan.config.get("healthy_max_fh"),
        "records": records,
    }


def _report(ctx: StageContext) -> dict[str, Any]:
    """``metrics.json`` (every stage's summary) and ``report.html``."""
    ps = ctx.resources["plans"]
    manifest = ps["test"].extra_manifest
    counts = ctx["record_counts"]
    phme20, faults = ctx["phme20_validation"], ctx["fault_study"]
    summary = json_safe(
        {
            "features": ctx["evaluation_fleet"],
            "development": {"features": ctx["development_fleet"]},
            "fleets": {
                "evaluation": _fleet_info(ps["eval"], counts["evaluation"], "eval-db"),
                "development": _fleet_info(ps["test"], counts["testing"], "test-db"),
            },
            "timings_s": ctx.resources["timings"],
            "config": dict(ctx.cfg),
            "versions": _versions(),
            "database": {
                "phi_crit": manifest["phi_crit"],
                "hazard_phi": manifest["hazard_phi"],
                "fs_records": counts["feature_selection"],
                "testing_records": counts["testing"],
                "evaluation_records": counts["evaluation"],
            },
            **({"phme20": phme20} if phme20 is not None else {}),
            "maintenance": ctx["maintenance"],
            "sensor_study": {**ctx["sensor_study"], "evaluation": ctx["sensor_held_out"]["rows"]},
            "temperature_envelope": ctx["temperature_envelope"],
            **({"fault_study": faults} if faults is not None else {}),
            "quick": ctx.cfg.get("quick", False),
        }
    )
    t0 = time.perf_counter()
    write_json_atomic(ctx.out / "metrics.json", summary)
    render_report(ctx.out)
    summary["timings_s"] = {**summary["timings_s"], "report": round(time.perf_counter() - t0, 3)}
    write_json_atomic(ctx.out / "metrics.json", summary)
    return dict(summary)


def _record_counts(ctx: StageContext) -> dict[str, int]:
    """The number of records of each database (``metrics.json`` → ``database``, ``fleets``)."""
    return {
        "feature_selection": len(ctx["feature_selection_database"]),
        "testing": len(ctx["testing_database"]),
        "evaluation": len(ctx["evaluation_database"]),
    }


_CHAIN = ("study", "detection", "prognosis")
"""The configuration sections of the chain (:meth:`PipelineConfig.from_study`)."""
_FS, _TEST, _EVAL = (
    ("study", "feature_selection"),
    ("study", "testing"),
    ("study", "testing", "evaluation"),
)

STAGES: tuple[Stage, ...] = (
    Stage("feature_selection_database", _database("fs", "fs-db"), config=_FS,
          outputs=("fs-db/manifest.json",), cached=False,
          doc="the feature-selection database (fs-db/)"),
    Stage("testing_database", _database("test", "test-db"), config=_TEST,
          outputs=("test-db/manifest.json",), cached=False,
          doc="the development fleet (test-db/, master seed = study seed + 1)"),
    Stage("features_and_ranking", _features,
          inputs=("feature_selection_database", "testing_database"),
          outputs=("feature_model.json", "ranking.json", "figures/ranking.png"), cached=False,
          doc="feature model, feature tables, ranking"),
    Stage("pipelines", _pipelines, inputs=("features_and_ranking",),
          config=(*_CHAIN, "testing", "feature_selection"), cached=False, timed=False,
          doc="one frozen chain per monitored feature"),
    Stage("development_fleet", _fleet("development", None, "development"),
          inputs=("features_and_ranking", "pipelines"), config=_CHAIN,
          outputs=_fleet_outputs("development"), timed=False,
          doc="the chain and the baselines on the development fleet (development/)"),
    Stage("sensor_study", _sensor_study,
          inputs=("feature_selection_database", "testing_database", "pipelines"),
          config=(*_CHAIN, "sensor_study"),
          outputs=("sensor_study.json", "figures/sensor_study.png"),
          doc="filter ΔP sensor classes on the development fleet"),
    Stage("temperature_envelope", _envelope, inputs=("features_and_ranking", "pipelines"),
          config=("study",),
          outputs=("temperature_envelope.json", "figures/features_vs_temperature.png"),
          doc="the features across the oil-temperature envelope"),
    Stage("fault_study", _fault_study, inputs=("feature_selection_database",),
          config=("study", "detection", "prognosis", "fault_study"),
          outputs=("faults.json", f"figures/{FAULT_FIGURES[0][1]}"),
          when=lambda cfg: bool(cfg["fault_study"]["enabled"]), otherwise=_clear_fault_outputs,
          doc="false alarms and isolation under faults (faults/; optional)"),
    # Every setting is frozen from here on: the evaluation fleet is built and read once.
    Stage("evaluation_database", _database("eval", "eval-db"), config=_EVAL,
          outputs=("eval-db/manifest.json",), cached=False,
          doc="the evaluation fleet (eval-db/, its own seed)"),
    Stage("evaluation_fleet", _fleet("evaluation", "evaluation_database", ""),
          inputs=("features_and_ranking", "pipelines", "evaluation_database"), config=_CHAIN,
          outputs=_fleet_outputs(""), timed=False,
          doc="the frozen chain and the baselines on the evaluation fleet: the headline"),
    Stage("sensor_held_out", _sensor_held_out,
          inputs=("feature_selection_database", "evaluation_database", "pipelines",
                  "sensor_study"),
          config=(*_CHAIN, "sensor_study"), outputs=("sensor_evaluation.json",),
          doc="the sensor study's recommended sensors on the evaluation fleet"),
    Stage("record_counts", _record_counts,
          inputs=("feature_selection_database", "testing_database", "evaluation_database"),
          timed=False, doc="records per database"),
    Stage("filter_curve", _filter_curve, outputs=("figures/filter_curve.png",),
          doc="the HP filter's ΔP-versus-flow curves"),
    Stage("phme20_validation", _phme20, config=("study", "quick"),
          outputs=("phme20.json", "figures/phme20.png"),
          when=lambda cfg: _phme20_dir(cfg) is not None, otherwise=_phme20_skipped,
          fingerprint=_phme20_fingerprint, doc="real-data validation (PHME20)"),
    Stage("maintenance", _maintenance, inputs=("development_fleet", "evaluation_fleet"),
          config=("study", "maintenance"),
          outputs=("maintenance.json", "figures/maintenance_risk_cost.png"),
          doc="replacement policies in cost and risk"),
    Stage("report", _report,
          inputs=("development_fleet", "sensor_study", "temperature_envelope", "fault_study",
                  "evaluation_fleet", "sensor_held_out", "record_counts", "phme20_validation",
                  "maintenance"),
          config=(*DEFAULT_CONFIG, "quick"), outputs=("metrics.json", "report.html"),
          timed=False, doc="metrics.json and report.html"),
)  # fmt: skip
"""The study, in order (:mod:`pcm_phm.study.stages` runs it)."""


def _code_key(cfg: Mapping[str, Any]) -> str:
    """The code the stages' keys hold: the package's, and the files of the configuration's
    plug-in modules (``[study] plugins``; a changed plug-in reruns the stages)."""
    h = hashlib.sha256(code_digest().encode())
    for name in sorted(cfg["study"].get("plugins", [])):
        module = sys.modules.get(name)
        path = getattr(module, "__file__", None)
        h.update(name.encode())
        if path and Path(path).is_file():
            h.update(Path(path).read_bytes())
    return h.hexdigest()


def run_study(
    out_dir: str | os.PathLike[str],
    config: dict[str, Any] | None = None,
    *,
    workers: int | None = None,
    scheduler: str | None = None,
    quiet: bool = False,
    overwrite: bool = False,
    resume: bool = True,
    stages: Sequence[str] | None = None,
    log: Callable[[str], None] = print,
) -> dict[str, Any]:
    """Run the whole chain into ``out_dir``; returns the summary written to ``metrics.json``.

    ``resume``: stages whose record is fresh are resumed (:mod:`pcm_phm.study.stages`);
    ``overwrite`` rebuilds the databases and reruns every stage; ``stages``: run only these
    (and what they need), e.g. ``["sensor_study"]``; the summary is then the report's if it ran,
    else ``{}``."""
    cfg = config if config is not None else load_config()
    resources: dict[str, Any] = {"plans": plans(cfg), "timings": {}}
    out = Path(out_dir)  # created only once the plans are valid
    out.mkdir(parents=True, exist_ok=True)
    (out / "figures").mkdir(exist_ok=True)
    ctx = StageContext(
        out=out, cfg=cfg, workers=workers, scheduler=scheduler, quiet=quiet,
        overwrite=overwrite, log=log, resources=resources, timings=resources["timings"],
    )  # fmt: skip
    code = _code_key(cfg)
    done: StagesRun = run_stages(
        STAGES, ctx, resume=resume and not overwrite, targets=stages, code=code
    )
    report = done.values.get("report")
    return dict(report) if isinstance(report, dict) else {}
