"""No wrong answer said with confidence (issue 27, first cases): a clogged filter never reads
healthy, past the threshold the RUL is 0, a negative dP is flagged, an output never overwrites
a recording, and the API takes one path as one file."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest

import pcm_phm
from pcm_phm.cli import main
from pcm_phm.records.assess import AssessConfig, Monitor
from pcm_phm.records.readers import PSI_TO_PA

FAIL_PSI = 20.0
CFG = AssessConfig(n_particles=200, predict_every=5.0, baseline_span=30.0)


def _rising(t_end: float = 300.0, start_psi: float = 1.0, seed: int = 0) -> pd.DataFrame:
    rng = np.random.default_rng(seed)
    t = np.arange(0.0, t_end, 0.1)
    dp = start_psi * np.exp(np.log(25.0 / start_psi) * t / 250.0)
    dp = dp * (1.0 + 0.02 * rng.standard_normal(t.size))
    return pd.DataFrame({"t": t, "dp": dp})


def _write(df: pd.DataFrame, path: Path) -> Path:
    df.to_csv(path, index=False)
    return path


def _assess(tmp_path: Path, df: pd.DataFrame, train: list[Path] | None = None) -> pd.DataFrame:
    run = _write(df, tmp_path / "run.csv")
    res = pcm_phm.assess(
        [run], FAIL_PSI, time_col="t", dp_col="dp", dp_unit="psi", particles=200,
        predict_every=5.0, baseline_span=30.0, train=train or [],
    )  # fmt: skip
    return res.to_pandas()


@pytest.mark.filterwarnings("ignore::UserWarning")
@pytest.mark.parametrize(
    ("case", "level_psi"),
    [("25 psi against 20", 25.0), ("1e12 Pa", 1e12 / PSI_TO_PA), ("at the threshold", 20.0)],
)
@pytest.mark.parametrize("with_training", [False, True])
def test_a_filter_clogged_from_the_first_sample_is_replace_now(
    tmp_path: Path, case: str, level_psi: float, with_training: bool
) -> None:
    t = np.arange(0.0, 120.0, 0.1)
    df = pd.DataFrame({"t": t, "dp": np.full(t.size, level_psi) * (1 + 1e-3 * np.sin(t))})
    train = []
    if with_training:
        train = [_write(_rising(seed=s), tmp_path / f"train{s}.csv") for s in (1, 2, 3)]
    out = _assess(tmp_path, df, train)
    assert out["alarm"].all(), case
    assert (out["rul_median_s"] == 0.0).all() and (out["rul_p95_s"] == 0.0).all()
    assert (out["replace_before_s"] <= out["time_s"]).all()


def test_past_the_failure_dp_the_rul_is_zero_and_replace_before_is_not_later_than_now() -> None:
    df = _rising()
    mon = Monitor(FAIL_PSI * PSI_TO_PA, config=CFG)
    rows = mon.update(df["t"].to_numpy(), df["dp"].to_numpy() * PSI_TO_PA)
    assert np.isfinite(mon.failed_time)
    first_above = df["t"][df["dp"] >= FAIL_PSI].iloc[0]
    # the first block whose mean reaches it (its samples scatter by 2 %: a few blocks late)
    assert first_above < mon.failed_time <= first_above + 5 * mon.block_dt
    after = rows[rows["time"] >= mon.failed_time]
    assert len(after) > 3 and (after["rul_median"] == 0.0).all() and after["alarm"].all()
    before = rows[(rows["time"] < mon.failed_time) & rows["alarm"]]
    assert (before["rul_median"] > 0.0).all()  # before the crossing: a real prediction


def test_negative_dp_is_flagged_on_stderr_not_read_as_healthy(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    df = _rising()
    df["dp"] = -df["dp"]  # upstream and downstream swapped
    run = _write(df, tmp_path / "swapped.csv")
    code = main(["assess", str(run), "--time-col", "t", "--dp-col", "dp", "--dp-unit", "psi",
                 "--failure-dp", "20", "--particles", "100", "--out", str(tmp_path / "o.csv")])  # fmt: skip
    assert code == 0
    err = capsys.readouterr().err
    assert "below 0 beyond its noise" in err and "swapped" in err
    mon = Monitor(FAIL_PSI * PSI_TO_PA, config=CFG)
    mon.update(df["t"].to_numpy(), df["dp"].to_numpy() * PSI_TO_PA)
    assert mon.flagged["negative_blocks"] > 200
    clean = Monitor(FAIL_PSI * PSI_TO_PA, config=CFG)
    clean.update(df["t"].to_numpy(), -df["dp"].to_numpy() * PSI_TO_PA)
    assert clean.flagged["negative_blocks"] == 0


@pytest.mark.parametrize("which", ["FILE", "--train"])
def test_the_output_never_overwrites_a_recording(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], which: str
) -> None:
    run = _write(_rising(), tmp_path / "run.csv")
    train = _write(_rising(seed=5), tmp_path / "train.csv")
    target = run if which == "FILE" else train
    before = target.read_bytes()
    code = main(["assess", str(run), "--time-col", "t", "--dp-col", "dp", "--dp-unit", "psi",
                 "--failure-dp", "20", "--out", str(target), "--overwrite", "--train",
                 str(train)])  # fmt: skip
    assert code == 2
    assert "--out" in capsys.readouterr().err
    assert target.read_bytes() == before


@pytest.mark.filterwarnings("ignore::UserWarning")
def test_one_path_is_one_file_for_the_api(tmp_path: Path) -> None:
    run = _write(_rising(t_end=150.0), tmp_path / "run.csv")
    kw = {"time_col": "t", "dp_col": "dp", "dp_unit": "psi", "particles": 100}
    one = pcm_phm.assess(str(run), FAIL_PSI, **kw).to_pandas()
    listed = pcm_phm.assess([run], FAIL_PSI, **kw).to_pandas()
    pd.testing.assert_frame_equal(one, listed)
