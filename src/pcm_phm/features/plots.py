"""Feature figures (matplotlib, Agg backend, PNG): the ranking table as bars, and the feature
mean and 5-95 % band versus degradation from the feature-selection records."""

from __future__ import annotations

import os
from collections.abc import Sequence

import numpy as np
import pandas as pd

from pcm_phm.features.ranking import METRICS, normalised_metrics
from pcm_phm.io import save_figure_atomic


def _save(fig: object, path: str | os.PathLike[str]) -> str:
    save_figure_atomic(fig, path)  # and closes it
    return os.fspath(path)


def plot_ranking(ranking: pd.DataFrame, path: str | os.PathLike[str]) -> str:
    """Grouped bars of the normalised metrics and the score per feature; returns the path."""
    # lazy: matplotlib (about 0.3 s) only when a figure is drawn (pyplot after the Agg backend)
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = list(ranking["feature"])
    cols = [*METRICS, "score"]
    fig, ax = plt.subplots(figsize=(max(6.0, 1.3 * len(names)), 4.5), constrained_layout=True)
    width = 0.8 / len(cols)
    for j, col in enumerate(cols):
        vals = []
        for _, row in ranking.iterrows():
            norm = normalised_metrics({str(k): v for k, v in row.items()})
            vals.append(float(row["score"]) if col == "score" else norm[col])
        ax.bar(np.arange(len(names)) + (j - len(cols) / 2) * width, vals, width, label=col)
    ax.set_xticks(np.arange(len(names)), names, rotation=20)
    ax.set_ylim(0, 1.05)
    ax.set_ylabel("normalised metric [-]")
    ax.legend(fontsize=7, ncol=4)
    return _save(fig, path)


def plot_feature_vs_degradation(
    fs_features: pd.DataFrame, path: str | os.PathLike[str], features: Sequence[str]
) -> str:
    """Per feature, mean and 5-95 % band over the FS records versus degradation; returns the path."""
    # lazy: matplotlib (about 0.3 s) only when a figure is drawn (pyplot after the Agg backend)
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(
        1, len(features), figsize=(4 * len(features), 3.5), constrained_layout=True, squeeze=False
    )
    df = fs_features[fs_features["degradation"] <= 1.0 + 1e-9]
    for ax, name in zip(axes[0], features, strict=True):
        g = df.groupby("degradation")[name]
        d = np.asarray(g.mean().index, dtype=float)
        ax.fill_between(d, g.quantile(0.05), g.quantile(0.95), alpha=0.3)
        ax.plot(d, g.mean(), marker="o", ms=3)
        ax.set_xlabel("degradation [-]")
        ax.set_title(name)
        ax.grid(alpha=0.3)
    return _save(fig, path)
