"""The fixed-step IMEX BDF2 integrator against scipy's Radau at tight tolerance, on the same
right-hand side (:func:`pcm_phm.physics.network.rhs`), over a short settled window."""

from __future__ import annotations

import numpy as np
import pytest

from pcm_phm.physics import network as nw
from pcm_phm.physics.fluid import get_fluid
from pcm_phm.physics.model import initial_state, pack_parameters, reference_solution, run_snapshot
from pcm_phm.physics.params import default_params
from pcm_phm.scenarios.conditions import demanded_speeds, get_condition

WINDOW_S = 0.1
SETTLE_S = 0.1


@pytest.mark.parametrize(
    ("condition", "occlusion", "tol_fluct"), [("manoeuvre", 0.3, 0.02), ("hover", 0.9, 0.02)]
)
def test_imex_matches_radau(condition: str, occlusion: float, tol_fluct: float) -> None:
    """RMS error of every pressure trace <= 1 % of its RMS (the goal), and a fraction
    ``tol_fluct`` of its standard deviation (hover has a nearly flat pump pressure)."""
    p = default_params()
    dt = p.numerics.time_step_s
    cond = get_condition(condition)
    vd = demanded_speeds(cond, SETTLE_S + WINDOW_S, dt, np.random.default_rng(3))
    P = pack_parameters(
        p, get_fluid(), cond.oil_temperature_mean_c, occlusion, cond.load_pressure_pa
    )
    y0 = initial_state(
        p, P, float(np.sum(np.abs(vd[0]) * np.asarray(p.actuators.area_m2))) + 2.5e-5
    )
    n_settle = int(round(SETTLE_S / dt))
    y_s = run_snapshot(P, y0, vd[: n_settle + 1], dt, n_settle).final_state
    t0 = n_settle * dt
    snap = run_snapshot(P, y_s, vd[n_settle:], dt, 1, t0)
    ref = reference_solution(
        P, y_s, vd[n_settle:], dt, snap.time_s, t0_s=t0, method="Radau", rtol=1e-7
    )
    assert ref.success
    assert np.allclose(ref.time_s, snap.time_s)
    for k in range(7):
        a = snap.channel(f"p{k + 1}_pa")
        b = ref.states[:, k]
        err = float(np.sqrt(np.mean((a - b) ** 2)))
        assert err <= 0.01 * float(np.sqrt(np.mean(b**2))), f"p{k + 1}"
        assert err <= tol_fluct * float(np.std(b)), f"p{k + 1} against its fluctuation"
    dp_imex = snap.channel("p2_pa") - snap.channel("p3_pa")
    dp_ref = ref.states[:, 1] - ref.states[:, 2]
    assert float(np.mean(dp_imex)) == pytest.approx(float(np.mean(dp_ref)), rel=1e-3)
    q_ref = ref.pump_flow_m3s(P)
    assert float(np.mean(snap.channel("q_pump_m3s"))) == pytest.approx(
        float(np.mean(q_ref)), rel=1e-3
    )
    # the comparison is not vacuous: the window has real dynamics
    assert float(np.std(ref.states[:, 3])) > 1e3
    assert float(np.ptp(ref.states[:, nw.Y_TH])) > 1e-3


def test_rhs_jacobian_matches_central_differences() -> None:
    p = default_params()
    P = pack_parameters(p, get_fluid(), 50.0, 0.4, (3e6, 3e6, 3e6, 3e6))
    y = initial_state(p, P, 1.0e-4)
    y[:7] += np.array([4e5, 2e5, 1e5, -1e5, -3e5, 1e5, 0.0])  # every branch off dp = 0
    y[nw.Y_XCV] = 0.5e-3
    vd = np.full((3, 4), 0.02)
    jac = nw.rhs_jacobian(0.001, y, 0.0, 0.01, vd, P)
    for j in (0, 3, 5, nw.Y_QSL, nw.Y_TH, nw.Y_XCV):
        h = 1e-6 * max(abs(y[j]), nw.STATE_SCALES[j])
        yp, ym = y.copy(), y.copy()
        yp[j] += h
        ym[j] -= h
        fd = (nw.rhs(0.001, yp, 0.0, 0.01, vd, P) - nw.rhs(0.001, ym, 0.0, 0.01, vd, P)) / (2 * h)
        assert np.allclose(jac[:, j], fd, rtol=1e-3, atol=1e-6 * np.max(np.abs(fd)))


@pytest.mark.parametrize(("condition", "occlusion"), [("cruise", 0.3), ("hover", 0.9)])
def test_newton_steps_accepted_after_one_correction_are_invisible_to_the_sensors(
    condition: str, occlusion: float
) -> None:
    """Most steps take one Newton correction (its predicted successor below ``newton_tol_pa``),
    one in 16 at least two (the quadratic rate's re-measurement). Against Newton iterated to a
    1e-6 Pa correction on every step the pressures drift a little further than the tolerance
    (up to ~220 Pa at the pump outlet's ripple peaks over 0.4 s, far below the ~600 Pa RMS time-step
    error against Radau), but below every sensor's resolution: the two ΔP transducers' 10 Pa
    and the supply-pressure transducer's 1 kPa."""
    p = default_params()
    dt = p.numerics.time_step_s
    cond = get_condition(condition)
    n = 4000
    vd = demanded_speeds(cond, n * dt, dt, np.random.default_rng(5))
    P = pack_parameters(
        p, get_fluid(), cond.oil_temperature_mean_c, occlusion, cond.load_pressure_pa
    )
    y0 = initial_state(
        p, P, float(np.sum(np.abs(vd[0]) * np.asarray(p.actuators.area_m2))) + 2.5e-5
    )
    fast = run_snapshot(P, y0, vd, dt, 1)
    tight = P.copy()
    tight[nw.P_NTOL] = 1e-6
    ref = run_snapshot(tight, y0, vd, dt, 1)
    assert 1.0 + 1.0 / nw.FULL_CHECK_STEPS <= fast.newton_iterations / n < 1.5
    assert ref.newton_iterations / n > 2.0

    def dev(a: str, b: str | None = None) -> float:
        x = fast.channel(a) - (fast.channel(b) if b else 0.0)
        y = ref.channel(a) - (ref.channel(b) if b else 0.0)
        return float(np.max(np.abs(x - y)))

    sens = p.sensors
    assert dev("p2_pa", "p3_pa") < sens.dp_hp_filter.resolution
    assert dev("p3_pa", "p4_pa") < sens.dp_orifice.resolution
    for k in range(7):
        assert dev(f"p{k + 1}_pa") < sens.supply_pressure.resolution, f"p{k + 1}"
