"""Validation of the simulated PCM network (issue 2): conservation, pump, compensator, relief
and check valves, clogging, robustness and determinism. Short raw runs (0.2-0.4 s)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pcm_phm.physics import network as nw
from pcm_phm.physics.fluid import P_ATM_PA, get_fluid
from pcm_phm.physics.hp_filter import filter_coefficients
from pcm_phm.physics.model import initial_state, pack_parameters, run_snapshot
from pcm_phm.physics.params import default_params
from pcm_phm.simulation import simulate

DT = default_params().numerics.time_step_s
DECIM = 20  # 1 kHz output at the default step
SETTLE_STEPS = int(round(0.1 / (DT * DECIM))) * DECIM


def _n_total(duration_s: float) -> int:
    return SETTLE_STEPS + int(round(duration_s / (DT * DECIM))) * DECIM


@pytest.fixture(scope="module")
def raw_run():  # type: ignore[no-untyped-def]
    res = simulate(0.3, "manoeuvre", 0.2, seed=1, keep_raw=True)
    assert res.snapshot is not None
    return res


def test_node_and_global_flow_balances(raw_run) -> None:  # type: ignore[no-untyped-def]
    c = raw_run.snapshot.channel
    scale = float(np.max(np.abs(c("q_pump_m3s"))))
    store = [c(f"q_store{k}_m3s") for k in range(1, 8)]
    nodes = [
        c("q_pump_m3s") - c("q_case_m3s") - c("q_check_m3s"),
        c("q_check_m3s") - c("q_hp_filter_m3s"),
        c("q_hp_filter_m3s") - c("q_orifice_m3s"),
        c("q_orifice_m3s") - c("q_relief_m3s") - c("q_supply_line_m3s"),
        c("q_supply_line_m3s") - c("q_users_m3s") - c("q_leak_m3s"),
        c("q_users_m3s") + c("q_leak_m3s") - c("q_return_line_m3s"),
        c("q_return_line_m3s") + c("q_relief_m3s") - c("q_lp_filter_m3s"),
    ]
    for k, (net, st) in enumerate(zip(nodes, store, strict=True)):
        assert np.max(np.abs(net - st)) < 1e-10 * scale, f"node {k + 1}"
    # pump delivery - case leak = users + leakages + relief + storage of the HP side
    hp = (
        c("q_pump_m3s")
        - c("q_case_m3s")
        - (c("q_users_m3s") + c("q_leak_m3s") + c("q_relief_m3s") + sum(store[:5]))
    )
    assert np.max(np.abs(hp)) < 1e-10 * scale
    # the flows are not trivially equal: storage and leakage are both significant
    assert np.max(np.abs(store[0])) > 1e-3 * scale
    assert np.mean(c("q_leak_m3s")) > 1e-3 * np.mean(c("q_pump_m3s"))


def test_global_fluid_volume_is_conserved(raw_run) -> None:  # type: ignore[no-untyped-def]
    """Reservoir volume + fluid volume taken up by compression of each node (V_k int dp/beta,
    with the fluid law's bulk modulus) is constant."""
    c = raw_run.snapshot.channel
    p = default_params()
    fl = get_fluid(p.fluid.name)
    P = pack_parameters(
        p, fl, raw_run.temperature_c, raw_run.occlusion, raw_run.info["load_pressure_pa"]
    )
    k0 = SETTLE_STEPS  # after the settling transient
    total = c("v_reservoir_m3")[k0:].copy()
    for k in range(7):
        pk = c(f"p{k + 1}_pa")[k0:]
        inv = 1.0 / fl.bulk_modulus_pa(pk)
        total += P[nw.P_V1 + k] * np.concatenate(
            [[0.0], np.cumsum(0.5 * (inv[1:] + inv[:-1]) * np.diff(pk))]
        )
    pumped = float(np.sum(c("q_pump_m3s")[k0:]) * DT)
    case = float(np.sum(c("q_case_m3s")[k0:]) * DT)
    drift = float(np.max(np.abs(total - total[0])))
    assert drift < 1e-4 * pumped
    assert drift < 1e-2 * case  # losing the case drain would show


def test_mean_pump_flow_and_ripple_at_full_stroke() -> None:
    """Compensator disabled: theta = theta_max; mean delivery z A_p omega R tan(theta)/pi
    (within the port-smoothing bias) minus the laminar case leakage; ripple at 18 per rev."""
    p = default_params().replace("compensator", enabled=False)
    res = simulate(0.0, "ground", 0.3, seed=2, params=p, keep_raw=True)
    c = res.snapshot.channel  # type: ignore[union-attr]
    pp = p.pump
    k0 = SETTLE_STEPS
    rev = 2 * math.pi / pp.speed_rad_s
    n = int(round(int((res.snapshot.time_s.size - k0) * DT / rev) * rev / DT))  # type: ignore[union-attr]
    sl = slice(k0, k0 + n)
    theta = c("theta_rad")[sl]
    assert np.allclose(theta, pp.theta_max_rad, rtol=1e-4)
    a_p = 0.25 * math.pi * pp.piston_diameter_m**2
    q_th = (
        pp.n_pistons
        * a_p
        * pp.speed_rad_s
        * pp.pitch_radius_m
        * math.tan(pp.theta_max_rad)
        / math.pi
    )
    q_geo = float(np.mean(c("q_pump_m3s")[sl]))
    assert q_geo == pytest.approx(q_th, rel=0.01)
    assert q_geo > q_th  # the smoothed port timing only adds a small positive bias
    # net delivery into the circuit = geometric - laminar case leakage (g (p1 - p_res))
    P = pack_parameters(p, get_fluid(), res.temperature_c, 0.0, res.info["load_pressure_pa"])
    leak = P[nw.P_GCASE] * (c("p1_pa")[sl] - c("p_reservoir_pa")[sl])
    assert np.allclose(c("q_case_m3s")[sl], leak, rtol=1e-12)
    q_net = float(np.mean(c("q_check_m3s")[sl]))
    assert q_net == pytest.approx(q_th - float(np.mean(leak)), rel=0.01)
    assert float(np.mean(leak)) > 0.01 * q_th
    # ripple: dominant frequency of the pump flow and of the pump pressure = 18 x shaft
    f_shaft = pp.speed_rad_s / (2 * math.pi)
    for name in ("q_pump_m3s", "p1_pa"):
        x = c(name)[sl]
        tt = np.arange(x.size)
        x = x - np.polyval(np.polyfit(tt, x, 1), tt)  # slow pressure drift out
        spec = np.abs(np.fft.rfft(x * np.hanning(x.size)))
        freqs = np.fft.rfftfreq(x.size, DT)
        spec[freqs < 2 * f_shaft] = 0.0  # above the shaft frequency: the ripple band
        f_peak = freqs[np.argmax(spec)]
        assert f_peak == pytest.approx(2 * pp.n_pistons * f_shaft, rel=0.01), name


def _step_demands(duration_s: float, levels: list[tuple[float, float]]) -> np.ndarray:
    """Equal demanded speed [m/s] on all actuators, stepping to ``levels`` (t_start_s, v)."""
    n = _n_total(duration_s)
    t = np.arange(n + 1) * DT - SETTLE_STEPS * DT
    v = np.zeros(n + 1)
    for t_start, level in levels:
        v[t >= t_start] = level
    return np.repeat(v[:, None], 4, axis=1)


def test_compensator_holds_207_bar_through_demand_steps() -> None:
    levels = [(-1.0, 0.005), (0.1, 0.045), (0.2, 0.015), (0.3, 0.03)]
    res = simulate(0.0, "hover", 0.4, seed=3, demands_m_s=_step_demands(0.4, levels))
    t = res.time_s
    p_pump = res.truth["true_p_pump_pa"]
    q_users = res.truth["true_q_users_m3s"]
    report = []
    for i, (t_start, _) in enumerate(levels):
        t_a = max(t_start, 0.0) + 0.04  # settled
        t_b = levels[i + 1][0] if i + 1 < len(levels) else t[-1]
        m = (t > t_a) & (t <= t_b)
        p_mean = float(np.mean(p_pump[m]))
        w = (t > max(t_start, 0.0)) & (t <= t_b)
        report.append(
            (
                t_start,
                float(np.mean(q_users[m])) * 6e4,
                p_mean / 1e5,
                float(p_pump[w].min()) / 1e5,
                float(p_pump[w].max()) / 1e5,
            )
        )
        assert p_mean == pytest.approx(2.07e7, rel=0.02), report[-1]
    print("step start [s], users [L/min], plateau / min / max pump pressure [bar]:", report)
    flows = [r[1] for r in report]
    assert max(flows) > 3 * min(flows)  # the demand steps really changed the delivery
    assert all(0.95 * 207.0 < r[3] and r[4] < 1.05 * 207.0 for r in report)  # transient peaks


def test_relief_valve_cracks_at_its_setting_with_users_blocked() -> None:
    p = default_params().replace("compensator", enabled=False)
    rv = p.relief_valve
    n = _n_total(0.2)
    res = simulate(
        0.0, "ground", 0.2, seed=4, params=p, demands_m_s=np.zeros((n + 1, 4)), keep_raw=True
    )
    c = res.snapshot.channel  # type: ignore[union-attr]
    sl = slice(SETTLE_STEPS, None)
    dp_relief = c("p4_pa")[sl] - c("p7_pa")[sl]
    assert np.all(c("q_users_m3s")[sl] == 0.0)
    # the whole pump delivery (less leakages) goes through the relief valve ...
    q_in = np.mean(c("q_pump_m3s")[sl] - c("q_case_m3s")[sl] - c("q_leak_m3s")[sl])
    assert float(np.mean(c("q_relief_m3s")[sl])) == pytest.approx(float(q_in), rel=0.01)
    # ... at its cracking pressure plus a few % override (spring and flow force at full flow)
    ratio = float(np.mean(dp_relief)) / rv.crack_pressure_pa
    assert 1.0 < ratio < 1.08
    assert float(np.mean(c("x_relief_m")[sl])) > 0.0


def test_relief_valve_stays_closed_below_its_setting(raw_run) -> None:  # type: ignore[no-untyped-def]
    c = raw_run.snapshot.channel
    sl = slice(SETTLE_STEPS, None)
    assert np.max(c("p4_pa")[sl] - c("p7_pa")[sl]) < default_params().relief_valve.crack_pressure_pa
    assert np.max(np.abs(c("q_relief_m3s")[sl])) < 1e-3 * np.mean(c("q_pump_m3s")[sl])


def test_check_valve_kernel_blocks_reverse_flow() -> None:
    p = default_params()
    P = pack_parameters(p, get_fluid(), 40.0, 0.0)
    cv = p.check_valve
    rho = P[nw.P_RHO]
    open_q, _ = nw.valve_flow(-2.0e7, cv.max_lift_m, P, nw.P_CV)
    # seated: the stop pushes the poppet slightly below the seat
    for dp in (-1e5, -2e7):
        x_seat = (
            -(
                cv.crack_pressure_pa * 0.25 * math.pi * cv.seat_diameter_m**2
                - 0.25 * math.pi * cv.seat_diameter_m**2 * dp
            )
            / P[nw.P_STOPK]
        )
        q, _ = nw.valve_flow(dp, x_seat, P, nw.P_CV)
        bound = (
            cv.cd_max
            * (cv.leak_area_m2 + math.pi * cv.seat_diameter_m * P[nw.P_STOPW])
            * math.sqrt(2 * abs(dp) / rho)
        )
        assert -bound <= q < 0.0
        assert abs(q) < 1e-3 * abs(open_q)


def test_check_valve_prevents_backflow_when_the_pump_stops() -> None:
    """Swashplate at zero stroke, pump outlet at reservoir pressure, circuit at 207 bar: the
    check valve closes and the circuit drains through the actuators, not back into the pump."""
    p = default_params().replace("compensator", crack_pressure_pa=1.0e3, full_off_pressure_pa=2.0e3)
    P = pack_parameters(p, get_fluid(), 40.0, 0.0)
    y0 = initial_state(p, P, 0.0)
    y0[0] = P_ATM_PA + 3.5e5
    y0[1:5] = P_ATM_PA + 2.07e7
    y0[nw.Y_TH] = 0.0
    y0[nw.Y_XCV] = 0.0
    y0[nw.Y_QSL] = y0[nw.Y_QRL] = 0.0
    n = 4000
    snap = run_snapshot(P, y0, np.zeros((n + 1, 4)), DT, 1)
    c = snap.channel
    back = -np.minimum(c("q_check_m3s"), 0.0)
    drained = float(np.sum(c("q_leak_m3s")) * DT)
    assert float(np.sum(back) * DT) < 0.01 * drained
    assert c("p2_pa")[-1] - P_ATM_PA < 0.6 * 2.07e7  # the circuit drains through the users ...
    assert np.max(c("p1_pa")) < P_ATM_PA + 1.0e6  # ... the pump outlet is not refilled from it
    assert np.all(c("x_check_m") < 1e-6)
    assert np.all(np.isfinite(snap.channels))


def test_simulated_filter_dp_follows_the_filter_law(raw_run) -> None:  # type: ignore[no-untyped-def]
    c = raw_run.snapshot.channel
    p = default_params()
    fl = get_fluid()
    mu = float(fl.dynamic_viscosity_pa_s(raw_run.temperature_c))
    rho = float(fl.density_kg_m3(raw_run.temperature_c))
    coef = filter_coefficients(p.hp_filter, raw_run.occlusion, mu, rho)
    q = c("q_hp_filter_m3s")
    # the recorded flow is the last Newton evaluation moved along its linearisation (so that
    # every node balance holds exactly); a step accepted after one correction leaves the law's
    # residual at the size of the next correction, predicted below tol (measured: <= 0.025 Pa
    # in manoeuvre, cruise and ground runs at occlusions 0.3-0.8)
    tol = p.numerics.newton_tol_pa
    assert np.max(np.abs(c("p2_pa") - c("p3_pa") - coef.dp(q))) < 0.1 * tol


def test_filter_dp_rises_with_occlusion_and_full_jamming_is_finite() -> None:
    dps, qs = [], []
    for occ in (0.0, 0.5, 0.9, 1.0):
        res = simulate(occ, "cruise", 0.2, seed=5)
        df = res.to_pandas()
        assert np.all(np.isfinite(df.to_numpy(dtype=float)))
        dps.append(float(df["true_dp_hp_filter_pa"].mean()))
        qs.append(float(df["true_q_hp_filter_m3s"].mean()))
    assert all(b > a for a, b in zip(dps, dps[1:], strict=False))
    # jammed: the filter takes almost all of the supply pressure, flow collapses
    assert dps[-1] > 50 * dps[0]
    assert qs[-1] < qs[0]


def test_same_seed_same_output_other_seed_differs() -> None:
    a = simulate(0.2, "hover", 0.2, seed=11).to_pandas()
    b = simulate(0.2, "hover", 0.2, seed=11).to_pandas()
    c = simulate(0.2, "hover", 0.2, seed=12).to_pandas()
    assert a.equals(b)
    assert not a["p_supply_pa"].equals(c["p_supply_pa"])
    for col in (
        "time_s",
        "p_supply_pa",
        "dp_hp_filter_pa",
        "dp_orifice_pa",
        "t_oil_c",
        "x_mra1_m",
        "x_mra2_m",
        "x_mra3_m",
        "x_tra_m",
        "true_q_pump_m3s",
        "true_q_hp_filter_m3s",
        "true_dp_hp_filter_pa",
        "true_mu_pa_s",
        "true_occlusion",
    ):
        assert col in a.columns
    assert 1.0 / np.median(np.diff(a["time_s"])) >= 500.0
