"""The tutorial (docs/tutorial.md) runs as written and says what it computes; the how-to pages'
snippets (docs/howto/*.md) run.

Every ```python block of the tutorial is executed in order, in one namespace, in a temporary
folder (the page writes its databases into the working folder); the assertions check the page's
claims on the objects its blocks leave behind.
"""

from __future__ import annotations

import re
import subprocess
import sys
import warnings
from pathlib import Path
from typing import Any

import numpy as np
import pytest

TUTORIAL = Path(__file__).resolve().parents[1] / "docs" / "tutorial.md"
BLOCK = re.compile(r"^```python\n(.*?)^```$", re.MULTILINE | re.DOTALL)


def python_blocks(text: str) -> list[str]:
    """The ```python blocks of a Markdown page, in order."""
    return [m.group(1) for m in BLOCK.finditer(text)]


def test_blocks_are_found() -> None:
    blocks = python_blocks(TUTORIAL.read_text(encoding="utf-8"))
    assert len(blocks) >= 6
    assert python_blocks("a\n```python\nx = 1\n```\n```bash\nls\n```\n") == ["x = 1\n"]


@pytest.fixture(scope="module")
def tutorial(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Any]:
    """The namespace the tutorial's blocks leave, run in a fresh folder."""
    folder = tmp_path_factory.mktemp("tutorial")
    namespace: dict[str, Any] = {"__name__": "__tutorial__"}
    with pytest.MonkeyPatch.context() as mp, warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        mp.chdir(folder)
        for i, block in enumerate(python_blocks(TUTORIAL.read_text(encoding="utf-8"))):
            code = compile(block, f"{TUTORIAL.name}[block {i + 1}]", "exec")
            exec(code, namespace)  # the page's own code, as a reader runs it
    namespace["_folder"] = folder
    namespace["_warnings"] = [str(w.message) for w in caught]
    return namespace


def test_snapshot_clogged_filter_has_the_higher_dp(tutorial: dict[str, Any]) -> None:
    clean, clogged = tutorial["clean"], tutorial["clogged"]
    assert len(clean) == len(clogged) == 200  # 0.2 s at 1 kHz
    assert clogged["dp_hp_filter_pa"].mean() > clean["dp_hp_filter_pa"].mean()
    assert 0.0 < tutorial["curve"].phi_crit < 1.0


def test_databases_are_written_and_complete(tutorial: dict[str, Any]) -> None:
    assert tutorial["fs_report"].complete and tutorial["test_report"].complete
    for name in ("fs-db", "test-db"):
        assert (tutorial["_folder"] / name / "manifest.json").is_file()
    assert tutorial["info"]["kind"] == "testing"


def test_feature_rises_with_occlusion(tutorial: dict[str, Any]) -> None:
    by_level = tutorial["by_level"]
    assert len(by_level) == 5 and by_level.is_monotonic_increasing
    ranking = tutorial["ranking"]
    truth = ranking["feature"] == "F_true_flow"
    assert ranking.loc[truth, "rank"].isna().all() and ranking.loc[~truth, "rank"].notna().all()


def test_every_failing_history_detected_before_its_end_of_life(tutorial: dict[str, Any]) -> None:
    per = tutorial["per_history"]
    failing = per[~per["healthy"]]
    assert len(failing) == 3 and failing["alarmed"].all()
    assert (failing["detection_time_fh"] < failing["eol_fh"]).all()
    assert (failing["degradation_at_detection"] < 1.0).all()
    assert not per.loc[per["healthy"], "alarmed"].any()
    assert tutorial["detection"].detection_rate == 1.0


def test_rul_intervals_hold_median_and_mean(tutorial: dict[str, Any]) -> None:
    pred = tutorial["pred"]
    assert len(pred) > 0
    lo, hi = pred["rul_p05_fh"], pred["rul_p95_fh"]
    assert ((lo <= pred["rul_median_fh"]) & (pred["rul_median_fh"] <= hi)).all()
    assert ((lo <= pred["rul_mean_fh"]) & (pred["rul_mean_fh"] <= hi)).all()
    assert 0.0 <= tutorial["m"]["coverage_90"] <= 1.0
    # the page explains the one warning of this size: no covariates in the measurement model
    assert any("fitted without covariates" in w for w in tutorial["_warnings"])


def test_one_distribution(tutorial: dict[str, Any]) -> None:
    rul, p05, p95 = tutorial["rul"], tutorial["p05"], tutorial["p95"]
    assert p05 <= rul.median <= p95 and p05 <= rul.mean <= p95
    assert rul.prob_in(p05, p95) >= 0.85
    samples = tutorial["samples"]
    assert list(samples.columns) == ["time_of_event", "rul", "weight"]
    assert np.isclose(samples["weight"].sum(), 1.0)


def test_online_monitor_interval_holds_the_true_rul(tutorial: dict[str, Any]) -> None:
    monitor, last, true_rul = tutorial["monitor"], tutorial["last"], tutorial["true_rul"]
    assert monitor.detection_time is not None and monitor.detection_time >= 30.0
    assert last["rul_p05"] <= true_rul <= last["rul_p95"]


HOWTO = sorted((TUTORIAL.parent / "howto").glob("*.md"))
RUN_PAGES = """
import os, re, sys, tempfile
block = re.compile(r"^```python\\n(.*?)^```$", re.MULTILINE | re.DOTALL)
for page in sys.argv[1:]:
    os.chdir(tempfile.mkdtemp())
    namespace = {"__name__": "__howto__"}
    for i, code in enumerate(block.findall(open(page, encoding="utf-8").read())):
        exec(compile(code, f"{os.path.basename(page)}[block {i + 1}]", "exec"), namespace)
"""


def test_howto_snippets_run() -> None:
    """The how-to pages' blocks run, page by page in order, in a separate process: they add a
    feature and a detector to the registries, which must not leak into the other tests."""
    assert [p.stem for p in HOWTO] == ["degradation-model", "detector", "feature", "sensor"]
    assert all(python_blocks(p.read_text(encoding="utf-8")) for p in HOWTO)
    done = subprocess.run(
        [sys.executable, "-c", RUN_PAGES, *map(str, HOWTO)],
        capture_output=True, text=True, timeout=600, check=False,
    )  # fmt: skip
    assert done.returncode == 0, done.stderr[-3000:]
