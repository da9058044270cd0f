"""Fault study of the public API: filter false alarms under faults of the users, pump and sensors."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

from pcm_phm.api._common import PathLike
from pcm_phm.errors import InputError, is_integer

FAULT_FILES = ("faults.json", "false_alarms.png", "confusion.png")


def run_fault_study(
    fs_db: PathLike,
    out_dir: PathLike,
    faults: list[str] | None = None,
    *,
    histories: int = 4,
    features: tuple[str, ...] = ("F_co", "F_AS"),
    seed: int = 0,
    detector: str = "ninety_ninety",
    workers: int | None = None,
    scheduler: str | None = None,
    overwrite: bool = False,
    quiet: bool = True,
    clogging: bool = False,
    particles: int = 300,
    filter_histories: int = 8,
    training_histories: int | None = None,
) -> dict[str, Any]:
    """Build a fault database and report each feature's filter false alarms per fault (issue 11).

    Parameters
    ----------
    fs_db : path
        Feature-selection database folder: the feature model and the detector's healthy baseline.
    out_dir : path
        Output folder: the fault database ``fault-db/`` (resumable), ``faults.json`` and
        ``false_alarms.png``.
    faults : list of str, optional
        ``KIND[:WHERE]:SEVERITY`` (:mod:`pcm_phm.physics.faults`); default every kind of
        :data:`pcm_phm.pcm.fault_study.DEFAULT_FAULT_KINDS` at 50 % and 100 % of its range.
    histories : int, default 4
        Healthy-filter histories per fault (and for the fault-free reference).
    features : tuple of str, default ("F_co", "F_AS")
        Monitored features.
    seed : int, default 0
        Master seed of the fault database.
    detector : str, default "ninety_ninety"
        Detector (:func:`detect`).
    workers : int, optional
        Local worker processes of the database build.
    scheduler : str, optional
        Dask scheduler address of the database builds (instead of ``workers``).
    overwrite : bool, default False
        Replace an earlier ``faults.json`` and figures in ``out_dir``, and fault databases
        there built with another configuration.
    quiet : bool, default True
        No progress bar.
    clogging : bool, default False
        Also build run-to-failure histories with each fault (``fault-db-clogging/``) and report
        the RUL accuracy under each fault and its change against the fault-free histories
        (``ra_under_faults``).
    particles : int, default 300
        Particles of the prognosis with ``clogging``.
    filter_histories : int, default 8
        Fault-free clogging histories of the diagnosis' filter class, in the training and in
        the held-out fleet each (0: no diagnosis, no sensor validation).
    training_histories : int, optional
        Histories per fault of the training fault database (default ``max(3, histories)``: a
        fault mode needs 3 detected histories): other units, operating points and noise (seed
        ``seed + 1``) and other severities, every default kind whatever ``faults`` holds
        (:func:`pcm_phm.pcm.fault_study.training_faults`). The diagnosis is fitted on it and
        scored on the held-out ``fault-db/`` once.

    Returns
    -------
    dict
        The content of ``faults.json``: ``faults`` (per fault and feature: ``false_alarm_rate``,
        ``false_alarm_rate_ci``, ``false_alarm_rate_upper95``, ``n_alarms``, ``n_histories``,
        ``n_alarms_before_onset``; with the diagnosis also ``false_alarm_rate_validated`` and
        its ``_ci``), ``signature_detection`` (per fault: detection by its own residual
        signature, with its interval), ``isolation`` (accuracy with its interval and the
        confusion matrix on the held-out fleet), ``diagnoser``, ``onset_fh``,
        ``histories_per_fault``, ``timings_s``.

    Examples
    --------
    >>> import pcm_phm
    >>> res = pcm_phm.run_fault_study("fs-db", "faults", histories=2)  # doctest: +SKIP
    """
    import time

    import pandas as pd

    from pcm_phm.campaigns.plans import fault_plan
    from pcm_phm.campaigns.runner import build_database, load_records
    from pcm_phm.features import FeatureModel
    from pcm_phm.features.model import with_features
    from pcm_phm.io import json_safe, write_json_atomic
    from pcm_phm.pcm.diagnosis import Diagnoser
    from pcm_phm.pcm.fault_study import (
        default_faults,
        diagnosis_frame,
        false_alarm_table,
        isolation_summary,
        plot_confusion,
        plot_false_alarms,
        signature_table,
        table_to_json,
        training_faults,
    )

    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise InputError("out_dir", str(out), "a folder (this path is a file)")
    old = [out / n for n in FAULT_FILES if (out / n).exists()]
    if old and not overwrite:
        raise InputError(
            "out_dir", str(out), f"a folder without {old[0].name} (overwrite=True replaces it)"
        )
    if not is_integer(filter_histories) or (filter_histories < 0):
        raise InputError("filter_histories", filter_histories, "an integer >= 0")
    n_train = max(3, histories) if training_histories is None else training_histories
    if not is_integer(n_train) or n_train < 1:
        raise InputError("training_histories", training_histories, "an integer >= 1")
    specs = list(faults) if faults else default_faults()
    plan = fault_plan(specs, histories, seed)
    t0 = time.perf_counter()
    fs = load_records(os.fspath(fs_db))
    build_database(
        plan,
        out / "fault-db",
        workers=workers,
        scheduler=scheduler,
        overwrite=overwrite,
        quiet=quiet,
    )
    t_build = time.perf_counter() - t0
    fm = FeatureModel.fit(fs)
    fs_feat, fault_feat = with_features(fs, fm), with_features(load_records(out / "fault-db"), fm)
    onset = float(plan.config["onset_fh"])
    timings: dict[str, float] = {"fault_database": round(t_build, 3)}
    diagnoser, signature, isolation = None, None, None
    if filter_histories:
        t1 = time.perf_counter()
        # Training fleet: other units (seed + 1) and, for the default faults, other severities;
        # the held-out fault-db/ and filter-db/ are read once, for the reported figures.
        train_specs = training_faults(specs)
        builds = {
            "fault-db-training": fault_plan(train_specs, n_train, seed + 1),
            "filter-db-training": fault_plan([], filter_histories, seed + 1, clogging=True),
            "filter-db": fault_plan([], filter_histories, seed, clogging=True),
        }
        for name, p in builds.items():
            build_database(
                p,
                out / name,
                workers=workers,
                scheduler=scheduler,
                overwrite=overwrite,
                quiet=quiet,
            )
        timings["diagnosis_databases"] = round(time.perf_counter() - t1, 3)
        t2 = time.perf_counter()
        diagnoser = Diagnoser.fit(
            fs, [(load_records(out / "fault-db-training"), False),
                 (load_records(out / "filter-db-training"), True)],
        )  # fmt: skip
        filt = with_features(load_records(out / "filter-db"), fm)
        diag = pd.concat(
            [diagnosis_frame(diagnoser, fault_feat, False, onset),
             diagnosis_frame(diagnoser, filt, True, onset)], ignore_index=True,
        )  # fmt: skip
        signature = signature_table(diag)
        isolation = isolation_summary(diag, diagnoser.components)
        fd = diag[diag["fault"] == "clogging"]
        isolation["filter_histories"] = {
            "n": int(len(fd)), "detected": int(fd["detected"].sum()),
            "isolated_filter": int((fd["detected"] & (fd["component"] == "filter")).sum()),
            "untrusted": {f: int(filt.loc[diagnoser.untrusted(filt, f), "history_id"].nunique())
                          for f in features},
        }  # fmt: skip
        timings["diagnosis"] = round(time.perf_counter() - t2, 3)
    t3 = time.perf_counter()
    table = false_alarm_table(fs_feat, fault_feat, features, onset, detector, diagnoser)
    timings["false_alarms"] = round(time.perf_counter() - t3, 3)
    meta: dict[str, Any] = {
        "onset_fh": onset,
        "histories_per_fault": int(plan.config["histories_per_fault"]),
        "history_fh": float(plan.config["healthy_max_fh"]),
        "detector": detector,
        "timings_s": timings,
    }
    if diagnoser is not None:
        meta["diagnoser"] = {**diagnoser.to_json(), "training_histories_per_fault": n_train,
                             "filter_histories": filter_histories,
                             "training_seed": seed + 1}  # fmt: skip
    ra = None
    if clogging:
        from pcm_phm.pcm.fault_study import ra_change_table

        t4 = time.perf_counter()
        cplan = fault_plan(specs, histories, seed, clogging=True)
        build_database(
            cplan,
            out / "fault-db-clogging",
            workers=workers,
            scheduler=scheduler,
            overwrite=overwrite,
            quiet=quiet,
        )
        clog_feat = with_features(load_records(out / "fault-db-clogging"), fm)
        ra = ra_change_table(fs_feat, clog_feat, features, cplan.extra_manifest, particles, seed,
                             detector)  # fmt: skip
        if diagnoser is not None:  # the same chain with sensor validation and checked alarms
            rv = ra_change_table(fs_feat, clog_feat, features, cplan.extra_manifest, particles,
                                 seed, detector, diagnoser)  # fmt: skip
            keep = ["ra_mean", "ra_mean_ci", "ra_change", "coverage_90",
                    "detection_degradation_median"]  # fmt: skip
            rv = rv[["feature", "fault", *keep]].rename(columns={k: f"{k}_validated" for k in keep})
            ra = ra.merge(rv, on=["feature", "fault"], how="left")
        timings["ra_under_faults"] = round(time.perf_counter() - t4, 3)
    payload = json_safe(table_to_json(table, meta, ra, signature, isolation))
    write_json_atomic(out / "faults.json", payload)
    plot_false_alarms(table, out / "false_alarms.png")
    if isolation is not None and isolation["n"]:
        plot_confusion(isolation, out / "confusion.png")
    return dict(payload)
