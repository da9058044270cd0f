"""Missions (issue 10): the mission table, the fleet usage spectrum, the Dryden and pilot command
model (spectra against the analytic forms), continuity across phases, the simulator and CLI hooks."""

from __future__ import annotations

import math
import tomllib
from importlib import resources
from pathlib import Path

import numpy as np
import pytest
from scipy.integrate import quad
from scipy.signal import welch

import pcm_phm
from pcm_phm.cli import main
from pcm_phm.errors import InputError
from pcm_phm.scenarios.conditions import default_conditions
from pcm_phm.scenarios.missions import (
    FlightPhase,
    Repeat,
    default_missions,
    draw_flight,
    draw_usage,
    get_mission,
)
from pcm_phm.scenarios.pilot import (
    command_sequence,
    discretise,
    dryden_low_altitude,
    dryden_psd,
    dryden_state_space,
    run_lti,
)

LIB = default_missions()
MODEL = LIB.model
FT = 0.3048


def test_the_table_loads_every_phase_maps_to_a_condition_and_numbers_have_sources() -> None:
    assert set(LIB.missions) == {"offshore", "ems_sar", "training", "utility"}
    conditions = default_conditions()
    for m in LIB.missions.values():
        assert all(p.condition in conditions for p in m.phases.values()), m.name
        first, last = m.sequence[0], m.sequence[-1]
        assert isinstance(first, str) and isinstance(last, str)
        assert m.phases[first].condition == "ground" and m.phases[last].condition == "ground"
        used = {
            n for item in m.sequence for n in (item.phases if isinstance(item, Repeat) else [item])
        }
        assert used == set(m.phases), m.name  # no phase defined and never flown
    assert any(isinstance(i, Repeat) for i in get_mission("training").sequence)  # circuits
    raw = tomllib.loads(resources.files("pcm_phm.scenarios").joinpath("missions.toml").read_text())
    for table in ("model", "fleet"):
        for key, v in raw[table].items():
            if isinstance(v, dict) and "value" in v:
                assert v.get("source") and v.get("unit"), f"{table}.{key}"
    assert abs(sum(LIB.fleet.mission_mix.values()) - 1.0) < 1e-9


def test_flights_have_positive_durations_in_range_and_are_reproducible() -> None:
    m = get_mission("training")
    a = draw_flight(m, np.random.default_rng(5))
    b = draw_flight(m, np.random.default_rng(5))
    c = draw_flight(m, np.random.default_rng(6))
    assert [(f.phase.name, f.duration_s) for f in a] == [(f.phase.name, f.duration_s) for f in b]
    assert [f.duration_s for f in a] != [f.duration_s for f in c]
    for f in a:
        lo, _, hi = f.phase.duration_s
        assert 0 < lo <= f.duration_s <= hi
    starts = np.array([f.start_s for f in a])
    ends = starts + np.array([f.duration_s for f in a])
    assert np.allclose(starts[1:], ends[:-1])  # phases follow each other without gaps
    circuits = sum(f.phase.name == "touch_and_go" for f in a)
    assert 4 <= circuits <= 10


def test_usage_spectrum_is_reproducible_and_centred_on_the_fleet_mix() -> None:
    u1 = draw_usage(np.random.default_rng(3))
    assert u1 == draw_usage(np.random.default_rng(3))
    assert abs(sum(u1.mission_mix.values()) - 1.0) < 1e-12
    rng = np.random.default_rng(4)
    draws = [draw_usage(rng) for _ in range(2000)]
    for name, share in LIB.fleet.mission_mix.items():
        mean = np.mean([d.mission_mix[name] for d in draws])
        assert abs(mean - share) < 0.01, name
    pilots = np.array([d.pilot_intensity for d in draws])
    envs = np.array([d.environment_intensity for d in draws])
    assert abs(np.median(pilots) - 1.0) < 0.02 and abs(np.std(np.log(pilots)) - 0.15) < 0.01
    lo, hi = LIB.fleet.environment_intensity_range
    assert envs.min() >= lo and envs.max() <= hi
    assert u1.draw_mission(np.random.default_rng(0)) in LIB.missions


def test_dryden_scales_follow_mil_f_8785c_low_altitude() -> None:
    (lu, lv, lw), (su, sv, sw) = dryden_low_altitude(500 * FT, 15 * 0.5144)
    d = 0.177 + 0.000823 * 500
    assert lw == pytest.approx(500 * FT) and lu == lv == pytest.approx(500 / d**1.2 * FT)
    assert sw == pytest.approx(0.1 * 15 * 0.5144) and su == pytest.approx(sw / d**0.4)
    (lu, _, lw), (su, _, sw) = dryden_low_altitude(1000 * FT, 10.0)  # h = 1000 ft: isotropic
    assert lu == pytest.approx(lw, rel=1e-3) and su == pytest.approx(sw, rel=1e-3)
    for comp in ("u", "w"):  # the one-sided PSD integrates to sigma^2
        total = quad(lambda f, c=comp: float(dryden_psd(f, c, 1.3, 60.0, 30.0)), 0, np.inf)[0]
        assert total == pytest.approx(1.3**2, rel=1e-6)


@pytest.mark.parametrize("component", ["u", "w"])
def test_discretised_dryden_matches_the_analytic_psd_and_variance(component: str) -> None:
    """Exact (Van Loan) discretisation at 20 Hz, tau = L/V = 1 s (corner 0.16 Hz), 2^18 samples
    (13 100 s): Welch estimate (1024-sample segments) against the analytic one-sided Dryden PSD
    over 0.06-1.92 Hz: every half-octave band within 15 % and the mean ratio within 3 %
    (6 seeds gave at most 11 % and 1.5 %); sample variance within 5 % of sigma^2 (at most 2.3 %)."""
    sigma, scale, speed, dt = 1.5, 50.0, 50.0, 0.05
    a, b, c = dryden_state_space(component, sigma, scale, speed)
    phi, q = discretise(a, b, dt)
    y = (run_lti(phi, q, 2**18, np.random.default_rng(11)) @ c.T)[:, 0]
    assert np.var(y) == pytest.approx(sigma**2, rel=0.05)
    f, pxx = welch(y, fs=1.0 / dt, nperseg=1024)
    ratio = pxx / dryden_psd(f, component, sigma, scale, speed)
    edges = 0.06 * 2.0 ** (np.arange(0, 11) / 2.0)  # half-octave bands, 0.06 to 1.92 Hz
    bands = np.array(
        [ratio[(f >= lo) & (f < hi)].mean() for lo, hi in zip(edges[:-1], edges[1:], strict=True)]
    )
    assert np.max(np.abs(bands - 1.0)) < 0.15, np.round(bands, 3)
    assert abs(ratio[(f >= edges[0]) & (f < edges[-1])].mean() - 1.0) < 0.03


def test_the_state_recursion_is_phi_to_the_k_plus_the_noise() -> None:
    """run_lti's compiled recursion: without noise x[k] = Φ^k x0 exactly (to round-off); with
    noise the one-step residual x[k+1] - Φ x[k] is the noise, whose sample covariance is Q_d."""
    a, b, _ = dryden_state_space("w", 1.0, 40.0, 30.0)
    phi, q = discretise(a, b, 0.05)
    x0 = np.array([0.3, -0.2])
    out = run_lti(phi, np.zeros_like(q), 50, np.random.default_rng(0), x0)
    expect = np.array([np.linalg.matrix_power(phi, k) @ x0 for k in range(50)])
    np.testing.assert_allclose(out, expect, rtol=1e-12, atol=1e-15)
    out = run_lti(phi, q, 200_000, np.random.default_rng(1))
    resid = out[1:] - out[:-1] @ phi.T
    np.testing.assert_allclose(np.cov(resid.T), q, rtol=0.02, atol=0.02 * np.abs(q).max())


def _half_power_hz(f: np.ndarray, pxx: np.ndarray, f_bw: float) -> float:
    """Where the PSD falls to half its low-frequency plateau (mean below 0.25 f_bw): a quadratic
    fit of log PSD against log f over 0.6-1.6 f_bw, solved for log(1/2)."""
    plateau = pxx[(f > 0) & (f < 0.25 * f_bw)].mean()
    sel = (f > 0.6 * f_bw) & (f < 1.6 * f_bw)
    coef = np.polyfit(np.log(f[sel]), np.log(pxx[sel] / plateau), 2)
    roots = np.roots(coef - np.array([0.0, 0.0, np.log(0.5)]))
    fr = np.exp(roots[np.isreal(roots)].real)
    return float(fr[(fr > 0.6 * f_bw) & (fr < 1.6 * f_bw)][0])


def test_pilot_input_bandwidth_and_rms_are_the_phases() -> None:
    """Calm air, 2^17 samples at 10 Hz (13 100 s): the half-power frequency of the pilot's
    collective-position PSD (Welch, 1024-sample segments) within 7 % of the phase's pilot
    bandwidth (0.6 Hz; 6 seeds gave 0.594-0.618 Hz); the actuators' RMS speeds within 3 % of the
    condition's (the pilot model keeps the table's activity level)."""
    m = get_mission("ems_sar")
    ph = m.phase("winch_hover")
    dt, n = 0.1, 2**17
    flight = (FlightPhase(ph, 0.0, n * dt),)
    rng = np.random.default_rng(2)
    cmd = command_sequence(m, flight, MODEL, dt, rng, environment_intensity=0.0)
    f, pxx = welch(cmd.pilot_position_m[:, 0], fs=1.0 / dt, nperseg=1024)
    f_half = _half_power_hz(f, pxx, ph.pilot_bandwidth_hz)
    assert f_half == pytest.approx(ph.pilot_bandwidth_hz, rel=0.07)
    target = np.array(default_conditions()[ph.condition].speed_rms_m_s) * ph.pilot_scale
    assert np.allclose(np.std(cmd.speed_m_s, axis=0), target, rtol=0.03)
    assert np.allclose(cmd.gust_m_s, 0.0) and np.allclose(cmd.stabilisation_position_m, 0.0)


def test_turbulence_adds_small_stabilisation_motion() -> None:
    m = get_mission("offshore")
    ph = m.phase("cruise")
    flight = (FlightPhase(ph, 0.0, 600.0),)
    calm = command_sequence(
        m, flight, MODEL, 0.05, np.random.default_rng(1), environment_intensity=0.0
    )
    windy = command_sequence(
        m, flight, MODEL, 0.05, np.random.default_rng(1), environment_intensity=2.0
    )
    stab = np.std(windy.stabilisation_position_m, axis=0)
    assert np.all(stab > 0) and np.all(np.std(calm.stabilisation_position_m, axis=0) < 1e-9)
    assert np.all(stab < np.std(windy.pilot_position_m, axis=0))  # small against the pilot's


def test_commands_are_continuous_across_phase_boundaries() -> None:
    """At each boundary the step of position and speed is within 5 x the RMS step of the
    10 s around it: no jump (the states and the trim ramps carry over)."""
    m = get_mission("training")
    seq = ("preflight_ground_run", "takeoff", "circuit_climb", "touch_and_go")
    flight, t = [], 0.0
    for name in seq:
        flight.append(FlightPhase(m.phases[name], t, 40.0))
        t += 40.0
    dt = 0.01
    cmd = command_sequence(m, tuple(flight), MODEL, dt, np.random.default_rng(7))
    for fp in flight[1:]:
        k = int(round(fp.start_s / dt))
        for sig in (cmd.position_m, cmd.speed_m_s):
            d = np.abs(np.diff(sig[k - 500 : k + 500], axis=0))
            rms = np.sqrt(np.mean(d**2, axis=0))
            assert np.all(np.abs(sig[k] - sig[k - 1]) <= 5.0 * rms), fp.phase.name
    # the trims do change between these phases: the continuity is not trivial
    assert abs(cmd.trim_m[-1, 0] - cmd.trim_m[0, 0]) > 0.02


def test_same_seed_same_sequence() -> None:
    a = pcm_phm.mission_commands("training", seed=3, step=0.25)
    b = pcm_phm.mission_commands("training", seed=3, step=0.25)
    c = pcm_phm.mission_commands("training", seed=4, step=0.25)
    assert np.array_equal(a.speed_m_s, b.speed_m_s) and np.array_equal(a.time_s, b.time_s)
    assert a.time_s.size != c.time_s.size or not np.array_equal(a.speed_m_s, c.speed_m_s)
    df = a.to_pandas()
    assert {"time_s", "phase", "v_cmd_tra_m_s", "gust_w_m_s"} <= set(df.columns)


def test_simulate_a_phase_snapshot_and_name_errors() -> None:
    res = pcm_phm.simulate(0.2, duration=0.1, seed=1, mission="ems_sar", phase="winch_hover")
    again = pcm_phm.simulate(0.2, duration=0.1, seed=1, mission="ems_sar", phase="winch_hover")
    assert res.condition == "hover" and res.info["phase"] == "winch_hover"
    assert res.temperature_c == default_conditions()["hover"].oil_temperature_mean_c
    assert np.array_equal(res.truth["true_v_tra_m_s"], again.truth["true_v_tra_m_s"])
    assert np.all(np.isfinite(res.sensors["dp_hp_filter_pa"]))
    with pytest.raises(InputError) as e:
        pcm_phm.simulate(duration=0.1, mission="ems_sar", phase="winch")
    assert e.value.field == "phase" and "winch_hover" in e.value.allowed
    with pytest.raises(InputError) as e:
        pcm_phm.simulate(duration=0.1, mission="ofshore", phase="cruise")
    assert e.value.field == "mission"
    with pytest.raises(InputError):
        pcm_phm.simulate(duration=0.1, phase="cruise")  # a phase needs its mission


def test_cli_mission_figure_and_bad_names(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "m.png"
    assert main(["mission", "ems_sar", "--out", str(out), "--seed", "2", "--step", "0.2"]) == 0
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "ems_sar" in capsys.readouterr().out
    bad = tmp_path / "b.png"
    assert main(["mission", "trainin", "--out", str(bad)]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and "did you mean 'training'?" in err
    assert err.startswith("pcm-phm mission: error: NAME='trainin'") and not bad.exists()
    snap = tmp_path / "s.parquet"
    argv = ["simulate", "--occlusion", "0.1", "--duration", "0.05", "--out", str(snap)]
    assert main([*argv, "--mission", "utility", "--phase", "hook_up_hover"]) == 0
    assert "utility/hook_up_hover (hover)" in capsys.readouterr().out
    assert main([*argv, "--overwrite", "--mission", "utility", "--phase", "hookup"]) == 2
    err = capsys.readouterr().err
    assert "--phase='hookup'" in err and "did you mean 'hook_up_hover'?" in err
    assert math.isfinite(out.stat().st_size)
