"""The store's prior, learnt once at ``fleet init`` from run-to-failure runs.

Training runs come from a testing database (its failing histories: one run each, the records
read as the station reads a testing-format file, :mod:`pcm_phm.station.records`) or from
record files (testing or recording format; one run per history/unit, else per file). A run
whose monitored dP never reaches the failure dP has no end of life and is left out (counted).
The prior is :func:`pcm_phm.records.assess.learn_prior` with the store's block length.
"""

from __future__ import annotations

import json
import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import pyarrow.parquet as pq

from pcm_phm.errors import InputError
from pcm_phm.records.assess import learn_prior
from pcm_phm.records.hi_model import HIPrior
from pcm_phm.records.readers import RecordedRun
from pcm_phm.station.config import StationConfig
from pcm_phm.station.records import read_table, training_runs


def testing_database_settings(path: str | os.PathLike[str]) -> dict[str, Any]:
    """A testing database's rated flow and fluid (its ``manifest.json``), checked as one."""
    folder = Path(path)
    manifest = folder / "manifest.json"
    if not manifest.is_file() or not (folder / "data").is_dir():
        raise InputError("test_db", str(path), "a testing database folder (manifest.json, data/)")
    meta = json.loads(manifest.read_text(encoding="utf-8"))
    if meta.get("kind") != "testing":
        raise InputError("test_db", str(path), f"a testing database, not {meta.get('kind')!r}")
    return {k: meta[k] for k in ("rated_flow_m3s", "fluid") if k in meta}


def collect_runs(
    config: StationConfig,
    test_db: str | os.PathLike[str] | None,
    train: Sequence[str | os.PathLike[str]],
) -> tuple[list[RecordedRun], list[str]]:
    """The training runs of a testing database and of files, and the names left out."""
    runs: list[RecordedRun] = []
    skipped: list[str] = []
    if test_db is not None:
        table = pq.read_table(Path(test_db) / "data")
        r, s = training_runs(table, config, Path(test_db).name)
        runs += r
        skipped += s
    for f in train:
        r, s = training_runs(read_table(Path(f)), config, Path(f).stem)
        runs += r
        skipped += s
    return runs, skipped


def learn_station_prior(
    config: StationConfig,
    test_db: str | os.PathLike[str] | None,
    train: Sequence[str | os.PathLike[str]],
) -> tuple[HIPrior, dict[str, Any]]:
    """The prior and a summary of its training (runs used, left out, lives [fh])."""
    if test_db is None and not train:
        raise InputError("train", [], "run-to-failure runs: a testing database or record files")
    runs, skipped = collect_runs(config, test_db, train)
    if len(runs) < 2:
        raise InputError(
            "train", len(runs),
            f"at least 2 runs whose dP reaches the failure dP ({config.failure_dp_pa:.6g} Pa); "
            f"{len(skipped)} run(s) never reach it",
        )  # fmt: skip
    prior = learn_prior(runs, config.failure_dp_pa, config.assess_config())
    lives = [float(x) for x in prior.lives]
    summary = {
        "runs": [r.name for r in runs], "left_out": skipped, "lives_fh": lives,
        "test_db": None if test_db is None else str(test_db), "files": [str(f) for f in train],
    }  # fmt: skip
    return prior, summary
