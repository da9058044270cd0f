"""Database functions of the public API: build the two simulation databases, read and summarise one."""

from __future__ import annotations

import json
import os
from collections.abc import Callable
from typing import TYPE_CHECKING, Any, TypeVar

from pcm_phm.api._common import PathLike
from pcm_phm.errors import InputError

if TYPE_CHECKING:  # pragma: no cover
    from pcm_phm.campaigns.runner import BuildReport


def _config_table(config: dict[str, Any] | PathLike | None) -> dict[str, Any] | None:
    import tomllib  # lazy: tomllib and datetime (about 8 ms) only with a config file

    if config is None or isinstance(config, dict):
        return config
    try:
        with open(config, "rb") as fh:
            return tomllib.load(fh)
    except OSError as exc:
        raise InputError("config", str(config), f"a readable TOML file ({exc.strerror})") from None
    except tomllib.TOMLDecodeError as exc:
        raise InputError("config", str(config), f"a valid TOML file ({exc})") from None


_BUILD_OPTIONS = """\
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
"""

_F = TypeVar("_F", bound=Callable[..., Any])


def _with_build_options(func: _F) -> _F:
    """Document the options both builders share: :data:`_BUILD_OPTIONS` replaces the
    ``{build_options}`` line of ``func``'s docstring."""
    if func.__doc__:
        func.__doc__ = func.__doc__.replace("    {build_options}\n", _BUILD_OPTIONS)
    return func


def _build(plan: Any, out_dir: PathLike, **options: Any) -> BuildReport:
    # lazy: the library (numpy, pandas, ...): pcm_phm.api is loaded at the CLI's start-up
    from pcm_phm.campaigns.runner import build_database

    return build_database(plan, out_dir, **options)


@_with_build_options
def build_feature_selection_database(
    out_dir: PathLike,
    *,
    levels: int = 21,
    per_level: int = 200,
    seed: int = 0,
    config: dict[str, Any] | PathLike | None = None,
    hazard_levels: int | None = None,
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
        (``duration_s`` [s], ``windows``, ``hazard_levels``).
    hazard_levels : int, optional
        Extra levels evenly across the hazard band around the critical occlusion, ``per_level``
        simulations each (default: the config's, else 4).
    {build_options}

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
    # lazy: the library (numpy, pandas, ...): pcm_phm.api is loaded at the CLI's start-up
    from pcm_phm.campaigns.plans import feature_selection_plan

    table = _config_table(config)
    if hazard_levels is not None:
        table = {**(table or {})}
        table["feature_selection"] = {**table.get("feature_selection", {}),
                                      "hazard_levels": hazard_levels}  # fmt: skip
    plan = feature_selection_plan(levels=levels, per_level=per_level, seed=seed, config=table)
    return _build(
        plan, out_dir, workers=workers, scheduler=scheduler, overwrite=overwrite, quiet=quiet,
        chunk_size=chunk_size,
    )  # fmt: skip


@_with_build_options
def build_testing_database(
    out_dir: PathLike,
    *,
    histories: int = 50,
    healthy_histories: int = 25,
    seed: int = 0,
    config: dict[str, Any] | PathLike | None = None,
    usage: str | None = None,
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
        ``duration_s`` [s], ``windows``, ``healthy_max_fh`` [fh], ``debris_source``, ``usage``,
        ``monitoring_points``).
    usage : {"conditions", "missions"}, optional
        ``"missions"``: every unit flies its missions and its filter clogs from the simulated
        motion of their phases; monitoring snapshots at the pre-flight ground run and in flight,
        with ``mission``, ``phase``, ``monitoring_point`` and ``wear_volume_m3`` columns
        (:mod:`pcm_phm.scenarios.usage`). Default: the config's, else ``"conditions"`` (an
        independent flight condition every hour).
    {build_options}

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
    # lazy: the library (numpy, pandas, ...): pcm_phm.api is loaded at the CLI's start-up
    from pcm_phm.campaigns.plans import testing_plan

    table = _config_table(config)
    if usage is not None:
        table = {**(table or {})}
        table["testing"] = {**table.get("testing", {}), "usage": usage}
    plan = testing_plan(
        histories=histories, healthy_histories=healthy_histories, seed=seed, config=table,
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
    # lazy: the library (numpy, pandas, ...): pcm_phm.api is loaded at the CLI's start-up
    from pcm_phm.campaigns.runner import database_info as _info

    return _info(path)


def read_database(
    path: PathLike, field: str, kind: str | None = None
) -> tuple[Any, dict[str, Any]]:
    """Records and manifest of a database folder; :class:`InputError` on ``field`` if it is not
    one, or if its manifest's ``kind`` is not ``kind`` (a swapped database is named as such)."""
    # lazy: the library (numpy, pandas, ...): pcm_phm.api is loaded at the CLI's start-up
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


def feature_tables(fs_db: PathLike, test_db: PathLike) -> tuple[Any, Any, Any, dict[str, Any]]:
    """Both record tables with the feature columns, the fitted model and the test manifest."""
    # lazy: the library (numpy, pandas, ...): pcm_phm.api is loaded at the CLI's start-up
    from pcm_phm.features.model import FeatureModel, with_features

    fs, fs_manifest = read_database(fs_db, "fs_db", "feature-selection")
    test, test_manifest = read_database(test_db, "test_db", "testing")
    check_same_design(("fs_db", fs_manifest), ("test_db", test_manifest))
    model = FeatureModel.fit(fs, fluid=str(fs_manifest.get("fluid", "MIL-PRF-5606")))
    return with_features(fs, model), with_features(test, model), model, test_manifest


DESIGN_KEYS = ("tables", "fluid", "rated_flow_m3s")
"""What makes two databases the same PCM design: the digest of the parameter, condition and
uncertainty tables they were simulated with (``config.tables``), the fluid and the filter's
rated flow. A feature's healthy baseline from one design read against histories of another
raises an alarm on every history (a false-alarm rate of 1)."""


def check_same_design(*named: tuple[str, dict[str, Any]]) -> None:
    """:class:`InputError` on the second database of ``(field, manifest)`` pairs whose design
    (:data:`DESIGN_KEYS`) differs from the first's; keys a manifest lacks are not compared.

    >>> a = {"config": {"tables": "0c08"}, "fluid": "MIL-PRF-5606"}
    >>> check_same_design(("fs_db", a), ("test_db", {"config": {"tables": "77aa"}}))
    Traceback (most recent call last):
    pcm_phm.errors.InputError: test_db='tables 77aa' is not valid: a database of the same PCM design as fs_db (tables 0c08): both built from the same parameter tables and package
    """

    def design(manifest: dict[str, Any]) -> dict[str, Any]:
        raw = manifest.get("config")
        cfg: dict[str, Any] = raw if isinstance(raw, dict) else {}
        out = {"tables": cfg.get("tables")} if cfg.get("tables") is not None else {}
        for key in DESIGN_KEYS[1:]:
            if manifest.get(key) is not None:
                out[key] = manifest[key]
        return out

    (field0, m0), *rest = named
    d0 = design(m0)
    for field, m in rest:
        d = design(m)
        for key in DESIGN_KEYS:
            if key in d and key in d0 and d[key] != d0[key]:
                raise InputError(
                    field, f"{key} {d[key]}",
                    f"a database of the same PCM design as {field0} ({key} {d0[key]}): both "
                    "built from the same parameter tables and package",
                )  # fmt: skip


def check_feature(feature: str, fs: Any, test: Any) -> None:
    # lazy: the library (numpy, pandas, ...): pcm_phm.api is loaded at the CLI's start-up
    from pcm_phm.features.definitions import get_feature

    get_feature(feature)
    if feature not in fs.columns or feature not in test.columns:
        raise InputError("feature", feature, "a feature whose columns both databases hold")
