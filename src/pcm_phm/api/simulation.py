"""Simulation functions of the public API: one PCM snapshot and the HP-filter characteristic."""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

from pcm_phm.api._common import PathLike
from pcm_phm.errors import InputError

if TYPE_CHECKING:  # pragma: no cover
    import pandas as pd

    from pcm_phm.physics.params import PCMParams
    from pcm_phm.simulation import SimulationResult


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
    from pcm_phm.simulation import output_rate_hz

    p = default_params() if params is None else params
    rate = output_rate_hz(p)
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
