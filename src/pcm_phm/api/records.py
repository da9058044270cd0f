"""Recorded-data functions of the public API: assess recorded runs, validate on PHME20."""

from __future__ import annotations

import os
import re
import sys
import warnings
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

from pcm_phm.api._common import PathLike
from pcm_phm.errors import InputError

if TYPE_CHECKING:  # pragma: no cover
    import pandas as pd


DP_UNITS = ("pa", "kpa", "bar", "psi", "psid")
_TIME_UNIT = re.compile(r"^[A-Za-z][A-Za-z0-9]*$")


def assess_columns(time_unit: str) -> tuple[str, ...]:
    """Columns of :func:`assess`'s table, in order, for a time unit (``"s"`` -> ``time_s``).

    >>> assess_columns("s")[:4]
    ('run', 'time_s', 'alarm', 'confidence')
    """
    u = time_unit
    return (
        "run", f"time_{u}", "alarm", "confidence", f"rul_mean_{u}", f"rul_median_{u}",
        f"rul_p05_{u}", f"rul_p95_{u}", "rul_censored_fraction", "rul_capped",
        f"replace_before_{u}",
    )  # fmt: skip


REPLACE_RISK = 0.05
"""Risk p of the ``replace_before`` decision rule [-]: the 5th percentile of the RUL, the one
quantile below the median the online Monitor reports (another p needs another quantile there)."""


def weak_prior_message(config: Any) -> str:
    """What :class:`~pcm_phm.records.monitor.Monitor` assumes without training runs."""
    span = (
        f"{config.baseline_span:g} time units"
        if config.baseline_span is not None
        else "30 blocks, the default"
    )
    return (
        "no training runs: the prior is weak. It assumes the healthy baseline span "
        f"({span}) is 15 % of the filter's life and a plain exponential dP growth from the "
        "baseline level to the failure dP over that life (rate spread: a factor e either way); "
        f"RULs beyond {config.horizon_factor:g} x max(elapsed time, that life) are capped at "
        "it (rul_capped). Such RULs can rise while the truth falls: give run-to-failure runs "
        "with --train (Python: train=...) for usable RULs"
    )


@dataclass(frozen=True)
class AssessResult:
    """Detection and RUL on recorded runs (:func:`assess`).

    Attributes
    ----------
    table : DataFrame
        The rows of every run (:func:`assess_columns`): ``run``, ``time_<u>``, ``alarm``,
        ``confidence`` [-], ``rul_mean_<u>``, ``rul_median_<u>``, ``rul_p05_<u>``,
        ``rul_p95_<u>`` (in the time unit ``<u>`` of the files; empty before detection),
        ``rul_censored_fraction`` [-] (share of the RUL distribution beyond the horizon,
        reported as the horizon), ``rul_capped`` (the median is at the horizon: the true
        RUL is at least that) and ``replace_before_<u>``, the decision rule (issue 12): the
        latest time at which a replacement keeps the risk of reaching the failure ΔP first at
        or below p = :data:`REPLACE_RISK`, time + ``rul_p05`` (empty before detection).
    time_unit : str
        Unit of the time columns (the files' own, as stated by the caller).
    detection_time : dict
        Run name -> detection time [time unit] (NaN when no fault was declared).
    weak_prior : bool
        True when no training run was given (see :func:`weak_prior_message`).
    failed_time : dict
        Run name -> time of the first block at or above the failure ΔP [time unit] (NaN when
        none): from then on the rows read RUL 0, replace now.
    flags : dict
        Run name -> the samples and blocks the monitor left out or flagged
        (:attr:`pcm_phm.records.monitor.Monitor.flagged`: dropouts, stuck, outliers,
        negative_blocks, locked_out).
    """

    table: pd.DataFrame
    time_unit: str
    detection_time: dict[str, float] = field(default_factory=dict)
    weak_prior: bool = False
    failed_time: dict[str, float] = field(default_factory=dict)
    flags: dict[str, dict[str, int]] = field(default_factory=dict)

    def to_pandas(self) -> pd.DataFrame:
        """The table (a copy)."""
        return self.table.copy()

    def plot(self, path: PathLike) -> None:
        """RUL median and 90 % interval versus time, one panel per run (PNG, atomic)."""
        # lazy: matplotlib (about 0.3 s) only when a figure is drawn (pyplot after the Agg backend)
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        from pcm_phm.io import save_figure_atomic

        u = self.time_unit
        runs = list(dict.fromkeys(self.table["run"]))
        fig, axes = plt.subplots(len(runs), 1, figsize=(8, 2.6 * len(runs)), squeeze=False)
        for ax, name in zip(axes[:, 0], runs, strict=True):
            g = self.table[self.table["run"] == name]
            t = g[f"time_{u}"]
            ax.fill_between(t, g[f"rul_p05_{u}"], g[f"rul_p95_{u}"], alpha=0.3, label="90 %")
            ax.plot(t, g[f"rul_median_{u}"], lw=1.2, label="median")
            capped = g["rul_capped"].astype(bool)
            if capped.any():
                ax.plot(t[capped], g.loc[capped, f"rul_median_{u}"], "kx", ms=3, label="capped")
            ax.set_title(str(name), fontsize=9)
            ax.set_ylabel(f"RUL [{u}]")
            ax.legend(fontsize=7, loc="upper right")
        axes[-1, 0].set_xlabel(f"time [{u}]")
        fig.tight_layout()
        save_figure_atomic(fig, path)


def assess(
    files: Sequence[PathLike],
    failure_dp: float,
    *,
    time_col: str,
    dp_unit: str,
    dp_col: str | None = None,
    p_up_col: str | None = None,
    p_down_col: str | None = None,
    flow_col: str | None = None,
    temperature_col: str | None = None,
    train: Sequence[PathLike] = (),
    time_unit: str = "s",
    particles: int = 1000,
    predict_every: float | None = None,
    block_dt: float | None = None,
    baseline: str = "run",
    baseline_span: float | None = None,
    seed: int = 0,
    progress: bool = False,
) -> AssessResult:
    """Causal detection and RUL prognosis on recorded runs (CSV or Parquet files).

    Each run is assessed by the online :class:`~pcm_phm.records.monitor.Monitor`: a row at time
    t uses only the samples before t, never the length or the end of the file. Without
    ``train`` the prior is weak (a :class:`UserWarning` says what it assumes).

    Parameters
    ----------
    files : sequence of path
        Recorded runs to assess (``.csv`` or ``.parquet``).
    failure_dp : float
        Failure filter dP, in ``dp_unit``.
    time_col : str
        Time column; its unit is kept (state it with ``time_unit``).
    dp_unit : str
        Unit of the pressure columns: ``pa``, ``kpa``, ``bar``, ``psi`` or ``psid`` (psi
        differential, the same factor as psi).
    dp_col : str, optional
        Filter differential-pressure column (or ``p_up_col`` with ``p_down_col``).
    p_up_col : str, optional
        Upstream pressure column (dP = p_up - p_down).
    p_down_col : str, optional
        Downstream pressure column.
    flow_col : str, optional
        Flow column: samples with the pump off are skipped.
    temperature_col : str, optional
        Temperature column [degC] (read and checked).
    train : sequence of path, default ()
        Run-to-failure runs to learn the prior from (same columns and units).
    time_unit : str, default "s"
        Name of the files' time unit, used in the column names (``time_s``, ``rul_median_s``).
    particles : int, default 1000
        Particles of the filter.
    predict_every : float, optional
        Prediction interval [time unit]; default 2 blocks.
    block_dt : float, optional
        Block length [time unit]; default the training runs', else 10 sample intervals.
    baseline : str, default "run"
        Healthy baseline from the run's initial span (``"run"``) or the training runs
        (``"train"``).
    baseline_span : float, optional
        Healthy initial span of each run [time unit]; default 15 % of the shortest training
        life, else 30 blocks.
    seed : int, default 0
        Random seed of the particle filter.
    progress : bool, default False
        A progress bar over the runs on stderr.

    Returns
    -------
    AssessResult
        ``table`` with the same columns whatever the number of runs (:func:`assess_columns`);
        ``to_pandas()``, ``plot(path)``.

    Examples
    --------
    >>> import pcm_phm
    >>> res = pcm_phm.assess(["run.csv"], 20, time_col="Time(s)", dp_unit="psi",  # doctest: +SKIP
    ...                      p_up_col="Upstream_Pressure(psi)",
    ...                      p_down_col="Downstream_Pressure(psi)", train=["train1.csv"])
    >>> res.to_pandas()[["time_s", "rul_median_s", "rul_capped"]].tail()  # doctest: +SKIP
    """
    # lazy: the library (numpy, pandas, ...): pcm_phm.api is loaded at the CLI's start-up
    import numpy as np
    import pandas as pd
    from tqdm import tqdm

    from pcm_phm.records.assess import AssessConfig, assess_run, learn_prior
    from pcm_phm.records.readers import ColumnSpec, dp_to_pa, read_runs

    if isinstance(files, str | os.PathLike):  # one path, not the characters of its name
        files = [files]
    if isinstance(train, str | os.PathLike):
        train = [train]
    if not files:
        raise InputError("files", list(files), "at least one recorded run")
    if not isinstance(time_unit, str) or not _TIME_UNIT.match(time_unit):
        raise InputError("time_unit", time_unit, "a unit name of letters and digits, e.g. s, h")
    if str(dp_unit).strip().lower() not in DP_UNITS:
        raise InputError("dp_unit", dp_unit, f"one of {list(DP_UNITS)}")
    if (
        isinstance(failure_dp, bool)
        or not isinstance(failure_dp, int | float)
        or not failure_dp > 0
    ):
        raise InputError("failure_dp", failure_dp, "a positive pressure in dp_unit")
    unit = str(dp_unit).strip().lower()
    spec = ColumnSpec(
        time_col=time_col, dp_unit=unit, dp_col=dp_col, p_up_col=p_up_col,
        p_down_col=p_down_col, flow_col=flow_col, temperature_col=temperature_col,
    )  # fmt: skip
    config = AssessConfig(
        n_particles=particles, seed=seed, predict_every=predict_every, baseline=baseline,
        baseline_span=baseline_span, block_dt=block_dt,
    )  # fmt: skip
    failure_pa = float(dp_to_pa(float(failure_dp), unit))
    runs = read_runs([Path(f) for f in files], spec)
    train_runs = read_runs([Path(f) for f in train], spec) if len(train) else []
    if not train_runs:
        warnings.warn(weak_prior_message(config), UserWarning, stacklevel=2)
    prior = learn_prior(train_runs, failure_pa, config) if train_runs else None
    u = time_unit
    frames, detection, failed, flags = [], {}, {}, {}
    bar = tqdm(runs, desc="assess", unit="run", file=sys.stderr, disable=not progress)
    for run in bar:
        res = assess_run(run, failure_pa, prior, config)
        detection[run.name] = float(res.detection_time)
        failed[run.name] = float(res.failed_time)
        flags[run.name] = dict(res.flagged)
        df = res.to_pandas()
        censored = df["rul_censored"].to_numpy(dtype=float)
        frames.append(
            pd.DataFrame(
                {
                    "run": run.name,
                    f"time_{u}": df["time"],
                    "alarm": df["alarm"].astype(bool),
                    "confidence": df["confidence"],
                    f"rul_mean_{u}": df["rul_mean"],
                    f"rul_median_{u}": df["rul_median"],
                    f"rul_p05_{u}": df["rul_p05"],
                    f"rul_p95_{u}": df["rul_p95"],
                    "rul_censored_fraction": censored,
                    "rul_capped": np.nan_to_num(censored, nan=0.0) >= 0.5,
                    # P(EoL <= replace_before) = REPLACE_RISK: the rule of pcm_phm.maintenance
                    f"replace_before_{u}": df["time"] + df["rul_p05"],
                }
            )
        )
    table = pd.concat(frames, ignore_index=True)[list(assess_columns(u))]
    return AssessResult(table, u, detection, not train_runs, failed, flags)


@dataclass(frozen=True)
class ValidationResult:
    """The PHME20 validation (:func:`validate_phme20`).

    Attributes
    ----------
    data : dict
        JSON-ready: ``validation`` and ``loco`` summaries (``method`` and
        ``baselines.<name>`` for the names of :data:`pcm_phm.records.phme20.BASELINES`:
        ``ra_lambda`` (the headline) and RA at λ 0.25/0.5/0.75 [-], α-λ pass rates [-],
        ``ra_mean_0.9``, ``ra_mean``, ``coverage_90`` [-], ``mae_s`` [s], each with ``_ci``),
        per-run results under ``runs``, ``elapsed_s`` [s].
    """

    data: dict[str, Any]

    def to_dict(self) -> dict[str, Any]:
        """The JSON-ready results."""
        return self.data

    def to_pandas(self) -> pd.DataFrame:
        """One row per assessed run (split, sample, scores), without the per-time series."""
        # lazy: pandas only for the table; pcm_phm.api is loaded at the CLI's start-up
        import pandas as pd

        rows = [
            {k: v for k, v in r.items() if not isinstance(v, list | dict)}
            for r in self.data.get("runs", [])
        ]
        return pd.DataFrame(rows)

    def table(self) -> str:
        """The plain-text table the CLI prints."""
        # lazy: the library (numpy, pandas, ...): pcm_phm.api is loaded at the CLI's start-up
        from pcm_phm.records.phme20 import format_table

        return format_table(self.data)

    def plot(self, path: PathLike) -> None:
        """RUL versus time for each validation run (PNG, atomic)."""
        # lazy: the library (numpy, pandas, ...): pcm_phm.api is loaded at the CLI's start-up
        from pcm_phm.records.phme20 import plot_validation

        plot_validation(self.data, path)


def validate_phme20(
    data_dir: PathLike | None = None,
    *,
    particles: int = 4000,
    seed: int = 0,
    loco: bool = True,
    progress: bool = False,
) -> ValidationResult:
    """Validate the recorded-data prognosis on the PHME20 runs, beside three baselines.

    Learns the prior on the 24 training runs and assesses the 8 held-out validation runs, and
    leave-one-condition-out (LOCO) on the training runs; a prediction every 2 s.

    Parameters
    ----------
    data_dir : path, optional
        The PHME20 folder; default ``../shared/data/phme20`` (or ``/work/shared/data/phme20``).
    particles : int, default 4000
        Particles of the filter (the Monte-Carlo spread of RA(0.5) is about ±0.003 at 4000).
    seed : int, default 0
        Random seed (filter and bootstrap intervals).
    loco : bool, default True
        Also run leave-one-condition-out on the training runs.
    progress : bool, default False
        Print a line after each split (validation, each LOCO condition).

    Returns
    -------
    ValidationResult
        ``to_dict()`` (JSON-ready), ``to_pandas()`` (per run), ``table()``, ``plot(path)``.

    Examples
    --------
    >>> import pcm_phm
    >>> res = pcm_phm.validate_phme20(particles=1000, loco=False)  # doctest: +SKIP
    >>> print(res.table())  # doctest: +SKIP
    """
    # lazy: the library (numpy, pandas, ...): pcm_phm.api is loaded at the CLI's start-up
    from pcm_phm.records.assess import AssessConfig
    from pcm_phm.records.phme20 import find_data_dir
    from pcm_phm.records.phme20 import validate_phme20 as _validate

    if isinstance(particles, bool) or not isinstance(particles, int) or particles < 2:
        raise InputError("particles", particles, "an integer >= 2")
    folder = find_data_dir(data_dir)
    config = AssessConfig(n_particles=particles, predict_every=2.0, seed=seed)
    return ValidationResult(_validate(folder, config=config, loco=loco, progress=progress))
