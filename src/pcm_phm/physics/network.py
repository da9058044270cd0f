"""The PCM hydraulic network and its compiled integrator.

Network form (Modelica.Fluid / Simscape style): 7 pressure nodes and algebraic or inertive
branches alternate.

```
 reservoir ─pump─► n1 ─check valve─► n2 ─HP filter─► n3 ─orifice─► n4 ─supply line (L)─► n5
     ▲    └case leak┘                                              │relief            │ users:
     │                                                             ▼                  │ 3 MRA + TRA
     └──LP filter(+bypass)── n7 ◄──────return line (L)─────────── n6 ◄───────────────┘ (+ leakages)
```

State vector ``y`` (21): ``p1..p7`` [Pa abs], ``q_sl, q_rl`` (line flows) [m^3/s], swashplate
``theta, theta_dot`` [rad, rad/s], check valve ``x, v``, relief valve ``x, v`` [m, m/s], four
actuator positions [m], reservoir oil volume [m^3].

Node law ``dp/dt = beta_eff(p)/V sum Q``; line law ``rho L/A dQ/dt = dp - dp_loss(Q)``; poppet
``m x'' = A_s dp - F_flow - k (x + x0) - c x' + F_stop``; swashplate (pressure compensator)
``theta'' = wn^2 (theta_t(p1) - theta) - 2 zeta wn theta'``; pump delivery from the kinematics
of 9 chambers ``Q = A_p sum_i sp(s_i')``, ``s_i' = R (omega tan(theta) sin(phi_i) +
theta' sec^2(theta) (1 - cos(phi_i)))``.

The integrator (:func:`integrate`) is a fixed-step IMEX scheme: pressures and line flows by
BDF2 (backward Euler on the first step) with Newton iterations on the analytic 9x9 Jacobian
(to a correction below ``newton_tol_pa``, or one correction whose predicted successor, from the
measured quadratic rate, is below it: against Newton iterated to convergence the pressures then
move by at most ~220 Pa over a snapshot, the filter ΔP by ~6 Pa, below every sensor's resolution
and far below the time step's error);
poppets, swashplate, actuators and reservoir by semi-implicit Euler (linear implicit in spring,
damping and stop forces). :func:`rhs` is the same model as a plain ODE right-hand side for
scipy's stiff solvers.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from numpy.typing import NDArray

from pcm_phm.physics.laws import (
    line_loss_kernel,
    orifice_kernel,
    quadratic_resistance_kernel,
    smooth_min_kernel,
    smooth_pos_kernel,
    smooth_step_kernel,
)

N_NODES = 7
N_IMPLICIT = 9  # 7 pressures + 2 line flows
N_STATES = 21
# state indices
Y_P1, Y_QSL, Y_QRL = 0, 7, 8
Y_TH, Y_THD, Y_XCV, Y_VCV, Y_XRV, Y_VRV, Y_XACT, Y_VRES = 9, 10, 11, 12, 13, 14, 15, 19

# packed parameter indices (see pack_parameters)
PARAM_NAMES = (
    "rho", "nu", "mu", "beta_l", "beta_dp", "air0", "poly_n", "patm",
    "n_pist", "omega", "a_piston", "r_pitch", "th_max", "g_case", "port_eps",
    "comp_crack", "comp_full", "comp_wn", "comp_zeta", "comp_on",
    "cv_as", "cv_ds", "cv_m", "cv_c", "cv_k", "cv_x0", "cv_xmax", "cv_cd", "cv_lamc", "cv_cosj", "cv_leak",
    "rv_as", "rv_ds", "rv_m", "rv_c", "rv_k", "rv_x0", "rv_xmax", "rv_cd", "rv_lamc", "rv_cosj", "rv_leak",
    "f_a", "f_b",
    "or_area", "or_dh", "or_cd", "or_lamc",
    "sl_len", "sl_d", "sl_k", "rl_len", "rl_d", "rl_k",
    "lp_a", "lp_b", "lp_crack", "lp_g",
    "res_p0", "res_k", "res_v0",
    "act_area0", "act_area1", "act_area2", "act_area3",
    "act_amax0", "act_amax1", "act_amax2", "act_amax3",
    "act_glam0", "act_glam1", "act_glam2", "act_glam3",
    "act_alt0", "act_alt1", "act_alt2", "act_alt3",
    "act_pload0", "act_pload1", "act_pload2", "act_pload3",
    "valve_cd", "stop_k", "stop_w", "gain_circuit", "gain_utility", "util_area",
    "v1", "v2", "v3", "v4", "v5", "v6", "v7",
    "newton_tol", "newton_iter",
)
(P_RHO, P_NU, P_MU, P_BETA_L, P_BETA_DP, P_AIR0, P_POLYN, P_PATM,
 P_NPIST, P_OMEGA, P_APIST, P_RPITCH, P_THMAX, P_GCASE, P_PORTEPS,
 P_CCRACK, P_CFULL, P_CWN, P_CZETA, P_CON,
 P_CV, _cv1, _cv2, _cv3, _cv4, _cv5, _cv6, _cv7, _cv8, _cv9, _cv10,
 P_RV, _rv1, _rv2, _rv3, _rv4, _rv5, _rv6, _rv7, _rv8, _rv9, _rv10,
 P_FA, P_FB,
 P_ORA, P_ORDH, P_ORCD, P_ORLAMC,
 P_SLLEN, P_SLD, P_SLK, P_RLLEN, P_RLD, P_RLK,
 P_LPA, P_LPB, P_LPCRACK, P_LPG,
 P_RESP0, P_RESK, P_RESV0,
 P_AAREA, _a1, _a2, _a3, P_AMAX, _m1, _m2, _m3, P_AGLAM, _g1, _g2, _g3, P_AALT, _t1, _t2, _t3,
 P_APLOAD, _l1, _l2, _l3,
 P_VALVECD, P_STOPK, P_STOPW, P_GCIRC, P_GUTIL, P_UTILA,
 P_V1, _v2, _v3, _v4, _v5, _v6, _v7,
 P_NTOL, P_NITER) = range(len(PARAM_NAMES))
N_PARAMS = len(PARAM_NAMES)
# valve parameter offsets relative to P_CV / P_RV
V_AS, V_DS, V_M, V_C, V_K, V_X0, V_XMAX, V_CD, V_LAMC, V_COSJ, V_LEAK = range(11)

# recorded channels
CHANNELS = (
    "p1_pa", "p2_pa", "p3_pa", "p4_pa", "p5_pa", "p6_pa", "p7_pa",
    "q_pump_m3s", "q_case_m3s", "q_check_m3s", "q_hp_filter_m3s", "q_orifice_m3s", "q_relief_m3s",
    "q_supply_line_m3s", "q_return_line_m3s", "q_lp_filter_m3s", "q_users_m3s", "q_leak_m3s",
    "theta_rad", "x_check_m", "x_relief_m",
    "x_mra1_m", "x_mra2_m", "x_mra3_m", "x_tra_m",
    "v_mra1_m_s", "v_mra2_m_s", "v_mra3_m_s", "v_tra_m_s",
    "v_reservoir_m3", "p_reservoir_pa",
    "q_store1_m3s", "q_store2_m3s", "q_store3_m3s", "q_store4_m3s", "q_store5_m3s", "q_store6_m3s",
    "q_store7_m3s", "q_utility_m3s",
)
N_CHANNELS = len(CHANNELS)
C_STORE = CHANNELS.index("q_store1_m3s")

# work array ``extra`` of branch_flows: 0 q_case, 1 q_check, 2 q_filter, 3 q_orifice, 4-7 user
# flows, 8-14 beta/V of the nodes, 15 q_relief, 16 q_lp, 17 q_users, 18 q_leak, 19 p_reservoir,
# then the branch conductances dQ/d(dp) [m^3/(s Pa)] used to update the flows to the final
# Newton iterate without another evaluation.
E_GCASE, E_GCV, E_GF, E_GOR, E_GRV, E_GLP, E_GUTOT, E_GLTOT, E_GU = 20, 21, 22, 23, 24, 25, 26, 27, 28
E_QUTIL, E_GUTIL = 32, 33  # utility consumer flow and conductance
N_EXTRA = 34
# elimination order of the implicit block: the network is a ring p1-p2-p3-p4-q_sl-p5-p6-q_rl-p7
# (-p4 through the relief valve), so in this order I - gamma dt J is tridiagonal plus the two
# corner entries (p4, p7) and (p7, p4).
RING = (0, 1, 2, 3, 7, 4, 5, 8, 6)
FULL_CHECK_STEPS = 16  # steps between Newton iterations run to the tolerance (integrate)


@njit(cache=True)
def bulk_modulus(p: float, P: NDArray[np.float64]) -> float:
    """Effective bulk modulus [Pa] at absolute pressure ``p`` (same law as FluidLaw.bulk_modulus_pa)."""
    pp = max(p, 1.0e3)
    beta_l = P[P_BETA_L] + P[P_BETA_DP] * pp
    eps0 = P[P_AIR0]
    n = P[P_POLYN]
    gas = eps0 * (P[P_PATM] / pp) ** (1.0 / n)
    eps = gas / ((1.0 - eps0) + gas)
    return 1.0 / ((1.0 - eps) / beta_l + eps / (n * pp))


@njit(cache=True)
def pump_delivery(phase: float, theta: float, theta_dot: float, P: NDArray[np.float64]) -> float:
    """Instantaneous pump delivery [m^3/s] from the kinematics of the chambers at shaft ``phase``."""
    n = int(P[P_NPIST])
    r = P[P_RPITCH]
    om = P[P_OMEGA]
    th = smooth_pos_kernel(theta, 1e-4)
    tan_t = math.tan(th)
    sec2 = 1.0 + tan_t * tan_t
    # port-timing smoothing relative to the current stroke (a width fixed at full stroke gave
    # a spurious delivery of n A_p eps/2, 5 % of the full flow, at zero stroke)
    eps = P[P_PORTEPS] * r * om * tan_t
    q = 0.0
    sn = math.sin(phase)
    cs = math.cos(phase)
    ds = math.sin(2.0 * math.pi / n)
    dc = math.cos(2.0 * math.pi / n)
    a1 = r * om * tan_t
    a2 = r * theta_dot * sec2
    for _i in range(n):
        q += smooth_pos_kernel(a1 * sn + a2 * (1.0 - cs), eps)
        sn, cs = sn * dc + cs * ds, cs * dc - sn * ds
    return P[P_APIST] * q


@njit(cache=True)
def theta_target(p1: float, P: NDArray[np.float64]) -> float:
    """Swashplate angle [rad] the compensator demands at pump outlet pressure ``p1`` [Pa abs]."""
    if P[P_CON] < 0.5:
        return P[P_THMAX]
    s = (P[P_CFULL] - p1) / (P[P_CFULL] - P[P_CCRACK])
    # smooth clip of s to [0, 1]
    e = 0.02
    s = smooth_pos_kernel(s, e) - smooth_pos_kernel(s - 1.0, e)
    return P[P_THMAX] * s


@njit(cache=True)
def valve_flow(dp: float, x: float, P: NDArray[np.float64], o: int) -> tuple[float, float]:
    """Poppet valve flow [m^3/s] and dQ/ddp at lift ``x`` [m] (o = P_CV or P_RV)."""
    lift = smooth_pos_kernel(x, P[P_STOPW])
    area = math.pi * P[o + V_DS] * lift + P[o + V_LEAK]
    dh = 2.0 * lift + 2.0 * P[o + V_LEAK] / (math.pi * P[o + V_DS])
    return orifice_kernel(dp, area, P[P_RHO], P[P_NU], dh, P[o + V_CD], P[o + V_LAMC])


@njit(cache=True)
def valve_forces(dp: float, x: float, v: float, P: NDArray[np.float64], o: int
                 ) -> tuple[float, float, float]:
    """Poppet: net force at (x, v) [N] without spring/damper/stop, plus stop stiffness [N/m] and
    stop damping [N s/m] (for the linear-implicit update)."""
    lift = smooth_pos_kernel(x, P[P_STOPW])
    area = math.pi * P[o + V_DS] * lift
    f_press = P[o + V_AS] * dp
    f_flow = 2.0 * P[o + V_CD] * area * dp * P[o + V_COSJ]
    return f_press - f_flow, 0.0, 0.0


@njit(cache=True)
def stop_force(x: float, v: float, xmax: float, m: float, P: NDArray[np.float64]
               ) -> tuple[float, float, float]:
    """Lift-stop force [N] at x in [0, xmax] and its stiffness dF/dx [N/m] and damping [N s/m]."""
    k = P[P_STOPK]
    w = P[P_STOPW]
    c = 2.0 * math.sqrt(k * m)
    lo = smooth_pos_kernel(-x, w)
    hi = smooth_pos_kernel(x - xmax, w)
    s_lo = smooth_step_kernel(-x, w)
    s_hi = smooth_step_kernel(x - xmax, w)
    f = k * (lo - hi) - c * v * (s_lo + s_hi)
    return f, k * (s_lo + s_hi), c * (s_lo + s_hi)


@njit(cache=True)
def reservoir_pressure(vol: float, P: NDArray[np.float64]) -> float:
    """Reservoir pressure [Pa abs] of the spring accumulator at oil volume ``vol`` [m^3]."""
    return P[P_PATM] + P[P_RESP0] + P[P_RESK] * (vol - P[P_RESV0])


@njit(cache=True)
def branch_flows(z: NDArray[np.float64], y: NDArray[np.float64], qgeo: float, vd: NDArray[np.float64],
                 P: NDArray[np.float64], f: NDArray[np.float64], jac: NDArray[np.float64],
                 extra: NDArray[np.float64], want_jac: bool) -> None:
    """Right-hand side ``f`` of the implicit block z = (p1..p7, q_sl, q_rl) given the mechanical
    states in ``y``; fills ``jac`` (df/dz) if ``want_jac`` and the branch flows in ``extra``."""
    rho = P[P_RHO]
    nu = P[P_NU]
    p1, p2, p3, p4, p5, p6, p7 = z[0], z[1], z[2], z[3], z[4], z[5], z[6]
    qsl, qrl = z[7], z[8]
    pres = reservoir_pressure(y[Y_VRES], P)
    # pump case leakage (laminar)
    qcase = P[P_GCASE] * (p1 - pres)
    g_case = P[P_GCASE]
    # check valve, HP filter, orifice, relief valve
    qcv, gcv = valve_flow(p1 - p2, y[Y_XCV], P, P_CV)
    qf, gf = quadratic_resistance_kernel(p2 - p3, P[P_FA], P[P_FB])
    qor, gor = orifice_kernel(p3 - p4, P[P_ORA], rho, nu, P[P_ORDH], P[P_ORCD], P[P_ORLAMC])
    qrv, grv = valve_flow(p4 - p7, y[Y_XRV], P, P_RV)
    # LP filter with bypass
    qlp, glp = quadratic_resistance_kernel(p7 - pres, P[P_LPA], P[P_LPB])
    bw = 1.0e4
    qbp = P[P_LPG] * smooth_pos_kernel(p7 - pres - P[P_LPCRACK], bw)
    gbp = P[P_LPG] * smooth_step_kernel(p7 - pres - P[P_LPCRACK], bw)
    qlp += qbp
    glp += gbp
    # users: regulated resistances passing A_i |v_i| plus laminar and turbulent leakages
    dpu = p5 - p6
    qu_tot = 0.0
    gu_tot = 0.0
    ql_tot = 0.0
    gl_tot = 0.0
    for i in range(4):
        area = P[P_AAREA + i]
        qreq = area * abs(vd[i])
        qmax, gmax = orifice_kernel(dpu - P[P_APLOAD + i], P[P_AMAX + i], rho, nu,
                                    math.sqrt(P[P_AMAX + i]), P[P_VALVECD], 100.0)
        eq = 1e-7
        qmp = smooth_pos_kernel(qmax, eq)
        gmp = smooth_step_kernel(qmax, eq) * gmax
        qu, dqu = smooth_min_kernel(qreq, qmp, 2.0e-7)
        if qreq < 1e-12:
            qu = 0.0
            dqu = 0.0
        qlt, glt = orifice_kernel(dpu, P[P_AALT + i], rho, nu, math.sqrt(P[P_AALT + i]), 0.6, 100.0)
        qu_tot += qu
        gu_tot += dqu * gmp
        ql_tot += P[P_AGLAM + i] * dpu + qlt
        gl_tot += P[P_AGLAM + i] + glt
        extra[4 + i] = qu * P[P_GCIRC]
        extra[E_GU + i] = dqu * gmp * P[P_GCIRC]
    # circuit shut-off valve (3a): a gain on the flight-control users and their leakages
    qu_tot *= P[P_GCIRC]
    gu_tot *= P[P_GCIRC]
    ql_tot *= P[P_GCIRC]
    gl_tot *= P[P_GCIRC]
    # utility shut-off valve (3b): the accessory line as an orifice from supply to return
    qut, gut = orifice_kernel(p4 - p7, P[P_UTILA] * P[P_GUTIL], rho, nu, math.sqrt(P[P_UTILA]), 0.65, 100.0)
    # lines (inertance states)
    dsl, gsl = line_loss_kernel(qsl, P[P_SLLEN], P[P_SLD], P[P_SLK], rho, nu)
    drl, grl = line_loss_kernel(qrl, P[P_RLLEN], P[P_RLD], P[P_RLK], rho, nu)
    a_sl = 0.25 * math.pi * P[P_SLD] ** 2
    a_rl = 0.25 * math.pi * P[P_RLD] ** 2
    isl = a_sl / (rho * P[P_SLLEN])
    irl = a_rl / (rho * P[P_RLLEN])
    quser = qu_tot + ql_tot
    guser = gu_tot + gl_tot
    # node balances (c = beta/V, evaluated by the caller)
    c = extra[8:15]
    f[0] = c[0] * (qgeo - qcase - qcv)
    f[1] = c[1] * (qcv - qf)
    f[2] = c[2] * (qf - qor)
    f[3] = c[3] * (qor - qrv - qut - qsl)
    f[4] = c[4] * (qsl - quser)
    f[5] = c[5] * (quser - qrl)
    f[6] = c[6] * (qrl + qrv + qut - qlp)
    f[7] = isl * (p4 - p5 - dsl)
    f[8] = irl * (p6 - p7 - drl)
    extra[0] = qcase
    extra[1] = qcv
    extra[2] = qf
    extra[3] = qor
    extra[15] = qrv
    extra[16] = qlp
    extra[17] = qu_tot
    extra[18] = ql_tot
    extra[19] = pres
    extra[E_GCASE] = g_case
    extra[E_GCV] = gcv
    extra[E_GF] = gf
    extra[E_GOR] = gor
    extra[E_GRV] = grv
    extra[E_GLP] = glp
    extra[E_GUTOT] = gu_tot
    extra[E_GLTOT] = gl_tot
    extra[E_QUTIL] = qut
    extra[E_GUTIL] = gut
    if want_jac:
        jac[:, :] = 0.0
        jac[0, 0] = -c[0] * (g_case + gcv)
        jac[0, 1] = c[0] * gcv
        jac[1, 0] = c[1] * gcv
        jac[1, 1] = -c[1] * (gcv + gf)
        jac[1, 2] = c[1] * gf
        jac[2, 1] = c[2] * gf
        jac[2, 2] = -c[2] * (gf + gor)
        jac[2, 3] = c[2] * gor
        jac[3, 2] = c[3] * gor
        jac[3, 3] = -c[3] * (gor + grv + gut)
        jac[3, 6] = c[3] * (grv + gut)
        jac[3, 7] = -c[3]
        jac[4, 4] = -c[4] * guser
        jac[4, 5] = c[4] * guser
        jac[4, 7] = c[4]
        jac[5, 4] = c[5] * guser
        jac[5, 5] = -c[5] * guser
        jac[5, 8] = -c[5]
        jac[6, 3] = c[6] * (grv + gut)
        jac[6, 6] = -c[6] * (grv + gut + glp)
        jac[6, 8] = c[6]
        jac[7, 3] = isl
        jac[7, 4] = -isl
        jac[7, 7] = -isl * gsl
        jac[8, 5] = irl
        jac[8, 6] = -irl
        jac[8, 8] = -irl * grl


@njit(cache=True)
def solve_dense(a: NDArray[np.float64], b: NDArray[np.float64]) -> None:
    """Solve a x = b in place (b <- x) by Gaussian elimination without pivoting: the Newton
    matrix I - gamma dt J of the network is strictly diagonally dominant."""
    n = b.shape[0]
    for k in range(n):
        inv = 1.0 / a[k, k]
        for i in range(k + 1, n):
            m = a[i, k] * inv
            if m != 0.0:
                for j in range(k + 1, n):
                    a[i, j] -= m * a[k, j]
                b[i] -= m * b[k]
    for k in range(n - 1, -1, -1):
        s = b[k]
        for j in range(k + 1, n):
            s -= a[k, j] * b[j]
        b[k] = s / a[k, k]


@njit(cache=True)
def solve_ring(a: NDArray[np.float64], b: NDArray[np.float64]) -> None:
    """Solve a x = b in place (b <- x) for the Newton matrix of the network (9 x 9, sparsity of
    :func:`branch_flows`'s Jacobian): Gaussian elimination without pivoting in the ring order
    :data:`RING`, where the matrix is tridiagonal plus the corners (3, 8) and (8, 3); fill-in
    stays in the last row and column, so it costs O(n) instead of O(n^3)."""
    last = RING[8]
    for k in range(8):
        pk = RING[k]
        pn = RING[k + 1]
        inv = 1.0 / a[pk, pk]
        # row k+1
        m = a[pn, pk] * inv
        if m != 0.0:
            a[pn, pn] -= m * a[pk, pn]
            if k + 1 < 8:
                a[pn, last] -= m * a[pk, last]
            b[pn] -= m * b[pk]
        # last row (p7), when it is not row k+1
        if k + 1 < 8:
            m = a[last, pk] * inv
            if m != 0.0:
                a[last, pn] -= m * a[pk, pn]
                a[last, last] -= m * a[pk, last]
                b[last] -= m * b[pk]
    b[last] = b[last] / a[last, last]
    for k in range(7, -1, -1):
        pk = RING[k]
        pn = RING[k + 1]
        s = b[pk] - a[pk, pn] * b[pn]
        if k + 1 < 8:
            s -= a[pk, last] * b[last]
        b[pk] = s / a[pk, pk]


@njit(cache=True)
def linearised_flows(dz: NDArray[np.float64], extra: NDArray[np.float64]) -> None:
    """Move the branch flows in ``extra`` by their linearisation ``g dDelta p`` for the last
    Newton correction ``dz`` (pressures [Pa]): the recorded flows then satisfy the linear
    system just solved, i.e. every node balance of the discrete scheme, exactly."""
    d1, d2, d3, d4, d5, d6, d7 = dz[0], dz[1], dz[2], dz[3], dz[4], dz[5], dz[6]
    extra[0] += extra[E_GCASE] * d1
    extra[1] += extra[E_GCV] * (d1 - d2)
    extra[2] += extra[E_GF] * (d2 - d3)
    extra[3] += extra[E_GOR] * (d3 - d4)
    extra[15] += extra[E_GRV] * (d4 - d7)
    extra[E_QUTIL] += extra[E_GUTIL] * (d4 - d7)
    extra[16] += extra[E_GLP] * d7
    du = d5 - d6
    for i in range(4):
        extra[4 + i] += extra[E_GU + i] * du
    extra[17] += extra[E_GUTOT] * du
    extra[18] += extra[E_GLTOT] * du


@njit(cache=True)
def poppet_accel_terms(y: NDArray[np.float64], P: NDArray[np.float64], o: int, ix: int, dp: float
                       ) -> tuple[float, float, float, float]:
    """(force at current state [N], effective stiffness [N/m], effective damping [N s/m], mass)."""
    x = y[ix]
    v = y[ix + 1]
    m = P[o + V_M]
    f_net, _, _ = valve_forces(dp, x, v, P, o)
    fs, ks, cs = stop_force(x, v, P[o + V_XMAX], m, P)
    force = f_net - P[o + V_K] * (x + P[o + V_X0]) - P[o + V_C] * v + fs
    return force, P[o + V_K] + ks, P[o + V_C] + cs, m


@njit(cache=True)
def rhs(t: float, y: NDArray[np.float64], t0: float, dt_in: float, vd_grid: NDArray[np.float64],
        P: NDArray[np.float64]) -> NDArray[np.float64]:
    """dy/dt of the full model at time ``t`` [s]; demanded speeds linearly interpolated from
    ``vd_grid`` (n, 4) sampled every ``dt_in`` from ``t0``."""
    n = vd_grid.shape[0]
    s = (t - t0) / dt_in
    i = min(max(int(math.floor(s)), 0), n - 2)
    w = min(max(s - i, 0.0), 1.0)
    vd = (1.0 - w) * vd_grid[i] + w * vd_grid[i + 1]
    z = y[:N_IMPLICIT].copy()
    f = np.zeros(N_IMPLICIT)
    jac = np.zeros((N_IMPLICIT, N_IMPLICIT))
    extra = np.zeros(N_EXTRA)
    qgeo = pump_delivery(P[P_OMEGA] * t, y[Y_TH], y[Y_THD], P)
    for k in range(7):
        extra[8 + k] = bulk_modulus(z[k], P) / P[P_V1 + k]
    branch_flows(z, y, qgeo, vd, P, f, jac, extra, False)
    dy = np.zeros(N_STATES)
    dy[:N_IMPLICIT] = f
    wn = P[P_CWN]
    dy[Y_TH] = y[Y_THD]
    dy[Y_THD] = wn * wn * (theta_target(y[0], P) - y[Y_TH]) - 2.0 * P[P_CZETA] * wn * y[Y_THD]
    fcv, _, _, mcv = poppet_accel_terms(y, P, P_CV, Y_XCV, y[0] - y[1])
    frv, _, _, mrv = poppet_accel_terms(y, P, P_RV, Y_XRV, y[3] - y[6])
    dy[Y_XCV] = y[Y_VCV]
    dy[Y_VCV] = fcv / mcv
    dy[Y_XRV] = y[Y_VRV]
    dy[Y_VRV] = frv / mrv
    for k in range(4):
        dy[Y_XACT + k] = math.copysign(extra[4 + k], vd[k]) / P[P_AAREA + k]
    dy[Y_VRES] = extra[16] + extra[0] - qgeo
    return dy


@njit(cache=True)
def _mech_update(y: NDArray[np.float64], P: NDArray[np.float64], dt: float) -> None:
    """Semi-implicit Euler update of swashplate and poppets (pressures at the old step)."""
    wn = P[P_CWN]
    th_t = theta_target(y[0], P)
    vnew = (y[Y_THD] + dt * wn * wn * (th_t - y[Y_TH])) / (1.0 + 2.0 * P[P_CZETA] * wn * dt
                                                          + wn * wn * dt * dt)
    y[Y_THD] = vnew
    y[Y_TH] += dt * vnew
    for o, ix, dp in ((P_CV, Y_XCV, y[0] - y[1]), (P_RV, Y_XRV, y[3] - y[6])):
        force, keff, ceff, m = poppet_accel_terms(y, P, o, ix, dp)
        # v+ = v + dt/m (F + ceff v - ceff v+ - keff dt v+), linear-implicit in v+
        v = y[ix + 1]
        vnew = (v + dt / m * (force + ceff * v)) / (1.0 + dt * ceff / m + dt * dt * keff / m)
        y[ix + 1] = vnew
        y[ix] += dt * vnew


@njit(cache=True)
def integrate(y0: NDArray[np.float64], t0: float, dt: float, n_steps: int, vd_grid: NDArray[np.float64],
              P: NDArray[np.float64], decim: int) -> tuple[NDArray[np.float64], NDArray[np.float64], int]:
    """Integrate ``n_steps`` fixed steps of ``dt`` [s]; ``vd_grid`` (n_steps + 1, 4) demanded
    speeds [m/s] at each step. Returns (recorded channel means over every ``decim`` steps
    (n_steps // decim, N_CHANNELS), final state, total Newton iterations)."""
    y = y0.copy()
    n_out = n_steps // decim
    out = np.zeros((n_out, N_CHANNELS))
    z = y[:N_IMPLICIT].copy()
    z_prev = z.copy()
    z_old = z.copy()
    f = np.zeros(N_IMPLICIT)
    jac = np.zeros((N_IMPLICIT, N_IMPLICIT))
    a = np.zeros((N_IMPLICIT, N_IMPLICIT))
    r = np.zeros(N_IMPLICIT)
    extra = np.zeros(N_EXTRA)
    acc = np.zeros(N_CHANNELS)
    tol = P[P_NTOL]
    max_iter = int(P[P_NITER])
    total_iter = 0
    # Newton's convergence is quadratic, |dz_k+1| ~ c |dz_k|^2: c is measured whenever a step
    # iterates twice or more (at least every FULL_CHECK_STEPS steps), and a first correction
    # whose predicted next one is below tol is accepted without the iteration that would only
    # confirm it (Hairer & Wanner's test on the estimated remaining error, Solving ODEs
    # II, IV.8, with the quadratic rate in place of the linear one)
    c_quad = -1.0  # [1/Pa]; < 0: not measured yet
    k_out = 0
    k_acc = 0
    for n in range(n_steps):
        t1 = t0 + (n + 1) * dt
        vd = vd_grid[n + 1]
        _mech_update(y, P, dt)
        qgeo = pump_delivery(P[P_OMEGA] * t1, y[Y_TH], y[Y_THD], P)
        bdf2 = n > 0
        gam = 2.0 / 3.0 if bdf2 else 1.0
        # predictor: linear extrapolation
        for i in range(N_IMPLICIT):
            z_old[i] = y[i]
            z[i] = 2.0 * y[i] - z_prev[i] if bdf2 else y[i]
        for k in range(N_NODES):  # beta/V frozen over the step (at the old pressures)
            extra[8 + k] = bulk_modulus(y[k], P) / P[P_V1 + k]
        d_prev = 0.0
        may_accept = c_quad >= 0.0 and n % FULL_CHECK_STEPS != 0
        for _it in range(max_iter):
            total_iter += 1
            branch_flows(z, y, qgeo, vd, P, f, jac, extra, True)
            for i in range(N_IMPLICIT):
                hist = (4.0 * z_old[i] - z_prev[i]) / 3.0 if bdf2 else z_old[i]
                r[i] = -(z[i] - hist - gam * dt * f[i])
                for j in range(N_IMPLICIT):
                    a[i, j] = -gam * dt * jac[i, j]
                a[i, i] += 1.0
            solve_ring(a, r)
            dmax = 0.0
            for i in range(N_IMPLICIT):
                z[i] += r[i]
                if i < N_NODES and abs(r[i]) > dmax:
                    dmax = abs(r[i])
            if _it > 0 and d_prev > 0.0:
                c_quad = dmax / (d_prev * d_prev)
            if dmax < tol or (_it == 0 and may_accept and c_quad * dmax * dmax < tol):
                break
            d_prev = dmax
        # flows at the final iterate, linearised from the last evaluation (no extra call)
        linearised_flows(r, extra)
        for i in range(N_IMPLICIT):
            y[i] = z[i]
        # explicit-implicit rest: reservoir and actuators with the converged flows
        y[Y_VRES] += dt * (extra[16] + extra[0] - qgeo)
        for k in range(4):
            y[Y_XACT + k] += dt * math.copysign(extra[4 + k], vd[k]) / P[P_AAREA + k]
        # record
        for k in range(7):
            acc[k] += y[k]
        acc[7] += qgeo
        acc[8] += extra[0]
        acc[9] += extra[1]
        acc[10] += extra[2]
        acc[11] += extra[3]
        acc[12] += extra[15]
        acc[13] += y[Y_QSL]
        acc[14] += y[Y_QRL]
        acc[15] += extra[16]
        acc[16] += extra[17]
        acc[17] += extra[18]
        acc[18] += y[Y_TH]
        acc[19] += y[Y_XCV]
        acc[20] += y[Y_XRV]
        for k in range(4):
            acc[21 + k] += y[Y_XACT + k]
            acc[25 + k] += math.copysign(extra[4 + k], vd[k]) / P[P_AAREA + k]
        acc[29] += y[Y_VRES]
        acc[30] += extra[19]
        # stored flow of each node, V/beta dp/dt, consistent with the discrete scheme
        for k in range(7):
            if bdf2:
                dpdt = (z[k] - (4.0 * z_old[k] - z_prev[k]) / 3.0) / (gam * dt)
            else:
                dpdt = (z[k] - z_old[k]) / dt
            acc[C_STORE + k] += dpdt / extra[8 + k]
        acc[C_STORE + 7] += extra[E_QUTIL]
        for i in range(N_IMPLICIT):
            z_prev[i] = z_old[i]
        k_acc += 1
        if k_acc == decim:
            for c in range(N_CHANNELS):
                out[k_out, c] = acc[c] / decim
                acc[c] = 0.0
            k_out += 1
            k_acc = 0
    return out, y, total_iter


# typical magnitude of each state, for finite-difference increments [unit of the state]
STATE_SCALES = np.array([1e6] * N_NODES + [1e-4, 1e-4, 0.1, 10.0, 1e-3, 0.1, 1e-3, 0.1,
                                            1e-2, 1e-2, 1e-2, 1e-2, 1e-3, 1.0])


@njit(cache=True)
def rhs_jacobian(t: float, y: NDArray[np.float64], t0: float, dt_in: float,
                 vd_grid: NDArray[np.float64], P: NDArray[np.float64]) -> NDArray[np.float64]:
    """Forward-difference Jacobian d(rhs)/dy (21, 21) of :func:`rhs`, for scipy's stiff
    solvers (it only steers their Newton iterations, not their accuracy)."""
    f0 = rhs(t, y, t0, dt_in, vd_grid, P)
    jac = np.empty((N_STATES, N_STATES))
    yp = y.copy()
    for j in range(N_STATES):
        h = 1.0e-7 * max(abs(y[j]), STATE_SCALES[j])
        yp[j] = y[j] + h
        fj = rhs(t, yp, t0, dt_in, vd_grid, P)
        for i in range(N_STATES):
            jac[i, j] = (fj[i] - f0[i]) / h
        yp[j] = y[j]
    return jac
