"""From a simulated snapshot to database records (one row per window).

Each window gives the means of the sensor readings, the virtual flow sensor
``q_orifice_m3s`` (calibrated orifice with the theoretical density, per sample then averaged)
and ``q_actuators_lvdt_m3s = sum_i A_i mean|v_i|`` with ``v_i`` from the LVDT positions
differentiated by a Savitzky-Golay filter (noise-robust, Savitzky & Golay 1964), plus truths.
"""

from __future__ import annotations

import functools
from typing import Any

import numpy as np

from pcm_phm.physics.fluid import FluidLaw
from pcm_phm.physics.params import PCMParams
from pcm_phm.physics.sensor_registry import simulated_sensors
from pcm_phm.physics.sensors import orifice_flow_estimate
from pcm_phm.simulation import ACTUATORS, SimulationResult

SAVGOL_WINDOW = 51  # samples of the LVDT derivative filter (51 ms at 1 kHz)
SAVGOL_ORDER = 2


@functools.lru_cache(maxsize=8)
def _savgol_derivative(win: int, order: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The Savitzky-Golay first derivative at unit spacing as linear maps of the samples:
    (interior kernel, y[i] = kernel @ x[i-h:i+h+1]; left edge matrix, y[:h] = L @ x[:win];
    right edge matrix, y[-h:] = R @ x[-win:]), h = win // 2. The edges are the derivative of
    the least-squares polynomial of ``order`` through the ``win`` samples at that end (what
    ``scipy.signal.savgol_filter(mode="interp")`` does), in coordinates centred on the window
    for conditioning."""
    h = win // 2
    t = np.arange(win, dtype=float) - h
    vander = np.vander(t, order + 1, increasing=True)  # win x (order + 1)
    fit = np.linalg.pinv(vander)  # polynomial coefficients from the window's samples
    powers = np.arange(order + 1)
    dvander = powers * np.where(powers > 0, t[:, None], 1.0) ** np.maximum(powers - 1, 0)
    deriv = dvander @ fit  # win x win: the fitted polynomial's derivative at every sample
    return deriv[h].copy(), deriv[:h].copy(), deriv[h + 1 :].copy()


def lvdt_speeds(x_m: np.ndarray, dt_s: float) -> np.ndarray:
    """Speed [m/s] from LVDT positions [m] sampled every ``dt_s`` [s] (Savitzky-Golay derivative,
    window :data:`SAVGOL_WINDOW`, order :data:`SAVGOL_ORDER`, polynomial fits at the ends; equal
    to ``scipy.signal.savgol_filter(x_m, win, order, deriv=1, delta=dt_s)`` to round-off, from
    precomputed linear maps: scipy's per-call edge fits were a fifth of a snapshot's cost)."""
    x = np.asarray(x_m, dtype=float)
    win = min(SAVGOL_WINDOW, (len(x) // 2) * 2 - 1)
    if win <= SAVGOL_ORDER:
        return np.gradient(x, dt_s)
    kernel, left, right = _savgol_derivative(win, SAVGOL_ORDER)
    h = win // 2
    y = np.empty_like(x)
    y[h : len(x) - h] = np.correlate(x, kernel, mode="valid")
    y[:h] = left @ x[:win]
    y[len(x) - h :] = right @ x[-win:]
    return y / dt_s


def window_records(
    res: SimulationResult, n_windows: int, params_nominal: PCMParams, fluid_th: FluidLaw
) -> list[dict[str, Any]]:
    """Window means of one snapshot. ``params_nominal`` gives the areas and orifice calibration
    the monitoring system knows (nominal, not the perturbed truth). A registered simulated
    sensor's columns (:mod:`pcm_phm.physics.sensor_registry`) come last, as window means."""
    s, tr = res.sensors, res.truth
    n = len(res.time_s)
    dt = float(res.time_s[1] - res.time_s[0])
    q_co = orifice_flow_estimate(s["dp_orifice_pa"], s["t_oil_c"], params_nominal.orifice, fluid_th)
    areas = params_nominal.actuators.area_m2
    q_lvdt = np.zeros(n)
    for a, area in zip(ACTUATORS, areas, strict=True):
        q_lvdt += area * np.abs(lvdt_speeds(s[f"x_{a}_m"], dt))
    edges = np.linspace(0, n, n_windows + 1).astype(int)
    # the registered simulated sensors' columns, after the simulator's own (window means)
    extra = [c for info in simulated_sensors() for c in info.columns if c in s]
    rows = []
    for w in range(n_windows):
        sl = slice(edges[w], edges[w + 1])
        rows.append(
            {
                "window": w,
                "dp_hp_filter_pa": float(np.mean(s["dp_hp_filter_pa"][sl])),
                "dp_orifice_pa": float(np.mean(s["dp_orifice_pa"][sl])),
                "q_orifice_m3s": float(np.mean(q_co[sl])),
                "q_actuators_lvdt_m3s": float(np.mean(q_lvdt[sl])),
                "t_oil_c": float(np.mean(s["t_oil_c"][sl])),
                "p_supply_pa": float(np.mean(s["p_supply_pa"][sl])),
                # the on/off indicators: 1 if on at any sample of the window
                "lp_filter_indicator": float(np.any(s["lp_filter_indicator"][sl])),
                "oil_level_switch": float(np.any(s["oil_level_switch"][sl])),
                "true_q_hp_filter_m3s": float(np.mean(tr["true_q_hp_filter_m3s"][sl])),
                "true_dp_hp_filter_pa": float(np.mean(tr["true_dp_hp_filter_pa"][sl])),
                "true_mu_pa_s": float(np.mean(tr["true_mu_pa_s"][sl])),
                "true_q_users_m3s": float(np.mean(tr["true_q_users_m3s"][sl])),
                "true_q_leak_m3s": float(np.mean(tr["true_q_leak_m3s"][sl])),
                **{c: float(np.mean(s[c][sl])) for c in extra},
            }
        )
    return rows
