"""A fleet that flies missions (issue 10): flights, their wear from the simulated motion, the
calibration of the nominal life and the testing database's monitoring points."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from pcm_phm.campaigns.plans import history_life
from pcm_phm.campaigns.plans import testing_plan as make_testing_plan
from pcm_phm.errors import InputError
from pcm_phm.scenarios.debris_sources import SOURCES, default_debris_sources, source_transport
from pcm_phm.scenarios.missions import UnitUsage, default_missions
from pcm_phm.scenarios.usage import (
    ThermalModel,
    fly,
    life_statistics,
    mission_rate,
    monitoring_condition_shares,
    monitoring_phase,
    nominal_mission_rate,
)

LIB = default_missions()


def _rates(value: float = 1.0e-12) -> dict[tuple[str, str], float]:
    """A rate per phase that differs between phases (so the expected-time weights matter)."""
    return {
        (m.name, p): value * (1.0 + 0.1 * i)
        for m in LIB.missions.values()
        for i, p in enumerate(sorted(m.phases))
    }


def test_a_flight_log_conserves_the_wear_of_its_phases() -> None:
    """The log's wear is the sum over flights of rate x duration x the flight's activity, it
    never decreases, flights follow one another and each one is a mission of the unit's mix."""
    usage = UnitUsage({"training": 0.5, "utility": 0.5, "offshore": 0.0, "ems_sar": 0.0}, 1, 1)
    rates = _rates()
    log = fly(usage, LIB, rates, 200.0, np.random.default_rng(3), activity_rel_std=0.0)
    assert log.end_fh[-1] >= 200.0 > log.start_fh[-1]
    np.testing.assert_allclose(log.start_fh[1:], log.end_fh[:-1])
    assert set(log.mission) <= {"training", "utility"} and len(set(log.mission)) == 2
    expect = sum(
        rates[(m, fp.phase.name)] * fp.duration_s / 3600.0
        for m, phases in zip(log.mission, log.phases, strict=True)
        for fp in phases
    )
    assert log.wear_m3[-1] == pytest.approx(expect, rel=1e-12)
    assert (np.diff(log.wear_m3) >= 0).all() and (np.diff(log.knots_fh) >= 0).all()
    j = log.flight_at(100.0)
    assert log.start_fh[j] <= 100.0 < log.end_fh[j]


def test_the_expected_rate_is_the_long_run_rate() -> None:
    """Over many flights the wear per operating hour tends to ``nominal_mission_rate`` (expected
    wear over expected time per flight, repeat blocks included); with the mix of one mission it
    is that mission's ``mission_rate``. 20 000 h of flights: the mean's relative standard error
    is well under 1 %."""
    rates = _rates()
    mix = dict(LIB.fleet.mission_mix)
    usage = UnitUsage(mix, 1.0, 1.0)
    log = fly(usage, LIB, rates, 20_000.0, np.random.default_rng(11))
    long_run = log.wear_m3[-1] / log.knots_fh[-1]
    assert long_run == pytest.approx(nominal_mission_rate(LIB, rates, mix), rel=0.01)
    one = UnitUsage({"training": 1.0}, 1.0, 1.0)
    log = fly(one, LIB, rates, 5_000.0, np.random.default_rng(12))
    assert log.wear_m3[-1] / log.knots_fh[-1] == pytest.approx(
        mission_rate(LIB.mission("training"), rates), rel=0.01
    )


def test_monitoring_points() -> None:
    """The ground run is the flight's first phase, on the ground; an in-flight point is an
    airborne phase, drawn in proportion to the phases' durations."""
    usage = UnitUsage({"ems_sar": 1.0}, 1.0, 1.0)
    log = fly(usage, LIB, _rates(), 10.0, np.random.default_rng(5))
    rng = np.random.default_rng(6)
    assert monitoring_phase(log, 0, "ground_run", rng).phase.name == "preflight_ground_run"
    draws = [monitoring_phase(log, 0, "in_flight", rng) for _ in range(2000)]
    assert all(fp.phase.condition != "ground" for fp in draws)
    air = [fp for fp in log.phases[0] if fp.phase.condition != "ground"]
    longest = max(air, key=lambda fp: fp.duration_s)
    share = sum(fp is longest for fp in draws) / len(draws)
    assert share == pytest.approx(longest.duration_s / sum(fp.duration_s for fp in air), abs=0.04)


def test_the_oil_warms_from_the_ambient_to_the_hot_day_operating_temperature() -> None:
    th = ThermalModel()
    assert th.oil_c(-40.0, 50.0, 0.0) == -40.0
    assert th.oil_c(15.0, 50.0, 1.0e6) == pytest.approx(50.0)  # ISA day: the condition's
    assert th.oil_c(45.0, 50.0, 1.0e6) == pytest.approx(80.0)  # hot day: 30 degC higher
    tau = th.warmup_tau_s
    assert th.oil_c(-20.0, 50.0, tau) == pytest.approx(-20.0 + (15.0 - -20.0) * (1 - np.exp(-1)))
    temps = [th.oil_c(-30.0, 45.0, t) for t in np.linspace(0.0, 3600.0, 50)]
    assert (np.diff(temps) > 0).all()
    rng = np.random.default_rng(1)
    amb = [th.draw_ambient_c(th.draw_base_c(rng), rng) for _ in range(4000)]
    assert min(amb) >= -40.0 and max(amb) <= 49.0
    assert np.mean(amb) == pytest.approx(15.0, abs=1.0)
    assert np.std(amb) == pytest.approx(np.hypot(th.base_std_c, th.daily_std_c), rel=0.1)


def test_a_mission_testing_database() -> None:
    """Each step has a ground-run and an in-flight snapshot of the flight flown then, with its
    mission, phase and the cumulative wear; wear and occlusion grow together; the unit's life ends where its own critical occlusion is reached; same seed, same records."""
    cfg = {"testing": {"usage": "missions", "duration_s": 0.2, "step_fh": 250.0}}
    plan = make_testing_plan(1, 1, seed=2, config=cfg)
    df = plan.run_task(plan.tasks[0])
    for col in ("mission", "phase", "monitoring_point", "wear_volume_m3", "phi_crit"):
        assert col in df.columns
    assert set(df["monitoring_point"]) == {"ground_run", "in_flight"}
    ground = df[df["monitoring_point"] == "ground_run"]
    assert (ground["phase"] == "preflight_ground_run").all()
    assert (ground["condition"] == "ground").all()
    assert (df.loc[df["monitoring_point"] == "in_flight", "condition"] != "ground").all()
    assert set(df["mission"]) <= set(LIB.missions)
    # the climate: each flight's ambient in the MIL-HDBK-310 range, the oil warming from it
    assert df["ambient_c"].between(-40.0, 49.0).all()
    g = df.groupby("monitoring_point")["t_oil_c"].mean()
    assert g["ground_run"] < g["in_flight"]
    longest = max(m.phases["preflight_ground_run"].duration_s[2] for m in LIB.missions.values())
    ground_s = df.loc[df["monitoring_point"] == "ground_run", "since_flight_start_s"]
    assert (ground_s <= longest).all()
    per_t = df.groupby("time_fh")["wear_volume_m3"].first()
    assert (np.diff(per_t.to_numpy()) > 0).all()
    occ = df.groupby("time_fh")["occlusion"].first().to_numpy()
    assert (np.diff(occ) > 0).all()
    eol, phi_crit = float(df["eol_fh"].iloc[0]), float(df["phi_crit"].iloc[0])
    life = history_life(plan, 0)  # the same unit and flights without the snapshots
    assert life["eol_fh"] == eol and life["phi_crit"] == phi_crit
    # the deposit's Sauter diameter: between the sources' captured ones, the life's at its end
    _, d32 = source_transport(default_debris_sources())
    assert df["particle_diameter_m"].between(d32.min(), d32.max()).all()
    assert d32.min() <= life["particle_diameter_m"] <= d32.max()
    # every source's captured debris, summing to the total
    parts = df[[f"wear_volume_{s}_m3" for s in SOURCES]].sum(axis=1)
    np.testing.assert_allclose(parts, df["wear_volume_m3"], rtol=1e-9, atol=1e-20)
    assert (df.groupby("time_fh")["wear_volume_pump_m3"].first().diff().dropna() > 0).all()
    # one flight, one activity: the ground run and the in-flight snapshot of a step share it
    per_step = df.groupby("time_fh")[["flight", "flight_activity"]].nunique()
    assert (per_step == 1).all().all()
    assert (df["flight_activity"] > 0).all() and df["flight_activity"].nunique() > 1
    assert 0.85 < phi_crit < 0.95
    assert per_t.index.max() >= eol  # the history runs past its end of life
    before = df[df["time_fh"] < eol]
    assert (before["occlusion"] < phi_crit).all()
    assert (df.loc[df["time_fh"] > eol + 1.0, "occlusion"] >= phi_crit).all()
    healthy = plan.run_task(plan.tasks[1])
    assert (healthy["occlusion"] == 0).all() and (healthy["wear_volume_m3"] == 0).all()
    again = make_testing_plan(1, 1, seed=2, config=cfg).run_task(plan.tasks[0])
    pd.testing.assert_frame_equal(df, again)


def test_a_conditions_fleet_life_is_its_histories() -> None:
    cfg = {"testing": {"duration_s": 0.2, "step_fh": 500.0}}
    plan = make_testing_plan(2, 0, seed=4, config=cfg)
    for i in range(2):
        df = plan.run_task(plan.tasks[i])
        assert history_life(plan, i)["eol_fh"] == df["eol_fh"].iloc[0]


def test_a_units_particle_size_sets_how_fast_its_debris_clogs() -> None:
    """Per-unit debris sizes (the debris-source table's spread): two units' deposits differ;
    finer debris occludes more per captured volume (blocking ~ 1/d, the deposit's Carman-Kozeny
    resistance ~ 1/d^2), so the same wear means a shorter life. The former imposed spread
    (``particle_size_rel_std``) is refused with where the spread now lives."""
    import dataclasses

    from pcm_phm.physics.params import default_params
    from pcm_phm.scenarios.debris import DebrisModel, occlusion_from_debris

    base = {"usage": "missions", "duration_s": 0.2, "step_fh": 500.0}
    plan = make_testing_plan(2, 0, seed=8, config={"testing": base})
    d = [history_life(plan, i)["particle_diameter_m"] for i in range(2)]
    assert d[0] != d[1]
    p, m = default_params(), DebrisModel()
    v = np.array([1e-9, 5e-9, 1e-8])
    fine = occlusion_from_debris(v, p, dataclasses.replace(m, particle_diameter_m=4e-6))
    coarse = occlusion_from_debris(v, p, dataclasses.replace(m, particle_diameter_m=6e-6))
    assert (fine > coarse).all()
    np.testing.assert_allclose(occlusion_from_debris(v, p, m, np.full(3, 4e-6)), fine)
    with pytest.raises(InputError, match="particle_size_rel_std.*debris_sources.toml"):
        make_testing_plan(2, 0, config={"testing": {**base, "particle_size_rel_std": 0.1}})


def test_mission_configuration_errors_and_life_statistics() -> None:
    with pytest.raises(InputError, match="usage"):
        make_testing_plan(1, 0, config={"testing": {"usage": "mission"}})
    with pytest.raises(InputError, match="monitoring_points"):
        make_testing_plan(1, 0, config={"testing": {"usage": "missions", "monitoring_points": []}})
    with pytest.raises(InputError, match="monitoring_points"):
        make_testing_plan(
            1, 0, config={"testing": {"usage": "missions", "monitoring_points": ["hover"]}}
        )
    s = life_statistics(np.array([1000.0, 1200.0, np.nan, 1400.0]))
    assert s["n"] == 3 and s["n_censored"] == 1
    assert s["mean_fh"] == pytest.approx(1200.0) and s["std_fh"] == pytest.approx(200.0)
    assert s["min_fh"] == 1000.0 and s["max_fh"] == 1400.0


def test_in_flight_snapshots_every_few_steps_keep_the_other_draws() -> None:
    """With ``in_flight_step_fh`` = 2 x ``step_fh`` the ground run is still taken every step
    and the in-flight snapshot every other step; every record kept is the every-step
    database's record (each snapshot's seed is spawned whether it is taken or not)."""
    base = {"usage": "missions", "duration_s": 0.2, "step_fh": 250.0, "max_fh": 2000.0}
    every = make_testing_plan(1, 0, seed=3, config={"testing": base})
    sparse = make_testing_plan(
        1, 0, seed=3, config={"testing": {**base, "in_flight_step_fh": 500.0}}
    )
    a, b = every.run_task(every.tasks[0]), sparse.run_task(sparse.tasks[0])
    t_air = b.loc[b["monitoring_point"] == "in_flight", "time_fh"].unique()
    t_ground = b.loc[b["monitoring_point"] == "ground_run", "time_fh"].unique()
    assert len(t_ground) >= 8 and (t_ground == a["time_fh"].unique()).all()
    np.testing.assert_allclose(t_air, t_ground[::2])
    key = ["time_fh", "monitoring_point", "window"]
    kept = a.merge(b[key], on=key).sort_values(key).reset_index(drop=True)
    pd.testing.assert_frame_equal(kept, b.sort_values(key).reset_index(drop=True))
    for bad in (375.0, 125.0, "often"):
        with pytest.raises(InputError, match="in_flight_step_fh"):
            make_testing_plan(1, 0, config={"testing": {**base, "in_flight_step_fh": bad}})


def test_the_monitors_condition_mix_is_what_its_snapshots_see() -> None:
    """``monitoring_condition_shares``: ground runs alone are all "ground"; with in-flight
    snapshots every 5th step the ground share is 5/6; the in-flight shares agree with a
    Monte-Carlo of the snapshots themselves (the flight in progress at random times of a
    long log of the fleet mix, its airborne phase drawn as the database draws it)."""
    from pcm_phm.scenarios.conditions import default_conditions

    names = list(default_conditions())
    only_ground = monitoring_condition_shares(LIB, names, ["ground_run"])
    assert only_ground["ground"] == 1.0 and sum(only_ground.values()) == 1.0
    both = monitoring_condition_shares(LIB, names, ["ground_run", "in_flight"], 5)
    assert both["ground"] == pytest.approx(5.0 / 6.0, abs=1e-12)
    air = monitoring_condition_shares(LIB, names, ["in_flight"])
    assert air["ground"] == 0.0 and sum(air.values()) == pytest.approx(1.0)
    usage = UnitUsage(dict(LIB.fleet.mission_mix), 1.0, 1.0)
    log = fly(usage, LIB, _rates(), 20_000.0, np.random.default_rng(21))
    rng = np.random.default_rng(22)
    seen = [
        monitoring_phase(log, log.flight_at(float(t)), "in_flight", rng).phase.condition
        for t in rng.uniform(0.0, 19_900.0, 6000)
    ]
    for c in names:  # binomial standard error <= 0.0065 at 6000 draws
        assert np.mean([s == c for s in seen]) == pytest.approx(air[c], abs=0.025), c


def test_a_flight_log_stops_once_its_history_has_all_it_reads() -> None:
    """A unit's log ends soon after its debris reaches the hazard band's top (``_flight_stop``),
    not at ``max_fh``: its flights are the first flights of the log flown to ``max_fh``, its
    end of life the same, and it reaches past the history's last snapshot."""
    import math

    from pcm_phm.campaigns.plans import _unit, mission_trajectory

    cfg = {"testing": {"usage": "missions", "duration_s": 0.2, "step_fh": 125.0}}
    plan = make_testing_plan(1, 0, seed=6, config=cfg)
    unit, _, phi_crit, streams = _unit(plan, 0)
    _, short, phi_s, eol_s, _ = mission_trajectory(
        plan, unit, np.random.default_rng(streams[3]), phi_crit
    )
    _, full, phi_f, eol_f, _ = mission_trajectory(
        plan, unit, np.random.default_rng(streams[3]), phi_crit, min_fh=math.inf
    )
    n = len(short.start_fh)
    assert full.end_fh[-1] >= plan.config["max_fh"] > short.end_fh[-1]
    assert short.mission == full.mission[:n] and short.phases == full.phases[:n]
    np.testing.assert_array_equal(short.ambient_c, full.ambient_c[:n])
    np.testing.assert_array_equal(phi_s, phi_f[: len(phi_s)])
    assert math.isfinite(eol_s) and eol_s == eol_f
    hazard_hi = max(plan.extra_manifest["hazard_phi"][1], phi_crit)
    t_hazard = short.knots_fh[np.nonzero(phi_s > hazard_hi)[0][0]]
    last_snapshot = math.ceil((t_hazard + plan.config["extra_fh_after_hazard"]) / 125.0) * 125.0
    assert short.end_fh[-1] > last_snapshot
    # and it stops within a few flights of the two steps past it
    assert short.end_fh[-1] < last_snapshot + 2 * 125.0 + 10.0
    # a stop rule on the hours alone: the log ends with the first flight past them
    usage = UnitUsage(dict(LIB.fleet.mission_mix), 1.0, 1.0)
    few = fly(usage, LIB, _rates(), 500.0, np.random.default_rng(8), stop=lambda t, v, d: t >= 50.0)
    assert few.end_fh[-1] >= 50.0 > few.end_fh[-2]
