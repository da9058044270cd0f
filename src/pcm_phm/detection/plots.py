"""Detection figure like the seed's Fig. 3 (matplotlib, Agg backend, PNG).

Top: the healthy baseline distribution (white), the running distribution at the detection instant
(red) and at a late time (dark grey), with the baseline's 90th percentile. Bottom: confidence,
alarm flag and degradation versus flight hours.
"""

from __future__ import annotations

import os
from typing import TYPE_CHECKING

import numpy as np

from pcm_phm.errors import InputError
from pcm_phm.io import save_figure_atomic

if TYPE_CHECKING:
    from pcm_phm.detection.run import DetectionResult


def pick_history(result: DetectionResult) -> int:
    """A representative faulty history: the one whose detection degradation is the median."""
    ph = result.per_history
    faulty = ph[~ph["healthy"] & ph["alarmed"]]
    if faulty.empty:
        faulty = ph
        return int(faulty["history_id"].iloc[0])
    d = faulty["degradation_at_detection"].to_numpy(dtype=float)
    return int(faulty["history_id"].iloc[int(np.argmin(np.abs(d - np.nanmedian(d))))])


def plot_detection(
    result: DetectionResult,
    path: str | os.PathLike[str],
    history_id: int | None = None,
    late_time_fh: float | None = None,
    bins: int = 40,
) -> str:
    """Save the Fig.-3-like detection figure of one history to ``path`` (PNG); returns the path.

    ``history_id`` defaults to :func:`pick_history`; ``late_time_fh`` to the first record at
    80 % of the critical occlusion (the last record without degradation truth).
    """
    # lazy: matplotlib (about 0.3 s) only when a figure is drawn (pyplot after the Agg backend)
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    hid = pick_history(result) if history_id is None else int(history_id)
    if hid not in result.traces:
        raise InputError("history_id", hid, f"one of {sorted(result.traces)[:10]}...")
    tr = result.traces[hid]
    window = int(result.options.get("window", 10))
    x = tr["value_aligned"].to_numpy(dtype=float)
    t = tr["time_fh"].to_numpy(dtype=float)
    alarm = tr["alarm"].to_numpy(dtype=bool)
    i_det = int(np.argmax(alarm)) if alarm.any() else None
    deg = tr["degradation"].to_numpy(dtype=float)
    if late_time_fh is not None:
        i_late = int(np.searchsorted(t, late_time_fh, "right") - 1)
    elif np.nanmax(deg, initial=0.0) >= 0.8:
        i_late = int(np.argmax(deg >= 0.8))  # late: 80 % of the critical occlusion
    else:
        i_late = len(t) - 1
    i_late = max(i_late, 0)

    def running(i: int) -> np.ndarray:
        """The running distribution at record ``i``: the ``window`` records up to it."""
        return x[max(0, i - window + 1) : i + 1]

    fig, (ax_top, ax_bot) = plt.subplots(2, 1, figsize=(8, 7), constrained_layout=True)
    base = result.baseline.values
    lo = float(np.nanmin([base.min(), np.nanmin(x)]))
    hi = float(np.nanmax([base.max(), np.nanmax(running(i_late))]))
    edges = np.linspace(lo, hi, bins + 1)
    ax_top.hist(
        base,
        bins=edges,
        density=True,
        facecolor="white",
        edgecolor="black",
        label=f"baseline (n={result.baseline.n})",
    )

    def hist_running(i: int, color: str, label: str) -> None:
        ax_top.hist(running(i), bins=edges, density=True, color=color, alpha=0.7, label=label)

    if i_det is not None:
        hist_running(i_det, "tab:red", f"running at detection, t={t[i_det]:.0f} fh")
    hist_running(i_late, "dimgray", f"running at t={t[i_late]:.0f} fh")
    q = float(result.options.get("baseline_quantile", 0.9))
    ax_top.axvline(
        result.baseline.quantile(q),
        color="k",
        ls="--",
        lw=1,
        label=f"baseline {100 * q:.0f}th percentile",
    )
    ax_top.set_xlabel(result.feature)
    ax_top.set_ylabel("density")
    ax_top.set_title(f"{result.feature}, {result.detector}, history {hid}")
    ax_top.legend(fontsize=8)

    ax_bot.plot(t, tr["confidence"], color="tab:blue", label="confidence")
    ax_bot.step(t, alarm.astype(float), where="post", color="tab:red", label="alarm flag")
    if np.isfinite(deg).any():
        ax_bot.plot(t, deg, color="k", label="degradation (phi/phi_crit)")
    ax_bot.set_xlabel("time [fh]")
    ax_bot.set_ylabel("[-]")
    ax_bot.set_ylim(-0.05, 1.2)
    ax_bot.legend(fontsize=8, loc="upper left")
    ax_bot.grid(alpha=0.3)

    save_figure_atomic(fig, path)
    return os.fspath(path)
