"""The healthy PCM's analytical-redundancy residuals and a history's signatures against itself.

:class:`ResidualModel` holds the three least-squares residual models (one intercept per flight
condition) and :func:`signatures` the changes of the residuals over a trailing window against a
history's own reference (the method: :mod:`pcm_phm.pcm.diagnosis`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import pandas as pd

from pcm_phm.errors import InputError
from pcm_phm.physics.fluid import theoretical_viscosity_pa_s

SIGNATURES = (
    "d_filter",
    "d_flow",
    "d_supply",
    "d_filter_slope",
    "d_flow_viscosity",
    "d_filter_jump",
    "d_filter_trend",
)
REFERENCE_FH = 500.0
"""A history's own reference: its first 500 fh, 10 snapshots at the databases' 50 fh step (the
fault database's onset is at 500 fh, after it; in service, the first 500 fh after a filter
change or a repair; doubled with the 6000 fh design life, as the step)."""
WINDOW_FH = 250.0
"""Trailing window of a signature: 5 snapshots of 2 records at the databases' 50 fh step (a
design estimate, not tuned: enough records for a slope, short against a fault's onset)."""
_NEEDED = ("dp_hp_filter_pa", "q_orifice_m3s", "q_actuators_lvdt_m3s", "p_supply_pa", "t_oil_c")


def _features_of(df: pd.DataFrame, conditions: Sequence[str]) -> dict[str, np.ndarray]:
    missing = [c for c in (*_NEEDED, "condition") if c not in df.columns]
    if missing:
        raise InputError("records", missing, f"records with the columns {[*_NEEDED, 'condition']}")
    cond = df["condition"].astype(str).to_numpy()
    unknown = sorted(set(cond) - set(conditions))
    if unknown:
        raise InputError(
            "condition", unknown[0], f"a flight condition of the residual model, {list(conditions)}"
        )
    with np.errstate(divide="ignore", invalid="ignore"):
        mu = theoretical_viscosity_pa_s(df["t_oil_c"].to_numpy(float))
        dp = df["dp_hp_filter_pa"].to_numpy(float)
        q = df["q_orifice_m3s"].to_numpy(float)
        dp, q = np.where(dp > 0, dp, np.nan), np.where(q > 0, q, np.nan)
        onehot = np.stack([cond == c for c in conditions], axis=1).astype(float)
        return {
            "onehot": onehot,
            "log_dp": np.log(dp),
            "log_mu": np.log(mu),
            "log_q": np.log(q),
            "log_muq": np.log(mu * q),
            "q": q,
            "q_lvdt": df["q_actuators_lvdt_m3s"].to_numpy(float),
            "ps_over_mu": df["p_supply_pa"].to_numpy(float) / mu,
            "p_s": df["p_supply_pa"].to_numpy(float),
            "t": df["t_oil_c"].to_numpy(float),
        }


# Column scales of the least-squares designs (their columns differ by 20 orders of magnitude).
_Q_SCALE, _PS_MU_SCALE, _T_SCALE = 1.0e-4, 1.0e9, 100.0


def _designs(f: dict[str, np.ndarray]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    oh = f["onehot"]
    x_filter = np.c_[oh, f["log_mu"], f["log_q"]]
    x_flow = np.c_[oh, f["q_lvdt"] / _Q_SCALE, f["ps_over_mu"] / _PS_MU_SCALE]
    x_supply = np.c_[oh, f["q"] / _Q_SCALE, f["t"] / _T_SCALE]
    return x_filter, x_flow, x_supply


def _lstsq(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    ok = np.isfinite(y) & np.all(np.isfinite(x), axis=1)
    coef, *_ = np.linalg.lstsq(x[ok], y[ok], rcond=None)
    return np.asarray(coef)


@dataclass(frozen=True)
class ResidualModel:
    """The healthy PCM's three residual models (module docstring), per flight condition.

    Attributes
    ----------
    conditions : tuple of str
        Flight conditions (one intercept each).
    coef_filter, coef_flow, coef_supply : ndarray
        Least-squares coefficients (intercepts, then the two slopes) of ``log dP_f``,
        ``Q_co / 1e-4 m^3/s`` and ``p_s`` [Pa].
    """

    conditions: tuple[str, ...]
    coef_filter: np.ndarray
    coef_flow: np.ndarray
    coef_supply: np.ndarray

    @classmethod
    def fit(cls, fs_records: pd.DataFrame) -> ResidualModel:
        """Fit on the feature-selection database's new filters (``occlusion == 0``)."""
        if "occlusion" not in fs_records.columns:
            raise InputError("fs_records", "no 'occlusion' column", "feature-selection records")
        healthy = fs_records[fs_records["occlusion"].to_numpy(float) == 0.0]
        if len(healthy) < 20:
            raise InputError("fs_records", len(healthy), "at least 20 records of new filters")
        conditions = tuple(sorted(healthy["condition"].astype(str).unique()))
        f = _features_of(healthy, conditions)
        xf, xq, xp = _designs(f)
        return cls(
            conditions,
            _lstsq(xf, f["log_dp"]),
            _lstsq(xq, f["q"] / _Q_SCALE),
            _lstsq(xp, f["p_s"]),
        )

    def residuals(self, records: pd.DataFrame) -> pd.DataFrame:
        """Per record: ``r_filter`` [-], ``r_flow`` [m^3/s], ``r_supply`` [Pa] and the two
        regressors ``log_muq`` (log of mu_th Q_co in Pa m^3) and ``ps_over_mu`` [1/s]."""
        f = _features_of(records, self.conditions)
        xf, xq, xp = _designs(f)
        return pd.DataFrame(
            {
                "r_filter": f["log_dp"] - xf @ self.coef_filter,
                "r_flow": (f["q"] / _Q_SCALE - xq @ self.coef_flow) * _Q_SCALE,
                "r_supply": f["p_s"] - xp @ self.coef_supply,
                "log_muq": f["log_muq"],
                "ps_over_mu": f["ps_over_mu"],
            },
            index=records.index,
        )


def _slope(x: np.ndarray, y: np.ndarray) -> float:
    ok = np.isfinite(x) & np.isfinite(y)
    if ok.sum() < 3:
        return math.nan
    xo, yo = x[ok] - x[ok].mean(), y[ok] - y[ok].mean()
    var = float(xo @ xo)
    return float(xo @ yo) / var if var > 0 else math.nan


def _mean(x: pd.Series) -> float:
    v = x.to_numpy(float)
    v = v[np.isfinite(v)]
    return float(v.mean()) if len(v) else math.nan


def _stats(res: pd.DataFrame, sel: np.ndarray) -> np.ndarray:
    r = res[sel]
    with np.errstate(invalid="ignore"):
        return np.array([
            _mean(r["r_filter"]),
            _mean(r["r_flow"]),
            _mean(r["r_supply"]),
            _slope(r["log_muq"].to_numpy(), r["r_filter"].to_numpy()),
            _slope(r["ps_over_mu"].to_numpy() / _PS_MU_SCALE, r["r_flow"].to_numpy() / _Q_SCALE),
        ])  # fmt: skip


def signatures(
    records: pd.DataFrame,
    model: ResidualModel,
    reference_fh: float = REFERENCE_FH,
    window_fh: float = WINDOW_FH,
) -> pd.DataFrame:
    """The six signatures (:data:`SIGNATURES`) of every history of ``records`` at each of its
    snapshot times ``t`` from ``reference_fh + window_fh`` after its start: changes over the
    records of ``(t - window_fh, t]`` against the history's first ``reference_fh`` (module
    docstring). Columns ``history_id``, ``time_fh`` and the signatures (NaN where a window holds
    too few valid records); causal: the row at ``t`` reads no record after ``t``."""
    if "history_id" not in records.columns or "time_fh" not in records.columns:
        raise InputError("records", "no history_id/time_fh", "testing-database records")
    if not (reference_fh > 0 and window_fh > 0):
        raise InputError("reference_fh/window_fh", (reference_fh, window_fh), "both > 0")
    res = model.residuals(records)
    res["history_id"] = records["history_id"].to_numpy()
    res["time_fh"] = records["time_fh"].to_numpy(float)
    rows: list[dict[str, Any]] = []
    for hid, g in res.groupby("history_id", sort=True):
        g = g.sort_values("time_fh", kind="stable")
        t = g["time_fh"].to_numpy()
        t0 = t[0]
        in_ref = t < t0 + reference_fh
        ref = _stats(g, in_ref)
        for tk in np.unique(t[t >= t0 + reference_fh + window_fh]):
            in_tail = (t > tk - window_fh) & (t <= tk)
            tail = _stats(g, in_tail)
            prev = _stats(g, (t > tk - 2 * window_fh) & (t <= tk - window_fh))
            since = _stats(g, ~in_ref & (t <= tk))  # every record since the reference
            d = tail - ref
            d[4] = since[4] - ref[4]
            rows.append({
                "history_id": hid, "time_fh": float(tk),
                **dict(zip(SIGNATURES[:5], d.tolist(), strict=True)),
                "d_filter_jump": float(tail[0] - prev[0]),
                "d_filter_trend": window_fh * _slope(t[in_tail], g["r_filter"].to_numpy()[in_tail]),
            })  # fmt: skip
    cols = ["history_id", "time_fh", *SIGNATURES]
    return pd.DataFrame(rows, columns=cols)
