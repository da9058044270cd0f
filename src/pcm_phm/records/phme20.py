"""Validation of the recorded-data prognosis on the PHME20 filter-clogging runs.

Protocol (see ``../shared/data/phme20/README.md``): end of life t_EoL = first time
p_up − p_down > 20 psi; RUL r*(t) = t_EoL − t.

- ``validation``: the HI prior is learnt on the 24 training runs, the 8 validation runs
  (solid ratio 0.475 %, outside the training range) are assessed.
- ``loco`` (leave one condition out): for each of the 6 training conditions, learn on the
  other 20 training runs and assess the 4 runs of the left-out condition.

Each assessed run gives predictions from its detection time t_P on; at
t_λ = t_P + λ(t_EoL − t_P), λ ∈ {0.25, 0.5, 0.75}, the first prediction at or after t_λ is
scored (Saxena et al. 2010; :mod:`pcm_phm.evaluation.metrics`):

- RA_λ = 1 − |r* − r̂|/r* with r̂ the RUL median,
- α-λ (α = 0.2, β = 0.5): pass when the RUL distribution has mass ≥ β inside r*(1 ± α)
  (for the point-valued baseline: when r̂ lies inside),
- coverage_90: share of predictions t_P ≤ t < t_EoL whose 5-95 % interval holds r*,
- MAE: mean |r̂ − r*| over the same predictions [s],
- ra_mean: mean RA over the predictions t_P ≤ t ≤ t_P + 0.9(t_EoL − t_P) (RA is unbounded
  below as r* → 0, so the last tenth is left out).

The validation runs are a held-out test set: the model (:mod:`pcm_phm.records.hi_model`)
and its settings were chosen by leave-one-condition-out on the training runs only
(``bench/phme20_settings.py`` prints that search), no test asserts on the validation runs, and
they are read once per validation for the reported figure. Every run is assessed causally by
the online :class:`~pcm_phm.records.monitor.Monitor` (nothing at time t uses the file after t).
Each summary figure has a 95 % interval over runs (``<metric>_ci``: bootstrap for means,
Clopper–Pearson for the α-λ pass rates).

Three baselines, on the same block means and at the same prediction times:

- ``baseline`` — the exponential extrapolation of :mod:`pcm_phm.records.baseline` (no training);
- ``mean_life`` — the mean training life: r̂ = max(L̄ − (t − t_start), 0);
- ``similarity`` — a Bayesian similarity model with priors from the training runs: each
  training template Y_k (the HI model's, :func:`~pcm_phm.records.hi_model.fit_hi_prior`) run
  at a constant speed s (log-normal prior of the HI model) is scored by the Gaussian likelihood
  of the block means so far (the HI model's Student-t noise law); r̂ is the posterior
  median of t_start + L_k/s − t (Wang et al., PHM 2008, with time-warped templates).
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
from pcm_phm.evaluation.intervals import bootstrap_ci, clopper_pearson
from pcm_phm.evaluation.metrics import alpha_lambda, coverage, relative_accuracy
from pcm_phm.io import save_figure_atomic
from pcm_phm.records.assess import AssessConfig, RunAssessment, assess_run, learn_prior
from pcm_phm.records.baseline import exponential_rul
from pcm_phm.records.hi_model import HIPrior
from pcm_phm.records.readers import PSI_TO_PA, RecordedRun, load_phme20

LAMBDAS = (0.25, 0.5, 0.75)
ALPHA = 0.2
BETA = 0.5
RA_MEAN_UPTO = 0.9  # mean RA over t_P <= t <= t_P + 0.9 (t_EoL - t_P): RA blows up as r* -> 0
# particles of the validation filter: the Monte-Carlo spread of the validation RA(0.5) over
# seeds 0-2 is about ±0.01 with 1000 particles and about ±0.003 with 4000
VALIDATION_PARTICLES = 4000
DEFAULT_DATA_DIRS = ("../shared/data/phme20", "/work/shared/data/phme20")
BASELINES = ("baseline", "mean_life", "similarity")
SIMILARITY_SPEEDS = np.geomspace(0.4, 2.5, 121)
"""Speed grid of the similarity baseline [-] (the training lives span a factor 1.6)."""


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
) -> Any:
    """RUL of the similarity baseline at each of ``t_pred`` from the block means (time, dP) with
    time ≤ t_pred (see the module docstring) [time unit]."""
    tpl = prior.templates
    t = np.asarray(time, dtype=float)
    z = np.asarray(dp_pa, dtype=float)
    k_n, s_n = tpl.n_templates, SIMILARITY_SPEEDS.size
    k = np.repeat(np.arange(k_n, dtype=np.intp), s_n)
    spd = np.tile(SIMILARITY_SPEEDS, k_n)
    u = spd[:, None] * (t - t_start)[None, :]  # (K*S, n)
    level = tpl.level(np.repeat(k[:, None], t.size, axis=1).ravel(), u.ravel()).reshape(u.shape)
    mean = np.exp(level)  # the HI model's measurement law: Student-t, sigma_a + sigma_rel dP
    std = np.sqrt(prior.sigma_a_pa**2 + (prior.sigma_rel * mean) ** 2)
    u2 = ((z[None, :] - mean) / std) ** 2
    nu = prior.nu
    nll = 0.5 * (nu + 1.0) * np.log1p(u2 / nu) + np.log(std)
    sse = 2.0 * np.cumsum(nll, axis=1)
    log_prior = -0.5 * ((np.log(spd) - prior.log_rate_mean) / prior.log_rate_std) ** 2
    eol = t_start + tpl.lives[k] / spd
    out = []
    for tp in np.atleast_1d(np.asarray(t_pred, dtype=float)):
        j = int(np.searchsorted(t, tp, side="right")) - 1
        if j < 0:
            out.append(float(horizon))
            continue
        logw = log_prior - 0.5 * sse[:, j]
        w = np.exp(logw - logw.max())
        rul = np.clip(eol - tp, 0.0, horizon)
        order = np.argsort(rul)
        cw = np.cumsum(w[order])
        out.append(float(rul[order][np.searchsorted(cw, 0.5 * cw[-1])]))
    return np.array(out)


def _point_scores(
    t: Any, r_true: Any, pred: Any, t_p: float, eol: float, early: Any
) -> dict[str, Any]:
    """RA at each λ, α-λ, MAE and mean RA of a point predictor (α-λ: inside the cone)."""
    mass = ((pred >= r_true * (1 - ALPHA)) & (pred <= r_true * (1 + ALPHA))).astype(float)
    out: dict[str, Any] = {}
    for lam in LAMBDAS:
        al = alpha_lambda(t, mass, t_p, eol, lam=lam, beta=BETA)
        i = al.index
        out[f"{lam:g}"] = (
            None
            if i < 0
            else {
                "t_s": float(t[i]),
                "rul_true_s": float(r_true[i]),
                "rul_pred_s": float(pred[i]),
                "ra": float(relative_accuracy(r_true[i], pred[i])),
                "alpha_lambda_pass": bool(al.passed),
            }
        )
    out["mae_s"] = float(np.mean(np.abs(pred - r_true)))
    out["ra_mean"] = float(np.mean(relative_accuracy(r_true[early], pred[early])))
    return out


def score_run(
    run: RecordedRun,
    result: RunAssessment,
    failure_dp_pa: float,
    horizon: float,
    prior: HIPrior | None = None,
) -> dict[str, Any]:
    """Metrics of one assessed run, for the method and the baselines (see module docstring).

    A run never detected before its end of life is listed (``detected: False``) and counts as
    an α-λ failure in :func:`summarise`."""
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
    blocks = result.blocks
    assert blocks is not None
    t_start = float(run.time[0])
    base = np.array(
        [exponential_rul(blocks.time, blocks.dp_pa, float(tp), failure_dp_pa, horizon) for tp in t]
    )
    preds = {"baseline": base}
    if prior is not None and prior.n_train > 0:
        preds["mean_life"] = np.maximum(float(np.mean(prior.lives)) - (t - t_start), 0.0)
        preds["similarity"] = similarity_rul(prior, blocks.time, blocks.dp_pa, t_start, t, horizon)
    dists = [d for d, s in zip(result.distributions, sel, strict=True) if s]
    mass = np.array(
        [
            d.prob_in(rt * (1 - ALPHA), rt * (1 + ALPHA)) if d is not None else np.nan
            for d, rt in zip(dists, r_true, strict=True)
        ]
    )
    early = t <= t_p + RA_MEAN_UPTO * (eol - t_p)
    method: dict[str, Any] = {}
    for lam in LAMBDAS:
        al = alpha_lambda(t, mass, t_p, eol, lam=lam, beta=BETA)
        i = al.index
        key = f"{lam:g}"
        if i < 0:
            method[key] = None
            continue
        method[key] = {
            "t_s": float(t[i]),
            "rul_true_s": float(r_true[i]),
            "rul_median_s": float(med[i]),
            "rul_p05_s": float(result.rul_p05[sel][i]),
            "rul_p95_s": float(result.rul_p95[sel][i]),
            "ra": float(relative_accuracy(r_true[i], med[i])),
            "alpha_mass": float(mass[i]),
            "alpha_lambda_pass": bool(al.passed),
        }
    method["coverage_90"] = coverage(r_true, result.rul_p05[sel], result.rul_p95[sel])
    method["mae_s"] = float(np.mean(np.abs(med - r_true)))
    method["ra_mean"] = float(np.mean(relative_accuracy(r_true[early], med[early])))
    out["method"] = method
    for name, pred in preds.items():
        out[name] = _point_scores(t, r_true, pred, t_p, eol, early)
    out["trace"] = {
        "time_s": t.tolist(),
        "rul_true_s": r_true.tolist(),
        "rul_median_s": med.tolist(),
        "rul_p05_s": result.rul_p05[sel].tolist(),
        "rul_p95_s": result.rul_p95[sel].tolist(),
        **{f"{name}_s": pred.tolist() for name, pred in preds.items()},
    }
    return out


def summarise(runs: Sequence[dict[str, Any]], seed: int = 0) -> dict[str, Any]:
    """Means over runs of the method's and the baselines' metrics, each with its 95 % interval
    over runs (``<metric>_ci``): seeded percentile bootstrap for means, Clopper–Pearson for the
    α-λ pass rates.

    RA(λ) and the mean RA are over the runs detected before their end of life (their count is
    ``n_detected``); the α-λ pass rates count an undetected run, or one without a prediction at
    t_λ, as a failure (denominator ``n_runs``), and the undetected runs are listed in
    ``undetected``.
    """
    det = [r for r in runs if r.get("detected")]
    summary: dict[str, Any] = {
        "n_runs": len(runs),
        "n_detected": len(det),
        "undetected": [r["run"] for r in runs if not r.get("detected")],
    }
    k = 0

    def with_ci(s: dict[str, Any], key: str, values: list[float]) -> None:
        nonlocal k
        k += 1
        s[key] = float(np.mean(values)) if values else None
        s[f"{key}_ci"] = list(bootstrap_ci(values, seed=seed + k)) if values else None

    for who in ("method", *BASELINES):
        if not any(who in r for r in det):
            continue
        s: dict[str, Any] = {}
        for lam in LAMBDAS:
            key = f"{lam:g}"
            vals = [r[who][key] for r in det if r[who].get(key) is not None]
            with_ci(s, f"ra_lambda_{key}", [v["ra"] for v in vals])
            n_pass = sum(bool(v["alpha_lambda_pass"]) for v in vals)
            # undetected (or no prediction at t_λ): an α-λ failure; pass/fail of independent
            # runs is binomial, so the exact Clopper-Pearson interval
            rate_key = f"alpha_lambda_pass_rate_{key}"
            s[rate_key] = n_pass / len(runs) if runs else None
            s[f"{rate_key}_ci"] = list(clopper_pearson(n_pass, len(runs))) if runs else None
        s["alpha_lambda_pass_rate"] = s["alpha_lambda_pass_rate_0.5"]
        s["alpha_lambda_pass_rate_ci"] = s["alpha_lambda_pass_rate_0.5_ci"]
        with_ci(s, "mae_s", [r[who]["mae_s"] for r in det])
        with_ci(s, "ra_mean", [r[who]["ra_mean"] for r in det])
        if who == "method":
            with_ci(s, "coverage_90", [r[who]["coverage_90"] for r in det])
        summary[who] = s
    summary["detection_fraction_median"] = (
        float(np.median([r["detection_fraction"] for r in det])) if det else None
    )
    return summary


def _evaluate(
    test: Sequence[RecordedRun],
    train: Sequence[RecordedRun],
    failure_dp_pa: float,
    config: AssessConfig,
    prior_options: Mapping[str, Any] | None = None,
    workers: int = 1,
) -> list[dict[str, Any]]:
    from pcm_phm.parallel import fork_map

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
        "baseline_name": "exponential extrapolation dP = a + b exp(c t) of the data so far",
        "mean_life_name": "mean life of the training runs",
        "similarity_name": "Bayesian similarity: training templates at a constant speed",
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
        ("RA(lambda=0.25)", "ra_lambda_0.25", "{:.3f}"),
        ("RA(lambda=0.5)", "ra_lambda_0.5", "{:.3f}"),
        ("RA(lambda=0.75)", "ra_lambda_0.75", "{:.3f}"),
        ("alpha-lambda pass (0.5)", "alpha_lambda_pass_rate_0.5", "{:.2f}"),
        ("mean RA after detection", "ra_mean", "{:.3f}"),
        ("90% coverage", "coverage_90", "{:.2f}"),
        ("MAE [s]", "mae_s", "{:.1f}"),
    ]
    lines = []
    for split in ("validation", "loco"):
        if split not in result:
            continue
        s = result[split]
        who = [w for w in ("method", *BASELINES) if w in s]
        lines.append(
            f"{split} ({s['n_detected']}/{s['n_runs']} runs detected, detection at "
            f"{_fmt(s['detection_fraction_median'], '{:.2f}')} of life, median; "
            "95 % intervals over runs)"
        )
        lines.append(f"  {'metric':<26}" + "".join(f"{w:>24}" for w in who))
        for label, key, fmt in rows:
            cells = []
            for w in who:
                v, ci = s[w].get(key), s[w].get(f"{key}_ci")
                cell = _fmt(v, fmt)
                if v is not None and ci is not None:
                    cell += f" [{fmt.format(ci[0])}, {fmt.format(ci[1])}]"
                cells.append(f"{cell:>24}")
            lines.append(f"  {label:<26}" + "".join(cells))
    return "\n".join(lines)


def _fmt(v: Any, fmt: str) -> str:
    return "-" if v is None else fmt.format(v)


def plot_validation(result: dict[str, Any], path: str | os.PathLike[str]) -> None:
    """RUL versus time for each validation run: truth, α cone, method median and 90 % band,
    baseline. Written atomically as PNG."""
    import matplotlib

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
        ax.plot(t, tr["baseline_s"], "C3--", lw=1.0, label="exp. baseline")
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
