"""One set of CLI conventions everywhere: help with defaults and an example, bare commands print
help, "did you mean", ``--json -``, outputs refused without ``--overwrite`` (and a rerun clears
stale files), errors name the flag, a swapped database is named as such, assess's ``--train``."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from pcm_phm.cli import build_parser, main
from pcm_phm.features.synthetic import synthetic_fs_records, synthetic_test_records, write_database


def _run(argv: list[str], capsys: pytest.CaptureFixture[str]) -> tuple[int, str, str]:
    try:
        rc = main(argv)
    except SystemExit as exc:  # argparse's own usage errors and --help
        rc = int(exc.code or 0)
    out, err = capsys.readouterr()
    return rc, out, err


def _leaf_parsers() -> list[argparse.ArgumentParser]:
    found, todo = [], [build_parser()]
    while todo:
        p = todo.pop()
        found.append(p)
        for a in p._actions:
            if isinstance(a, argparse._SubParsersAction):
                todo.extend(dict.fromkeys(a.choices.values()))
    return found


def test_every_help_shows_defaults_and_ends_with_an_example() -> None:
    parsers = _leaf_parsers()
    assert len(parsers) >= 13
    for p in parsers:
        text = p.format_help()
        assert "example" in (p.epilog or ""), p.prog
        assert "``" not in text and ":class:" not in text, p.prog
        for a in p._actions:
            if a.option_strings and a.default not in (None, False, argparse.SUPPRESS):
                if a.help is argparse.SUPPRESS or a.dest == "help":
                    continue
                assert "default" in p._get_formatter()._format_action(a), (p.prog, a.dest)
    validate = next(p for p in parsers if p.prog.endswith("validate"))
    assert "(default: 4000)" in validate.format_help()
    prognose = next(p for p in parsers if p.prog.endswith("prognose"))
    assert "Orchard" in prognose.format_help()  # --method has a help


@pytest.mark.parametrize("argv", [[], ["database"], ["features"]])
def test_bare_commands_print_the_help_and_exit_0(
    argv: list[str], capsys: pytest.CaptureFixture[str]
) -> None:
    rc, out, _ = _run(argv, capsys)
    assert rc == 0 and out.startswith("usage: pcm-phm") and "example" in out


def test_did_you_mean(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    rc, _, err = _run(["simulat"], capsys)
    assert rc == 2 and "did you mean 'simulate'?" in err
    rc, _, err = _run(["prognose", "--method", "orchad"], capsys)
    assert rc == 2 and "did you mean 'orchard'?" in err
    out = tmp_path / "s.parquet"
    argv = ["simulate", "--occlusion", "0.1", "--condition", "hoover", "--out", str(out)]
    rc, _, err = _run(argv, capsys)
    assert rc == 2 and "--condition='hoover'" in err and "did you mean 'hover'?" in err
    assert len(err.strip().splitlines()) == 1 and not out.exists()


def test_simulate_refuses_an_existing_output_and_warns_when_large(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    out = tmp_path / "s.parquet"
    argv = ["simulate", "--occlusion", "0.1", "--duration", "0.02", "--out", str(out)]
    assert _run(argv, capsys)[0] == 0
    rc, _, err = _run(argv, capsys)
    assert rc == 2 and "--out=" in err and "--overwrite" in err
    monkeypatch.setattr("pcm_phm.cli.simulate.LARGE_OUTPUT_BYTES", 1000.0)
    rc, _, err = _run([*argv, "--overwrite"], capsys)
    assert rc == 0 and "warning" in err and "kB" in err and "in seconds" in err


@pytest.fixture(scope="module")
def dbs(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path]:
    root = tmp_path_factory.mktemp("dbs")
    fs = synthetic_fs_records(1, levels=11, per_level=20)
    write_database(root / "fs", fs, "feature-selection", seed=1)
    test = synthetic_test_records(2, histories=2, healthy_histories=1, step_fh=25.0)
    write_database(root / "test", test, "testing", seed=2)
    return root / "fs", root / "test"


def test_swapped_databases_are_named(dbs: tuple[Path, Path], capsys) -> None:  # type: ignore[no-untyped-def]
    fs, test = dbs
    argv = ["detect", "--fs-db", str(test), "--test-db", str(fs), "--feature", "F_co"]
    rc, _, err = _run(argv, capsys)
    assert rc == 2 and err.startswith("pcm-phm detect: error: --fs-db=")
    assert "a feature-selection database, but this is a testing database" in err
    assert "--test-db" in err and "history_id" not in err


def test_json_dash_is_stdout_everywhere(
    dbs: tuple[Path, Path], tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch
) -> None:  # type: ignore[no-untyped-def]
    fs, test = dbs
    monkeypatch.chdir(tmp_path)
    rc, out, err = _run(
        ["detect", "--fs-db", str(fs), "--test-db", str(test), "--feature", "F_co", "--json", "-"],
        capsys,
    )
    assert rc == 0 and not Path("-").exists()
    assert json.loads(out)["feature"] == "F_co" and "false_alarm_rate" in err
    rc, out, _ = _run(
        ["features", "rank", "--fs-db", str(fs), "--test-db", str(test), "--json", "-"], capsys
    )
    assert rc == 0 and {r["feature"] for r in json.loads(out)} >= {"F_co", "F_AS"}
    build = ["database", "feature-selection", "--out", "db", "--levels", "2", "--per-level", "1"]
    config = Path("c.toml")
    config.write_text("[feature_selection]\nduration_s = 0.1\nwindows = 2\nhazard_levels = 0\n")
    assert _run([*build, "--workers", "1", "--quiet", "--config", str(config)], capsys)[0] == 0
    rc, out, _ = _run(["database", "info", "db", "--json", "-"], capsys)
    assert rc == 0 and json.loads(out)["kind"] == "feature-selection"
    rc, out, _ = _run(["database", "info", "db", "--json"], capsys)  # bare --json: stdout too
    assert rc == 0 and json.loads(out)["n_records"] == 4
    rc, _, _ = _run(["database", "info", "db", "--json", "info.json"], capsys)
    assert rc == 0 and json.loads(Path("info.json").read_text())["kind"] == "feature-selection"
    rc, _, err = _run(["database", "info", "db", "--json", "info.json"], capsys)
    assert rc == 2 and "--json='info.json'" in err


def test_prognose_refuses_then_replaces_every_earlier_output(
    dbs: tuple[Path, Path], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    fs, test = dbs
    out = tmp_path / "out"
    argv = ["prognose", "--fs-db", str(fs), "--test-db", str(test), "--feature", "F_co"]
    argv += ["--out", str(out), "--particles", "100"]
    rc, _, err = _run(argv, capsys)
    assert rc == 0 and "prognose F_co" in err and "history" in err  # the progress bar
    figure = out / "figures" / "prognosis.png"
    assert figure.exists()
    (out / "notes.txt").write_text("mine")
    rc, _, err = _run([*argv, "--feature", "F_AS"], capsys)
    assert rc == 2 and "--out=" in err and "--overwrite replaces" in err
    rc, _, err = _run([*argv, "--feature", "F_AS", "--no-figures", "--overwrite"], capsys)
    assert rc == 0
    assert json.loads((out / "metrics.json").read_text())["feature"] == "F_AS"
    assert not figure.exists()  # no stale figure of F_co beside the F_AS metrics
    assert (out / "notes.txt").read_text() == "mine"  # not ours: left alone


def _run_file(path: Path, seed: int) -> str:
    rng = np.random.default_rng(seed)
    t = np.arange(0.0, 250.05, 0.1)
    dp = 7.0 * np.exp(np.log(10.0) / 250.0 * t) * (1 + 0.02 * rng.standard_normal(t.size))
    pd.DataFrame({"t": t, "dp": dp}).to_csv(path, index=False)
    return str(path)


def test_assess_train_placement_units_and_warning(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    a, b, run = (_run_file(tmp_path / f"{n}.csv", i) for i, n in enumerate(("a", "b", "run")))
    out = tmp_path / "o.csv"
    common = ["--time-col", "t", "--dp-col", "dp", "--dp-unit", "PSID", "--failure-dp", "70"]
    common += ["--particles", "150", "--predict-every", "20", "--out", str(out)]
    rc, _, err = _run(["assess", "--train", a, b, run, *common], capsys)
    assert rc == 2 and "--train took every file after it" in err and "run.csv" in err
    assert not out.exists()
    rc, stdout, err = _run(["assess", *common, "--train", a, "--train", b, "--", run], capsys)
    assert rc == 0 and "warning" not in err, err
    df = pd.read_csv(out)
    assert list(df.columns)[:3] == ["run", "time_s", "alarm"] and "rul_median_s" in df
    assert df["rul_capped"].dtype == bool and set(df["run"]) == {"run"}
    assert "run: detected at" in stdout
    rc, _, err = _run(["assess", run, *common, "--time-unit", "min"], capsys)
    assert rc == 2 and "--out=" in err  # exists: refused
    rc, _, err = _run(["assess", run, *common, "--time-unit", "min", "--overwrite"], capsys)
    assert rc == 0 and "warning: no training runs: the prior is weak" in err
    assert "time_min" in pd.read_csv(out).columns
