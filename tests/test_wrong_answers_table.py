"""The table of issue 27: inputs on which a tool that answers with confidence could be wrong.

Each case says what it expects: a refusal (``InputError`` naming the field, exit 2 at the CLI,
nothing written), a flag (a warning on stderr / a ``UserWarning`` and a key in the result's
flags, with the answer still given) or a correct answer. The first cases are the issue's own;
the others are ones a careful user could make. The basic cases of the Monitor (clogged from the
first sample, past the threshold, negative dP, output over an input, one path) are in
tests/test_records_wrong_answers.py.
"""

from __future__ import annotations

import re
import warnings
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import pytest

import pcm_phm
from pcm_phm.cli import main
from pcm_phm.errors import InputError
from pcm_phm.maintenance.fleet import FleetSpec
from pcm_phm.physics.params import default_params, load_params
from pcm_phm.records.readers import PSI_TO_PA

FAIL_PSI = 20.0
FAST = {"particles": 120, "predict_every": 10.0, "baseline_span": 30.0}
PARAMS_TOML = Path(pcm_phm.__file__).parent / "physics" / "params.toml"


def _rising(t_end: float = 300.0, start_psi: float = 1.0, seed: int = 0, dt: float = 0.1):
    """A run whose dP grows exponentially from ``start_psi`` to 25 psi at t = 250 [s]."""
    rng = np.random.default_rng(seed)
    t = np.arange(0.0, t_end, dt)
    dp = start_psi * np.exp(np.log(25.0 / start_psi) * t / 250.0)
    return pd.DataFrame({"t": t, "dp": dp * (1.0 + 0.02 * rng.standard_normal(t.size))})


def _csv(tmp_path: Path, name: str, df: pd.DataFrame) -> Path:
    path = tmp_path / name
    df.to_csv(path, index=False)
    return path


def _train(tmp_path: Path, n: int = 3, time_scale: float = 1.0) -> list[Path]:
    runs = []
    for s in range(n):
        df = _rising(seed=10 + s)
        df["t"] = df["t"] * time_scale
        runs.append(_csv(tmp_path, f"train{s}.csv", df))
    return runs


def _assess(files: Any, failure: float = FAIL_PSI, **kw: Any) -> Any:
    args = {"time_col": "t", "dp_col": "dp", "dp_unit": "psi", **FAST, **kw}
    return pcm_phm.assess(files, failure, **args)


def _params_file(tmp_path: Path, old: str, new: str) -> Path:
    text = PARAMS_TOML.read_text()
    assert old in text, old
    path = tmp_path / "params.toml"
    path.write_text(text.replace(old, new, 1))
    return path


SPEED = 'speed_rad_s = { value = 523.6, unit = "rad/s"'
CRACK = "crack_pressure_pa = { value = "

# --------------------------------------------------------------------------------------------
# Refusals: an InputError naming the field (the CLI turns it into one line and exit 2)
# --------------------------------------------------------------------------------------------
Refusal = Callable[[Path], object]

REFUSALS: list[tuple[str, Refusal, str, str]] = [
    # (case, call, field named, words of the allowed part)
    ("4: --time-unit min for a column headed Time(s) (relabelling without converting)",
     lambda p: pcm_phm.assess(
         _csv(p, "r.csv", _rising().rename(columns={"t": "Time(s)"})), FAIL_PSI,
         time_col="Time(s)", dp_col="dp", dp_unit="psi", time_unit="min", **FAST),
     "time_unit", "the time column 'Time(s)' states"),
    ("4: a failure dP in Pa for psi training runs (they never reach it)",
     lambda p: _assess(_csv(p, "r.csv", _rising()), FAIL_PSI * PSI_TO_PA, train=_train(p)),
     "train", "its highest dP is"),
    ("4: utilisation above 24 fh on every flying day",
     lambda p: FleetSpec(utilisation_fh_per_year=30000.0), "utilisation_fh_per_year", "24 fh"),
    ("5: a parameter in Pa where the table wants rad/s",
     lambda p: load_params(_params_file(p, SPEED, 'speed_rad_s = { value = 523.6, unit = "Pa"')),
     "pump.speed_rad_s.unit", "rad/s or a unit of the same dimension"),
    ("5: a parameter unit nobody knows",
     lambda p: load_params(_params_file(p, SPEED, 'speed_rad_s = { value = 5, unit = "furlong"')),
     "pump.speed_rad_s.unit", "unknown unit"),
    ("5: Hz for rad/s (the 2 pi is not guessed)",
     lambda p: load_params(_params_file(p, SPEED, 'speed_rad_s = { value = 83.3, unit = "Hz"')),
     "pump.speed_rad_s.unit", "same dimension"),
    ("9: simulate a duration whose arrays cannot fit in memory",
     lambda p: pcm_phm.simulate(duration=1e9), "duration", "on this machine"),
    ("time unit that is not a time", lambda p: _assess(_csv(p, "r.csv", _rising()),
     time_unit="cycles"), "time_unit", "a time unit"),
    ("output time unit that is not a time", lambda p: _assess(_csv(p, "r.csv", _rising()),
     out_time_unit="psi"), "out_time_unit", "a time unit"),
    ("failure dP of zero", lambda p: _assess(_csv(p, "r.csv", _rising()), 0.0),
     "failure_dp", "positive"),
    ("failure dP NaN", lambda p: _assess(_csv(p, "r.csv", _rising()), float("nan")),
     "failure_dp", "positive"),
    ("failure dP True", lambda p: _assess(_csv(p, "r.csv", _rising()), True),
     "failure_dp", "positive"),
    ("a pressure unit that is not one", lambda p: _assess(_csv(p, "r.csv", _rising()),
     dp_unit="atm"), "dp_unit", "one of"),
    ("a dP column that is not in the file", lambda p: _assess(_csv(p, "r.csv", _rising()),
     dp_col="dP"), "dp_col", "dp"),
    ("both a dP column and the two pressures", lambda p: _assess(_csv(p, "r.csv", _rising()),
     p_up_col="dp", p_down_col="t"), "dp_col", "not both"),
    ("an upstream pressure without the downstream one",
     lambda p: pcm_phm.assess(_csv(p, "r.csv", _rising()), FAIL_PSI, time_col="t",
                              p_up_col="dp", dp_unit="psi"),
     "p_up_col/p_down_col", "both"),
    ("times that go backwards",
     lambda p: _assess(_csv(p, "r.csv", _rising().iloc[::-1])), "time_col", "increasing"),
    ("a NaN in the dP", lambda p: _assess(_csv(p, "r.csv", _rising().assign(
        dp=lambda d: d["dp"].where(d.index != 50)))), "dp_col", "row 50 is nan"),
    ("a header without data", lambda p: _assess(_csv(p, "r.csv", _rising().iloc[:0])),
     "file", "data rows"),
    ("no run to assess", lambda p: _assess([]), "files", "at least one"),
    ("a run that is a folder", lambda p: _assess([p]), "file", "not a directory"),
    ("a simulated occlusion above 1", lambda p: pcm_phm.simulate(occlusion=1.5),
     "occlusion", "[0, 1]"),
    ("an oil temperature outside the envelope",
     lambda p: pcm_phm.simulate(temperature_c=300.0), "temperature_c", "degC"),
    ("a particle count of 1.5", lambda p: _assess(_csv(p, "r.csv", _rising()), particles=1.5),
     "particles", "integer"),
]  # fmt: skip


@pytest.mark.filterwarnings("ignore::UserWarning")
@pytest.mark.parametrize(
    ("case", "call", "field", "allowed"), REFUSALS, ids=[r[0] for r in REFUSALS]
)
def test_refused_with_the_field_named(
    tmp_path: Path, case: str, call: Refusal, field: str, allowed: str
) -> None:
    with pytest.raises(InputError) as info:
        call(tmp_path)
    assert info.value.field == field, (case, str(info.value))
    assert allowed in str(info.value), (case, str(info.value))


def test_designs_of_different_tables_are_not_combined(tmp_path: Path) -> None:
    """4: a testing database of another design than the feature-selection one: refused at the
    CLI in one line (exit 2) before any detection."""
    import json
    import shutil

    fs, test = tmp_path / "fs", tmp_path / "test"
    assert main(["database", "feature-selection", "--out", str(fs), "--levels", "3",
                 "--per-level", "2", "--workers", "1", "--quiet"]) == 0  # fmt: skip
    assert main(["database", "testing", "--out", str(test), "--histories", "1",
                 "--healthy-histories", "1", "--workers", "1", "--quiet"]) == 0  # fmt: skip
    other = tmp_path / "other"
    shutil.copytree(test, other)
    manifest = json.loads((other / "manifest.json").read_text())
    manifest["config"]["tables"] = "f" * 16  # built from other parameter tables
    (other / "manifest.json").write_text(json.dumps(manifest))
    out = tmp_path / "det.json"
    code = main(["detect", "--fs-db", str(fs), "--test-db", str(other), "--feature", "F_co",
                 "--json", str(out)])  # fmt: skip
    assert code == 2 and not out.exists()
    with pytest.raises(InputError, match="same PCM design") as info:
        pcm_phm.detect(fs, other, "F_co")
    assert info.value.field == "test_db"
    pcm_phm.detect(fs, test, "F_co")  # the same design: answered


# --------------------------------------------------------------------------------------------
# Flags: the answer is given, and a warning says why it may be wrong
# --------------------------------------------------------------------------------------------
def _flag_case(tmp_path: Path, case: str) -> tuple[Any, list[str]]:
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        if case == "failure dP in Pa for psi data":
            res = _assess(_csv(tmp_path, "r.csv", _rising()), FAIL_PSI * PSI_TO_PA)
        elif case == "run in ms, training runs in s":
            run = _rising(seed=3)
            run["t"] = run["t"] * 1000.0
            res = _assess(_csv(tmp_path, "r.csv", run), train=_train(tmp_path))
        elif case == "starts half-clogged":
            res = _assess(_csv(tmp_path, "r.csv", _rising(start_psi=12.0)), train=_train(tmp_path))
        elif case == "negative dP":
            res = _assess(_csv(tmp_path, "r.csv", _rising().assign(dp=lambda d: -d["dp"])))
        else:
            raise AssertionError(case)
    return res, [str(w.message) for w in caught if issubclass(w.category, UserWarning)]


@pytest.mark.parametrize(
    ("case", "flag", "words"),
    [
        ("failure dP in Pa for psi data", "failure_dp_scale", "times the run's clean level"),
        ("run in ms, training runs in s", "time_scale", "same time unit"),
        ("starts half-clogged", "starts_clogged", "not clean when the recording began"),
        ("negative dP", "negative_blocks", ""),
    ],
)
def test_flagged_and_still_answered(tmp_path: Path, case: str, flag: str, words: str) -> None:
    res, messages = _flag_case(tmp_path, case)
    assert res.flags["r"][flag] > 0, res.flags
    assert not words or any(words in m for m in messages), messages
    assert len(res.table) > 0


@pytest.mark.filterwarnings("ignore::UserWarning")
def test_no_scale_flag_on_consistent_runs(tmp_path: Path) -> None:
    """The negative control: a run like its training runs raises none of the scale flags."""
    res = _assess(_csv(tmp_path, "r.csv", _rising(seed=4)), train=_train(tmp_path))
    assert not {"failure_dp_scale", "time_scale", "starts_clogged"} & set(res.flags["r"])
    assert res.flags["r"]["negative_blocks"] == 0


def test_no_scale_flag_on_the_phme20_validation_runs() -> None:
    """Real recordings at their stated units: none of the validation runs is flagged."""
    from pcm_phm.records.assess import AssessConfig, learn_prior
    from pcm_phm.records.checks import scale_flags
    from pcm_phm.records.monitor import baseline_span
    from pcm_phm.records.phme20 import find_data_dir
    from pcm_phm.records.readers import load_phme20

    data = load_phme20(find_data_dir(None))
    config = AssessConfig()
    prior = learn_prior(data.training, data.failure_dp_pa, config)
    train_dt = float(np.median([np.median(np.diff(r.time)) for r in data.training]))
    for run in data.validation:
        span = baseline_span(config, prior.lives, prior.block_dt)
        assert scale_flags(run, data.failure_dp_pa, span, prior, train_dt) == [], run.name


def test_the_cli_prints_each_flag_on_stderr(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    run = _csv(tmp_path, "r.csv", _rising())
    code = main(["assess", str(run), "--time-col", "t", "--dp-col", "dp", "--dp-unit", "psi",
                 "--failure-dp", str(FAIL_PSI * PSI_TO_PA), "--particles", "100",
                 "--out", str(tmp_path / "o.csv")])  # fmt: skip
    assert code == 0
    err = capsys.readouterr().err
    assert "warning: r: the failure dP is" in err and "dp_unit" in err


# --------------------------------------------------------------------------------------------
# Correct answers where a careless tool would give a wrong one
# --------------------------------------------------------------------------------------------
@pytest.mark.filterwarnings("ignore::UserWarning")
def test_time_unit_converts(tmp_path: Path) -> None:
    """4: the same run in s and in min gives the same times and RULs, converted; an output
    unit converts the values, not only the column names."""
    df = _rising(seed=2)
    in_s = _assess(_csv(tmp_path, "s.csv", df)).table
    as_min = _assess(_csv(tmp_path, "s2.csv", df), out_time_unit="min").table
    assert list(as_min.columns)[1] == "time_min" and "rul_median_min" in as_min
    np.testing.assert_allclose(as_min["time_min"], in_s["time_s"] / 60.0, rtol=1e-12)
    np.testing.assert_allclose(as_min["rul_median_min"], in_s["rul_median_s"] / 60.0, rtol=1e-12)
    minutes = df.assign(t=df["t"] / 60.0)
    kw = {**FAST, "predict_every": FAST["predict_every"] / 60, "baseline_span": 0.5}
    in_min = pcm_phm.assess(
        _csv(tmp_path, "m.csv", minutes), FAIL_PSI, time_col="t", dp_col="dp", dp_unit="psi",
        time_unit="minutes", **kw,
    ).table  # fmt: skip
    assert "time_min" in in_min and len(in_min) == len(in_s)
    np.testing.assert_allclose(in_min["time_min"], in_s["time_s"] / 60.0, rtol=1e-9)
    alarm = in_s["alarm"].to_numpy()
    assert (in_min["alarm"].to_numpy() == alarm).all()
    np.testing.assert_allclose(
        in_min["rul_median_min"][alarm], in_s["rul_median_s"][alarm] / 60.0, rtol=1e-6
    )


def test_a_parameter_in_rpm_is_converted_to_rad_s(tmp_path: Path) -> None:
    """5: ``value = 5000, unit = "rpm"`` is 523.599 rad/s, not 5000 rad/s."""
    p = load_params(_params_file(tmp_path, SPEED, 'speed_rad_s = { value = 5000, unit = "rpm"'))
    assert p.pump.speed_rad_s == pytest.approx(5000 * 2 * np.pi / 60, rel=1e-12)
    assert "from rpm" in p.sources["pump.speed_rad_s"]
    text = PARAMS_TOML.read_text()
    value = float(re.search(CRACK + r"([0-9.e+]+)", text).group(1))  # type: ignore[union-attr]
    line = re.search(CRACK + r"[0-9.e+]+, unit = \"Pa\"", text).group(0)  # type: ignore[union-attr]
    bar = load_params(
        _params_file(tmp_path, line, f'{CRACK}{value / 1e5!r}, unit = "bar"')
    ).compensator.crack_pressure_pa
    assert bar == pytest.approx(value, rel=1e-12)
    assert load_params(PARAMS_TOML) == default_params()  # SI units: nothing converted


def test_numpy_scalars_are_numbers() -> None:
    """9: np.float32 / np.int64 are accepted wherever a number is, with the same result."""
    a = pcm_phm.simulate(occlusion=np.float32(0.25), duration=np.float64(0.2), seed=np.int64(3))
    b = pcm_phm.simulate(occlusion=float(np.float32(0.25)), duration=0.2, seed=3)
    np.testing.assert_array_equal(a.sensors["dp_hp_filter_pa"], b.sensors["dp_hp_filter_pa"])
    assert a.seed == 3
    spec = FleetSpec(helicopters=np.int64(3), years=np.float32(2.0))
    assert spec.to_json() == FleetSpec(helicopters=3, years=2.0).to_json()


def test_results_print_short(tmp_path: Path) -> None:
    """9: print(SimulationResult) is one short line, not the arrays."""
    res = pcm_phm.simulate(duration=0.5)
    text = repr(res)
    assert len(text) < 600 and "ndarray(shape=" in text and "\n" not in text
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        ares = _assess(_csv(tmp_path, "r.csv", _rising()))
    assert len(repr(ares)) < 600 and "DataFrame(" in repr(ares)


@pytest.mark.filterwarnings("ignore::UserWarning")
def test_no_inf_or_nan_after_detection_in_an_assess_table(tmp_path: Path) -> None:
    """8: censored RULs are reported at the horizon; after the alarm every RUL is finite."""
    res = _assess(_csv(tmp_path, "r.csv", _rising(t_end=200.0)))
    t = res.table
    num = t.select_dtypes("number").to_numpy(dtype=float)
    assert not np.isinf(num).any()
    after = t[t["alarm"]]
    assert len(after) and after[["rul_median_s", "rul_p05_s", "rul_p95_s"]].notna().all().all()


def test_a_span_too_short_to_wear_filters_out_states_no_saving(quick_study: Path) -> None:
    """7: a fleet flying less than the longest life gets a warning and no stated saving; one
    flying long enough gets its savings."""
    kw = {"helicopters": 5, "policies": "scheduled,condition_based", "seed": 1}
    with pytest.warns(UserWarning, match="less than the longest filter life"):
        short = pcm_phm.run_maintenance(quick_study, years=2.0, **kw)
    assert short.savings and all(
        s["condition_based_p"] is None and s["note"].startswith("not stated") for s in short.savings
    )
    assert short.info["span_warning"]
    longest = max(short.info["lives"][f]["max_fh"] for f in ("development", "evaluation"))
    years = float(np.ceil(longest / 600.0))
    with warnings.catch_warnings():
        warnings.simplefilter("error", UserWarning)
        enough = pcm_phm.run_maintenance(quick_study, years=years, **kw)
    assert enough.info["span_warning"] is None
    assert any(s.get("saving_eur_per_fh") is not None for s in enough.savings)
