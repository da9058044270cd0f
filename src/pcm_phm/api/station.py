"""The fleet ground station in the public API (``pcm-phm fleet ...``): a store of every flight's
records, every filter's monitor state and status, and the replacement plan
(:mod:`pcm_phm.station`; docs/station.md)."""

from __future__ import annotations

import contextlib
import math
import sys
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

from pcm_phm.api._common import PathLike
from pcm_phm.errors import InputError, is_integer, is_number
from pcm_phm.reprs import short_repr

if TYPE_CHECKING:  # pragma: no cover
    import pandas as pd

    from pcm_phm.station.ingest import IngestReport


@dataclass(frozen=True)
class StationInfo:
    """A store's settings and contents (:func:`fleet_init`).

    Attributes
    ----------
    store : str
        The store folder.
    config : dict
        Its settings (:class:`pcm_phm.station.config.StationConfig`; pressures [Pa], times [fh]).
    training : dict
        The prior's training: ``runs`` used, ``left_out`` (no end of life), ``lives_fh``.
    counts : dict
        ``units``, ``elements``, ``files``, ``flights``, ``parts``.
    """

    __repr__ = short_repr

    store: str
    config: dict[str, Any]
    training: dict[str, Any]
    counts: dict[str, int]

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready."""
        return {"store": self.store, "config": self.config, "training": self.training,
                "counts": self.counts}  # fmt: skip


def station_info(store: PathLike) -> StationInfo:
    """The settings and counts of the store ``store``."""
    import json

    from pcm_phm.station.store import Store

    s = Store(store)
    with contextlib.closing(s.connect()) as conn:
        counts = {
            t: int(conn.execute(f"SELECT COUNT(*) FROM {t}").fetchone()[0])
            for t in ("units", "elements", "files", "flights", "parts")
        }
    return StationInfo(str(store), json.loads(s.config.to_json()),
                       json.loads(s.meta.get("training", "{}")), counts)  # fmt: skip


def fleet_init(
    store: PathLike,
    failure_dp: float,
    *,
    dp_unit: str,
    test_db: PathLike | None = None,
    train: Sequence[PathLike] = (),
    dp_reference: str = "rated",
    rated_flow_m3s: float | None = None,
    fluid: str | None = None,
    block_fh: float = 25.0,
    particles: int = 500,
    seed: int = 0,
    risk: float = 0.05,
    margin_fh: float = 25.0,
    fh_per_day: float = 2.0,
    inspection_interval_fh: float = 100.0,
    time_col: str = "time_fh",
    dp_col: str | None = None,
    p_up_col: str | None = None,
    p_down_col: str | None = None,
    flow_col: str | None = None,
    temperature_col: str | None = None,
    time_unit: str = "h",
    units: Sequence[str] = (),
    units_file: PathLike | None = None,
) -> StationInfo:
    """Create a ground-station store and learn its prior once from run-to-failure runs.

    Parameters
    ----------
    store : path
        The store folder (created; refused if it already holds a store).
    failure_dp : float
        Failure filter dP, in ``dp_unit`` (70 psid for the PCM's HP filter: its indicator
        setting at rated flow and 40 degC, where ``dp_reference="rated"`` puts every record).
    dp_unit : str
        Unit of ``failure_dp`` and of a recording-format file's pressure columns: ``pa``,
        ``kpa``, ``bar``, ``psi`` or ``psid``.
    test_db : path, optional
        A testing database whose failing histories train the prior (its rated flow and fluid
        are taken from its manifest).
    train : sequence of path, default ()
        Record files of run-to-failure runs (testing or recording format), also or instead.
    dp_reference : str, default "rated"
        ``"rated"``: a testing-format record's filter dP referred to rated flow and 40 degC,
        dP·μ_th(40 °C)/μ_th(T)·Q_rated/Q; ``"raw"``: taken as it is.
    rated_flow_m3s : float, optional
        Rated flow [m^3/s]; default the testing database's, else 2.5e-4 (15 L/min).
    fluid : str, optional
        Fluid of μ_th(T); default the testing database's, else ``MIL-PRF-5606``.
    block_fh : float, default 25
        Block length of every monitor [fh] (one row a block).
    particles : int, default 500
        Particles of each element's filter.
    seed : int, default 0
        Master seed (each element draws from its own stream).
    risk : float, default 0.05
        Risk threshold p of the condition-based decision [-].
    margin_fh : float, default 25
        Margin added to the decision's look-aheads [fh].
    fh_per_day : float, default 2
        Flight hours between pre-flight checks [fh] ("replace now" looks that far ahead).
    inspection_interval_fh : float, default 100
        Flight hours between inspections [fh] ("replace at the inspection" looks that far).
    time_col : str, default "time_fh"
        Time column of recording-format files (the unit's running hours, in ``time_unit``).
    dp_col : str, optional
        Filter dP column of recording-format files (default ``dp``, unless ``p_up_col`` and
        ``p_down_col`` are given).
    p_up_col : str, optional
        Upstream pressure column (dP = p_up - p_down).
    p_down_col : str, optional
        Downstream pressure column.
    flow_col : str, optional
        Flow column of recording-format files (samples with the pump off are skipped).
    temperature_col : str, optional
        Temperature column [degC] of recording-format files (checked).
    time_unit : str, default "h"
        Unit of ``time_col`` (``s``, ``min``, ``h``...), converted to flight hours.
    units : sequence of str, default ()
        Units to register at once (:func:`fleet_register`).
    units_file : path, optional
        A file of units to register (one id a line, or a table with a ``unit_id`` column).

    Returns
    -------
    StationInfo
        The store's settings, training summary and counts (``to_dict()``).

    Examples
    --------
    >>> import pcm_phm
    >>> info = pcm_phm.fleet_init("store", 70, dp_unit="psid", test_db="test-db",  # doctest: +SKIP
    ...                           units=["F-HABC", "F-HABD"])
    >>> info.training["lives_fh"][:3]  # doctest: +SKIP
    """
    from pcm_phm.records.readers import dp_to_pa
    from pcm_phm.station.config import StationConfig
    from pcm_phm.station.prior import learn_station_prior, testing_database_settings
    from pcm_phm.station.store import DB_NAME, create
    from pcm_phm.station.units import register_units, units_from_file

    if (Path(store) / DB_NAME).exists():
        raise InputError("store", str(store), "a folder without a store (this one has one)")
    if not is_number(failure_dp) or not failure_dp > 0:
        raise InputError("failure_dp", failure_dp, "a positive pressure in dp_unit")
    db = testing_database_settings(test_db) if test_db is not None else {}
    if isinstance(train, str | Path):
        train = [train]
    if dp_col is None and p_up_col is None and p_down_col is None:
        dp_col = "dp"
    if (dp_col is None) == (p_up_col is None or p_down_col is None):
        raise InputError("dp_col", dp_col, "dp_col, or both p_up_col and p_down_col, not both")
    config = StationConfig(
        failure_dp_pa=float(dp_to_pa(float(failure_dp), dp_unit)), dp_reference=dp_reference,
        rated_flow_m3s=float(rated_flow_m3s or db.get("rated_flow_m3s", 2.5e-4)),
        fluid=str(fluid or db.get("fluid", "MIL-PRF-5606")), block_fh=block_fh,
        particles=particles, seed=seed, risk=risk, margin_fh=margin_fh, fh_per_day=fh_per_day,
        inspection_interval_fh=inspection_interval_fh, time_col=time_col, dp_col=dp_col,
        p_up_col=p_up_col, p_down_col=p_down_col, flow_col=flow_col,
        temperature_col=temperature_col, dp_unit=str(dp_unit).strip().lower(), time_unit=time_unit,
    )  # fmt: skip
    prior, training = learn_station_prior(config, test_db, [Path(f) for f in train])
    s = create(store, config, prior, training)
    ids = [*units, *(units_from_file(units_file) if units_file is not None else [])]
    if ids:
        register_units(s, ids)
    return station_info(store)


def fleet_register(
    store: PathLike,
    units: Sequence[str] = (),
    *,
    units_file: PathLike | None = None,
    installed_at: float | None = None,
) -> dict[str, list[str]]:
    """Register units (each with its first filter element); records of others are refused.

    Parameters
    ----------
    store : path
        The store folder.
    units : sequence of str, default ()
        Unit ids (tail numbers, serials...).
    units_file : path, optional
        A file of unit ids (one a line, or a table with a ``unit_id`` column).
    installed_at : float, optional
        Flight-hour reading at which the first element was installed [fh]; default: every
        record of the unit is its.

    Returns
    -------
    dict
        ``registered`` (new units) and ``known`` (already registered, left as they are).

    Examples
    --------
    >>> import pcm_phm
    >>> pcm_phm.fleet_register("store", ["F-HABE"])  # doctest: +SKIP
    {'registered': ['F-HABE'], 'known': []}
    """
    from pcm_phm.station.store import Store
    from pcm_phm.station.units import register_units, units_from_file

    ids = [*units, *(units_from_file(units_file) if units_file is not None else [])]
    return register_units(Store(store), ids, installed_at)


def fleet_ingest(
    store: PathLike, files: Sequence[PathLike], *, progress: bool = False
) -> IngestReport:
    """Append per-flight record files to the store, each one all or nothing.

    A file already ingested (same bytes) adds nothing; a flight already stored with the same
    samples adds nothing. A bad file (wrong columns, NaNs, time going backwards, a unit never
    registered, a flight already stored with other data) is refused with its reason and moved
    to ``STORE/rejected/``; the others go in.

    Parameters
    ----------
    store : path
        The store folder.
    files : sequence of path
        Record files (CSV or Parquet) with ``unit_id`` and ``flight_id`` columns: the testing
        database's record columns or the store's recording columns.
    progress : bool, default False
        One line per file on stderr.

    Returns
    -------
    IngestReport
        ``accepted``, ``duplicates``, ``rejected`` (``to_dict()``).

    Examples
    --------
    >>> import pcm_phm
    >>> rep = pcm_phm.fleet_ingest("store", ["F-HABC-0412.parquet"])  # doctest: +SKIP
    >>> rep.rejected  # doctest: +SKIP
    []
    """
    from pcm_phm.station.ingest import ingest_files
    from pcm_phm.station.store import Store

    if isinstance(files, str | Path):
        files = [files]

    def show(kind: str, name: str, detail: Any) -> None:
        print(f"{kind}: {name}" + ("" if kind == "accepted" else f": {detail}"), file=sys.stderr)

    return ingest_files(Store(store), [Path(f) for f in files], show if progress else None)


@dataclass(frozen=True)
class UpdateReport:
    """What :func:`fleet_update` did.

    Attributes
    ----------
    elements : int
        Elements advanced and committed [-].
    units : int
        Units with new records [-].
    rows : int
        Output rows added (one a block) [-].
    stale : int
        Elements left for the next update (their state changed meanwhile) [-].
    held : int
        Elements whose new samples close no block yet: held back, their state untouched,
        their status seen from the latest sample [-].
    executor : str
        Where the work ran.
    elapsed_s : float
        Wall time [s].
    """

    __repr__ = short_repr

    elements: int
    units: int
    rows: int
    stale: int
    held: int
    executor: str
    elapsed_s: float

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready."""
        return dict(self.__dict__)


def fleet_update(
    store: PathLike,
    *,
    workers: int | None = 1,
    scheduler: str | None = None,
    rebuild: bool = False,
    flush: bool = False,
    chunk_size: int | None = None,
    progress: bool = False,
) -> UpdateReport:
    """Advance every filter with new records from its saved state; write its status.

    Each element's monitor (detector and particle filter, bounded state) reads only the
    records ingested since its last update; the rows equal those of one run over all its
    records. The status: alarm, confidence, RUL quantiles [fh], ``replace_before`` (time +
    the RUL's 5th percentile) and the condition-based policy's decision.

    Parameters
    ----------
    store : path
        The store folder.
    workers : int, optional, default 1
        Local worker processes (1 = in-process; None = every CPU).
    scheduler : str, optional
        A Dask scheduler address (``tcp://host:port``) instead; its workers must reach the store
        folder. Same results as in-process.
    rebuild : bool, default False
        Replay every element from its records (after an upgrade of pcm-phm, or to verify).
    flush : bool, default False
        Feed the held-back samples now too (no row changes; the saved states catch up).
    chunk_size : int, optional
        Elements sent to a worker and committed together (default: about four chunks a
        worker, at most 16).
    progress : bool, default False
        A line per committed chunk on stderr.

    Returns
    -------
    UpdateReport
        Counts and wall time (``to_dict()``).

    Examples
    --------
    >>> import pcm_phm
    >>> pcm_phm.fleet_update("store", workers=2).elements  # doctest: +SKIP
    """
    from pcm_phm.station.store import Store
    from pcm_phm.station.update import run_update

    if scheduler is not None and workers == 1:
        workers = None  # the default, not a choice: the cluster decides

    def show(counts: dict[str, int]) -> None:
        print(f"committed {counts['elements']} element(s)", file=sys.stderr)

    if chunk_size is not None and (not is_integer(chunk_size) or chunk_size < 1):
        raise InputError("chunk_size", chunk_size, "an integer >= 1")
    out = run_update(Store(store), workers=workers, scheduler=scheduler, rebuild=rebuild,
                     flush=flush, chunk_size=chunk_size, on_commit=show if progress else None)  # fmt: skip
    return UpdateReport(out["elements"], out["units"], out["rows"], out["stale"], out["held"],
                        out["executor"], out["elapsed_s"])  # fmt: skip


def fleet_replace(store: PathLike, unit: str, at: float, *, note: str = "") -> dict[str, Any]:
    """Log a filter replacement: the unit's current element ends at ``at``, a new one starts.

    Records at or after ``at`` belong to the new element, whose monitor starts afresh at the
    next update (an element whose monitor had already read past ``at`` is replayed).

    Parameters
    ----------
    store : path
        The store folder.
    unit : str
        A registered unit.
    at : float
        Flight-hour reading of the replacement [fh].
    note : str, default ""
        Free text for the maintenance log (work order...).

    Returns
    -------
    dict
        ``unit_id``, ``removed_element``, ``element`` (the new one), ``at_fh``.

    Examples
    --------
    >>> import pcm_phm
    >>> pcm_phm.fleet_replace("store", "F-HABC", at=2412.0, note="WO 1234")  # doctest: +SKIP
    """
    from pcm_phm.station.store import Store
    from pcm_phm.station.units import log_replacement

    return log_replacement(Store(store), str(unit), at, note)


@dataclass(frozen=True)
class FleetStatus:
    """Every unit's status (:func:`fleet_status`).

    Attributes
    ----------
    table : DataFrame
        One row per unit (:data:`pcm_phm.station.plan.FLEET_COLUMNS`): times and RULs [fh],
        risks [-], the decision.
    """

    __repr__ = short_repr

    table: pd.DataFrame

    def to_pandas(self) -> pd.DataFrame:
        """The table (a copy, without the quantile lists)."""
        return self.table.drop(columns=["eol_quantiles_fh"], errors="ignore").copy()

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready: ``units``, one record each."""
        return {"units": self.to_pandas().to_dict("records")}


def fleet_status(store: PathLike) -> FleetStatus:
    """Every unit's current status, as the last update left it.

    Parameters
    ----------
    store : path
        The store folder.

    Returns
    -------
    FleetStatus
        ``table``, ``to_pandas()``, ``to_dict()``.

    Examples
    --------
    >>> import pcm_phm
    >>> pcm_phm.fleet_status("store").to_pandas()[["unit_id", "decision"]]  # doctest: +SKIP
    """
    from pcm_phm.station.plan import fleet_table
    from pcm_phm.station.store import Store

    return FleetStatus(fleet_table(Store(store)))


@dataclass(frozen=True)
class ReplacementPlan:
    """The filters to replace at the next inspection (:func:`fleet_plan`).

    Attributes
    ----------
    table : DataFrame
        :data:`pcm_phm.station.plan.PLAN_COLUMNS`, most urgent first: times [fh], the risk
        P(EoL before the inspection | alive now) [-], the decision.
    rule : str
        The rule that put them there.
    units : int
        Units of the fleet [-].
    """

    __repr__ = short_repr

    table: pd.DataFrame
    rule: str
    units: int = 0
    extra: dict[str, Any] = field(default_factory=dict)

    def to_pandas(self) -> pd.DataFrame:
        """The plan (a copy)."""
        return self.table.copy()

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready: ``rule``, ``units``, ``replace`` (one record a filter)."""
        return {"rule": self.rule, "units": self.units,
                "replace": self.table.to_dict("records"), **self.extra}  # fmt: skip


PLAN_RULE = (
    "replace when replace_before (time + RUL 5th percentile, P(EoL <= replace_before) = 5 %) "
    "falls before the next inspection, or when the decision is replace_now"
)


def fleet_plan(store: PathLike, next_inspection: Any) -> ReplacementPlan:
    """The filters to replace at the next inspection, each with its risk.

    Parameters
    ----------
    store : path
        The store folder.
    next_inspection : float or dict or path
        The next inspection's flight-hour reading [fh]: one for every unit, a mapping unit ->
        reading, or a CSV/Parquet file with ``unit_id`` and ``next_inspection_fh``.

    Returns
    -------
    ReplacementPlan
        ``table`` (most urgent first), ``to_pandas()``, ``to_dict()``.

    Examples
    --------
    >>> import pcm_phm
    >>> pcm_phm.fleet_plan("store", next_inspection=2500.0).to_pandas()  # doctest: +SKIP
    """
    from pcm_phm.station.plan import fleet_table, replacement_plan
    from pcm_phm.station.store import Store

    fleet = fleet_table(Store(store))
    plan = replacement_plan(fleet, next_inspection)
    extra = {"next_inspection_fh": float(next_inspection)} if is_number(next_inspection) else {}
    return ReplacementPlan(plan, PLAN_RULE, len(fleet), extra)


def fleet_dashboard(
    store: PathLike,
    out: PathLike,
    *,
    next_inspection: Any = None,
    overwrite: bool = False,
) -> Path:
    """Write the fleet's web page: the plan, the table sortable by RUL and risk, each trend.

    One self-contained HTML file (inline CSS, JS and SVG; no network), read from the store
    (while an update writes, if need be).

    Parameters
    ----------
    store : path
        The store folder.
    out : path
        The page (``.html``), written atomically.
    next_inspection : float or dict or path, optional
        As :func:`fleet_plan`; default each unit's latest record + the store's inspection
        interval.
    overwrite : bool, default False
        Replace an existing ``out``.

    Returns
    -------
    Path
        The page.

    Examples
    --------
    >>> import pcm_phm
    >>> pcm_phm.fleet_dashboard("store", "fleet.html", next_inspection=2500.0)  # doctest: +SKIP
    """
    from pcm_phm.io import write_text_atomic
    from pcm_phm.station.dashboard import render
    from pcm_phm.station.plan import fleet_table, inspection_risks, replacement_plan, trends
    from pcm_phm.station.store import Store

    path = Path(out)
    if path.suffix.lower() not in (".html", ".htm"):
        raise InputError("out", str(out), "a file name ending in .html")
    if path.exists() and not overwrite:
        raise InputError("out", str(out), "a path that does not exist yet (overwrite replaces it)")
    s = Store(store)
    fleet = fleet_table(s)
    if next_inspection is None:
        x = s.config.inspection_interval_fh
        next_inspection = {
            str(u): (t + x if math.isfinite(t) else math.nan)
            for u, t in zip(fleet["unit_id"], fleet["data_until_fh"], strict=True)
        }
        note = f"Next inspection: each unit's latest record + {x:g} fh."
    elif is_number(next_inspection):
        note = f"Next inspection at {float(next_inspection):,.0f} fh."
    else:
        note = "Next inspection: per unit, as given."
    plan = replacement_plan(fleet, next_inspection)
    risks = inspection_risks(fleet, next_inspection)
    rows, blocks = trends(s)
    page = render(f"pcm-phm ground station: {Path(store).resolve().name}", fleet, plan, risks,
                  rows, blocks, s.config.failure_dp_pa, note)  # fmt: skip
    return write_text_atomic(path, page)
