"""The database plans: proportional condition split, seeded tasks, physical records."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest

from pcm_phm.campaigns import plans as _plans
from pcm_phm.campaigns.records import lvdt_speeds
from pcm_phm.errors import InputError
from pcm_phm.scenarios.conditions import default_conditions

condition_counts = _plans.condition_counts
condition_floor = _plans.condition_floor
feature_selection_plan = _plans.feature_selection_plan
make_testing_plan = _plans.testing_plan  # not named test*: pytest would collect it

FS_SMALL = {"feature_selection": {"duration_s": 0.3, "windows": 2}}
TE_SMALL = {"testing": {"duration_s": 0.2, "windows": 1, "step_fh": 375.0}}


def test_condition_counts_follow_shares() -> None:
    c = default_conditions()
    counts = condition_counts(c, 200)
    assert sum(counts.values()) == 200
    for name, k in counts.items():
        assert abs(k - 200 * c[name].share) < 1.0
    assert sum(condition_counts(c, 7).values()) == 7
    # given shares and a floor: every condition its floor, the rest by the shares
    shares = {n: (0.9 if n == "ground" else 0.1 / (len(c) - 1)) for n in c}
    counts = condition_counts(c, 200, shares, floor=5)
    assert sum(counts.values()) == 200 and min(counts.values()) >= 5
    for name, k in counts.items():
        assert abs(k - (5 + 170 * shares[name])) < 1.0
    assert condition_floor(200, 6) == 5 and condition_floor(12, 6) == 1


def test_feature_selection_plan_levels_span_new_to_jammed() -> None:
    plan = feature_selection_plan(levels=21, per_level=200, seed=3)
    occ = sorted({t.payload["occlusion"] for t in plan.tasks})
    assert len(plan.tasks) == 5000 and len(occ) == 25  # 21 even levels and 4 in the hazard band
    assert occ[0] == 0.0 and occ[-1] == 1.0
    assert [t.index for t in plan.tasks] == list(range(5000))
    lo, hi = plan.extra_manifest["hazard_phi"]
    assert lo < plan.extra_manifest["phi_crit"] < hi


def test_fs_task_is_deterministic_and_physical() -> None:
    plan = feature_selection_plan(levels=3, per_level=4, seed=11, config=FS_SMALL)
    a = plan.run_task(plan.tasks[5])
    b = plan.run_task(plan.tasks[5])
    pd.testing.assert_frame_equal(a, b)
    other = feature_selection_plan(levels=3, per_level=4, seed=12, config=FS_SMALL).run_task(
        plan.tasks[5]
    )
    assert not np.allclose(a["dp_hp_filter_pa"], other["dp_hp_filter_pa"])
    assert len(a) == 2 and set(a["window"]) == {0, 1}
    # virtual flow sensor and LVDT flows against the truths
    np.testing.assert_allclose(a["q_orifice_m3s"], a["true_q_hp_filter_m3s"], rtol=0.08)
    np.testing.assert_allclose(a["q_actuators_lvdt_m3s"], a["true_q_users_m3s"], rtol=0.15)
    assert (a["degradation"] == a["occlusion"] / plan.extra_manifest["phi_crit"]).all()


def test_testing_history_runs_to_failure() -> None:
    plan = make_testing_plan(histories=1, healthy_histories=1, seed=4, config=TE_SMALL)
    df = plan.run_task(plan.tasks[0])
    occ = df.groupby("time_fh")["occlusion"].first().to_numpy()
    assert np.all(np.diff(occ) >= 0) and occ[0] == 0.0
    assert occ[-1] > plan.extra_manifest["hazard_phi"][1]
    eol = float(df["eol_fh"].iloc[0])
    assert 300 < eol < 4000
    np.testing.assert_allclose(df["rul_fh"], eol - df["time_fh"])
    # the end of life is the unit's own critical occlusion (its filter and fluid at 70 psid)
    phi_c = df["phi_crit"].to_numpy()
    assert np.all(phi_c == phi_c[0]) and abs(phi_c[0] - plan.extra_manifest["phi_crit"]) < 0.05
    assert phi_c[0] != plan.extra_manifest["phi_crit"]
    np.testing.assert_allclose(df["degradation"], df["occlusion"] / phi_c[0])
    before, after = df[df["time_fh"] < eol], df[df["time_fh"] >= eol]
    assert (before["occlusion"] < phi_c[0]).all() and (after["occlusion"] >= phi_c[0]).all()
    healthy = plan.run_task(plan.tasks[1])
    assert healthy["healthy"].all() and (healthy["occlusion"] == 0).all()
    assert healthy["eol_fh"].isna().all()
    # one unit per history: a new filter's dP differs between units only by their parameters
    assert df["history_id"].nunique() == 1 and healthy["history_id"].iloc[0] == 1


def test_lvdt_speed_estimate_recovers_a_sine() -> None:
    dt = 1e-3
    t = np.arange(0, 2, dt)
    x = 0.01 * np.sin(2 * np.pi * 1.5 * t)
    v = lvdt_speeds(x + np.random.default_rng(0).normal(0, 1e-5, t.size), dt)
    truth = 0.01 * 2 * np.pi * 1.5 * np.cos(2 * np.pi * 1.5 * t)
    inner = slice(100, -100)
    assert math.sqrt(np.mean((v[inner] - truth[inner]) ** 2)) < 0.02 * np.abs(truth).max()
    # the exact derivative of a quadratic, edges included (the polynomial fits there)
    q = 3.0 + 2.0 * t - 5.0 * t**2
    np.testing.assert_allclose(lvdt_speeds(q, dt), 2.0 - 10.0 * t, rtol=0, atol=1e-9)


@pytest.mark.parametrize("n", [1000, 2000, 52, 51, 9, 5])
def test_lvdt_speeds_are_scipys_savitzky_golay_derivative(n: int) -> None:
    """The precomputed linear maps give scipy's ``savgol_filter(mode="interp")`` (the oracle)
    to round-off, interior and both edges, for windows shorter than the default too."""
    from scipy.signal import savgol_filter

    from pcm_phm.campaigns.records import SAVGOL_ORDER, SAVGOL_WINDOW

    rng = np.random.default_rng(n)
    x = np.cumsum(rng.standard_normal(n)) * 1e-4 + 0.01 * np.sin(np.arange(n) / 25.0)
    win = min(SAVGOL_WINDOW, (n // 2) * 2 - 1)
    ref = savgol_filter(x, win, SAVGOL_ORDER, deriv=1, delta=1e-3)
    np.testing.assert_allclose(lvdt_speeds(x, 1e-3), ref, rtol=0, atol=1e-12 * np.abs(ref).max())


def test_healthy_max_fh_shortens_healthy_histories_only() -> None:
    import pytest

    from pcm_phm.errors import InputError

    base = make_testing_plan(histories=1, healthy_histories=1, seed=4, config=TE_SMALL)
    none = {"testing": {**TE_SMALL["testing"], "healthy_max_fh": None}}
    # absent and None alike: the config (and so the database's config hash) is unchanged
    assert make_testing_plan(1, 1, seed=4, config=none).config == base.config
    short_cfg = {"testing": {**TE_SMALL["testing"], "healthy_max_fh": 750.0}}
    short = make_testing_plan(histories=1, healthy_histories=1, seed=4, config=short_cfg)
    assert short.config["healthy_max_fh"] == 750.0 and short.config != base.config
    healthy = short.run_task(short.tasks[1])
    assert healthy["time_fh"].max() == 750.0  # first snapshot at or after 750 fh (375 fh steps)
    assert base.run_task(base.tasks[1])["time_fh"].max() == 7875.0  # 1.3 x 6000 fh, rounded up
    pd.testing.assert_frame_equal(short.run_task(short.tasks[0]), base.run_task(base.tasks[0]))
    bad = {"testing": {**TE_SMALL["testing"], "healthy_max_fh": 250.0}}  # < step_fh
    with pytest.raises(InputError, match="healthy_max_fh"):
        make_testing_plan(1, 1, seed=4, config=bad)


def test_feature_selection_oil_temperature_band() -> None:
    """Issue 10: ``oil_temperature_c = [low, high]`` draws each simulation's oil temperature
    uniformly in the band (the records' mean reading is the drawn temperature within its noise
    and offset); the plan without it keeps its config; a bad band names the field."""
    from pcm_phm.campaigns.plans import feature_selection_plan
    from pcm_phm.errors import InputError

    small = {"levels": 2, "per_level": 30, "duration_s": 0.2, "windows": 1, "hazard_levels": 0}
    base = feature_selection_plan(2, 30, seed=3, config={"feature_selection": small})
    none = {"feature_selection": {**small, "oil_temperature_c": None}}
    assert feature_selection_plan(2, 30, seed=3, config=none).config == base.config
    band = {"feature_selection": {**small, "oil_temperature_c": [0.0, 90.0]}}
    plan = feature_selection_plan(2, 30, seed=3, config=band)
    t = np.array([plan.run_task(task)["t_oil_c"].iloc[0] for task in plan.tasks[:30]])
    t0 = np.array([base.run_task(task)["t_oil_c"].iloc[0] for task in base.tasks[:30]])
    assert t.min() > -3.0 and t.max() < 93.0 and t.std() > 15.0  # uniform 0-90: std 26
    assert t0.min() > 25.0 and t0.max() < 70.0  # the conditions' own, 35-55 degC nominal
    for bad in ([90.0, 0.0], [0.0], "hot", [0.0, 200.0]):
        with pytest.raises(InputError, match="oil_temperature_c"):
            feature_selection_plan(
                2, 30, config={"feature_selection": {**small, "oil_temperature_c": bad}}
            )


def test_feature_selection_plan_refines_the_hazard_band() -> None:
    """Issue 10: ``hazard_levels`` extra levels evenly across the hazard band, 200 simulations
    each by default, after the even levels, whose tasks stay as without them."""
    from pcm_phm.campaigns.plans import feature_selection_plan

    plan = feature_selection_plan()
    lo, hi = plan.extra_manifest["hazard_phi"]
    occ = np.array([t.payload["occlusion"] for t in plan.tasks])
    band = np.unique(occ[(occ >= lo - 1e-12) & (occ <= hi + 1e-12)])
    assert len(band) == 5  # 0.90 of the even grid and the four refined levels
    assert band[0] == pytest.approx(lo) and band[-1] == pytest.approx(hi)
    assert all(np.sum(occ == b) == 200 for b in band)
    plain = feature_selection_plan(config={"feature_selection": {"hazard_levels": 0}})
    assert len(plan.tasks) == len(plain.tasks) + 4 * 200
    assert [t.payload for t in plan.tasks[: len(plain.tasks)]] == [t.payload for t in plain.tasks]
    with pytest.raises(InputError, match="hazard_levels"):
        feature_selection_plan(config={"feature_selection": {"hazard_levels": -1}})


def test_simulated_motion_wear_agrees_with_the_closed_form() -> None:
    """Issue 10, first step: Archard's law on a simulated snapshot's own speeds and supply
    pressure against the closed form on the condition table's RMS speeds (two independent paths:
    the command generator is built to those RMS speeds). Per condition within 15 %, the nominal
    mix within 5 %; linear in the wear coefficient; one 1-s snapshot scatters by < 10 %."""
    from pcm_phm.campaigns.debris_rates import simulated_rate_table
    from pcm_phm.physics.params import default_params
    from pcm_phm.scenarios.debris import DebrisModel, captured_debris_rate, simulated_debris_rate
    from pcm_phm.simulation import simulate

    params, conds, model = default_params(), default_conditions(), DebrisModel()
    table = simulated_rate_table(conds, params, model, seed=7, snapshots=4)
    closed = {n: captured_debris_rate(c, params, model) for n, c in conds.items()}
    for name in conds:
        assert table[name] == pytest.approx(closed[name], rel=0.15), name
    mix = [sum(conds[n].share * r[n] for n in conds) for r in (table, closed)]
    assert mix[0] == pytest.approx(mix[1], rel=0.05)
    res = simulate(0.0, conds["cruise"], 1.0, 3, params)
    one = simulated_debris_rate(res, conds["cruise"], params, model)
    assert simulated_debris_rate(res, conds["cruise"], params, model, 2.5) == pytest.approx(
        2.5 * one
    )
    assert one == pytest.approx(table["cruise"], rel=0.10)


def test_testing_plan_with_debris_from_the_simulated_motion() -> None:
    from pcm_phm.campaigns.plans import testing_plan

    plain = testing_plan(1, 0, seed=5)
    sim = testing_plan(1, 0, seed=5, config={"testing": {"debris_source": "simulated"}})
    k0, k1 = (p.extra_manifest["wear_coefficient"] for p in (plain, sim))
    assert k1 == pytest.approx(k0, rel=0.10) and k1 != k0
    eol = [float(p.run_task(p.tasks[0])["eol_fh"].iloc[0]) for p in (plain, sim)]
    assert all(math.isfinite(e) for e in eol) and eol[1] == pytest.approx(eol[0], rel=0.25)
    assert sim.config["debris_source"] == "simulated" and "debris_source" not in plain.config
    with pytest.raises(InputError, match="debris_source"):
        testing_plan(1, 0, config={"testing": {"debris_source": "measured"}})


def test_a_conditions_fleet_has_no_mission_options_or_columns() -> None:
    """``[testing] usage = "conditions"`` (the study of such a fleet is a slow test): every record
    is flown at one of the operating conditions, its oil temperature drawn from that condition's;
    the config carries no mission option and the records no mission column."""
    cfg = {"testing": {**TE_SMALL["testing"], "usage": "conditions"}}
    plan = make_testing_plan(1, 0, seed=4, config=cfg)
    mission_options = {"monitoring_points", "missions_table", "climate", "in_flight_step_fh"}
    assert plan.config["usage"] == "conditions" and not mission_options & set(plan.config)
    df = plan.run_task(plan.tasks[0])
    assert not {"monitoring_point", "mission", "phase", "wear_volume_m3"} & set(df.columns)
    conditions = default_conditions()
    assert len(df) > 3 and set(df["condition"]) <= set(conditions)
    mean = df["condition"].map(lambda c: conditions[c].oil_temperature_mean_c)
    std = df["condition"].map(lambda c: conditions[c].oil_temperature_std_c)
    assert ((df["t_oil_c"] - mean).abs() <= 6 * std).all()
