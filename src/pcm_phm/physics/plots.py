"""Figures of the physics stage: the HP-filter characteristic (the seed's Fig. 2)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from pcm_phm.io import save_figure_atomic
from pcm_phm.physics.fluid import get_fluid
from pcm_phm.physics.hp_filter import critical_occlusion, filter_dp, hazard_occlusions
from pcm_phm.physics.params import PCMParams, default_params

PSI_PA = 6894.757  # 1 psi [Pa]
LPM_M3S = 1.0 / 60000.0  # 1 L/min [m^3/s]


def plot_filter_curve(
    path: str | Path | None = None,
    params: PCMParams | None = None,
    temperatures_c: tuple[float, ...] = (0.0, 20.0, 40.0, 60.0, 80.0),
    occlusions: tuple[float, ...] | None = None,
) -> Any:
    """HP-filter dP versus flow at several temperatures (clean) and occlusions (40 degC)."""
    # lazy: matplotlib (about 0.3 s) only when a figure is drawn (pyplot after the Agg backend)
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    p = default_params() if params is None else params
    fluid = get_fluid(p.fluid.name)
    hp = p.hp_filter
    phi_crit = critical_occlusion(hp, fluid)
    lo, hi = hazard_occlusions(hp, fluid)
    occ = occlusions if occlusions is not None else (0.0, 0.3, 0.6, 0.8, round(phi_crit, 3))
    q = np.linspace(0.0, 1.4 * hp.rated_flow_m3_s, 200)
    fig, ax = plt.subplots(1, 2, figsize=(11, 4.4))
    for t in temperatures_c:
        ax[0].plot(q / LPM_M3S, filter_dp(q, 0.0, t, hp, fluid) / 1e5, label=f"{t:.0f} degC")
    ax[0].axvline(hp.rated_flow_m3_s / LPM_M3S, color="0.6", ls=":", lw=1)
    ax[0].set_title(f"clean element, {fluid.name}")
    for o in occ:
        ax[1].plot(q / LPM_M3S, filter_dp(q, o, 40.0, hp, fluid) / 1e5, label=f"occlusion {o:.2f}")
    for dp, ls in (
        (hp.indicator_dp_pa, "--"),
        (hp.indicator_dp_pa - hp.indicator_tolerance_pa, ":"),
        (hp.indicator_dp_pa + hp.indicator_tolerance_pa, ":"),
    ):
        ax[1].axhline(dp / 1e5, color="tab:red", ls=ls, lw=1)
    ax[1].set_ylim(0, 1.3 * (hp.indicator_dp_pa + hp.indicator_tolerance_pa) / 1e5)
    ax[1].set_title(f"40 degC; phi_crit = {phi_crit:.3f}, hazard [{lo:.3f}, {hi:.3f}]")
    for a in ax:
        a.set_xlabel("flow [L/min]")
        a.set_ylabel("dP [bar]")
        a.grid(alpha=0.3)
        a.legend(fontsize=8)
    fig.suptitle("HP filter characteristic (indicator 70 +/- 10 psid)")
    fig.tight_layout()
    if path is not None:
        save_figure_atomic(fig, path)  # and closes it
    return fig
