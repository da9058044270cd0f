"""Figure of the maintenance comparison: risk versus cost of every policy and sweep point."""

from __future__ import annotations

from typing import Any

import numpy as np
import pandas as pd
from matplotlib.figure import Figure

STYLE = {
    "scheduled": ("tab:blue", "o"),
    "weibull_optimal": ("tab:purple", "D"),
    "indicator": ("tab:red", "X"),
    "condition_based": ("tab:green", "s"),
    "oracle": ("black", "*"),
    "oracle_inspection": ("dimgray", "P"),
}


def pareto_front(risk: Any, cost: Any) -> np.ndarray:
    """Mask of the points no other point dominates (lower or equal risk and cost, one lower).

    >>> pareto_front([0, 1, 0, 2], [3, 1, 4, 1]).tolist()
    [True, True, False, False]
    """
    r, c = np.asarray(risk, dtype=float), np.asarray(cost, dtype=float)
    keep = np.ones(r.size, dtype=bool)
    for i in range(r.size):
        dominated = (r <= r[i]) & (c <= c[i]) & ((r < r[i]) | (c < c[i]))
        keep[i] = not dominated.any()
    return keep


def plot_risk_cost(table: pd.DataFrame, title: str = "") -> Figure:
    """In-flight clogging events per 10⁵ fh (symlog) against cost per fh [EUR/fh] (log), each
    point with its 95 % intervals; sweeps joined in parameter order; the Pareto front of the
    policies one can fly (the oracles, which know the end of life, excluded) ringed."""
    fig = Figure(figsize=(8.5, 5.8), constrained_layout=True)
    ax = fig.subplots()
    risk = table["in_flight_events_per_1e5_fh"].to_numpy(dtype=float)
    cost = table["cost_per_fh"].to_numpy(dtype=float)
    real = ~table["name"].astype(str).str.startswith("oracle").to_numpy()  # the oracles know EoL
    front = np.zeros(risk.size, dtype=bool)
    front[real] = pareto_front(risk[real], cost[real])
    for name, g in table.groupby("name", sort=False):
        colour, marker = STYLE.get(str(name), ("gray", "o"))
        g = g.sort_values("parameter") if g["parameter"].notna().all() else g
        x = g["in_flight_events_per_1e5_fh"].to_numpy(dtype=float)
        y = g["cost_per_fh"].to_numpy(dtype=float)
        xe = np.array([list(c) if c is not None else [v, v] for c, v in zip(g["in_flight_events_per_1e5_fh_ci"], x, strict=True)], dtype=float).T  # fmt: skip
        ye = np.array([list(c) if c is not None else [v, v] for c, v in zip(g["cost_per_fh_ci"], y, strict=True)], dtype=float).T  # fmt: skip
        ax.errorbar(
            x, y, xerr=np.abs(xe - x), yerr=np.abs(ye - y), color=colour, marker=marker,
            linestyle="-" if len(g) > 1 else "none", lw=1, ms=7, capsize=2, alpha=0.85,
            label=str(name).replace("_", " "),
        )  # fmt: skip
        zero = np.flatnonzero(x == 0)
        ends = {int(zero[0]), int(zero[-1])} if zero.size else set()
        for k, (xi, yi, par, sel) in enumerate(
            zip(x, y, g["parameter"], g["selected"], strict=True)
        ):
            crowded = xi == 0 and k not in ends and not sel  # many points at zero risk
            if par is not None and np.isfinite(par) and len(g) > 1 and not crowded:
                text = f"{par:g}" + (" (dev. best)" if sel else "")
                ax.annotate(text, (xi, yi), textcoords="offset points", xytext=(4, 4), fontsize=7)
    order = np.argsort(risk[front])
    ax.plot(risk[front][order], cost[front][order], color="orange", lw=2, ls="--", marker="o",
            ms=16, mfc="none", mew=2, zorder=0, label="Pareto front (oracles excluded)")  # fmt: skip
    ax.set_xscale("symlog", linthresh=1.0)
    ax.set_yscale("log")
    ax.set_xlabel("in-flight clogging events per 10⁵ fh (risk)")
    ax.set_ylabel("cost per flight hour [EUR/fh]")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8, loc="upper left")
    ax.set_title(title or "filter replacement policies: risk versus cost (95 % intervals)")
    return fig
