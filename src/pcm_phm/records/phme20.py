"""Validation of the recorded-data prognosis on the PHME20 filter-clogging runs.

Protocol (see ``../shared/data/phme20/README.md``): end of life t_EoL = first time
p_up − p_down > 20 psi; RUL r*(t) = t_EoL − t.

- ``validation``: the HI prior is learnt on the 24 training runs, the 8 validation runs
  (solid ratio 0.475 %, outside the training range) are assessed.
- ``loco`` (leave one condition out): for each of the 6 training conditions, learn on the
  other 20 training runs and assess the 4 runs of the left-out condition.

Each assessed run gives predictions from its detection time t_P on, scored at Saxena's λ points
t_λ = t_P + λ(t_EoL − t_P), λ ∈ {0.25, 0.5, 0.75}, by the one scoring of every RUL figure,
:func:`pcm_phm.evaluation.lambdas.score_unit`: ``ra_lambda`` (the mean of RA at the three λ,
the headline), RA at each λ, α-λ (α = 0.2, β = 0.5; for a point predictor: r̂ inside the cone),
``ra_mean_0.9`` (mean RA up to λ = 0.9), ``ra_mean`` (over every prediction), the 90 % coverage
and the MAE [s].

The validation runs are a held-out test set: the model (:mod:`pcm_phm.records.hi_model`)
and its settings were chosen by leave-one-condition-out on the training runs only
(``bench/phme20_settings.py`` prints that search), no test asserts on the validation runs, and
they are read once per validation for the reported figure. Every run is assessed causally by
the online :class:`~pcm_phm.records.monitor.Monitor` (nothing at time t uses the file after t).
Each summary figure has a 95 % interval over runs (``<metric>_ci``: bootstrap for means,
Clopper–Pearson for the α-λ pass rates).

Four baselines (:mod:`pcm_phm.prognosis.baselines`), on the same block means and at the same
prediction times, under ``baselines.<name>`` with the method's keys:

- ``population_mean`` / ``population_median`` — the mean (median) training life minus the age,
  r̂ = max(L̄ − (t − t_start), 0);
- ``similarity`` — Bayesian similarity with priors from the training runs: each training template
  Y_k (the HI model's, :func:`~pcm_phm.records.hi_model.fit_hi_prior`) run at a constant speed s
  (log-normal prior of the HI model), weighed by the HI model's Student-t likelihood of the block
  means so far; its RUL distribution is the posterior over (k, s) of t_start + L_k/s − t among the
  pairs not yet failed (Wang et al., PHM 2008, with time-warped templates);
- ``exponential`` — the exponential extrapolation of the block means (no training).
"""

from __future__ import annotations

import os
import time as _time
from collections.abc import Mapping, Sequence
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from pcm_phm.errors import InputError
from pcm_phm.evaluation.lambdas import (
    ALPHA,
    BETA,
    LAMBDAS,
    lambda_indices,
    score_unit,
    summarise_units,
)
from pcm_phm.io import save_figure_atomic
from pcm_phm.parallel import fork_map
from pcm_phm.prognosis.baselines import exponential_rul, population_rul, predict_along
from pcm_phm.prognosis.rul import RULDistribution
from pcm_phm.records.assess import AssessConfig, RunAssessment, assess_run, learn_prior
from pcm_phm.records.hi_model import HIPrior
from pcm_phm.records.monitor import population_filter
from pcm_phm.records.readers import PSI_TO_PA, RecordedRun, load_phme20

# particles of the validation filter: the Monte-Carlo spread of the validation RA(0.5) over
# seeds 0-2 is about ±0.01 with 1000 particles and about ±0.003 with 4000
VALIDATION_PARTICLES = 4000
DEFAULT_DATA_DIRS = ("../shared/data/phme20", "/work/shared/data/phme20")
BASELINES = ("particle_filter", "population_mean", "population_median", "similarity",
             "exponential")  # fmt: skip
"""The baselines beside the method (:mod:`pcm_phm.prognosis.baselines`), in the tables' order."""
BASELINE_NAMES = {
    "particle_filter": "the particle filter alone (the HI model on the training templates)",
    "population_mean": "mean life of the training runs minus the age",
    "population_median": "median life of the training runs minus the age",
    "similarity": "Bayesian similarity: training templates at a constant speed",
    "exponential": "exponential extrapolation dP = a + b exp(c t) of the data so far",
}


def find_data_dir(data_dir: str | os.PathLike[str] | None = None) -> Path:
    """The PHME20 folder: ``data_dir`` if given, else ``../shared/data/phme20`` relative to the
    working directory, else relative to the repository's parent (``<repo>/../shared/...``)."""
    if data_dir is not None:
        return Path(data_dir)
    candidates = [Path.cwd() / "../shared/data/phme20"]
    repo = Path(__file__).resolve().parents[3]  # src/pcm_phm/records/phme20.py -> repo
    candidates.append(repo / "../shared/data/phme20")
    for c in candidates:
        if c.is_dir():
            return c.resolve()
    raise InputError(
        "data", str(candidates[0]), "an existing PHME20 folder (give it with --data DIR)"
    )


def similarity_rul(
    prior: HIPrior, time: Any, dp_pa: Any, t_start: float, t_pred: Any, horizon: float
) -> list[RULDistribution]:
    """RUL distributions of the similarity baseline at each of ``t_pred`` from the block means
    (time, dP) with time ≤ t_pred: the Monitor's population filter
    (:func:`~pcm_phm.records.monitor.population_filter`) on its own."""
    return predict_along(population_filter(prior, t_start, horizon), time, dp_pa, t_pred)


def _details(
    t: Any, r_true: Any, med: Any, p05: Any, p95: Any, mass: Any, t_p: float, eol: float
) -> dict[str, Any]:
    """The prediction scored at each λ point (time, truth, median, 90 % band, α-mass)."""
    out: dict[str, Any] = {}
    for lam, i in zip(LAMBDAS, lambda_indices(t, t_p, eol), strict=True):
        out[f"{lam:g}"] = (
            None
            if i < 0
            else {
                "t_s": float(t[i]),
                "rul_true_s": float(r_true[i]),
                "rul_median_s": float(med[i]),
                "rul_p05_s": float(p05[i]),
                "rul_p95_s": float(p95[i]),
                "alpha_mass": float(mass[i]),
            }
        )
    return out


def _distribution_scores(
    dists: Sequence[RULDistribution | None], r_true: Any
) -> tuple[Any, Any, Any, Any]:
    """(median, p05, p95, α-mass) of each prediction's RUL distribution (NaN without one)."""
    n = len(dists)
    med, p05, p95, mass = (np.full(n, np.nan) for _ in range(4))
    for i, (d, rt) in enumerate(zip(dists, r_true, strict=True)):
        if d is None:
            continue
        p05[i], med[i], p95[i] = d.percentile([5.0, 50.0, 95.0])
        mass[i] = d.prob_in(rt * (1 - ALPHA), rt * (1 + ALPHA))
    return med, p05, p95, mass


def score_run(
    run: RecordedRun,
    result: RunAssessment,
    failure_dp_pa: float,
    horizon: float,
    prior: HIPrior | None = None,
) -> dict[str, Any]:
    """Metrics of one assessed run, for the method and the baselines (see module docstring).

    Every predictor is scored by :func:`pcm_phm.evaluation.lambdas.score_unit` on the same
    prediction times (the method's, from detection to the end of life). A run never detected
    before its end of life is listed (``detected: False``) and counts as an α-λ failure in
    :func:`summarise`."""
    eol = run.first_crossing(failure_dp_pa)
    t_p = result.detection_time
    out: dict[str, Any] = {
        "run": run.name,
        "condition": run.meta.get("condition"),
        "eol_s": eol,
        "detection_s": t_p,
        "detection_fraction": (t_p - float(run.time[0])) / (eol - float(run.time[0]))
        if np.isfinite(t_p)
        else None,
    }
    if not np.isfinite(t_p) or t_p >= eol:
        out["detected"] = False
        return out
    out["detected"] = True
    sel = (result.time >= t_p) & (result.time < eol) & np.isfinite(result.rul_median)
    t = result.time[sel]
    r_true = eol - t
    med = result.rul_median[sel]
    p05, p95 = result.rul_p05[sel], result.rul_p95[sel]
    blocks = result.blocks
    assert blocks is not None
    t_start = float(run.time[0])
    dists = [d for d, s in zip(result.distributions, sel, strict=True) if s]
    mass = _distribution_scores(dists, r_true)[3]
    method = score_unit(
        t, r_true, med, t_p, eol, alpha_mass=mass, lower=p05, upper=p95, unit="s", beta=BETA,
        alpha=ALPHA,
    )  # fmt: skip
    method["at_lambda"] = _details(t, r_true, med, p05, p95, mass, t_p, eol)
    out["method"] = method
    preds: dict[str, Any] = {
        "exponential": np.array(
            [
                exponential_rul(blocks.time, blocks.dp_pa, float(tp), failure_dp_pa, horizon)
                for tp in t
            ]
        )  # fmt: skip
    }
    baselines: dict[str, Any] = {"exponential": score_unit(t, r_true, preds["exponential"], t_p,
                                                           eol, unit="s")}  # fmt: skip
    if prior is not None and prior.n_train > 0:
        for stat in ("mean", "median"):
            name = f"population_{stat}"
            preds[name] = population_rul(prior.lives, t - t_start, stat)
            baselines[name] = score_unit(t, r_true, preds[name], t_p, eol, unit="s")
        sim = similarity_rul(prior, blocks.time, blocks.dp_pa, t_start, t, horizon)
        s_med, s_p05, s_p95, s_mass = _distribution_scores(sim, r_true)
        preds["similarity"] = s_med
        baselines["similarity"] = score_unit(
            t, r_true, s_med, t_p, eol, alpha_mass=s_mass, lower=s_p05, upper=s_p95, unit="s"
        )
    physics = [d for d, s in zip(result.physics_distributions, sel, strict=False) if s]
    if physics and all(d is not None for d in physics):  # the method pooled: the PF alone too
        f_med, f_p05, f_p95, f_mass = _distribution_scores(physics, r_true)
        preds["particle_filter"] = f_med
        baselines["particle_filter"] = score_unit(
            t, r_true, f_med, t_p, eol, alpha_mass=f_mass, lower=f_p05, upper=f_p95, unit="s"
        )
    out["baselines"] = baselines
    out["trace"] = {
        "time_s": t.tolist(),
        "rul_true_s": r_true.tolist(),
        "rul_median_s": med.tolist(),
        "rul_p05_s": p05.tolist(),
        "rul_p95_s": p95.tolist(),
        **{f"{name}_s": pred.tolist() for name, pred in preds.items()},
    }
    return out


def summarise(runs: Sequence[dict[str, Any]], seed: int = 0) -> dict[str, Any]:
    """Means over runs of the method's and the baselines' figures, each with its 95 % interval
    over runs (:func:`pcm_phm.evaluation.lambdas.summarise_units`: seeded percentile bootstrap
    for means, Clopper–Pearson for the α-λ pass rates).

    RA figures are over the runs detected before their end of life (``n_detected``); the α-λ
    pass rates count an undetected run, or one without a prediction at t_λ, as a failure
    (denominator ``n_runs``), and the undetected runs are listed in ``undetected``. The
    baselines are under ``baselines.<name>``, with the same keys as ``method``.
    """
    det = [r for r in runs if r.get("detected")]
    n = len(runs)
    summary: dict[str, Any] = {
        "n_runs": n,
        "n_detected": len(det),
        "undetected": [r["run"] for r in runs if not r.get("detected")],
    }
    if det:
        summary["method"] = _with_alias(summarise_units([r["method"] for r in det], n, seed, "s"))
        names = [b for b in BASELINES if all(b in r["baselines"] for r in det)]
        summary["baselines"] = {
            b: _with_alias(summarise_units([r["baselines"][b] for r in det], n, seed, "s"))
            for b in names
        }
    summary["detection_fraction_median"] = (
        float(np.median([r["detection_fraction"] for r in det])) if det else None
    )
    return summary


def _with_alias(s: dict[str, Any]) -> dict[str, Any]:
    """The α-λ pass rate at λ = 0.5 also under the plain name (the fleet figures' name)."""
    s["alpha_lambda_pass_rate"] = s["alpha_lambda_pass_rate_0.5"]
    s["alpha_lambda_pass_rate_ci"] = s["alpha_lambda_pass_rate_0.5_ci"]
    return s


def _evaluate(
    test: Sequence[RecordedRun],
    train: Sequence[RecordedRun],
    failure_dp_pa: float,
    config: AssessConfig,
    prior_options: Mapping[str, Any] | None = None,
    workers: int = 1,
) -> list[dict[str, Any]]:
    prior = learn_prior(train, failure_dp_pa, config, **(prior_options or {}))
    horizon = config.horizon_factor * float(prior.lives.max())

    def one(item: tuple[int, RecordedRun]) -> dict[str, Any]:
        k, run = item  # each run its own seed: the same result in any number of workers
        res = assess_run(run, failure_dp_pa, prior, replace(config, seed=config.seed + k),
                         keep_distributions=True)  # fmt: skip
        return score_run(run, res, failure_dp_pa, horizon, prior)

    return list(fork_map(one, list(enumerate(test)), workers))


def validate_phme20(
    data_dir: str | os.PathLike[str] | None = None,
    config: AssessConfig | None = None,
    loco: bool = True,
    validation_samples: Sequence[int] | None = None,
    training_samples: Sequence[int] | None = None,
    progress: bool = False,
    prior_options: Mapping[str, Any] | None = None,
    validation: bool = True,
    workers: int = 1,
) -> dict[str, Any]:
    """Train on the PHME20 training runs, assess the validation runs (and leave-one-condition-out
    on training when ``loco``); returns a JSON-ready dict with ``method``/``baseline`` summaries
    under ``validation`` and ``loco``, and per-run results under ``runs``.

    ``validation_samples`` / ``training_samples`` restrict the runs by sample number (for quick
    checks); ``validation=False`` leaves the held-out runs unread (setting searches, tests);
    ``prior_options`` go to :func:`~pcm_phm.records.hi_model.fit_hi_prior`; ``config`` defaults to :data:`VALIDATION_PARTICLES` particles and a prediction
    every 2 s. The runs are assessed in ``workers`` processes (each run has its own seed: the
    result does not depend on it).
    """
    config = config or AssessConfig(n_particles=VALIDATION_PARTICLES, predict_every=2.0)
    data = load_phme20(find_data_dir(data_dir))
    fail = data.failure_dp_pa
    train = [
        r for r in data.training if training_samples is None or r.meta["sample"] in training_samples
    ]
    valid = [
        r
        for r in data.validation
        if validation_samples is None or r.meta["sample"] in validation_samples
    ]
    t_start = _time.perf_counter()
    result: dict[str, Any] = {
        "data": "PHME20 (Cranfield filter clogging), end of life dP > 20 psi",
        "failure_dp_psi": fail / PSI_TO_PA,
        "lambdas": list(LAMBDAS),
        "alpha": ALPHA,
        "beta": BETA,
        "config": {k: v for k, v in config.__dict__.items()},
        "method_name": (
            "particle filter, HI = dP following training-run templates on a learnt clock speed"
        ),
        "baseline_names": BASELINE_NAMES,
    }
    val_runs = (
        _evaluate(valid, train, fail, config, prior_options, workers)
        if valid and validation
        else []
    )
    for r in val_runs:
        r["split"] = "validation"
    if progress:
        print(f"validation: {len(val_runs)} runs in {_time.perf_counter() - t_start:.1f} s")
    if validation:
        result["validation"] = summarise(val_runs, seed=config.seed)
    loco_runs: list[dict[str, Any]] = []
    if loco:
        conditions = sorted({str(r.meta["condition"]) for r in train})
        for cond in conditions:
            test = [r for r in train if r.meta["condition"] == cond]
            rest = [r for r in train if r.meta["condition"] != cond]
            if not rest:
                continue
            runs = _evaluate(test, rest, fail, config, prior_options, workers)
            for r in runs:
                r["split"] = f"loco:{cond}"
            loco_runs.extend(runs)
            if progress:
                print(f"loco {cond}: {_time.perf_counter() - t_start:.1f} s")
        result["loco"] = summarise(loco_runs, seed=config.seed)
    result["runs"] = val_runs + loco_runs
    result["elapsed_s"] = _time.perf_counter() - t_start
    return result


def format_table(result: dict[str, Any]) -> str:
    """A plain-text table of the summaries: the method beside the baselines, each figure with
    its 95 % bootstrap interval over runs."""
    rows = [
        ("RA at lambda points (mean)", "ra_lambda", "{:.3f}"),
        ("RA(lambda=0.25)", "ra_lambda_0.25", "{:.3f}"),
        ("RA(lambda=0.5)", "ra_lambda_0.5", "{:.3f}"),
        ("RA(lambda=0.75)", "ra_lambda_0.75", "{:.3f}"),
        ("alpha-lambda pass (0.5)", "alpha_lambda_pass_rate_0.5", "{:.2f}"),
        ("mean RA up to lambda=0.9", "ra_mean_0.9", "{:.3f}"),
        ("mean RA, every prediction", "ra_mean", "{:.3f}"),
        ("90% coverage", "coverage_90", "{:.2f}"),
        ("MAE [s]", "mae_s", "{:.1f}"),
    ]
    lines = []
    for split in ("validation", "loco"):
        if split not in result:
            continue
        s = result[split]
        tables = {"method": s.get("method", {}), **s.get("baselines", {})}
        who = [w for w in ("method", *BASELINES) if w in tables]
        lines.append(
            f"{split} ({s['n_detected']}/{s['n_runs']} runs detected, detection at "
            f"{_fmt(s['detection_fraction_median'], '{:.2f}')} of life, median; "
            "95 % intervals over runs)"
        )
        lines.append(f"  {'metric':<26}" + "".join(f"{w:>26}" for w in who))
        for label, key, fmt in rows:
            cells = []
            for w in who:
                v, ci = tables[w].get(key), tables[w].get(f"{key}_ci")
                cell = _fmt(v, fmt)
                if v is not None and ci is not None:
                    cell += f" [{fmt.format(ci[0])}, {fmt.format(ci[1])}]"
                cells.append(f"{cell:>26}")
            lines.append(f"  {label:<26}" + "".join(cells))
    return "\n".join(lines)


def _fmt(v: Any, fmt: str) -> str:
    return "-" if v is None else fmt.format(v)


def plot_validation(result: dict[str, Any], path: str | os.PathLike[str]) -> None:
    """RUL versus time for each validation run: truth, α cone, method median and 90 % band,
    baseline. Written atomically as PNG."""
    import matplotlib  # lazy: matplotlib (about 0.3 s) only when a figure is drawn (pyplot after the Agg backend)

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    runs = [r for r in result["runs"] if r.get("split") == "validation" and r.get("detected")]
    if not runs:
        runs = [r for r in result["runs"] if r.get("detected")][:8]
    n = max(len(runs), 1)
    ncol = min(4, n)
    nrow = int(np.ceil(n / ncol))
    fig, axes = plt.subplots(nrow, ncol, figsize=(3.6 * ncol, 3.0 * nrow), squeeze=False)
    for ax, r in zip(axes.ravel(), runs, strict=False):
        tr = r["trace"]
        t = np.array(tr["time_s"])
        rt = np.array(tr["rul_true_s"])
        ax.fill_between(t, rt * (1 - ALPHA), rt * (1 + ALPHA), color="0.85", label="±20 % cone")
        ax.plot(t, rt, "k", lw=1.2, label="true RUL")
        ax.fill_between(t, tr["rul_p05_s"], tr["rul_p95_s"], color="C0", alpha=0.3, label="PF 90 %")
        ax.plot(t, tr["rul_median_s"], "C0", lw=1.2, label="PF median")
        ax.plot(t, tr["exponential_s"], "C3--", lw=1.0, label="exp. baseline")
        if "similarity_s" in tr:
            ax.plot(t, tr["similarity_s"], "C2:", lw=1.2, label="similarity")
        ax.set_ylim(0, 1.6 * float(rt.max()))
        ax.set_title(f"{r['run']} ({r.get('condition')})", fontsize=9)
        ax.set_xlabel("time [s]")
        ax.set_ylabel("RUL [s]")
    for ax in axes.ravel()[len(runs) :]:
        ax.axis("off")
    axes[0, 0].legend(fontsize=7, loc="upper right")
    fig.tight_layout()
    save_figure_atomic(fig, path, dpi=90)  # and closes it
