"""Filter false alarms under faults of the PCM's users, pump and sensors (the fault study's first
part, docs/faults.md).

A fault database (:func:`pcm_phm.campaigns.plans.fault_plan`) holds histories of a healthy filter
(no clogging) on their own units, each with one fault present from ``onset_fh`` on (and fault-free
reference histories, ``"none"``). The frozen detector of each feature (baseline from the
feature-selection database's new filters, as in the study) runs over every history; a filter alarm
in a healthy-filter history is a false alarm. Per fault and severity: the false-alarm rate (share of
histories alarming after the onset) with its exact 95 % Clopper–Pearson interval and one-sided upper
bound. The fault study's goal is ≤ 5 % under every non-filter fault up to the severity at which that
fault becomes detectable by its own signature; with a few histories per fault the upper bound cannot
reach 5 % (59 alarm-free histories are needed for that), so the figures say which faults alarm, not
that a rate is below 5 %.
"""

from __future__ import annotations

import os
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from pcm_phm.campaigns.plans import fault_plan
from pcm_phm.campaigns.runner import build_database, load_records
from pcm_phm.errors import InputError, is_integer
from pcm_phm.evaluation.intervals import clopper_pearson, clopper_pearson_upper
from pcm_phm.features import FeatureModel
from pcm_phm.features.model import with_features
from pcm_phm.io import json_safe, save_figure_atomic, write_json_atomic
from pcm_phm.pcm.diagnosis import Diagnoser, component_of, group_of
from pcm_phm.pcm.models import DEFAULT_MODEL
from pcm_phm.pcm.results import critical_spread
from pcm_phm.physics.faults import FAULT_KINDS, severity_range
from pcm_phm.physics.params import default_params
from pcm_phm.pipeline import PipelineConfig
from pcm_phm.pipeline.chain import Pipeline

DEFAULT_FAULT_FRACTIONS = (0.5, 1.0)
"""Severities as fractions of each fault's upper range (where it would need maintenance itself)."""
DEFAULT_FAULT_KINDS = (
    "actuator_leak:mra1",
    "actuator_leak:tra",
    "pump_case_leak",
    "compensator_drift",
    "relief_leak",
    "check_leak",
    "lp_filter_clog",
    "air",
)
DEFAULT_SENSOR_FAULTS = (
    ("sensor_bias:dp_hp_filter", 1.0),
    ("sensor_gain:dp_hp_filter", 1.0),
    ("sensor_bias:dp_orifice", -1.0),
    ("sensor_gain:lvdt_mra1", -1.0),
    ("sensor_drift:dp_hp_filter", 1.0),
    ("sensor_stuck:dp_hp_filter", 1.0),
    ("sensor_spikes:dp_hp_filter", 1.0),
    ("sensor_dropout:dp_orifice", 1.0),
)
"""Sensor faults of the features' sensors, with the sign that moves each feature towards clogging
(a higher filter ΔP, a lower orifice ΔP or LVDT speed reads as a more clogged filter): bias,
gain, drift, stuck-at (a high reading: 5 and 20 % of the range), spikes and dropout."""
DEFAULT_GROWING_FAULTS = (
    ("actuator_leak:mra1", 1.0),
    ("pump_case_leak", 1.0),
    ("sensor_bias:dp_hp_filter", 1.0),
)
"""Faults that also grow (:attr:`pcm_phm.physics.faults.Fault.ramp_fh`), with the sign that moves
the features towards clogging: a widening servovalve leak, pump wear, and a filter ΔP sensor's
zero drifting over its service (the sensor fault that most resembles clogging). Each at the
largest severity of its kind's list, reached :data:`GROWTH_RAMP_FH` after the onset."""
GROWTH_RAMP_FH = 1000.0
"""Flight hours from a growing fault's onset to its full severity: the fault database's history
after the onset (``healthy_max_fh`` − ``onset_fh``, 1500 − 500 fh), so that it grows all along."""
DEFAULT_SENSOR_FRACTIONS = (0.05, 0.2)
"""Sensor-fault severities as fractions of the range (±0.1 span for a bias: 5 and 20 kPa on a 10 bar
ΔP sensor, against a clean filter's ≈ 10–50 kPa)."""


TRAINING_FAULT_FRACTIONS = (0.3, 0.6, 1.0)
"""Severities of the training fault database (the held-out one has :data:`DEFAULT_FAULT_FRACTIONS`:
the classifier is scored on severities it was not fitted on, except the range's end)."""
TRAINING_SENSOR_FRACTIONS = (0.03, 0.1, 0.3, 1.0)
"""Sensor-fault severities of the training fault database (against :data:`DEFAULT_SENSOR_FRACTIONS`)."""


def default_faults(
    fractions: Sequence[float] = DEFAULT_FAULT_FRACTIONS,
    sensor_fractions: Sequence[float] = DEFAULT_SENSOR_FRACTIONS,
) -> list[str]:
    """``KIND[:WHERE]:SEVERITY`` for every kind of :data:`DEFAULT_FAULT_KINDS` at ``fractions``
    of its upper severity range (:func:`pcm_phm.physics.faults.severity_range`), every sensor
    fault of :data:`DEFAULT_SENSOR_FAULTS` at ``sensor_fractions`` of its range, signed, and each
    of :data:`DEFAULT_GROWING_FAULTS` growing to the largest of them (``@500fh``)."""
    params = default_params()
    out = []
    for name in DEFAULT_FAULT_KINDS:
        kind, _, where = name.partition(":")
        _, hi = severity_range(FAULT_KINDS[kind], where or None, params)
        out += [f"{name}:{float(f * hi)!r}" for f in fractions]  # exact: 1.0 x hi is in range
    for name, sign in DEFAULT_SENSOR_FAULTS:
        kind, _, where = name.partition(":")
        _, hi = severity_range(FAULT_KINDS[kind], where, params)
        out += [f"{name}:{float(sign * f * hi)!r}" for f in sensor_fractions]
    for name, sign in DEFAULT_GROWING_FAULTS:
        kind, _, where = name.partition(":")
        _, hi = severity_range(FAULT_KINDS[kind], where or None, params)
        top = max(sensor_fractions if kind.startswith("sensor_") else fractions)
        out.append(f"{name}:{float(sign * top * hi)!r}@{GROWTH_RAMP_FH:g}fh")
    return out


def training_faults(faults: Sequence[str]) -> list[str]:
    """The training fault database's faults: every default kind at the training severities
    (:data:`TRAINING_FAULT_FRACTIONS`, :data:`TRAINING_SENSOR_FRACTIONS`), so the classifier
    knows every component whatever is studied, plus each fault of ``faults`` whose kind and
    place the defaults lack, at its own severity."""
    train = default_faults(TRAINING_FAULT_FRACTIONS, TRAINING_SENSOR_FRACTIONS)

    known = {f.rpartition(":")[0] for f in train}  # kind and place (a ramp is in the severity)
    extra = [f for f in faults if f != "none" and f.rpartition(":")[0] not in known]
    return [*train, *dict.fromkeys(extra)]


def false_alarm_table(
    fs_features: pd.DataFrame,
    fault_features: pd.DataFrame,
    features: Sequence[str],
    onset_fh: float,
    detector: str = "ninety_ninety",
    validator: Diagnoser | None = None,
) -> pd.DataFrame:
    """One row per feature and fault: ``n_histories``, ``n_alarms`` (alarms at or after the
    onset), ``false_alarm_rate`` with ``_lo``/``_hi`` (Clopper–Pearson 95 %) and ``_upper95``,
    ``n_alarms_before_onset`` (the fault-free part of the history), and where the records carry
    the LP filter's pop-up indicator (``lp_filter_indicator``), ``n_lp_indicator`` and
    ``n_lp_indicator_before_onset``: the histories in which it showed at or after the onset, and
    before it (what the indicator makes observable: an LP filter clog). With a ``validator``
    (sensor validation before use, :meth:`Diagnoser.untrusted`), also
    ``false_alarm_rate_validated`` with ``_lo``/``_hi`` and ``n_alarms_validated``: the alarms
    left when the records the feature must not use are kept out."""
    if "fault" not in fault_features.columns:
        raise InputError("fault_features", "no 'fault' column", "a fault database's records")
    faults = fault_features.groupby("history_id")["fault"].first()
    config = PipelineConfig(detector=detector)

    def alarm_times(pipe: Pipeline, records: pd.DataFrame) -> np.ndarray:
        per = pipe.detect(records).per_history.set_index("history_id")
        return np.asarray(per["detection_time_fh"].reindex(faults.index).to_numpy(float))

    lp_after = lp_before = None
    if "lp_filter_indicator" in fault_features.columns:
        on = fault_features["lp_filter_indicator"].to_numpy(float) > 0.5
        late = fault_features["time_fh"].to_numpy(float) >= onset_fh
        hid = fault_features["history_id"]
        lp_after = pd.Series(on & late).groupby(hid.to_numpy()).any().reindex(faults.index)
        lp_before = pd.Series(on & ~late).groupby(hid.to_numpy()).any().reindex(faults.index)
    rows = []
    for feat in features:
        t = alarm_times(Pipeline(fs_features, feat, config=config), fault_features)
        t_val = None
        if validator is not None:
            t_val = alarm_times(
                Pipeline(fs_features, feat, config=config, validator=validator), fault_features
            )
        for spec, ids in faults.groupby(faults).groups.items():
            sel = faults.index.isin(ids)
            after = int(np.sum(np.isfinite(t[sel]) & (t[sel] >= onset_fh)))
            before = int(np.sum(np.isfinite(t[sel]) & (t[sel] < onset_fh)))
            n = int(sel.sum())
            lo, hi = clopper_pearson(after, n)
            row = {
                "feature": feat, "fault": str(spec), "n_histories": n, "n_alarms": after,
                "false_alarm_rate": after / n, "false_alarm_rate_lo": lo,
                "false_alarm_rate_hi": hi,
                "false_alarm_rate_upper95": clopper_pearson_upper(after, n),
                "n_alarms_before_onset": before,
            }  # fmt: skip
            if lp_after is not None and lp_before is not None:
                row["n_lp_indicator"] = int(lp_after.to_numpy(bool)[sel].sum())
                row["n_lp_indicator_before_onset"] = int(lp_before.to_numpy(bool)[sel].sum())
            if t_val is not None:
                # an alarm the plain chain raised before the onset is not the fault's, even
                # when the check holds its announcement past the onset
                tv, tr = t_val[sel], t[sel]
                k = int(np.sum(np.isfinite(tv) & (tv >= onset_fh) & ~(tr < onset_fh)))
                vlo, vhi = clopper_pearson(k, n)
                row.update(n_alarms_validated=k, false_alarm_rate_validated=k / n,
                           false_alarm_rate_validated_lo=vlo,
                           false_alarm_rate_validated_hi=vhi)  # fmt: skip
            rows.append(row)
    return pd.DataFrame(rows)


def diagnosis_frame(
    diagnoser: Diagnoser, records: pd.DataFrame, clogging: bool, onset_fh: float
) -> pd.DataFrame:
    """:meth:`Diagnoser.diagnose` of ``records`` (a fault database) with each history's
    ``fault``, its true ``truth`` component (:func:`component_of`; clogging histories without
    another fault are ``"filter"``) and ``detected`` (abnormal at or after ``onset_fh``; for
    clogging histories, from the start)."""
    d = diagnoser.diagnose(records)
    fault = records.groupby("history_id")["fault"].first()
    d["fault"] = fault.reindex(d["history_id"]).astype(str).to_numpy()
    if clogging:  # the filter class: "clogging" (with another fault: "clogging+<fault>")
        d["fault"] = ["clogging" if f == "none" else f"clogging+{f}" for f in d["fault"]]
    d["truth"] = [component_of(f.removeprefix("clogging+").replace("clogging", "none"), clogging)
                  for f in d["fault"]]  # fmt: skip
    t = d["detection_time_fh"].to_numpy(float)
    d["detected"] = np.isfinite(t) & ((t >= onset_fh) | clogging)
    return d


def signature_table(diag: pd.DataFrame) -> pd.DataFrame:
    """Per fault of :func:`diagnosis_frame` rows: ``component`` (the truth),
    ``n_histories``, ``n_detected`` (abnormal by the residual signatures), ``detection_rate``
    with ``_lo``/``_hi`` (Clopper–Pearson 95 %) and ``n_isolated_correctly``."""
    rows = []
    for spec, g in diag.groupby("fault", sort=True):
        n, k = len(g), int(g["detected"].sum())
        ok = int((g["detected"] & (g["component"] == g["truth"])).sum())
        lo, hi = clopper_pearson(k, n)
        rows.append({
            "fault": str(spec), "component": str(g["truth"].iloc[0]), "n_histories": n,
            "n_detected": k, "detection_rate": k / n, "detection_rate_lo": lo,
            "detection_rate_hi": hi, "n_isolated_correctly": ok,
        })  # fmt: skip
    return pd.DataFrame(rows)


def isolation_summary(diag: pd.DataFrame, classes: Sequence[str]) -> dict[str, Any]:
    """Isolation on the detected faulty histories of :func:`diagnosis_frame` rows (truth not
    ``"healthy"``): ``accuracy`` with its Clopper–Pearson 95 % ``accuracy_ci``, ``n``,
    ``classes`` and ``confusion`` (true component -> isolated component -> count); the same to
    the structural ambiguity groups (:data:`pcm_phm.pcm.diagnosis.ISOLATION_GROUPS`: a
    servovalve and a relief-seat leak are one group), ``group_accuracy``, ``group_accuracy_ci``,
    ``group_n_correct``; and the fault-free healthy histories wrongly found abnormal
    (``false_abnormal``)."""
    d = diag[diag["detected"] & (diag["truth"] != "healthy")]
    n, k = len(d), int((d["component"] == d["truth"]).sum())
    kg = sum(
        group_of(str(t)) == group_of(str(c))
        for t, c in zip(d["truth"], d["component"], strict=True)
    )
    confusion: dict[str, dict[str, int]] = {}
    for tc, pc in zip(d["truth"].astype(str), d["component"].astype(str), strict=True):
        row = confusion.setdefault(tc, {})
        row[pc] = row.get(pc, 0) + 1
    none = diag[diag["fault"] == "none"]
    none = none[none["truth"] == "healthy"]
    k0 = int(none["detected"].sum())
    return {
        "accuracy": k / n if n else None, "accuracy_ci": list(clopper_pearson(k, n)) if n else None,
        "n": n, "n_correct": k, "classes": list(classes), "confusion": confusion,
        "group_accuracy": kg / n if n else None,
        "group_accuracy_ci": list(clopper_pearson(kg, n)) if n else None, "group_n_correct": kg,
        "false_abnormal": {"n": len(none), "detected": k0,
                           "rate_ci": list(clopper_pearson(k0, len(none))) if len(none) else None},
    }  # fmt: skip


def plot_confusion(summary: dict[str, Any], path: str | os.PathLike[str]) -> Path:
    """The isolation confusion matrix (true component × isolated component, row-normalised
    colours, counts written) as a PNG, atomically."""
    # lazy: matplotlib (about 0.3 s) only when a figure is drawn
    from matplotlib.figure import Figure

    conf = summary["confusion"]
    truths = sorted(conf)
    preds = list(dict.fromkeys([*summary["classes"], *(p for r in conf.values() for p in r)]))
    m = np.array([[conf[t].get(p, 0) for p in preds] for t in truths], dtype=float)
    frac = m / np.maximum(m.sum(axis=1, keepdims=True), 1.0)
    fig = Figure(figsize=(2.5 + 0.75 * len(preds), 1.6 + 0.42 * len(truths)), layout="constrained")
    ax = fig.subplots()
    im = ax.imshow(frac, vmin=0.0, vmax=1.0, cmap="Blues", aspect="auto")
    for i in range(len(truths)):
        for j in range(len(preds)):
            if m[i, j]:
                ax.text(j, i, f"{m[i, j]:.0f}", ha="center", va="center",
                        color="white" if frac[i, j] > 0.6 else "black")  # fmt: skip
    ax.set_xticks(range(len(preds)), preds, rotation=35, ha="right", fontsize=8)
    ax.set_yticks(range(len(truths)), truths, fontsize=8)
    ax.set_xlabel("isolated component")
    ax.set_ylabel("true component")
    acc, ci = summary.get("accuracy"), summary.get("accuracy_ci")
    title = "isolation on the held-out fault fleet"
    if acc is not None and ci is not None:
        title += f": {acc:.1%} [{ci[0]:.1%}, {ci[1]:.1%}] of {summary['n']}"
    ax.set_title(title, fontsize=9)
    fig.colorbar(im, ax=ax, label="share of the true component [-]")
    return save_figure_atomic(fig, path)


def pooled_false_alarms(table: pd.DataFrame) -> dict[str, Any]:
    """Per feature, the false-alarm rate over every non-filter fault and severity together (the
    fault study's ≤ 5 % goal needs 59 alarm-free histories for its one-sided bound; one fault's few
    cannot reach it): ``n_histories``, ``n_alarms``, ``false_alarm_rate`` with its
    Clopper–Pearson 95 % ``_ci`` and one-sided ``_upper95``, and the same ``_validated``."""
    out: dict[str, Any] = {}
    faulty = table[table["fault"] != "none"]
    for feat, g in faulty.groupby("feature", sort=False):
        n = int(g["n_histories"].sum())
        row: dict[str, Any] = {"n_histories": n}
        cols = [("", "n_alarms")]
        if "n_alarms_validated" in g.columns:
            cols.append(("_validated", "n_alarms_validated"))
        for suffix, col in cols:
            k = int(g[col].sum())
            row.update({
                f"n_alarms{suffix}": k, f"false_alarm_rate{suffix}": k / n if n else None,
                f"false_alarm_rate{suffix}_ci": list(clopper_pearson(k, n)) if n else None,
                f"false_alarm_rate{suffix}_upper95": clopper_pearson_upper(k, n) if n else None,
            })  # fmt: skip
        out[str(feat)] = row
    return out


def plot_false_alarms(table: pd.DataFrame, path: str | os.PathLike[str]) -> Path:
    """The false-alarm matrix (fault × feature) as a heat map with the counts (PNG, atomically)."""
    # lazy: matplotlib (about 0.3 s) only when a figure is drawn
    from matplotlib.figure import Figure

    faults = list(dict.fromkeys(table["fault"]))
    feats = list(dict.fromkeys(table["feature"]))

    def grid(col: str) -> np.ndarray:
        pivot = table.pivot(index="fault", columns="feature", values=col).loc[faults, feats]
        return np.asarray(pivot.to_numpy(float))

    m, k, n = grid("false_alarm_rate"), grid("n_alarms"), grid("n_histories")
    fig = Figure(figsize=(2.2 + 1.6 * len(feats), 0.9 + 0.38 * len(faults)), layout="constrained")
    ax = fig.subplots()
    im = ax.imshow(m, vmin=0.0, vmax=1.0, cmap="Reds", aspect="auto")
    for i in range(len(faults)):
        for j in range(len(feats)):
            ax.text(j, i, f"{k[i, j]:.0f}/{n[i, j]:.0f}", ha="center", va="center")
    ax.set_xticks(range(len(feats)), feats)
    ax.set_yticks(range(len(faults)), faults, fontsize=8)
    ax.set_title("filter alarms of healthy filters under other faults")
    fig.colorbar(im, ax=ax, label="false-alarm rate [-]")
    return save_figure_atomic(fig, path)


def table_to_json(
    table: pd.DataFrame,
    meta: dict[str, Any],
    ra: pd.DataFrame | None = None,
    signature: pd.DataFrame | None = None,
    isolation: dict[str, Any] | None = None,
) -> dict[str, Any]:
    """``faults.json``: per fault the false-alarm rate of each feature with its interval (and
    with sensor validation), with ``ra`` (:func:`ra_change_table`) the RUL accuracy and its
    change under each fault, with ``signature`` (:func:`signature_table`) the detection of each
    fault by its own signature and with ``isolation`` (:func:`isolation_summary`) the
    confusion matrix. Where the records carry the LP filter's indicator, ``lp_filter_indicator``
    per fault: the histories in which it showed after the onset and before."""
    per: dict[str, Any] = {}
    lp: dict[str, Any] = {}
    for r in table.to_dict(orient="records"):
        per.setdefault(r["fault"], {})[r["feature"]] = {
            "false_alarm_rate": r["false_alarm_rate"],
            "false_alarm_rate_ci": [r["false_alarm_rate_lo"], r["false_alarm_rate_hi"]],
            "false_alarm_rate_upper95": r["false_alarm_rate_upper95"],
            "n_alarms": r["n_alarms"], "n_histories": r["n_histories"],
            "n_alarms_before_onset": r["n_alarms_before_onset"],
        }  # fmt: skip
        if (
            "false_alarm_rate_validated" in r
            and r["false_alarm_rate_validated"] == r["false_alarm_rate_validated"]
        ):
            per[r["fault"]][r["feature"]].update(
                false_alarm_rate_validated=r["false_alarm_rate_validated"],
                false_alarm_rate_validated_ci=[r["false_alarm_rate_validated_lo"],
                                               r["false_alarm_rate_validated_hi"]],
                n_alarms_validated=r["n_alarms_validated"],
            )  # fmt: skip
        if "n_lp_indicator" in r and r["n_lp_indicator"] == r["n_lp_indicator"]:
            lp[r["fault"]] = {  # the same for every feature
                "n_histories": r["n_histories"], "n_on": int(r["n_lp_indicator"]),
                "n_on_before_onset": int(r["n_lp_indicator_before_onset"]),
            }  # fmt: skip
    out: dict[str, Any] = {**meta, "faults": per, "pooled": pooled_false_alarms(table)}
    if lp:
        out["lp_filter_indicator"] = lp
    if signature is not None:
        out["signature_detection"] = {
            r["fault"]: {
                "component": r["component"], "detection_rate": r["detection_rate"],
                "detection_rate_ci": [r["detection_rate_lo"], r["detection_rate_hi"]],
                "n_detected": r["n_detected"], "n_histories": r["n_histories"],
                "n_isolated_correctly": r["n_isolated_correctly"],
            }
            for r in signature.to_dict(orient="records")
        }  # fmt: skip
    if isolation is not None:
        out["isolation"] = isolation
    if ra is not None:
        ra_per: dict[str, Any] = {}
        for r in ra.to_dict(orient="records"):
            keys = ["ra_mean", "ra_mean_ci", "ra_change", "coverage_90",
                    "detection_degradation_median", "n_histories"]  # fmt: skip
            keys += [f"{k}_validated" for k in keys[:5] if f"{k}_validated" in r]
            ra_per.setdefault(r["fault"], {})[r["feature"]] = {k: r[k] for k in keys}
        out["ra_under_faults"] = ra_per
    return out


def ra_change_table(
    fs_features: pd.DataFrame,
    fault_features: pd.DataFrame,
    features: Sequence[str],
    manifest: dict[str, Any],
    particles: int = 300,  # as the sensor study: MC noise of RA ≈ 0.005, below its interval
    seed: int = 0,
    detector: str = "ninety_ninety",
    validator: Diagnoser | None = None,
    model: str = DEFAULT_MODEL,
) -> pd.DataFrame:
    """RUL accuracy of the filter when another fault co-occurs: the chain (:class:`Pipeline`)
    on the run-to-failure histories of each fault of a ``clogging`` fault database. One row per
    feature and fault: ``ra_mean`` with its 95 % interval, ``ra_change`` (against the fault-free
    ``"none"`` histories of the same database), ``coverage_90``, ``detection_degradation_median``
    and ``n_histories``. ``manifest`` is the fault database's (hazard zone, critical occlusion and
    its spread over units). With a ``validator`` the chain validates the sensors before use;
    ``model``: the degradation model by name (:mod:`pcm_phm.pcm.models`)."""
    hazard = (float(manifest["hazard_degradation"][0]), float(manifest["hazard_degradation"][1]))
    config = PipelineConfig(
        detector=detector, particles=int(particles), seed=int(seed), model=model
    )
    rows = []
    for feat in features:
        pipe = Pipeline(fs_features, feat, hazard, float(manifest["phi_crit"]), config,
                        critical_spread(manifest), validator)  # fmt: skip
        for spec, g in fault_features.groupby("fault", sort=True):
            m = pipe.run(g).summary()
            rows.append({
                "feature": feat, "fault": str(spec), "n_histories": int(g["history_id"].nunique()),
                "ra_mean": m.get("ra_mean"), "ra_mean_ci": m.get("ra_mean_ci"),
                "coverage_90": m.get("coverage_90"),
                "detection_degradation_median": m.get("detection_degradation_median"),
            })  # fmt: skip
    ref = {str(r["feature"]): r["ra_mean"] for r in rows if r["fault"] == "none"}
    for r in rows:
        base = ref.get(str(r["feature"]))
        ok = isinstance(r["ra_mean"], float) and isinstance(base, float)
        r["ra_change"] = float(r["ra_mean"]) - float(base) if ok else None  # type: ignore[arg-type]
    return pd.DataFrame(rows)


def run_fault_study(
    fs_db: str | os.PathLike[str],
    out_dir: str | os.PathLike[str],
    faults: Sequence[str] | None = None,
    *,
    histories: int = 4,
    features: Sequence[str] = ("F_co", "F_AS"),
    seed: int = 0,
    detector: str = "ninety_ninety",
    workers: int | None = None,
    scheduler: str | None = None,
    overwrite: bool = False,
    quiet: bool = True,
    clogging: bool = False,
    particles: int = 300,
    filter_histories: int = 8,
    training_histories: int | None = None,
    model: str = DEFAULT_MODEL,
) -> dict[str, Any]:
    """The fault study into ``out_dir``: the fault databases, ``faults.json`` (returned),
    ``false_alarms.png`` and ``confusion.png``. The parameters are those of
    :func:`pcm_phm.api.run_fault_study`, which also refuses to replace earlier outputs; the
    study's fault stage (:mod:`pcm_phm.study`) calls this directly on the folder it owns."""
    out = Path(out_dir)
    if not is_integer(filter_histories) or (filter_histories < 0):
        raise InputError("filter_histories", filter_histories, "an integer >= 0")
    n_train = max(3, histories) if training_histories is None else training_histories
    if not is_integer(n_train) or n_train < 1:
        raise InputError("training_histories", training_histories, "an integer >= 1")
    specs = list(faults) if faults else default_faults()
    plan = fault_plan(specs, histories, seed)
    t0 = time.perf_counter()
    fs = load_records(os.fspath(fs_db))
    build_database(
        plan,
        out / "fault-db",
        workers=workers,
        scheduler=scheduler,
        overwrite=overwrite,
        quiet=quiet,
    )
    t_build = time.perf_counter() - t0
    fm = FeatureModel.fit(fs)
    fs_feat, fault_feat = with_features(fs, fm), with_features(load_records(out / "fault-db"), fm)
    onset = float(plan.config["onset_fh"])
    timings: dict[str, float] = {"fault_database": round(t_build, 3)}
    diagnoser, signature, isolation = None, None, None
    if filter_histories:
        t1 = time.perf_counter()
        # Training fleet: other units (seed + 1) and, for the default faults, other severities;
        # the held-out fault-db/ and filter-db/ are read once, for the reported figures.
        train_specs = training_faults(specs)
        builds = {
            "fault-db-training": fault_plan(train_specs, n_train, seed + 1),
            "filter-db-training": fault_plan([], filter_histories, seed + 1, clogging=True),
            "filter-db": fault_plan([], filter_histories, seed, clogging=True),
        }
        for name, p in builds.items():
            build_database(
                p,
                out / name,
                workers=workers,
                scheduler=scheduler,
                overwrite=overwrite,
                quiet=quiet,
            )
        timings["diagnosis_databases"] = round(time.perf_counter() - t1, 3)
        t2 = time.perf_counter()
        diagnoser = Diagnoser.fit(
            fs, [(load_records(out / "fault-db-training"), False),
                 (load_records(out / "filter-db-training"), True)],
        )  # fmt: skip
        filt = with_features(load_records(out / "filter-db"), fm)
        diag = pd.concat(
            [diagnosis_frame(diagnoser, fault_feat, False, onset),
             diagnosis_frame(diagnoser, filt, True, onset)], ignore_index=True,
        )  # fmt: skip
        signature = signature_table(diag)
        isolation = isolation_summary(diag, diagnoser.components)
        fd = diag[diag["fault"] == "clogging"]
        isolation["filter_histories"] = {
            "n": int(len(fd)), "detected": int(fd["detected"].sum()),
            "isolated_filter": int((fd["detected"] & (fd["component"] == "filter")).sum()),
            "untrusted": {f: int(filt.loc[diagnoser.untrusted(filt, f), "history_id"].nunique())
                          for f in features},
        }  # fmt: skip
        timings["diagnosis"] = round(time.perf_counter() - t2, 3)
    t3 = time.perf_counter()
    table = false_alarm_table(fs_feat, fault_feat, features, onset, detector, diagnoser)
    timings["false_alarms"] = round(time.perf_counter() - t3, 3)
    meta: dict[str, Any] = {
        "onset_fh": onset,
        "histories_per_fault": int(plan.config["histories_per_fault"]),
        "history_fh": float(plan.config["healthy_max_fh"]),
        "detector": detector,
        "timings_s": timings,
    }
    if diagnoser is not None:
        meta["diagnoser"] = {**diagnoser.to_json(), "training_histories_per_fault": n_train,
                             "filter_histories": filter_histories,
                             "training_seed": seed + 1}  # fmt: skip
    ra = None
    if clogging:
        t4 = time.perf_counter()
        cplan = fault_plan(specs, histories, seed, clogging=True)
        build_database(
            cplan,
            out / "fault-db-clogging",
            workers=workers,
            scheduler=scheduler,
            overwrite=overwrite,
            quiet=quiet,
        )
        clog_feat = with_features(load_records(out / "fault-db-clogging"), fm)
        ra = ra_change_table(fs_feat, clog_feat, features, cplan.extra_manifest, particles, seed,
                             detector, model=model)  # fmt: skip
        if diagnoser is not None:  # the same chain with sensor validation and checked alarms
            rv = ra_change_table(fs_feat, clog_feat, features, cplan.extra_manifest, particles,
                                 seed, detector, diagnoser, model=model)  # fmt: skip
            keep = ["ra_mean", "ra_mean_ci", "ra_change", "coverage_90",
                    "detection_degradation_median"]  # fmt: skip
            rv = rv[["feature", "fault", *keep]].rename(columns={k: f"{k}_validated" for k in keep})
            ra = ra.merge(rv, on=["feature", "fault"], how="left")
        timings["ra_under_faults"] = round(time.perf_counter() - t4, 3)
    payload = json_safe(table_to_json(table, meta, ra, signature, isolation))
    write_json_atomic(out / "faults.json", payload)
    plot_false_alarms(table, out / "false_alarms.png")
    if isolation is not None and isolation["n"]:
        plot_confusion(isolation, out / "confusion.png")
    return dict(payload)
