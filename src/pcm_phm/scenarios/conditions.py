"""Operating conditions: the documented table ``conditions.toml`` and command synthesis.

Each condition has its share of operating time, an oil-temperature distribution, the RMS and
band of each actuator's demanded speed and the actuators' load pressures. Demanded speeds are
band-limited Gaussian random signals synthesised in the frequency domain: a flat amplitude
spectrum on ``[f_lo, f_hi]`` with random phases, inverse real FFT, scaled to the RMS (a
stationary Gaussian process; e.g. Shinozuka & Deodatis 1991).
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from pcm_phm.errors import InputError, is_number

ACTUATORS = ("mra1", "mra2", "mra3", "tra")
"""The PCM's actuators (main-rotor 1-3, tail rotor), the order of every per-actuator entry: a
condition's speeds and loads, the parameters' areas, the simulated columns."""
NOMINAL_SUPPLY_PA = 2.07e7  # 207 bar (3000 psi) [Pa]
COMMAND_STEP_S = 1.0e-3  # grid of the command synthesis [s]


@dataclass(frozen=True)
class Condition:
    """One operating condition.

    Attributes: ``name``; ``share`` of operating time [-]; ``oil_temperature_mean_c`` and
    ``oil_temperature_std_c`` [degC]; ``speed_rms_m_s`` per actuator [m/s]; ``band_hz``
    (f_lo, f_hi) [Hz]; ``load_fraction`` per actuator [-] of the nominal supply; ``description``.
    """

    name: str
    share: float
    oil_temperature_mean_c: float
    oil_temperature_std_c: float
    speed_rms_m_s: tuple[float, float, float, float]
    band_hz: tuple[float, float]
    load_fraction: tuple[float, float, float, float]
    description: str = ""

    @property
    def load_pressure_pa(self) -> tuple[float, float, float, float]:
        """Load pressure F/A of each actuator [Pa]."""
        return tuple(f * NOMINAL_SUPPLY_PA for f in self.load_fraction)  # type: ignore[return-value]


def check_number(path: str, v: Any, lo: float, hi: float) -> float:
    """``v`` as a float if it is a finite number in [lo, hi], else an InputError naming ``path``."""
    if not is_number(v) or not math.isfinite(v) or not lo <= v <= hi:
        raise InputError(path, v, f"a number in [{lo}, {hi}]")
    return float(v)


def _list(path: str, v: Any, n: int, lo: float, hi: float) -> tuple[float, ...]:
    if not isinstance(v, list) or len(v) != n:
        raise InputError(path, v, f"a list of {n} numbers")
    return tuple(check_number(f"{path}[{i}]", x, lo, hi) for i, x in enumerate(v))


def conditions_from_dict(data: dict[str, Any], origin: str = "conditions") -> dict[str, Condition]:
    """Validate a parsed conditions table; shares must sum to 1 (within 1e-6)."""
    out: dict[str, Condition] = {}
    if not data:
        raise InputError(origin, "(empty)", "at least one condition table")
    for name, t in data.items():
        p = f"{origin}.{name}"
        if not isinstance(t, dict):
            raise InputError(p, t, "a table")
        for key in ("share", "oil_temperature_c", "speed_rms_m_s", "band_hz", "load_fraction"):
            if key not in t:
                raise InputError(
                    f"{p}.{key}", "(missing)", "a value (see the default conditions.toml)"
                )
        temp = t["oil_temperature_c"]
        if not isinstance(temp, dict) or "mean" not in temp or "std" not in temp:
            raise InputError(f"{p}.oil_temperature_c", temp, "{ mean = ..., std = ... } [degC]")
        band = _list(f"{p}.band_hz", t["band_hz"], 2, 1e-3, 100.0)
        if band[1] <= band[0]:
            raise InputError(f"{p}.band_hz", list(band), "[f_lo, f_hi] with f_lo < f_hi")
        out[name] = Condition(
            name=name,
            share=check_number(f"{p}.share", t["share"], 0.0, 1.0),
            oil_temperature_mean_c=check_number(
                f"{p}.oil_temperature_c.mean", temp["mean"], -54.0, 135.0
            ),
            oil_temperature_std_c=check_number(
                f"{p}.oil_temperature_c.std", temp["std"], 0.0, 50.0
            ),
            speed_rms_m_s=_list(f"{p}.speed_rms_m_s", t["speed_rms_m_s"], 4, 0.0, 0.5),  # type: ignore[arg-type]
            band_hz=band,  # type: ignore[arg-type]
            load_fraction=_list(f"{p}.load_fraction", t["load_fraction"], 4, 0.0, 0.9),  # type: ignore[arg-type]
            description=str(t.get("description", "")),
        )
    total = sum(c.share for c in out.values())
    if abs(total - 1.0) > 1e-6:
        raise InputError(f"{origin}.*.share", round(total, 6), "shares summing to 1")
    return out


def load_conditions(path: str | Path | None = None) -> dict[str, Condition]:
    """The packaged condition table, or a user TOML file."""
    if path is None:
        text = resources.files("pcm_phm.scenarios").joinpath("conditions.toml").read_text()
        origin = "conditions"
    else:
        if not Path(path).is_file():
            raise InputError("conditions", str(path), "an existing TOML file")
        text = Path(path).read_text()
        origin = str(path)
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise InputError("conditions", origin, f"valid TOML ({exc})") from None
    return conditions_from_dict(data, "conditions")


_DEFAULT: dict[str, Condition] | None = None


def default_conditions() -> dict[str, Condition]:
    global _DEFAULT
    if _DEFAULT is None:
        _DEFAULT = load_conditions()
    return _DEFAULT


def get_condition(name: str, conditions: dict[str, Condition] | None = None) -> Condition:
    """A condition by name, with an :class:`InputError` listing the known ones."""
    table = default_conditions() if conditions is None else conditions
    if name not in table:
        raise InputError("condition", name, f"one of {sorted(table)}")
    return table[name]


def band_limited_signal(
    n: int, dt_s: float, rms: float, band_hz: tuple[float, float], rng: np.random.Generator
) -> NDArray[np.float64]:
    """Stationary Gaussian signal of ``n`` samples every ``dt_s`` [s], flat spectrum on
    ``band_hz`` [Hz], scaled to RMS ``rms`` (periodic over the record)."""
    m = n // 2 + 1
    freqs = np.fft.rfftfreq(n, dt_s)
    mask = (freqs >= band_hz[0]) & (freqs <= band_hz[1])
    if not mask.any():  # record shorter than 1/f_lo: take the lowest non-zero bin
        mask[min(1, m - 1)] = True
    spec = np.zeros(m, dtype=complex)
    k = int(mask.sum())
    spec[mask] = np.exp(2j * np.pi * rng.random(k))
    x = np.fft.irfft(spec, n)
    s = float(np.sqrt(np.mean(x * x)))
    return x * (rms / s) if s > 0 else x


def demanded_speeds(
    condition: Condition,
    duration_s: float,
    dt_s: float,
    rng: np.random.Generator,
    scale: tuple[float, float, float, float] = (1.0, 1.0, 1.0, 1.0),
    max_speed_m_s: float = 0.15,
) -> NDArray[np.float64]:
    """Demanded speeds (n_steps + 1, 4) [m/s] for ``duration_s`` [s] at step ``dt_s`` [s]."""
    # lazy: scipy.fft (about 0.3 s) only to synthesise commands
    from scipy.fft import next_fast_len

    n = int(round(duration_s / dt_s)) + 1
    t = np.arange(n) * dt_s
    # synthesise on a coarse grid (commands are band-limited far below 1/dt), then interpolate
    dt_cmd = min(COMMAND_STEP_S, dt_s * 10.0)
    n_cmd = next_fast_len(int(math.ceil(duration_s / dt_cmd)) + 2, real=True)
    t_cmd = np.arange(n_cmd) * dt_cmd
    out = np.empty((n, 4))
    for i in range(4):
        sig = band_limited_signal(
            n_cmd, dt_cmd, condition.speed_rms_m_s[i] * scale[i], condition.band_hz, rng
        )
        out[:, i] = np.interp(
            t, t_cmd, max_speed_m_s * np.tanh(sig / max_speed_m_s)
        )  # servo rate limit
    return out
