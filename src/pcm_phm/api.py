"""The public Python API: one function per ``pcm-phm`` command, the CLI being a thin layer on it.

=======================================  ==================================================
function                                 command
=======================================  ==================================================
:func:`simulate`                         ``pcm-phm simulate``
:func:`filter_curve`                     ``pcm-phm filter-curve``
:func:`build_feature_selection_database` ``pcm-phm database feature-selection``
:func:`build_testing_database`           ``pcm-phm database testing``
:func:`database_info`                    ``pcm-phm database info``
:func:`rank_features`                    ``pcm-phm features rank``
:func:`detect`                           ``pcm-phm detect``
:func:`prognose`                         ``pcm-phm prognose``
:func:`assess`                           ``pcm-phm assess``
:func:`validate_phme20`                  ``pcm-phm validate phme20``
:func:`run_study`                        ``pcm-phm study``
=======================================  ==================================================

Every function is re-exported lazily by :mod:`pcm_phm` (``pcm_phm.detect(...)``). Mistakes raise
:class:`pcm_phm.errors.InputError` naming the parameter (the CLI names the flag instead).
Units are SI inside; the exceptions are stated: flight hours [fh] on the simulated fleets,
the recorded file's own time unit in :func:`assess`.
"""

from __future__ import annotations

import json
import math
import os
import re
import sys
import warnings
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

from pcm_phm.errors import InputError

if TYPE_CHECKING:  # pragma: no cover
    import pandas as pd

    from pcm_phm.campaigns.runner import BuildReport
    from pcm_phm.detection.run import DetectionResult
    from pcm_phm.evaluation.database import PrognosisResult
    from pcm_phm.features.model import FeatureModel
    from pcm_phm.physics.params import PCMParams
    from pcm_phm.simulation import SimulationResult

PathLike = str | os.PathLike[str]

__all__ = [
    "AssessResult",
    "FilterCurve",
    "RankingResult",
    "StudyResult",
    "ValidationResult",
    "assess",
    "build_feature_selection_database",
    "build_testing_database",
    "database_info",
    "detect",
    "filter_curve",
    "prognose",
    "rank_features",
    "run_study",
    "simulate",
    "validate_phme20",
]

# Files ``prognose`` writes into its output folder (cleared by a rerun with overwrite=True).
PROGNOSE_FILES = ("predictions.parquet", "tracks.parquet", "metrics.json", "measurement_model.json")
PROGNOSE_FIGURES = ("ra_vs_time", "alpha_lambda", "prognosis", "alpha_lambda_history")
DATABASE_KINDS = ("feature-selection", "testing")


# --- simulation -----------------------------------------------------------------------------
def simulate(
    occlusion: float = 0.0,
    condition: str = "cruise",
    duration: float = 2.0,
    seed: int = 0,
    *,
    temperature_c: float | None = None,
    params: PCMParams | PathLike | None = None,
) -> SimulationResult:
    """Simulate one PCM snapshot with a clogging HP filter.

    Parameters
    ----------
    occlusion : float, default 0.0
        HP-filter layer-1 occlusion φ in [0, 1] [-] (0 a new filter, 1 fully jammed).
    condition : str, default "cruise"
        Operating condition: ``ground``, ``takeoff_climb``, ``hover``, ``cruise``,
        ``manoeuvre`` or ``descent_landing`` (``scenarios/conditions.toml``).
    duration : float, default 2.0
        Simulated time [s], after a 0.1 s settling that is not returned.
    seed : int, default 0
        Seed of the actuator commands and the sensor noise (same seed, same output).
    temperature_c : float, optional
        Oil temperature [degC] in [-54, 135]; default the condition's mean.
    params : PCMParams or path, optional
        Parameter table, or the path of a TOML file of that form; default the packaged
        ``physics/params.toml``.

    Returns
    -------
    SimulationResult
        Sensor and truth signals at 1 kHz; ``to_pandas()`` (``time_s``, ``p_supply_pa``,
        ``dp_hp_filter_pa``, ..., ``true_q_hp_filter_m3s``) and ``plot(path)``.

    Examples
    --------
    >>> import pcm_phm
    >>> res = pcm_phm.simulate(occlusion=0.4, condition="hover", duration=0.05, seed=1)
    >>> df = res.to_pandas()
    >>> len(df), round(float(df["true_occlusion"].iloc[0]), 2)
    (50, 0.4)
    """
    from pcm_phm.physics.params import PCMParams, load_params
    from pcm_phm.scenarios.conditions import get_condition
    from pcm_phm.simulation import simulate as _simulate

    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise InputError("seed", seed, "an integer >= 0")
    get_condition(condition)
    table = params if isinstance(params, PCMParams) or params is None else load_params(Path(params))
    return _simulate(occlusion, condition, duration, seed, table, temperature_c=temperature_c)


def simulation_size_bytes(duration: float, params: PCMParams | None = None) -> int:
    """Estimated size of :func:`simulate`'s table in memory [B]: rows x columns x 8 bytes.

    >>> simulation_size_bytes(2.0) > 100_000
    True
    """
    from pcm_phm.physics.params import default_params

    p = default_params() if params is None else params
    rate = max(
        s.rate_hz
        for s in (
            p.sensors.supply_pressure,
            p.sensors.dp_hp_filter,
            p.sensors.dp_orifice,
            p.sensors.lvdt,
        )
    )
    columns = 26  # time, sensors and truths of SimulationResult.to_pandas at this version
    return int(math.ceil(float(duration) * rate) * columns * 8)


@dataclass(frozen=True)
class FilterCurve:
    """The HP-filter characteristic: figures of :func:`filter_curve`.

    Attributes
    ----------
    rated_flow_m3s : float
        Rated flow of the filter [m^3/s].
    clean_dp_pa : float
        Clean-filter dP at rated flow and 40 degC [Pa].
    phi_crit : float
        Critical occlusion (70 psid at rated flow, 40 degC) [-].
    hazard_occlusions : tuple of float
        Occlusions of the 60-80 psid hazard band [-].
    path : Path or None
        The figure written, if any.
    """

    rated_flow_m3s: float
    clean_dp_pa: float
    phi_crit: float
    hazard_occlusions: tuple[float, float]
    path: Path | None = None

    def to_pandas(self) -> pd.DataFrame:
        """One row with the four figures (units in the column names)."""
        import pandas as pd

        return pd.DataFrame(
            [
                {
                    "rated_flow_m3s": self.rated_flow_m3s,
                    "clean_dp_pa": self.clean_dp_pa,
                    "phi_crit": self.phi_crit,
                    "hazard_occlusion_lo": self.hazard_occlusions[0],
                    "hazard_occlusion_hi": self.hazard_occlusions[1],
                }
            ]
        )


def filter_curve(
    plot: PathLike | None = None, *, params: PCMParams | PathLike | None = None
) -> FilterCurve:
    """HP-filter dP versus flow at several temperatures and occlusions (the seed's Fig. 2).

    Parameters
    ----------
    plot : path, optional
        PNG figure to write (atomically); none by default.
    params : PCMParams or path, optional
        Parameter table or TOML file; default the packaged one.

    Returns
    -------
    FilterCurve
        Clean dP at rated flow [Pa], φ_crit [-] and the hazard band [-]; ``to_pandas()``.

    Examples
    --------
    >>> import pcm_phm
    >>> fc = pcm_phm.filter_curve()
    >>> 0.0 < fc.phi_crit < 1.0
    True
    """
    from pcm_phm.physics.fluid import get_fluid
    from pcm_phm.physics.hp_filter import critical_occlusion, filter_dp, hazard_occlusions
    from pcm_phm.physics.params import PCMParams, load_params
    from pcm_phm.physics.plots import plot_filter_curve

    table = (
        params
        if isinstance(params, PCMParams)
        else load_params(None if params is None else Path(params))
    )
    fluid = get_fluid(table.fluid.name)
    hp = table.hp_filter
    path = Path(plot) if plot is not None else None
    if path is not None:
        plot_filter_curve(path, table)  # written atomically
    lo, hi = hazard_occlusions(hp, fluid)
    return FilterCurve(
        rated_flow_m3s=float(hp.rated_flow_m3_s),
        clean_dp_pa=float(filter_dp(hp.rated_flow_m3_s, 0.0, 40.0, hp, fluid)),
        phi_crit=float(critical_occlusion(hp, fluid)),
        hazard_occlusions=(float(lo), float(hi)),
        path=path,
    )


# --- databases ------------------------------------------------------------------------------
def _config_table(config: dict[str, Any] | PathLike | None) -> dict[str, Any] | None:
    import tomllib

    if config is None or isinstance(config, dict):
        return config
    try:
        with open(config, "rb") as fh:
            return tomllib.load(fh)
    except OSError as exc:
        raise InputError("config", str(config), f"a readable TOML file ({exc.strerror})") from None
    except tomllib.TOMLDecodeError as exc:
        raise InputError("config", str(config), f"a valid TOML file ({exc})") from None


def _build(plan: Any, out_dir: PathLike, **options: Any) -> BuildReport:
    from pcm_phm.campaigns.runner import build_database

    return build_database(plan, out_dir, **options)


def build_feature_selection_database(
    out_dir: PathLike,
    *,
    levels: int = 21,
    per_level: int = 200,
    seed: int = 0,
    config: dict[str, Any] | PathLike | None = None,
    workers: int | None = None,
    scheduler: str | None = None,
    overwrite: bool = False,
    quiet: bool = False,
    chunk_size: int | None = None,
) -> BuildReport:
    """Build (or resume) the feature-selection database: occlusion levels x simulations.

    Parameters
    ----------
    out_dir : path
        Database folder (``manifest.json`` + ``data/*.parquet``); created if missing.
    levels : int, default 21
        Occlusion levels, evenly spaced from 0 (new) to 1 (jammed) [-].
    per_level : int, default 200
        Simulations per level, split across the operating conditions by time share.
    seed : int, default 0
        Master seed; each simulation's seed derives from it.
    config : dict or path, optional
        Overrides: a TOML table (or file) with a ``[feature_selection]`` section
        (``duration_s`` [s], ``windows``).
    workers : int, optional
        Local worker processes; default every CPU, 1 runs in-process.
    scheduler : str, optional
        Dask scheduler address ``tcp://host:port`` instead of local workers.
    overwrite : bool, default False
        Replace a database of another configuration already in ``out_dir``.
    quiet : bool, default False
        No progress bar on stderr.
    chunk_size : int, optional
        Tasks per Parquet chunk; default about 100 chunks.

    Returns
    -------
    BuildReport
        What this call did (records and chunks written, seconds); ``summary()``, ``to_dict()``.

    Examples
    --------
    >>> import pcm_phm
    >>> rep = pcm_phm.build_feature_selection_database(  # doctest: +SKIP
    ...     "fs-db", levels=3, per_level=6, workers=1)
    >>> rep.complete  # doctest: +SKIP
    True
    """
    from pcm_phm.campaigns.plans import feature_selection_plan

    plan = feature_selection_plan(
        levels=levels, per_level=per_level, seed=seed, config=_config_table(config)
    )
    return _build(
        plan, out_dir, workers=workers, scheduler=scheduler, overwrite=overwrite, quiet=quiet,
        chunk_size=chunk_size,
    )  # fmt: skip


def build_testing_database(
    out_dir: PathLike,
    *,
    histories: int = 50,
    healthy_histories: int = 25,
    seed: int = 0,
    config: dict[str, Any] | PathLike | None = None,
    workers: int | None = None,
    scheduler: str | None = None,
    overwrite: bool = False,
    quiet: bool = False,
    chunk_size: int | None = None,
) -> BuildReport:
    """Build (or resume) the testing database: run-to-failure and healthy histories.

    Parameters
    ----------
    out_dir : path
        Database folder; created if missing.
    histories : int, default 50
        Run-to-failure histories (debris from Archard's law clogging the filter).
    healthy_histories : int, default 25
        Histories without debris growth (for the false-alarm rate).
    seed : int, default 0
        Master seed.
    config : dict or path, optional
        Overrides: a TOML table (or file) with a ``[testing]`` section (``step_fh`` [fh],
        ``duration_s`` [s], ``windows``, ``healthy_max_fh`` [fh]).
    workers : int, optional
        Local worker processes; default every CPU, 1 runs in-process.
    scheduler : str, optional
        Dask scheduler address ``tcp://host:port`` instead of local workers.
    overwrite : bool, default False
        Replace a database of another configuration already in ``out_dir``.
    quiet : bool, default False
        No progress bar on stderr.
    chunk_size : int, optional
        Tasks per Parquet chunk; default about 100 chunks.

    Returns
    -------
    BuildReport
        What this call did; ``summary()``, ``to_dict()``.

    Examples
    --------
    >>> import pcm_phm
    >>> rep = pcm_phm.build_testing_database(  # doctest: +SKIP
    ...     "test-db", histories=2, healthy_histories=1, workers=1)
    """
    from pcm_phm.campaigns.plans import testing_plan

    plan = testing_plan(
        histories=histories, healthy_histories=healthy_histories, seed=seed,
        config=_config_table(config),
    )  # fmt: skip
    return _build(
        plan, out_dir, workers=workers, scheduler=scheduler, overwrite=overwrite, quiet=quiet,
        chunk_size=chunk_size,
    )  # fmt: skip


def database_info(path: PathLike) -> dict[str, Any]:
    """Summary of a database folder (manifest, state, size, columns).

    Parameters
    ----------
    path : path
        Database folder.

    Returns
    -------
    dict
        JSON-ready: ``kind``, ``complete``, ``n_records``, ``size_bytes`` [B], ``columns`` ...

    Examples
    --------
    >>> import pcm_phm
    >>> pcm_phm.database_info("fs-db")["kind"]  # doctest: +SKIP
    'feature-selection'
    """
    from pcm_phm.campaigns.runner import database_info as _info

    return _info(path)


def read_database(
    path: PathLike, field: str, kind: str | None = None
) -> tuple[Any, dict[str, Any]]:
    """Records and manifest of a database folder; :class:`InputError` on ``field`` if it is not
    one, or if its manifest's ``kind`` is not ``kind`` (a swapped database is named as such)."""
    import pandas as pd

    text = os.fspath(path)
    allowed = f"a {kind or 'pcm-phm'} database folder with manifest.json and data/*.parquet"
    data = os.path.join(text, "data")
    if not os.path.isdir(text) or not os.path.isdir(data):
        raise InputError(field, text, allowed)
    manifest: dict[str, Any] = {}
    mpath = os.path.join(text, "manifest.json")
    if os.path.exists(mpath):
        try:
            with open(mpath, encoding="utf-8") as fh:
                manifest = json.load(fh)
        except (OSError, json.JSONDecodeError):
            raise InputError(field, text, f"{allowed} (manifest.json unreadable)") from None
    found = manifest.get("kind")
    if kind is not None and found is not None and found != kind:
        other = {"feature-selection": "fs_db", "testing": "test_db"}.get(str(found))
        hint = f"; are {field} and {other} swapped?" if other and other != field else ""
        raise InputError(field, text, f"a {kind} database, but this is a {found} database{hint}")
    if not any(f.endswith(".parquet") for f in os.listdir(data)):
        raise InputError(field, text, f"{allowed} (no Parquet file under data/)")
    try:
        records = pd.read_parquet(data)
    except Exception as exc:  # pyarrow raises several types for broken files
        raise InputError(field, text, f"{allowed} ({type(exc).__name__})") from None
    return records, manifest


def _feature_tables(fs_db: PathLike, test_db: PathLike) -> tuple[Any, Any, Any, dict[str, Any]]:
    """Both record tables with the feature columns, the fitted model and the test manifest."""
    from pcm_phm.features.model import FeatureModel, with_features

    fs, fs_manifest = read_database(fs_db, "fs_db", "feature-selection")
    test, test_manifest = read_database(test_db, "test_db", "testing")
    model = FeatureModel.fit(fs, fluid=str(fs_manifest.get("fluid", "MIL-PRF-5606")))
    return with_features(fs, model), with_features(test, model), model, test_manifest


def _check_feature(feature: str, fs: Any, test: Any) -> None:
    from pcm_phm.features.definitions import get_feature

    get_feature(feature)
    if feature not in fs.columns or feature not in test.columns:
        raise InputError("feature", feature, "a feature whose columns both databases hold")


# --- features -------------------------------------------------------------------------------
@dataclass(frozen=True)
class RankingResult:
    """The feature ranking of :func:`rank_features`.

    Attributes
    ----------
    table : DataFrame
        One row per feature, best first: ``feature``, the metrics (``monotonicity``,
        ``trendability``, ``prognosability``, ``fisher``, ``snr``, ``spearman_occlusion``,
        ``robustness``, all [-]), ``score`` [-], ``uses_truth`` and ``rank`` (NaN for a
        reference feature that needs simulation truth: listed, not ranked).
    model : FeatureModel
        The feature model fitted on the feature-selection database.
    """

    table: pd.DataFrame
    model: FeatureModel

    def to_pandas(self) -> pd.DataFrame:
        """The ranking table (a copy)."""
        return self.table.copy()

    def to_json(self) -> list[dict[str, Any]]:
        """One JSON-ready object per feature (NaN -> None)."""
        rows = []
        for r in self.table.to_dict(orient="records"):
            rows.append(
                {
                    str(k): (bool(v) if k == "uses_truth" else _finite_or_none(v))
                    for k, v in r.items()
                }
            )
        return rows

    def plot(self, path: PathLike) -> None:
        """Bar chart of the scores (PNG, written atomically)."""
        from pcm_phm.features.plots import plot_ranking

        plot_ranking(self.table, path)


def _finite_or_none(v: Any) -> Any:
    if isinstance(v, float) and not math.isfinite(v):
        return None
    return v.item() if hasattr(v, "item") else v


def rank_features(fs_db: PathLike, test_db: PathLike) -> RankingResult:
    """Rank the candidate features on the two databases.

    Parameters
    ----------
    fs_db : path
        Feature-selection database folder (separation metrics, feature model fit).
    test_db : path
        Testing database folder (trajectory metrics on the run-to-failure histories).

    Returns
    -------
    RankingResult
        ``table`` (best first; features using simulation truth listed as references, after the
        ranked ones, without a rank), ``model``; ``to_pandas()``, ``to_json()``, ``plot(path)``.

    Examples
    --------
    >>> import pcm_phm
    >>> ranking = pcm_phm.rank_features("fs-db", "test-db")  # doctest: +SKIP
    >>> ranking.to_pandas().head(3)  # doctest: +SKIP
    """
    from pcm_phm.features.ranking import rank_features as _rank

    fs, test, model, _ = _feature_tables(fs_db, test_db)
    return RankingResult(_rank(fs, test), model)


# --- detection ------------------------------------------------------------------------------
def detect(
    fs_db: PathLike,
    test_db: PathLike,
    feature: str,
    detector: str = "ninety_ninety",
    *,
    window: int | None = None,
    persistence: int | None = None,
    reference_records: int | str | None = None,
    fa_resamples: int = 0,
) -> DetectionResult:
    """Run a fault detector with one feature over every history of the testing database.

    Parameters
    ----------
    fs_db : path
        Feature-selection database folder (the healthy baseline: its occlusion-0 records).
    test_db : path
        Testing database folder.
    feature : str
        Feature name, e.g. ``"F_co"`` or ``"F_AS"`` (:data:`pcm_phm.features.FEATURES`).
    detector : str, default "ninety_ninety"
        ``"ninety_ninety"`` (the seed's 90/90 rule), ``"cusum"`` or ``"ks"``.
    window : int, optional
        Records in the running distribution; default the detector's (10).
    persistence : int, optional
        Consecutive fault records before the alarm; default the detector's.
    reference_records : int or "auto", optional
        Records at each history start aligned with the baseline (0 = off); default "auto".
    fa_resamples : int, default 0
        Also estimate the false-alarm rate over this many snapshot orders per healthy history
        (``false_alarm_rate_resampled`` in ``to_json()``); 0 = off.

    Returns
    -------
    DetectionResult
        ``per_history`` (``detection_time_fh`` [fh], ``degradation_at_detection`` [-] ...),
        ``false_alarm_rate``, ``detection_rate``, ``detection_degradation_median`` (all [-]);
        ``to_pandas()``, ``to_json()``, ``plot(path)``.

    Examples
    --------
    >>> import pcm_phm
    >>> det = pcm_phm.detect("fs-db", "test-db", "F_co")  # doctest: +SKIP
    >>> det.false_alarm_rate, det.detection_degradation_median  # doctest: +SKIP
    """
    from dataclasses import replace

    from pcm_phm.detection import get_detector, run_detection
    from pcm_phm.detection.run import resampled_false_alarm_rate

    spec = get_detector(detector)
    if isinstance(fa_resamples, bool) or not isinstance(fa_resamples, int) or fa_resamples < 0:
        raise InputError("fa_resamples", fa_resamples, "an integer >= 0")
    if window is not None and "window" not in spec.defaults:
        raise InputError("window", window, f"no window option for {spec.name}")
    options: dict[str, Any] = {}
    if window is not None:
        options["window"] = window
    if persistence is not None:
        options["persistence"] = persistence
    if reference_records is not None:
        if reference_records != "auto" and (
            isinstance(reference_records, bool)
            or not isinstance(reference_records, int)
            or reference_records < 0
        ):
            raise InputError("reference_records", reference_records, "an integer >= 0 or 'auto'")
        options["reference_records"] = reference_records
    fs, test, _, _ = _feature_tables(fs_db, test_db)
    _check_feature(feature, fs, test)
    result = run_detection(fs, test, feature, spec.name, **options)
    if fa_resamples:
        rate = resampled_false_alarm_rate(
            fs, test, feature, spec.name, n_resamples=fa_resamples, **options
        )
        opts = {**result.options, "fa_resamples": fa_resamples, "false_alarm_rate_resampled": rate}
        result = replace(result, options=opts)
    return result


# --- prognosis ------------------------------------------------------------------------------
def hazard_from_manifest(manifest: dict[str, Any], path: str = "") -> tuple[float, float]:
    """Hazard zone on degradation [-]: the manifest's ``hazard_degradation``, else
    ``hazard_phi`` / ``phi_crit``; :class:`InputError` (``test_db``, ``path``) if neither."""
    try:
        lo, hi = manifest["hazard_degradation"]
        return float(lo), float(hi)
    except (KeyError, TypeError, ValueError):
        pass
    try:
        lo, hi = manifest["hazard_phi"]
        phi = float(manifest["phi_crit"])
        return float(lo) / phi, float(hi) / phi
    except (KeyError, TypeError, ValueError, ZeroDivisionError):
        raise InputError(
            "test_db", path, "a testing database whose manifest holds hazard_degradation"
        ) from None


def prognose_outputs(out_dir: PathLike) -> list[Path]:
    """The files of an earlier :func:`prognose` in ``out_dir`` (what a rerun replaces)."""
    out = Path(out_dir)
    names = [out / n for n in PROGNOSE_FILES]
    names += [out / "figures" / f"{n}.png" for n in PROGNOSE_FIGURES]
    return [p for p in names if p.exists()]


def prognose(
    fs_db: PathLike,
    test_db: PathLike,
    feature: str,
    *,
    out_dir: PathLike | None = None,
    particles: int = 1000,
    seed: int = 0,
    detector: str = "ninety_ninety",
    method: str = "first_passage",
    threshold: str = "critical",
    tune_noise: bool = True,
    covariates: bool = True,
    figures: bool = True,
    overwrite: bool = False,
    progress: bool = False,
) -> PrognosisResult:
    """Particle-filter prognosis of every detected faulty history, scored with Saxena's metrics.

    Fits the feature model and the measurement model on the feature-selection database, runs
    the detector on the testing database and prognoses each faulty history from its detection.

    Parameters
    ----------
    fs_db : path
        Feature-selection database folder.
    test_db : path
        Testing database folder (its manifest gives φ_crit and the hazard band).
    feature : str
        Feature used as measurement, e.g. ``"F_co"``.
    out_dir : path, optional
        Folder to write ``predictions.parquet``, ``tracks.parquet``, ``metrics.json``,
        ``measurement_model.json`` and ``figures/*.png`` into; nothing is written by default.
    particles : int, default 1000
        Particles of the filter (>= 2).
    seed : int, default 0
        Master seed; each history's generator comes from ``SeedSequence([seed, history_id])``.
    detector : str, default "ninety_ninety"
        Detector that starts the prognosis (see :func:`detect`).
    method : str, default "first_passage"
        ``"first_passage"``: the RUL is the first time each particle's projected degradation
        reaches the threshold; ``"orchard"``: Orchard's hazard-zone probability of failure.
    threshold : str, default "critical"
        Failure threshold: ``"critical"`` (the critical occlusion, d = 1) or ``"zone"`` (drawn
        from the hazard zone for each particle).
    tune_noise : bool, default True
        Tune the growth random-walk std from the innovations (inflation only).
    covariates : bool, default True
        Measurement model with the operating-condition covariates.
    figures : bool, default True
        Write the figures into ``out_dir/figures`` (when ``out_dir`` is given).
    overwrite : bool, default False
        Replace the outputs of an earlier prognose in ``out_dir`` (all of them, so that no
        stale figure remains); without it, such outputs are refused.
    progress : bool, default False
        A progress bar over the histories on stderr.

    Returns
    -------
    PrognosisResult
        ``predictions`` (``rul_median_fh`` [fh], ``ra`` [-] ...), ``tracks``, ``metrics``
        (``ra_mean``, ``alpha_lambda_pass_rate``, ``coverage_90`` ...); ``to_pandas()``,
        ``plot(folder)``, ``to_dir(folder)``.

    Examples
    --------
    >>> import pcm_phm
    >>> res = pcm_phm.prognose("fs-db", "test-db", "F_co", particles=500)  # doctest: +SKIP
    >>> res.metrics["ra_mean"]  # doctest: +SKIP
    """
    from pcm_phm.detection import get_detector, run_detection
    from pcm_phm.evaluation import prognose_database
    from pcm_phm.evaluation.database import detection_times
    from pcm_phm.prognosis import MeasurementModel

    if isinstance(particles, bool) or not isinstance(particles, int) or particles < 2:
        raise InputError("particles", particles, "an integer >= 2")
    if method not in ("first_passage", "orchard"):
        raise InputError("method", method, "one of ['first_passage', 'orchard']")
    if threshold not in ("critical", "zone"):
        raise InputError("threshold", threshold, "one of ['critical', 'zone']")
    get_detector(detector)
    out = Path(out_dir) if out_dir is not None else None
    if out is not None:
        if out.exists() and not out.is_dir():
            raise InputError("out_dir", str(out), "a folder (this path is a file)")
        old = prognose_outputs(out)
        if old and not overwrite:
            raise InputError(
                "out_dir", str(out), f"a folder without earlier prognose outputs ({old[0].name} "
                "is there; overwrite=True replaces them)",
            )  # fmt: skip
    fs_feat, test_feat, _, test_manifest = _feature_tables(fs_db, test_db)
    hazard = hazard_from_manifest(test_manifest, os.fspath(test_db))
    _check_feature(feature, fs_feat, test_feat)
    det = run_detection(fs_feat, test_feat, feature, detector=detector)
    groups = fs_feat["sim_id"] if "sim_id" in fs_feat.columns else None
    mm = MeasurementModel.fit(
        fs_feat["degradation"],
        fs_feat[feature],
        feature,
        groups=groups,
        covariates=fs_feat if covariates else None,
    )
    phi_crit = test_manifest.get("phi_crit")
    result = prognose_database(
        test_feat,
        feature,
        mm,
        detection_times(det.per_history),
        hazard_degradation=hazard,
        phi_crit=float(phi_crit) if isinstance(phi_crit, int | float) else None,
        n_particles=particles,
        seed=seed,
        method=method,
        threshold=threshold,
        tune_noise=tune_noise,
        progress=progress,
    )
    if out is not None:
        for old_file in prognose_outputs(out):  # overwrite: no stale file of ours remains
            old_file.unlink()
        result.to_dir(out)
        mm.save(out / "measurement_model.json")
        if figures and len(result.predictions):
            result.plot(out / "figures", hazard)
    return result


# --- recorded runs --------------------------------------------------------------------------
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
    )  # fmt: skip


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
        reported as the horizon) and ``rul_capped`` (the median is at the horizon: the true
        RUL is at least that).
    time_unit : str
        Unit of the time columns (the files' own, as stated by the caller).
    detection_time : dict
        Run name -> detection time [time unit] (NaN when no fault was declared).
    weak_prior : bool
        True when no training run was given (see :func:`weak_prior_message`).
    """

    table: pd.DataFrame
    time_unit: str
    detection_time: dict[str, float] = field(default_factory=dict)
    weak_prior: bool = False

    def to_pandas(self) -> pd.DataFrame:
        """The table (a copy)."""
        return self.table.copy()

    def plot(self, path: PathLike) -> None:
        """RUL median and 90 % interval versus time, one panel per run (PNG, atomic)."""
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
    import numpy as np
    import pandas as pd
    from tqdm import tqdm

    from pcm_phm.records.assess import AssessConfig, assess_run, learn_prior
    from pcm_phm.records.readers import ColumnSpec, dp_to_pa, read_runs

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
    frames, detection = [], {}
    bar = tqdm(runs, desc="assess", unit="run", file=sys.stderr, disable=not progress)
    for run in bar:
        res = assess_run(run, failure_pa, prior, config)
        detection[run.name] = float(res.detection_time)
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
                }
            )
        )
    table = pd.concat(frames, ignore_index=True)[list(assess_columns(u))]
    return AssessResult(table, u, detection, weak_prior=not train_runs)


@dataclass(frozen=True)
class ValidationResult:
    """The PHME20 validation (:func:`validate_phme20`).

    Attributes
    ----------
    data : dict
        JSON-ready: ``validation`` and ``loco`` summaries (``method``, ``baseline``,
        ``mean_life``, ``similarity``: RA at λ 0.25/0.5/0.75 [-], α-λ pass rate [-],
        ``coverage_90`` [-], ``mae_s`` [s], each with ``_ci``), per-run results under ``runs``,
        ``elapsed_s`` [s].
    """

    data: dict[str, Any]

    def to_dict(self) -> dict[str, Any]:
        """The JSON-ready results."""
        return self.data

    def to_pandas(self) -> pd.DataFrame:
        """One row per assessed run (split, sample, scores), without the per-time series."""
        import pandas as pd

        rows = [
            {k: v for k, v in r.items() if not isinstance(v, list | dict)}
            for r in self.data.get("runs", [])
        ]
        return pd.DataFrame(rows)

    def table(self) -> str:
        """The plain-text table the CLI prints."""
        from pcm_phm.records.phme20 import format_table

        return format_table(self.data)

    def plot(self, path: PathLike) -> None:
        """RUL versus time for each validation run (PNG, atomic)."""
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
    from pcm_phm.records.assess import AssessConfig
    from pcm_phm.records.phme20 import find_data_dir
    from pcm_phm.records.phme20 import validate_phme20 as _validate

    if isinstance(particles, bool) or not isinstance(particles, int) or particles < 2:
        raise InputError("particles", particles, "an integer >= 2")
    folder = find_data_dir(data_dir)
    config = AssessConfig(n_particles=particles, predict_every=2.0, seed=seed)
    return ValidationResult(_validate(folder, config=config, loco=loco, progress=progress))


# --- the whole study ------------------------------------------------------------------------
@dataclass(frozen=True)
class StudyResult:
    """The whole study (:func:`run_study`).

    Attributes
    ----------
    summary : dict
        What ``metrics.json`` holds: ``features`` (evaluation fleet), ``development``,
        ``phme20``, ``timings_s`` [s] ...
    out_dir : Path
        The study folder; the report is ``out_dir / "report.html"``.
    """

    summary: dict[str, Any]
    out_dir: Path

    @property
    def report(self) -> Path:
        """The HTML report."""
        return self.out_dir / "report.html"

    def to_pandas(self) -> pd.DataFrame:
        """One row per fleet and feature with the scalar figures (``ra_mean``, ...)."""
        import pandas as pd

        rows = []
        dev = self.summary.get("development", {}).get("features", {})
        for fleet, feats in (
            ("evaluation", self.summary.get("features", {})),
            ("development", dev),
        ):
            for feat, m in feats.items():
                scalars = {k: v for k, v in m.items() if isinstance(v, int | float)}
                rows.append({"fleet": fleet, "feature": feat, **scalars})
        return pd.DataFrame(rows)


def run_study(
    out_dir: PathLike = "study-output",
    config: PathLike | None = None,
    *,
    quick: bool = False,
    workers: int | None = None,
    scheduler: str | None = None,
    quiet: bool = False,
    overwrite: bool = False,
) -> StudyResult:
    """Run the whole PHM design study and write its report into ``out_dir``.

    Databases (feature selection, development and evaluation fleets) → features and ranking →
    detection → prognosis → PHME20 validation → ``report.html`` and ``metrics.json``. A rerun
    into the same folder reuses complete databases.

    Parameters
    ----------
    out_dir : path, default "study-output"
        Study folder.
    config : path, optional
        Study configuration (TOML; sections in the README's Configuration).
    quick : bool, default False
        A small version for smoke tests (about 15 s).
    workers : int, optional
        Local worker processes for the database builds; default every CPU.
    scheduler : str, optional
        Dask scheduler address ``tcp://host:port`` instead of local workers.
    quiet : bool, default False
        No progress bars or stage lines on stderr.
    overwrite : bool, default False
        Replace databases in ``out_dir`` built with another configuration.

    Returns
    -------
    StudyResult
        ``summary``, ``report`` (path), ``to_pandas()``.

    Examples
    --------
    >>> import pcm_phm
    >>> res = pcm_phm.run_study("quick-study", quick=True)  # doctest: +SKIP
    >>> res.to_pandas()[["fleet", "feature", "ra_mean"]]  # doctest: +SKIP
    """
    from pcm_phm.study import load_config
    from pcm_phm.study import run_study as _run

    if workers is not None and (isinstance(workers, bool) or workers < 1):
        raise InputError("workers", workers, "an integer >= 1")
    cfg = load_config(config, quick=quick)

    def log(line: str) -> None:
        if not quiet:
            print(line, file=sys.stderr)

    summary = _run(
        out_dir, cfg, workers=workers, scheduler=scheduler, quiet=quiet, overwrite=overwrite,
        log=log,
    )  # fmt: skip
    return StudyResult(summary, Path(out_dir))
