"""Figures of the scenarios: a mission's phases over time and its actuator commands."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from pcm_phm.io import save_figure_atomic
from pcm_phm.scenarios.conditions import ACTUATORS

if TYPE_CHECKING:  # pragma: no cover
    from pcm_phm.scenarios.pilot import MissionCommands

_CONDITION_COLOURS = {
    "ground": "#9e9e9e",
    "takeoff_climb": "#ef6c00",
    "hover": "#c62828",
    "cruise": "#1565c0",
    "manoeuvre": "#6a1b9a",
    "descent_landing": "#2e7d32",
}


def plot_mission(commands: MissionCommands, path: str | Path | None = None) -> Any:
    """Phases (coloured by condition) over time [min], actuator position commands [mm], speed
    commands [mm/s] and gusts [m/s]; written atomically to ``path`` if given."""
    # lazy: matplotlib (about 0.3 s) only when a figure is drawn (pyplot after the Agg backend)
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Patch

    t_min = commands.time_s / 60.0
    fig, ax = plt.subplots(
        4, 1, figsize=(11, 10), sharex=True, gridspec_kw={"height_ratios": [1, 2, 2, 1.4]}
    )
    seen: dict[str, Any] = {}
    for k, fp in enumerate(commands.phases):
        c = fp.phase.condition
        colour = _CONDITION_COLOURS.get(c, "#607d8b")
        t0, t1 = fp.start_s / 60.0, (fp.start_s + fp.duration_s) / 60.0
        ax[0].axvspan(t0, t1, color=colour, alpha=0.8, lw=0)
        if fp.duration_s > 0.03 * commands.time_s[-1]:
            ax[0].text(
                0.5 * (t0 + t1), 0.5, fp.phase.name.replace("_", " "), ha="center",
                va="center", rotation=90, fontsize=7,
            )  # fmt: skip
        seen.setdefault(c, Patch(color=colour, label=c))
        for a in ax[1:]:
            if k:
                a.axvline(t0, color="0.8", lw=0.5)
    ax[0].set_yticks([])
    ax[0].set_ylabel("phase")
    ax[0].legend(handles=list(seen.values()), ncol=6, fontsize=7, loc="upper center",
                 bbox_to_anchor=(0.5, 1.45))  # fmt: skip
    stride = max(1, commands.time_s.size // 20000)  # a readable line, not every sample
    for i, name in enumerate(ACTUATORS):
        ax[1].plot(t_min[::stride], commands.position_m[::stride, i] * 1e3, lw=0.5,
                   label=name.upper())  # fmt: skip
        ax[2].plot(t_min[::stride], commands.speed_m_s[::stride, i] * 1e3, lw=0.4,
                   label=name.upper())  # fmt: skip
    ax[1].set_ylabel("position command [mm]")
    ax[1].legend(ncol=4, fontsize=7, loc="upper right")
    ax[2].set_ylabel("speed command [mm/s]")
    for g, name in enumerate(("u", "v", "w")):
        ax[3].plot(t_min[::stride], commands.gust_m_s[::stride, g], lw=0.5, label=f"gust {name}")
    ax[3].set_ylabel("gust [m/s]")
    ax[3].set_xlabel("time [min]")
    ax[3].legend(ncol=3, fontsize=7, loc="upper right")
    rms = np.sqrt(np.mean(commands.speed_m_s**2, axis=0)) * 1e3
    fig.suptitle(
        f"mission {commands.mission}: {len(commands.phases)} phases, "
        f"{commands.time_s[-1] / 60.0:.0f} min; RMS speed "
        + ", ".join(f"{a.upper()} {r:.1f}" for a, r in zip(ACTUATORS, rms, strict=True))
        + " mm/s",
        y=0.995,
    )
    fig.tight_layout()
    if path is not None:
        save_figure_atomic(fig, path)  # and closes it
    return fig
