"""Maintenance decisions on a study's fleets: every policy, chosen on development, scored on evaluation.

Honest evaluation (as for the chain, docs/results.md): the costs (``costs.toml``) and the fleet
are fixed beforehand; the Weibull is fitted to the development fleet's lives; the best scheduled
interval (the sweep's lowest cost per fh) and the best risk threshold p of the condition-based
policy are chosen on the DEVELOPMENT fleet (``test-db`` and ``development/prognosis_<F>``); every
sweep point and the chosen ones are then reported on the EVALUATION fleet (``eval-db`` and
``prognosis_<F>``). The saving of condition-based replacement against the best scheduled and the
Weibull-optimal interval is taken at equal or lower risk: the cheapest p whose DEVELOPMENT in-flight
event rate is at most the comparator's, then its evaluation saving with a paired interval.

Intervals: 95 % percentile bootstrap over the database's failing histories (2000 resamples,
``SeedSequence([ci_seed, 12])``, the same resamples for every policy so that differences are
paired): a resample re-weights each history's sums in the simulated fleet
(:class:`~pcm_phm.maintenance.fleet.FleetOutcome`). The histories, not the helicopters, are the
independent units: every helicopter draws from the same 50 lives.
"""

from __future__ import annotations

import math
import os
import time
import warnings
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from pcm_phm.errors import InputError, is_number
from pcm_phm.evaluation.intervals import DEFAULT_N_BOOT
from pcm_phm.io import json_safe, save_figure_atomic
from pcm_phm.maintenance.costs import CostTable, load_costs
from pcm_phm.maintenance.fleet import (
    FleetLives,
    FleetOutcome,
    FleetSpec,
    Policy,
    draw_histories,
    load_lives,
    simulate_fleet,
)
from pcm_phm.maintenance.policies import (
    POLICIES,
    CBMRisk,
    ConditionBased,
    Indicator,
    Oracle,
    Scheduled,
    WeibullOptimum,
    check_policies,
    weibull_optimal_interval,
)
from pcm_phm.reprs import short_repr
from pcm_phm.scenarios.debris import INTERVAL_FH

SCHEDULED_INTERVALS_FH = (
    1000.0,
    1200.0,
    1600.0,
    2000.0,
    2400.0,
    3000.0,
    3600.0,
    4000.0,
    4800.0,
    6000.0,
)
"""The scheduled sweep [fh]: multiples of the default inspection interval up to the 6000 fh design
life of the debris model (``scenarios.debris.NOMINAL_LIFE_FH``; the sweep doubled with it)."""
MANUAL_INTERVAL_FH = INTERVAL_FH
"""The interval of the manual [fh]: AC 43.13-1B's 3000 h for a pressure-filter element without
type instructions (``scenarios.debris.INTERVAL_FH``), the age by which the fleet is calibrated
to clog ``CLOG_SHARE`` (5 %) of its elements."""
CONSERVATIVE_FACTORS = (2.0, 4.0)
"""The sensitivity of the saving to how conservative the interval is [-]: condition-based
replacement is also set against the manual interval divided by each factor (1500 and 750 fh:
an interval 2x or 4x more conservative than the age at which 5 % clog); always in the sweep.
A removal happens at the last inspection before the interval (every 100 fh by default), so the
750 fh interval removes at 700 fh (its row keeps the interval's value)."""
P_SWEEP = (0.001, 0.002, 0.005, 0.01, 0.02, 0.05, 0.1, 0.2, 0.3, 0.5)
"""Risk thresholds p of the condition-based sweep [-] (1000 particles resolve 0.001)."""
CBM_MARGIN_FH = 50.0
"""Margin m added to the look-ahead [fh]; estimate: one snapshot step (the prediction's age)."""
METRICS = (
    "cost_per_fh", "life_used_fraction", "in_flight_events_per_1e5_fh",
    "unscheduled_removals_per_1e5_fh", "removals_per_1e5_fh", "availability",
    "fh_beyond_eol_per_1e5_fh",
)  # fmt: skip
UNITS = {
    "cost_per_fh": "EUR/fh", "life_used_fraction": "-", "in_flight_events_per_1e5_fh": "1/1e5 fh",
    "unscheduled_removals_per_1e5_fh": "1/1e5 fh", "removals_per_1e5_fh": "1/1e5 fh",
    "availability": "-", "fh_beyond_eol_per_1e5_fh": "fh/1e5 fh",
    "scheduled": "fh", "weibull_optimal": "fh", "condition_based": "-",
}  # fmt: skip


def bootstrap_counts(n: int, n_boot: int, seed: int) -> np.ndarray:
    """(n_boot, n) resample counts of n units (each row sums to n)."""
    rng = np.random.default_rng(np.random.SeedSequence([int(seed), 12]))
    idx = rng.integers(0, n, size=(int(n_boot), n))
    counts = np.zeros((int(n_boot), n))
    np.add.at(counts, (np.repeat(np.arange(int(n_boot)), n), idx.ravel()), 1.0)
    return counts


def _ci(values: np.ndarray) -> list[float] | None:
    v = np.asarray(values, dtype=float)
    v = v[np.isfinite(v)]
    if v.size == 0:
        return None
    lo, hi = np.quantile(v, [0.025, 0.975])
    return [float(lo), float(hi)]


def score(outcome: FleetOutcome, counts: np.ndarray) -> dict[str, Any]:
    """Point figures of ``outcome`` and their 95 % bootstrap intervals (``<metric>_ci``)."""
    point, boot = outcome.metrics(), outcome.metrics(counts)
    row: dict[str, Any] = {"name": outcome.name, "parameter": outcome.parameter}
    for k in METRICS:
        v = float(point[k])
        row[k] = v if np.isfinite(v) else None
        row[f"{k}_ci"] = _ci(boot[k])
    return row


def build_policies(
    names: Sequence[str],
    lives: FleetLives,
    spec: FleetSpec,
    weibull: WeibullOptimum | None,
    intervals_fh: Sequence[float],
    p_values: Sequence[float],
    margin_fh: float,
) -> list[Policy]:
    """Every policy and sweep point of ``names`` on ``lives``."""
    out: list[Policy] = []
    for name in names:
        if name == "scheduled":
            out += [Scheduled(float(t), spec) for t in intervals_fh]
        elif name == "weibull_optimal" and weibull is not None:
            out.append(Scheduled(weibull.interval_fh, spec, name="weibull_optimal"))
        elif name == "indicator":
            out.append(Indicator())
        elif name == "condition_based":
            risk = CBMRisk.of(lives, spec, margin_fh)
            out += [ConditionBased(float(p), risk, spec) for p in p_values]
        elif name == "oracle":
            out.append(Oracle(lives, spec, "check"))
        elif name == "oracle_inspection":
            out.append(Oracle(lives, spec, "inspection"))
    return out


def fly(
    policies: Sequence[Policy], lives: FleetLives, spec: FleetSpec, costs: CostTable
) -> list[FleetOutcome]:
    """Every policy on the same fleet (the same draws of histories)."""
    draws = draw_histories(spec, lives.n)
    return [simulate_fleet(p, lives, spec, costs, draws) for p in policies]


@dataclass
class MaintenanceResult:
    """Policies compared on a study's fleets (:func:`run_on_study`).

    Attributes
    ----------
    evaluation : DataFrame
        One row per policy and sweep point on the EVALUATION fleet: ``name, parameter,
        parameter_unit, selected, manual`` and every metric with ``<metric>_ci``.
    development : DataFrame
        The same on the development fleet (where the settings were chosen).
    weibull : WeibullOptimum or None
        The Weibull fit of the development lives and its optimal interval.
    selection : dict
        The settings chosen on the development fleet (best scheduled interval, best p).
    savings : list of dict
        Condition-based against the best scheduled and the Weibull interval at equal or lower
        risk, on the evaluation fleet, with paired intervals.
    info : dict
        Fleet spec, cost table, feature, lives, timings [s].
    """

    __repr__ = short_repr

    evaluation: pd.DataFrame
    development: pd.DataFrame
    weibull: WeibullOptimum | None
    selection: dict[str, Any]
    savings: list[dict[str, Any]]
    info: dict[str, Any] = field(default_factory=dict)

    def to_pandas(self) -> pd.DataFrame:
        """The evaluation-fleet table (a copy), one row per policy and sweep point."""
        return self.evaluation.copy()

    def to_json(self) -> dict[str, Any]:
        """What ``maintenance.json`` holds (``policies``: the evaluation fleet)."""

        def rows(df: pd.DataFrame) -> list[dict[str, Any]]:
            return [
                {
                    k: (None if isinstance(v, float) and not np.isfinite(v) else v)
                    for k, v in ((str(k), v) for k, v in r.items())
                }
                for r in df.to_dict(orient="records")
            ]

        return json_safe(
            {
                "fleet": "evaluation",
                "policies": rows(self.evaluation),
                "development_policies": rows(self.development),
                "selection": self.selection,
                "savings": self.savings,
                "weibull": self.weibull.to_json() if self.weibull is not None else None,
                **self.info,
            }
        )

    def plot(self, path: str | os.PathLike[str]) -> Path:
        """The risk-versus-cost figure of the evaluation fleet (PNG) at ``path``."""
        from pcm_phm.maintenance.plots import (
            plot_risk_cost,  # lazy: matplotlib, only for the figure
        )

        feat = self.info.get("feature", "")
        title = f"evaluation fleet, prognosis with {feat}: risk versus cost (95 % intervals)"
        return save_figure_atomic(plot_risk_cost(self.evaluation, title), path)


def _table(outcomes: Sequence[FleetOutcome], counts: np.ndarray) -> pd.DataFrame:
    rows = []
    for o in outcomes:
        r = score(o, counts)
        r["parameter_unit"] = UNITS.get(o.name)
        rows.append(r)
    df = pd.DataFrame(rows)
    df["parameter"] = df["parameter"].astype(float)
    return df


def _val(df: pd.DataFrame, i: int, column: str) -> float:
    """``df[column]`` at row position ``i`` as a float."""
    return float(np.asarray(df[column], dtype=float)[i])


def _best(df: pd.DataFrame, name: str) -> int | None:
    """Row position of the lowest cost per fh among the rows of policy ``name``."""
    pos = np.flatnonzero(df["name"].to_numpy() == name)
    if pos.size == 0:
        return None
    return int(pos[np.argmin(np.asarray(df["cost_per_fh"], dtype=float)[pos])])


def study_paths(study_dir: str | os.PathLike[str], feature: str) -> dict[str, Path]:
    """The inputs of :func:`run_on_study`, checked to exist."""
    root = Path(study_dir)
    if not root.is_dir():
        raise InputError(
            "study", str(study_dir), "an existing study folder (pcm-phm study --out DIR)"
        )
    paths = {
        "dev_db": root / "test-db",
        "dev_pred": root / "development" / f"prognosis_{feature}" / "predictions.parquet",
        "eval_db": root / "eval-db",
        "eval_pred": root / f"prognosis_{feature}" / "predictions.parquet",
    }
    for p in paths.values():
        if not p.exists():
            raise InputError(
                "study",
                str(study_dir),
                f"a study folder with {p.relative_to(root)} (pcm-phm study --out DIR; feature "
                f"{feature!r})",
            )
    return paths


def run_on_study(
    study_dir: str | os.PathLike[str],
    *,
    feature: str = "F_co",
    spec: FleetSpec | None = None,
    costs: CostTable | None = None,
    policies: Sequence[str] = POLICIES,
    intervals_fh: Sequence[float] = SCHEDULED_INTERVALS_FH,
    p_values: Sequence[float] = P_SWEEP,
    margin_fh: float = CBM_MARGIN_FH,
    n_boot: int = DEFAULT_N_BOOT,
    ci_seed: int = 0,
) -> MaintenanceResult:
    """Compare the policies on a study's fleets (see the module docstring)."""
    t0 = time.perf_counter()
    names = check_policies(policies)
    spec = spec if spec is not None else FleetSpec()
    costs = costs if costs is not None else load_costs()
    intervals = sorted(
        {float(t) for t in (*intervals_fh, MANUAL_INTERVAL_FH, *_conservative_intervals())}
    )
    for t in intervals:
        Scheduled(t, spec)  # checks the value
    for p in p_values:
        if not is_number(p) or not 0 < p < 1:
            raise InputError("p_values", p, "probabilities in (0, 1)")
    paths = study_paths(study_dir, feature)
    dev = load_lives(paths["dev_db"], paths["dev_pred"])
    ev = load_lives(paths["eval_db"], paths["eval_pred"])
    weibull = None
    if "weibull_optimal" in names:
        weibull = weibull_optimal_interval(
            dev.eol_fh, costs.replacement_eur("inspection"), costs.failure_eur()
        )
    t_load = time.perf_counter() - t0

    tables = {}
    counts_by = {}
    outcomes_by = {}
    for fleet, lives in (("development", dev), ("evaluation", ev)):
        pols = build_policies(names, lives, spec, weibull, intervals, p_values, margin_fh)
        outcomes = fly(pols, lives, spec, costs)
        counts = bootstrap_counts(lives.n, n_boot, ci_seed)
        tables[fleet] = _table(outcomes, counts)
        counts_by[fleet], outcomes_by[fleet] = counts, outcomes
    dev_t, ev_t = tables["development"], tables["evaluation"]

    selection: dict[str, Any] = {"fleet": "development", "criterion": "lowest cost_per_fh"}
    flags = np.zeros(len(ev_t), dtype=bool)
    for name, key in (("scheduled", "scheduled_interval_fh"), ("condition_based", "p")):
        i = _best(dev_t, name)
        selection[key] = None if i is None else _val(dev_t, i, "parameter")
        if i is not None:
            flags[i] = True
    ev_t["selected"], dev_t["selected"] = flags, flags.copy()
    for table in (ev_t, dev_t):
        table["manual"] = (table["name"] == "scheduled") & np.isclose(
            table["parameter"], MANUAL_INTERVAL_FH
        )
    savings = _savings(dev_t, ev_t, outcomes_by["evaluation"], counts_by["evaluation"])
    short = span_warning(spec, dev, ev)
    if short is not None:  # no saving is stated on a span that wears nothing out
        warnings.warn(short, UserWarning, stacklevel=2)
        savings = [
            {"against": s["against"], "condition_based_p": None, "note": f"not stated: {short}"}
            for s in savings
        ]
    info = {
        "feature": feature,
        "fleet_spec": spec.to_json(),
        "costs": costs.to_json(),
        "manual_interval_fh": MANUAL_INTERVAL_FH,
        "margin_fh": float(margin_fh),
        "lives": {
            "development": {"n": dev.n, "mean_fh": float(np.mean(dev.eol_fh)),
                            "min_fh": float(np.min(dev.eol_fh)),
                            "max_fh": float(np.max(dev.eol_fh))},
            "evaluation": {"n": ev.n, "mean_fh": float(np.mean(ev.eol_fh)),
                           "min_fh": float(np.min(ev.eol_fh)),
                           "max_fh": float(np.max(ev.eol_fh))},
        },  # fmt: skip
        "span_warning": short,
        "intervals": f"95 % bootstrap over failing histories ({n_boot} resamples, paired)",
        "timings_s": {"load_and_fit": round(t_load, 3),
                      "total": round(time.perf_counter() - t0, 3)},
    }  # fmt: skip
    return MaintenanceResult(ev_t, dev_t, weibull, selection, savings, info)


def span_warning(spec: FleetSpec, *fleets: FleetLives) -> str | None:
    """Why the policies cannot be compared on ``spec``'s span, or None when they can.

    Each helicopter flies ``years x utilisation`` [fh]. When that is shorter than the longest
    life of the fleets, some filters can never reach their end of life in the span, and the
    cost per fh of every policy is dominated by the lives cut off at its end (the quick study's
    3000 fh gave three policies 0.000 EUR/fh): the comparison would state a saving that is not
    there.
    """
    span_fh = float(spec.years) * float(spec.utilisation_fh_per_year)
    longest = max(float(np.max(f.eol_fh)) for f in fleets)
    if span_fh >= longest:
        return None
    return (
        f"each helicopter flies {span_fh:.6g} fh ({spec.years:g} years x "
        f"{spec.utilisation_fh_per_year:g} fh/year), less than the longest filter life "
        f"{longest:.6g} fh: fly at least {math.ceil(longest / spec.utilisation_fh_per_year)} "
        "years (--years) for a comparison of the policies"
    )


def _conservative_intervals() -> tuple[float, ...]:
    """The manual interval divided by each of :data:`CONSERVATIVE_FACTORS` [fh]."""
    return tuple(MANUAL_INTERVAL_FH / f for f in CONSERVATIVE_FACTORS)


def _savings(
    dev_t: pd.DataFrame,
    ev_t: pd.DataFrame,
    outcomes: Sequence[FleetOutcome],
    counts: np.ndarray,
) -> list[dict[str, Any]]:
    """Condition-based against each comparator (the best scheduled interval, the Weibull optimum,
    the manual interval and the intervals :data:`CONSERVATIVE_FACTORS` times more conservative)
    at equal or lower (development) risk."""
    out: list[dict[str, Any]] = []
    cbm = [int(i) for i in np.flatnonzero(dev_t["name"].to_numpy() == "condition_based")]
    comparators = [("best scheduled", _best(dev_t, "scheduled"))]
    w = np.flatnonzero(dev_t["name"].to_numpy() == "weibull_optimal")
    comparators.append(("weibull_optimal", int(w[0]) if len(w) else None))
    manual = np.flatnonzero(dev_t["manual"].to_numpy(dtype=bool))
    comparators.append(("manual interval", int(manual[0]) if len(manual) else None))
    sched = dev_t["name"].to_numpy() == "scheduled"
    for f, t in zip(CONSERVATIVE_FACTORS, _conservative_intervals(), strict=True):
        hit = np.flatnonzero(sched & np.isclose(dev_t["parameter"].to_numpy(dtype=float), t))
        comparators.append((f"manual interval / {f:g}", int(hit[0]) if len(hit) else None))
    for label, ic in comparators:
        if ic is None or not len(cbm):
            continue
        risk_c = _val(dev_t, ic, "in_flight_events_per_1e5_fh")
        ok = [i for i in cbm if _val(dev_t, i, "in_flight_events_per_1e5_fh") <= risk_c + 1e-9]
        entry: dict[str, Any] = {
            "against": label,
            "against_parameter_fh": _val(dev_t, ic, "parameter"),
            "against_development_in_flight_events_per_1e5_fh": risk_c,
        }
        if not ok:
            entry["condition_based_p"] = None
            entry["note"] = "no condition-based point at equal or lower development risk"
            out.append(entry)
            continue
        ib = min(ok, key=lambda i: _val(dev_t, i, "cost_per_fh"))
        a, b = outcomes[ic].metrics(), outcomes[ib].metrics()
        ab, bb = outcomes[ic].metrics(counts), outcomes[ib].metrics(counts)
        save, save_b = a["cost_per_fh"] - b["cost_per_fh"], ab["cost_per_fh"] - bb["cost_per_fh"]
        drisk = b["in_flight_events_per_1e5_fh"] - a["in_flight_events_per_1e5_fh"]
        drisk_b = bb["in_flight_events_per_1e5_fh"] - ab["in_flight_events_per_1e5_fh"]
        entry.update(
            {
                "condition_based_p": _val(dev_t, ib, "parameter"),
                "saving_eur_per_fh": float(save),
                "saving_eur_per_fh_ci": _ci(save_b),
                "saving_fraction": float(save / a["cost_per_fh"]),
                "saving_fraction_ci": _ci(save_b / ab["cost_per_fh"]),
                "in_flight_difference_per_1e5_fh": float(drisk),
                "in_flight_difference_per_1e5_fh_ci": _ci(drisk_b),
                "against_cost_per_fh": float(a["cost_per_fh"]),
                "condition_based_cost_per_fh": float(b["cost_per_fh"]),
            }
        )
        out.append(entry)
    return out
