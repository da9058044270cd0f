"""``pcm-phm database``: argument handling, ``info``, and tiny real builds."""

from __future__ import annotations

import json
import re
from dataclasses import dataclass
from typing import Any

import numpy as np
import pandas as pd
import pytest

from pcm_phm.campaigns.runner import build_database, load_records
from pcm_phm.cli import main


@dataclass(frozen=True)
class _Task:
    index: int
    kind: str
    payload: dict


@dataclass(frozen=True)
class _Plan:
    kind: str = "testing"
    master_seed: int = 11
    config: Any = None
    extra_manifest: Any = None

    @property
    def tasks(self) -> list[_Task]:
        return [_Task(i, self.kind, {}) for i in range(5)]

    def run_task(self, task: _Task) -> pd.DataFrame:
        rng = np.random.default_rng(
            np.random.SeedSequence(self.master_seed, spawn_key=(task.index,))
        )
        return pd.DataFrame({"history_id": task.index, "time_fh": [0.0, 10.0], "x": rng.random(2)})


@dataclass(frozen=True)
class _Failing:
    """The same plan, failing at task 3."""

    inner: _Plan
    kind = "testing"

    def __getattr__(self, name: str) -> Any:
        return getattr(self.inner, name)

    def run_task(self, task: _Task) -> pd.DataFrame:
        if task.index == 3:
            raise RuntimeError("boom")
        return self.inner.run_task(task)


def _toy_db(path) -> None:
    plan = _Plan(config={"histories": 5}, extra_manifest={"phi_crit": 0.42})
    build_database(plan, path, workers=1, chunk_size=2, quiet=True)


def test_info_prints_a_summary(tmp_path, capsys):
    _toy_db(tmp_path / "db")
    assert main(["database", "info", str(tmp_path / "db")]) == 0
    out = capsys.readouterr().out
    assert "testing" in out and "complete" in out and "INCOMPLETE" not in out
    assert re.search(r"^records +10$", out, re.M) and "5 in 3 chunks of 2" in out
    assert re.search(r"^phi_crit +0.42$", out, re.M) and "history_id, time_fh, x" in out


def test_info_says_when_a_database_is_incomplete(tmp_path, capsys):
    plan = _Plan(config={"histories": 5}, extra_manifest={})
    with pytest.raises(RuntimeError, match="task 3"):
        build_database(_Failing(plan), tmp_path / "db", workers=1, chunk_size=2, quiet=True)
    assert main(["database", "info", str(tmp_path / "db")]) == 0
    out = capsys.readouterr().out
    assert "INCOMPLETE" in out and re.search(r"^records +4$", out, re.M)
    assert "(1 done, 1 files" in out


def test_info_json_matches_the_manifest(tmp_path, capsys):
    _toy_db(tmp_path / "db")
    assert main(["database", "info", str(tmp_path / "db"), "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    manifest = json.loads((tmp_path / "db" / "manifest.json").read_text())
    assert {k: info[k] for k in manifest} == manifest
    assert info["chunk_files"] == 3 and info["columns"]["time_fh"] == "double"


def test_info_on_a_folder_that_is_not_a_database_exits_2(tmp_path, capsys):
    assert main(["database", "info", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("pcm-phm database: error: database=") and "\n" not in err


@pytest.mark.parametrize(
    "argv",
    [
        ["database", "feature-selection", "--out", "x", "--workers", "0"],
        [
            "database",
            "feature-selection",
            "--out",
            "x",
            "--workers",
            "2",
            "--scheduler",
            "tcp://h:1",
        ],
        ["database", "testing", "--out", "x", "--histories", "-1"],
        ["database", "testing"],
    ],
)
def test_bad_arguments_exit_2(argv, capsys):
    with pytest.raises(SystemExit) as info:
        main(argv)
    assert info.value.code == 2
    assert "error" in capsys.readouterr().err


def test_a_malformed_config_file_is_an_input_error(tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text("levels = = 3\n")
    argv = ["database", "feature-selection", "--out", str(tmp_path / "db"), "--config", str(bad)]
    assert main([*argv, "--quiet"]) == 2
    assert "config=" in capsys.readouterr().err
    assert not (tmp_path / "db").exists()


def test_tiny_feature_selection_build_resume_refuse_overwrite(tmp_path, capsys):
    out = str(tmp_path / "fs")
    argv = ["database", "feature-selection", "--out", out, "--levels", "3", "--per-level", "2",
            "--hazard-levels", "1"]  # fmt: skip
    assert main([*argv, "--seed", "1", "--workers", "1", "--quiet"]) == 0
    records = load_records(out)
    for column in ("sim_id", "condition", "window", "occlusion", "degradation", "dp_hp_filter_pa"):
        assert column in records.columns
    assert records.sim_id.nunique() == 3 * 2 + 1 * 2  # and one level in the hazard band
    manifest = json.loads((tmp_path / "fs" / "manifest.json").read_text())
    assert manifest["complete"] and manifest["n_records"] == len(records)
    # the same seed on two processes and other chunks: the very same records
    out2 = str(tmp_path / "fs2")
    argv2 = ["database", "feature-selection", "--out", out2, "--levels", "3", "--per-level", "2",
             "--hazard-levels", "1"]  # fmt: skip
    assert main([*argv2, "--seed", "1", "--workers", "2", "--chunk-size", "4", "--quiet"]) == 0
    pd.testing.assert_frame_equal(load_records(out2), records)
    capsys.readouterr()

    assert main([*argv, "--seed", "1", "--workers", "1"]) == 0  # complete: nothing to do
    assert "nothing to do" in capsys.readouterr().err
    assert main([*argv, "--seed", "2", "--workers", "1", "--quiet"]) == 2  # another config
    assert "--overwrite" in capsys.readouterr().err
    assert main([*argv, "--seed", "2", "--workers", "1", "--quiet", "--overwrite"]) == 0
    assert json.loads((tmp_path / "fs" / "manifest.json").read_text())["seed"] == 2


def test_tiny_testing_build_with_a_config_file(tmp_path):
    config = tmp_path / "fast.toml"  # few, short snapshots: the engine is under test, not physics
    config.write_text("[testing]\nstep_fh = 1000.0\nduration_s = 0.2\nwindows = 1\n")
    out = str(tmp_path / "test")
    argv = ["database", "testing", "--out", out, "--histories", "1", "--healthy-histories", "1"]
    assert main([*argv, "--seed", "3", "--workers", "2", "--quiet", "--config", str(config)]) == 0
    records = load_records(out)
    for column in ("history_id", "time_fh", "eol_fh", "rul_fh", "occlusion", "healthy"):
        assert column in records.columns
    assert sorted(records.history_id.unique()) == [0, 1]
    assert records.loc[records.healthy, "eol_fh"].isna().all()
    assert (
        json.loads((tmp_path / "test" / "manifest.json").read_text())["config"]["step_fh"] == 1000.0
    )
