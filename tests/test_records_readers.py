"""Recorded-data readers: unit conversion and one clear error per kind of bad file."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from pcm_phm.cli import main
from pcm_phm.errors import InputError
from pcm_phm.records.readers import (
    PSI_TO_PA,
    ColumnSpec,
    dp_to_pa,
    pa_to_dp,
    read_run,
)


def _table(n: int = 200) -> pd.DataFrame:
    t = np.arange(n) * 0.1
    return pd.DataFrame(
        {
            "t_s": t,
            "dp": 0.5 + 0.01 * t,
            "p_up": 3.0 + 0.01 * t,
            "p_down": 2.5 + 0.0 * t,
            "flow": np.full(n, 10.0),
            "temp": np.full(n, 40.0),
        }
    )


def test_unit_factors_against_definitions() -> None:
    # 1 psi = 0.45359237 kg * 9.80665 m/s^2 / (0.0254 m)^2
    psi = 0.45359237 * 9.80665 / 0.0254**2
    assert dp_to_pa(1.0, "psi") == pytest.approx(psi, rel=1e-12)
    assert dp_to_pa(2.0, "bar") == 2.0e5
    assert dp_to_pa(7.0, "Pa") == 7.0
    assert pa_to_dp(dp_to_pa(3.3, "psi"), "psi") == pytest.approx(3.3)
    assert dp_to_pa(1.0, "kPa") == 1.0e3
    assert dp_to_pa(1.0, "psid") == dp_to_pa(1.0, "psi")  # psi differential
    with pytest.raises(InputError, match="dp_unit"):
        dp_to_pa(1.0, "mmHg")


@pytest.mark.parametrize("unit, factor", [("psi", PSI_TO_PA), ("bar", 1e5), ("pa", 1.0)])
def test_read_csv_and_parquet_convert_to_pa(tmp_path: Path, unit: str, factor: float) -> None:
    df = _table()
    csv = tmp_path / "run.csv"
    pq = tmp_path / "run.parquet"
    df.to_csv(csv, index=False)
    df.to_parquet(pq)
    spec = ColumnSpec(time_col="t_s", dp_col="dp", dp_unit=unit, flow_col="flow")
    for path in (csv, pq):
        run = read_run(path, spec)
        np.testing.assert_allclose(run.dp_pa, df["dp"].to_numpy() * factor, rtol=1e-12)
        np.testing.assert_allclose(run.time, df["t_s"].to_numpy())
    spec2 = ColumnSpec(time_col="t_s", p_up_col="p_up", p_down_col="p_down", dp_unit=unit)
    run2 = read_run(csv, spec2)
    np.testing.assert_allclose(run2.dp_pa, (df["p_up"] - df["p_down"]).to_numpy() * factor)


def _assess(tmp_path: Path, csv: Path, *extra: str, cols: tuple[str, ...] = ()) -> list[str]:
    args = ["assess", str(csv), "--time-col", "t_s", "--dp-unit", "psi", "--failure-dp", "5"]
    args += list(cols or ("--dp-col", "dp"))
    args += ["--out", str(tmp_path / "out.csv"), *extra]
    return args


def _run_bad(tmp_path: Path, capsys: pytest.CaptureFixture[str], args: list[str]) -> str:
    rc = main(args)
    err = capsys.readouterr().err
    assert rc == 2
    assert not (tmp_path / "out.csv").exists()
    assert not list(tmp_path.glob("*.tmp"))
    assert "Traceback" not in err
    return err


def test_missing_file(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    err = _run_bad(tmp_path, capsys, _assess(tmp_path, tmp_path / "nope.csv"))
    assert "nope.csv" in err and "existing" in err


def test_unreadable_file(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    bad = tmp_path / "bad.parquet"
    bad.write_bytes(b"this is not parquet")
    err = _run_bad(tmp_path, capsys, _assess(tmp_path, bad))
    assert "readable" in err


def test_misnamed_column_lists_available(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    csv = tmp_path / "run.csv"
    _table().to_csv(csv, index=False)
    err = _run_bad(tmp_path, capsys, _assess(tmp_path, csv, cols=("--dp-col", "DP_psi")))
    assert "--dp-col='DP_psi'" in err  # the flag as typed
    assert "available columns: t_s, dp, p_up, p_down, flow, temp" in err


def test_nan_names_column_and_row(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    df = _table()
    df.loc[17, "dp"] = np.nan
    csv = tmp_path / "run.csv"
    df.to_csv(csv, index=False)
    err = _run_bad(tmp_path, capsys, _assess(tmp_path, csv))
    assert "--dp-col='dp'" in err and "row 17" in err


@pytest.mark.parametrize("kind, value", [("repeated", None), ("decreasing", -1.0)])
def test_unsorted_or_repeated_times(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], kind: str, value: float | None
) -> None:
    df = _table()
    df.loc[50, "t_s"] = df.loc[49, "t_s"] if value is None else value
    csv = tmp_path / "run.csv"
    df.to_csv(csv, index=False)
    err = _run_bad(tmp_path, capsys, _assess(tmp_path, csv))
    assert f"{kind} time at row 50" in err


def test_non_numeric_column(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    df = _table().astype({"dp": object})
    df.loc[3, "dp"] = "high"
    csv = tmp_path / "run.csv"
    df.to_csv(csv, index=False)
    err = _run_bad(tmp_path, capsys, _assess(tmp_path, csv))
    assert "numeric" in err and "row 3" in err and "'high'" in err


def test_unknown_unit_and_column_combination(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    csv = tmp_path / "run.csv"
    _table().to_csv(csv, index=False)
    args = _assess(tmp_path, csv)
    args[args.index("psi")] = "mmHg"
    err = _run_bad(tmp_path, capsys, args)
    assert "--dp-unit='mmHg'" in err and "'kpa', 'bar', 'psi', 'psid'" in err
    err = _run_bad(tmp_path, capsys, _assess(tmp_path, csv, cols=("--p-up-col", "p_up")))
    assert "--p-down-col" in err
    err = _run_bad(
        tmp_path, capsys, _assess(tmp_path, csv, cols=("--dp-col", "dp", "--p-up-col", "p_up"))
    )
    assert "not both" in err


def test_temperature_out_of_range(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    df = _table()
    df.loc[5, "temp"] = -300.0
    csv = tmp_path / "run.csv"
    df.to_csv(csv, index=False)
    err = _run_bad(tmp_path, capsys, _assess(tmp_path, csv, "--temperature-col", "temp"))
    assert "--temperature-col" in err


def test_train_run_that_never_fails(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    csv = tmp_path / "run.csv"
    _table().to_csv(csv, index=False)
    err = _run_bad(tmp_path, capsys, _assess(tmp_path, csv, "--train", str(csv)))
    assert "run-to-failure" in err
