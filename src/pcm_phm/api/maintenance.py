"""Maintenance decisions in the public API: condition-based filter replacement against the
scheduled interval, on a study's fleets (the maintenance decisions, docs/architecture.md)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

from pcm_phm.api._common import PathLike
from pcm_phm.errors import InputError, is_integer

if TYPE_CHECKING:  # pragma: no cover
    from pcm_phm.maintenance.run import MaintenanceResult

MAINTENANCE_FILES = ("maintenance.json", "maintenance_risk_cost.png")
"""What :func:`run_maintenance` writes into ``out_dir``."""


def maintenance_outputs(out_dir: PathLike) -> list[Path]:
    """The files :func:`run_maintenance` writes into ``out_dir``."""
    return [Path(out_dir) / name for name in MAINTENANCE_FILES]


def run_maintenance(
    study: PathLike,
    out_dir: PathLike | None = None,
    *,
    feature: str = "F_co",
    policies: Sequence[str] | str | None = None,
    helicopters: int = 100,
    years: float = 10.0,
    utilisation_fh_per_year: float = 600.0,
    flying_days_per_year: float = 300.0,
    inspection_interval_fh: float = 100.0,
    intervals_fh: Sequence[float] | None = None,
    p_values: Sequence[float] | None = None,
    margin_fh: float = 50.0,
    costs: PathLike | None = None,
    seed: int = 0,
    overwrite: bool = False,
) -> MaintenanceResult:
    """Compare filter-replacement policies on a study's fleets, in cost and risk.

    A fleet of helicopters flies for years; each installs filter element after element, the i-th
    element drawing its clogging history (seeded, with replacement) from a testing database's
    failing histories, the same whatever the policy. Policies: scheduled every T fh (a sweep,
    with the conservative manual interval), the Weibull-optimal age-replacement interval (fit
    of the development lives with ``reliability``), the ΔP indicator only, condition-based
    (replace when the particle filter's risk of end of life before the next opportunity plus
    ``margin_fh`` exceeds p, a sweep of p) and the oracles (last check / last inspection before
    the end of life). The best interval and p are chosen on the development fleet and everything
    is reported on the evaluation fleet, with 95 % bootstrap intervals over histories.

    Parameters
    ----------
    study : path
        A study folder (``pcm-phm study --out DIR``) with ``test-db/``, ``eval-db/``,
        ``prognosis_<feature>/`` and ``development/prognosis_<feature>/``.
    out_dir : path, optional
        Folder for ``maintenance.json`` and ``maintenance_risk_cost.png`` (created); nothing is
        written without it.
    feature : str, default "F_co"
        The feature whose predictions drive the condition-based policy.
    policies : list of str or str, optional
        Policies to compare (a list or a comma-separated string): ``scheduled``,
        ``weibull_optimal``, ``indicator``, ``condition_based``, ``oracle``,
        ``oracle_inspection``; default all.
    helicopters : int, default 100
        Helicopters in the simulated fleet [-].
    years : float, default 10
        Service time simulated per helicopter [year].
    utilisation_fh_per_year : float, default 600
        Flight hours a year [fh/year].
    flying_days_per_year : float, default 300
        Flying days a year, each starting with a pre-flight check [day/year].
    inspection_interval_fh : float, default 100
        Flight hours between inspections [fh] (a multiple of the flight hours per day).
    intervals_fh : list of float, optional
        Scheduled intervals to sweep [fh]; default 1000-6000 fh (the manual 3000 fh and its
        conservative 1500 and 750 fh are always in).
    p_values : list of float, optional
        Risk thresholds of the condition-based sweep [-]; default 0.001-0.5.
    margin_fh : float, default 50
        Margin added to the condition-based look-ahead [fh] (one snapshot step).
    costs : path, optional
        A cost table (TOML, the layout of ``pcm_phm/maintenance/costs.toml``, the default).
    seed : int, default 0
        Seed of the fleet's draws of histories and of the bootstrap.
    overwrite : bool, default False
        Replace an earlier ``maintenance.json`` / figure in ``out_dir``.

    Returns
    -------
    MaintenanceResult
        ``to_pandas()`` (one row per policy and sweep point, evaluation fleet), ``development``,
        ``selection``, ``savings``, ``weibull``, ``to_json()``, ``plot(path)``.

    Examples
    --------
    >>> import pcm_phm
    >>> res = pcm_phm.run_maintenance("study-output", "study-output")  # doctest: +SKIP
    >>> res.to_pandas()[["name", "parameter", "cost_per_fh"]]  # doctest: +SKIP
    """
    # lazy: the library (numpy, pandas, ...): pcm_phm.api is loaded at the CLI's start-up
    from pcm_phm.io import write_json_atomic
    from pcm_phm.maintenance.costs import load_costs
    from pcm_phm.maintenance.fleet import FleetSpec
    from pcm_phm.maintenance.policies import POLICIES
    from pcm_phm.maintenance.run import P_SWEEP, SCHEDULED_INTERVALS_FH, run_on_study

    if not is_integer(seed) or seed < 0:
        raise InputError("seed", seed, "an integer >= 0")
    spec = FleetSpec(
        helicopters=helicopters, years=years, utilisation_fh_per_year=utilisation_fh_per_year,
        flying_days_per_year=flying_days_per_year, inspection_interval_fh=inspection_interval_fh,
        seed=seed,
    )  # fmt: skip
    table = load_costs(costs)
    outputs: list[Path] = []
    if out_dir is not None:
        folder = Path(out_dir)
        if folder.exists() and not folder.is_dir():
            raise InputError("out_dir", str(out_dir), "a folder")
        outputs = maintenance_outputs(folder)
        existing = [p for p in outputs if p.exists()]
        if existing and not overwrite:
            raise InputError(
                "out_dir", str(out_dir), f"a folder without {existing[0].name} (or overwrite=True)"
            )
    result = run_on_study(
        study, feature=feature, spec=spec, costs=table,
        policies=POLICIES if policies is None else policies,
        intervals_fh=SCHEDULED_INTERVALS_FH if intervals_fh is None else intervals_fh,
        p_values=P_SWEEP if p_values is None else p_values, margin_fh=margin_fh, ci_seed=seed,
    )  # fmt: skip
    if outputs:
        outputs[0].parent.mkdir(parents=True, exist_ok=True)
        write_json_atomic(outputs[0], result.to_json())
        result.plot(outputs[1])
    return result
