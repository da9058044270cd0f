"""pcm_phm.maintenance.run on a hand-made study folder: a few lives with a perfect prognosis, a
small fleet. Costs add up to the cost table, every policy flies the same hours, the settings
chosen on development are the cheapest there, the savings are differences of the table's rows,
and bad input raises InputError naming the parameter."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import pytest

from pcm_phm.errors import InputError
from pcm_phm.maintenance.costs import load_costs
from pcm_phm.maintenance.fleet import (
    SUMS,
    FleetLives,
    FleetOutcome,
    FleetSpec,
    draw_histories,
    load_lives,
    simulate_fleet,
)
from pcm_phm.maintenance.policies import weibull_optimal_interval
from pcm_phm.maintenance.run import (
    CONSERVATIVE_FACTORS,
    MANUAL_INTERVAL_FH,
    METRICS,
    MaintenanceResult,
    bootstrap_counts,
    build_policies,
    fly,
    run_on_study,
    score,
    study_paths,
)
from pcm_phm.pcm.results import EOL_HORIZONS_FH, eol_probability_column
from pcm_phm.scenarios.debris import INTERVAL_FH

COSTS = load_costs()
# 600 fh/year over 300 days: a check every 2 fh, an inspection every 100 fh; 1200 fh each
SPEC = FleetSpec(helicopters=4, years=2.0)
STEP_FH = 25.0
DEV_LIVES = (310.0, 420.0, 505.0, 610.0, 730.0, 880.0)
EVAL_LIVES = (350.0, 460.0, 540.0, 650.0, 800.0)
INTERVALS = (200.0, 400.0, 600.0)
P_VALUES = (0.01, 0.1, 0.5)
N_BOOT = 200


def _write_fleet(root: Path, db: str, pred: Path, lives: tuple[float, ...]) -> None:
    """A testing database (records every 25 fh, one healthy history last) and a perfect
    prognosis from half-life on: P(RUL <= h) = 1 when the true RUL is within h."""
    records, preds = [], []
    for hid, eol in enumerate((*lives, np.nan)):
        healthy = not np.isfinite(eol)
        end = 1000.0 if healthy else eol
        for t in np.arange(0.0, end, STEP_FH):
            records.append({"history_id": hid, "healthy": healthy, "eol_fh": eol, "time_fh": t})
            if not healthy and t >= STEP_FH * np.floor(0.5 * eol / STEP_FH):
                row = {"history_id": hid, "time_fh": t}
                row.update(
                    {eol_probability_column(h): float(eol - t <= h) for h in EOL_HORIZONS_FH}
                )
                preds.append(row)
    (root / db / "data").mkdir(parents=True)
    pd.DataFrame(records).to_parquet(root / db / "data" / "part-0.parquet", index=False)
    pred.parent.mkdir(parents=True)
    pd.DataFrame(preds).to_parquet(pred, index=False)


@pytest.fixture(scope="module")
def study(tmp_path_factory: pytest.TempPathFactory) -> Path:
    root = tmp_path_factory.mktemp("maintenance") / "study"
    _write_fleet(
        root, "test-db", root / "development/prognosis_F_co/predictions.parquet", DEV_LIVES
    )
    _write_fleet(root, "eval-db", root / "prognosis_F_co/predictions.parquet", EVAL_LIVES)
    return root


def _run(study: Path, **kw: Any) -> MaintenanceResult:
    args = dict(spec=SPEC, intervals_fh=INTERVALS, p_values=P_VALUES, n_boot=N_BOOT, ci_seed=1)
    return run_on_study(study, **{**args, **kw})


@pytest.fixture(scope="module")
def result(study: Path) -> MaintenanceResult:
    return _run(study)


# --------------------------------------------------------------------------------------------
# The pieces
# --------------------------------------------------------------------------------------------


def test_bootstrap_counts_resample_the_units() -> None:
    c = bootstrap_counts(5, 300, seed=3)
    assert c.shape == (300, 5)
    assert np.all(c.sum(axis=1) == 5) and np.all(c == np.round(c)) and c.min() >= 0
    assert np.array_equal(c, bootstrap_counts(5, 300, seed=3))
    assert not np.array_equal(c, bootstrap_counts(5, 300, seed=4))
    # stream SeedSequence([seed, 12]): the counts of the draws of that generator
    idx = np.random.default_rng(np.random.SeedSequence([3, 12])).integers(0, 5, size=(300, 5))
    assert np.array_equal(c, np.stack([np.bincount(r, minlength=5) for r in idx]))


def _outcome() -> FleetOutcome:
    """History 0: 1000 fh, two planned removals at inspections; history 1: 500 fh, one in-flight
    event and its unscheduled removal (2 fh past the end of life)."""
    failure = COSTS.failure_eur()
    per = {
        "fh": (1000.0, 500.0), "cost_eur": (900.0, failure), "in_flight_events": (0.0, 1.0),
        "unscheduled_removals": (0.0, 1.0), "planned_removals": (2.0, 0.0),
        "downtime_h": (0.0, 4.0), "life_used_fh": (800.0, 500.0),
        "life_available_fh": (1000.0, 500.0), "fh_beyond_eol": (0.0, 2.0),
    }  # fmt: skip
    return FleetOutcome("scheduled", 400.0, np.array([per[k] for k in SUMS]), 600.0)


def test_score_point_figures_and_intervals_by_hand() -> None:
    o = _outcome()
    row = score(o, np.ones((4, 2)))  # every resample is the fleet itself
    assert (row["name"], row["parameter"]) == ("scheduled", 400.0)
    assert row["cost_per_fh"] == pytest.approx((900.0 + COSTS.failure_eur()) / 1500.0)
    assert row["life_used_fraction"] == pytest.approx(1300.0 / 1500.0)
    assert row["in_flight_events_per_1e5_fh"] == pytest.approx(1e5 / 1500.0)
    assert row["fh_beyond_eol_per_1e5_fh"] == pytest.approx(2e5 / 1500.0)
    assert row["availability"] == pytest.approx(1 - 4.0 / (1500.0 / 600.0 * 8760.0))
    for k in METRICS:
        assert row[f"{k}_ci"] == pytest.approx([row[k], row[k]]), k
    # two resamples, each history twice: the 2.5 / 97.5 % quantiles of the two figures
    row = score(o, np.array([[2.0, 0.0], [0.0, 2.0]]))
    lo, hi = 0.9, COSTS.failure_eur() / 500.0
    assert row["cost_per_fh_ci"] == pytest.approx([lo + 0.025 * (hi - lo), lo + 0.975 * (hi - lo)])
    assert row["life_used_fraction_ci"] == pytest.approx([0.805, 0.995])


def test_score_reports_an_undefined_figure_as_none() -> None:
    sums = np.zeros((len(SUMS), 2))
    sums[SUMS.index("fh")] = 100.0  # flown, never removed: no life used out of none available
    row = score(FleetOutcome("indicator", None, sums, 600.0), np.ones((3, 2)))
    assert row["life_used_fraction"] is None and row["life_used_fraction_ci"] is None
    assert row["cost_per_fh"] == 0.0 and row["availability"] == 1.0


def _lives(study: Path) -> FleetLives:
    p = study_paths(study, "F_co")
    return load_lives(p["dev_db"], p["dev_pred"])


def test_build_policies_every_sweep_point(study: Path) -> None:
    lives = _lives(study)
    assert lives.n == len(DEV_LIVES) and lives.step_fh == STEP_FH
    w = weibull_optimal_interval(lives.eol_fh, 450.0, COSTS.failure_eur())
    names = ("scheduled", "weibull_optimal", "indicator", "condition_based", "oracle",
             "oracle_inspection")  # fmt: skip
    pols = build_policies(names, lives, SPEC, w, INTERVALS, P_VALUES, 25.0)
    got = [(p.name, p.parameter) for p in pols]
    assert got == [
        *(("scheduled", t) for t in INTERVALS), ("weibull_optimal", w.interval_fh),
        ("indicator", None), *(("condition_based", p) for p in P_VALUES), ("oracle", None),
        ("oracle_inspection", None),
    ]  # fmt: skip
    # without a Weibull fit there is no Weibull interval to fly
    assert [p.name for p in build_policies(["weibull_optimal", "indicator"], lives, SPEC, None,
                                           INTERVALS, P_VALUES, 25.0)] == ["indicator"]  # fmt: skip


def test_fly_same_fleet_same_hours_and_costs_add_up(study: Path) -> None:
    lives = _lives(study)
    names = ("scheduled", "indicator", "condition_based", "oracle", "oracle_inspection")
    pols = build_policies(names, lives, SPEC, None, INTERVALS, P_VALUES, 25.0)
    outcomes = fly(pols, lives, SPEC, COSTS)
    draws = draw_histories(SPEC, lives.n)
    service_fh = SPEC.helicopters * SPEC.horizon_checks * SPEC.fh_per_day
    assert service_fh == 4 * 1200.0
    c_unsched = COSTS.replacement_eur("unscheduled")
    dt_u = COSTS.downtime_h("unscheduled")
    for p, o in zip(pols, outcomes, strict=True):
        assert np.array_equal(o.sums, simulate_fleet(p, lives, SPEC, COSTS, draws).sums)
        assert o.total("fh") == pytest.approx(service_fh), o.name  # every policy flies it all
        # the downtime tells the planned removals at checks from those at inspections (1 h and
        # 0 h each); the cost is then the cost table's sum over the events
        planned, unsched = o.total("planned_removals"), o.total("unscheduled_removals")
        dt_c, dt_i = COSTS.downtime_h("check"), COSTS.downtime_h("inspection")
        at_check = (o.total("downtime_h") - dt_u * unsched - dt_i * planned) / (dt_c - dt_i)
        at_insp = planned - at_check
        assert at_check >= 0 and at_insp >= 0
        cost = (
            COSTS.in_flight_event_eur * o.total("in_flight_events")
            + c_unsched * unsched
            + COSTS.replacement_eur("check") * at_check
            + COSTS.replacement_eur("inspection") * at_insp
        )
        assert o.total("cost_eur") == pytest.approx(cost), o.name
    by = {(o.name, o.parameter): o for o in outcomes}
    assert by[("oracle", None)].total("in_flight_events") == 0
    assert by[("oracle_inspection", None)].total("in_flight_events") == 0
    assert by[("oracle_inspection", None)].total("downtime_h") == 0  # all at inspections
    ind = by[("indicator", None)]
    assert ind.total("planned_removals") == 0 and ind.metrics()["life_used_fraction"] == 1.0


# --------------------------------------------------------------------------------------------
# A study
# --------------------------------------------------------------------------------------------


def test_tables_selection_and_flags(result: MaintenanceResult) -> None:
    ev, dev = result.evaluation, result.development
    assert list(ev["name"]) == list(dev["name"])
    sched = ev[ev["name"] == "scheduled"]
    conservative = {MANUAL_INTERVAL_FH / f for f in CONSERVATIVE_FACTORS}  # always in the sweep
    assert sorted(sched["parameter"]) == sorted({*INTERVALS, MANUAL_INTERVAL_FH, *conservative})
    assert MANUAL_INTERVAL_FH == INTERVAL_FH == 3000.0  # AC 43.13-1B's, the calibration's age
    assert list(ev.loc[ev["name"] == "condition_based", "parameter"]) == list(P_VALUES)
    assert set(ev["name"]) == {"scheduled", "weibull_optimal", "indicator", "condition_based",
                               "oracle", "oracle_inspection"}  # fmt: skip
    assert set(ev.loc[ev["name"] == "scheduled", "parameter_unit"]) == {"fh"}
    # the manual interval is one scheduled row, flagged on both fleets
    assert ev["manual"].sum() == 1 and dev["manual"].sum() == 1
    assert float(ev.loc[ev["manual"], "parameter"].iloc[0]) == MANUAL_INTERVAL_FH
    # chosen on development: the cheapest scheduled interval and the cheapest p there
    sel = result.selection
    assert sel["fleet"] == "development"
    for name, key in (("scheduled", "scheduled_interval_fh"), ("condition_based", "p")):
        rows = dev[dev["name"] == name]
        best = rows.loc[rows["cost_per_fh"].idxmin()]
        assert sel[key] == best["parameter"], name
        assert bool(ev.loc[best.name, "selected"]) and bool(dev.loc[best.name, "selected"])
    assert ev["selected"].sum() == 2
    assert result.weibull is not None and result.weibull.n_lives == len(DEV_LIVES)
    w_row = ev[ev["name"] == "weibull_optimal"]
    assert float(w_row["parameter"].iloc[0]) == result.weibull.interval_fh
    for table in (ev, dev):
        # an interval longer than every life never removes an element before its end of life:
        # the manual 3000 fh interval flies exactly as the indicator alone
        manual = table[table["manual"]].iloc[0]
        indicator = table[table["name"] == "indicator"].iloc[0]
        assert max(DEV_LIVES + EVAL_LIVES) < MANUAL_INTERVAL_FH
        for k in METRICS:
            assert manual[k] == indicator[k] and manual[f"{k}_ci"] == indicator[f"{k}_ci"], k
        oracle = table[table["name"].isin(["oracle", "oracle_inspection"])]
        assert (oracle["in_flight_events_per_1e5_fh"] == 0).all()
        for _, r in table.iterrows():
            lo, hi = r["cost_per_fh_ci"]
            assert lo <= r["cost_per_fh"] <= hi and r["cost_per_fh"] > 0, r["name"]


def test_info_and_json(result: MaintenanceResult, tmp_path: Path) -> None:
    lives = result.info["lives"]
    assert lives["development"] == {
        "n": len(DEV_LIVES), "mean_fh": pytest.approx(np.mean(DEV_LIVES)), "min_fh": 310.0,
        "max_fh": 880.0,
    }  # fmt: skip
    assert result.info["span_warning"] is None  # 1200 fh a helicopter: every life fits
    assert lives["evaluation"]["n"] == len(EVAL_LIVES)
    assert lives["evaluation"]["mean_fh"] == pytest.approx(np.mean(EVAL_LIVES))
    assert result.info["fleet_spec"]["fleet_fh"] == 4800.0
    assert result.info["feature"] == "F_co" and f"{N_BOOT} resamples" in result.info["intervals"]
    data = json.loads(json.dumps(result.to_json(), allow_nan=False))
    assert data["fleet"] == "evaluation" and len(data["policies"]) == len(result.evaluation)
    assert len(data["development_policies"]) == len(result.development)
    assert data["weibull"]["interval_fh"] == result.weibull.interval_fh
    table = result.to_pandas()
    table.loc[:, "cost_per_fh"] = -1.0
    assert (result.evaluation["cost_per_fh"] > 0).all()  # a copy
    assert result.plot(tmp_path / "risk_cost.png").stat().st_size > 1000


def test_savings_are_differences_of_the_evaluation_rows(result: MaintenanceResult) -> None:
    ev, dev = result.evaluation, result.development
    cbm = dev[dev["name"] == "condition_based"]
    against = {
        "best scheduled": result.selection["scheduled_interval_fh"],
        "weibull_optimal": result.weibull.interval_fh,
        "manual interval": MANUAL_INTERVAL_FH,
        **{f"manual interval / {f:g}": MANUAL_INTERVAL_FH / f for f in CONSERVATIVE_FACTORS},
    }
    assert [s["against"] for s in result.savings] == list(against)
    for s in result.savings:
        assert s["against_parameter_fh"] == pytest.approx(against[s["against"]])
        risk = s["against_development_in_flight_events_per_1e5_fh"]
        ok = cbm[cbm["in_flight_events_per_1e5_fh"] <= risk + 1e-9]
        if ok.empty:
            assert s["condition_based_p"] is None
            continue
        # the cheapest condition-based point at equal or lower development risk ...
        assert s["condition_based_p"] == ok.loc[ok["cost_per_fh"].idxmin(), "parameter"]
        # ... scored on the evaluation fleet against the comparator's evaluation row
        name = "weibull_optimal" if s["against"] == "weibull_optimal" else "scheduled"
        a = ev[(ev["name"] == name) & np.isclose(ev["parameter"], s["against_parameter_fh"])]
        b = ev[(ev["name"] == "condition_based") & (ev["parameter"] == s["condition_based_p"])]
        ca, cb = float(a["cost_per_fh"].iloc[0]), float(b["cost_per_fh"].iloc[0])
        assert s["against_cost_per_fh"] == pytest.approx(ca)
        assert s["condition_based_cost_per_fh"] == pytest.approx(cb)
        assert s["saving_eur_per_fh"] == pytest.approx(ca - cb)
        assert s["saving_fraction"] == pytest.approx((ca - cb) / ca)
        da = float(a["in_flight_events_per_1e5_fh"].iloc[0])
        db = float(b["in_flight_events_per_1e5_fh"].iloc[0])
        assert s["in_flight_difference_per_1e5_fh"] == pytest.approx(db - da)
        lo, hi = s["saving_eur_per_fh_ci"]
        assert lo <= hi


def test_a_dearer_in_flight_event_costs_exactly_the_events(
    study: Path, result: MaintenanceResult
) -> None:
    """The fleet and the decisions do not depend on the costs (the Weibull interval aside):
    +Δ EUR per in-flight event adds Δ·events/fh to a policy's cost per fh, nothing else."""
    delta = 30000.0
    costs = dataclasses.replace(COSTS, in_flight_event_eur=COSTS.in_flight_event_eur + delta)
    dear = _run(study, costs=costs, policies="scheduled,indicator,condition_based,oracle")
    base = result.evaluation
    base = base[base["name"] != "weibull_optimal"]
    base = base[base["name"] != "oracle_inspection"].reset_index(drop=True)
    new = dear.evaluation
    assert list(new["name"]) == list(base["name"])
    events = base["in_flight_events_per_1e5_fh"].to_numpy(float) / 1e5
    assert np.allclose(new["cost_per_fh"], base["cost_per_fh"] + delta * events, rtol=1e-12)
    for k in ("in_flight_events_per_1e5_fh", "life_used_fraction", "availability"):
        assert np.array_equal(new[k].to_numpy(float), base[k].to_numpy(float)), k
    assert (events > 0).any()  # the check has teeth: some policy has in-flight events


def test_same_seed_same_result(study: Path, result: MaintenanceResult) -> None:
    again = _run(study)
    a, b = again.to_json(), result.to_json()
    a.pop("timings_s"), b.pop("timings_s")
    assert a == b


# --------------------------------------------------------------------------------------------
# Bad input
# --------------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("kw", "field"),
    [
        ({"policies": "scheduled,calendar"}, "policies"),
        ({"policies": []}, "policies"),
        ({"p_values": (0.0,)}, "p_values"),
        ({"p_values": (1.0,)}, "p_values"),
        ({"p_values": (True,)}, "p_values"),
        ({"intervals_fh": (0.0,)}, "interval_fh"),
        ({"intervals_fh": (1.0,)}, "interval_fh"),  # shorter than a day (2 fh)
        ({"margin_fh": -1.0}, "margin_fh"),
        ({"margin_fh": 400.0}, "margin_fh"),  # beyond the longest look-ahead (500 fh)
        ({"feature": "F_AS"}, "study"),  # no prognosis_F_AS in the folder
    ],
)
def test_bad_input_names_the_parameter(study: Path, kw: dict[str, object], field: str) -> None:
    with pytest.raises(InputError) as err:
        _run(study, **kw)
    assert err.value.field == field


def test_an_incomplete_study_folder_names_what_is_missing(study: Path, tmp_path: Path) -> None:
    with pytest.raises(InputError, match="an existing study folder") as err:
        run_on_study(tmp_path / "nowhere")
    assert err.value.field == "study"
    part = tmp_path / "part"
    (part / "test-db").mkdir(parents=True)
    with pytest.raises(InputError, match="development/prognosis_F_co/predictions.parquet"):
        run_on_study(part)
    # a predictions table without the P(RUL <= h) columns (written before issue 12)
    old = tmp_path / "old"
    for sub in ("test-db", "eval-db", "development/prognosis_F_co", "prognosis_F_co"):
        src = study / sub
        for f in src.rglob("*.parquet"):
            dst = old / sub / f.relative_to(src)
            dst.parent.mkdir(parents=True, exist_ok=True)
            df = pd.read_parquet(f)
            df = df[[c for c in df.columns if not c.startswith("p_eol_within_")]]
            df.to_parquet(dst, index=False)
    with pytest.raises(InputError, match="p_eol_within_") as err:
        _run(old)
    assert err.value.field == "predictions"
