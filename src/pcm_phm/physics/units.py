"""Units of a parameter file: parse a unit string, convert a value to the table's SI unit.

A parameter entry states its unit (``{ value = 5000, unit = "rpm", source = ... }``); the
packaged ``params.toml`` gives every field's SI unit. :func:`si_factor` returns the factor that
turns a value in the stated unit into the SI unit, or raises :class:`InputError` when the two
have different dimensions (``rpm`` for ``Pa``) or the unit is unknown. Units are products of
known names with integer powers: ``m^3/(s Pa)``, ``N s/m``, ``L/min``, ``1/m^4``. Dimensions
are (kg, m, s, K, rad): the radian is kept as its own dimension, so ``Hz`` and ``rad/s`` are not
silently converted into each other (the 2 pi is ambiguous), while ``rpm`` → ``rad/s`` is exact.
Temperatures with an offset (degC, degF) are only equal to themselves.
"""

from __future__ import annotations

import math
import re

from pcm_phm.errors import InputError

Dims = tuple[int, int, int, int, int]  # powers of kg, m, s, K, rad

_NONE: Dims = (0, 0, 0, 0, 0)
_KG: Dims = (1, 0, 0, 0, 0)
_M: Dims = (0, 1, 0, 0, 0)
_S: Dims = (0, 0, 1, 0, 0)
_K: Dims = (0, 0, 0, 1, 0)
_RAD: Dims = (0, 0, 0, 0, 1)
_PA: Dims = (1, -1, -2, 0, 0)
_N: Dims = (1, 1, -2, 0, 0)
_J: Dims = (1, 2, -2, 0, 0)
_W: Dims = (1, 2, -3, 0, 0)
_M3: Dims = (0, 3, 0, 0, 0)
_HZ: Dims = (0, 0, -1, 0, 0)
_PSI_PA = 6894.757293168361  # 1 lbf/in^2 [Pa] (NIST SP 811)
_US_GALLON_M3 = 3.785411784e-3  # [m^3] (NIST SP 811)

UNITS: dict[str, tuple[float, Dims]] = {
    "-": (1.0, _NONE),
    "1": (1.0, _NONE),
    "%": (0.01, _NONE),
    "kg": (1.0, _KG),
    "g": (1e-3, _KG),
    "m": (1.0, _M),
    "km": (1e3, _M),
    "cm": (1e-2, _M),
    "mm": (1e-3, _M),
    "um": (1e-6, _M),
    "µm": (1e-6, _M),
    "micron": (1e-6, _M),
    "in": (0.0254, _M),
    "ft": (0.3048, _M),
    "s": (1.0, _S),
    "ms": (1e-3, _S),
    "us": (1e-6, _S),
    "min": (60.0, _S),
    "h": (3600.0, _S),
    "K": (1.0, _K),
    "rad": (1.0, _RAD),
    "deg": (math.pi / 180.0, _RAD),
    "rev": (2.0 * math.pi, _RAD),
    "rpm": (2.0 * math.pi / 60.0, (0, 0, -1, 0, 1)),
    "Hz": (1.0, _HZ),
    "kHz": (1e3, _HZ),
    "Pa": (1.0, _PA),
    "hPa": (1e2, _PA),
    "kPa": (1e3, _PA),
    "MPa": (1e6, _PA),
    "bar": (1e5, _PA),
    "mbar": (1e2, _PA),
    "psi": (_PSI_PA, _PA),
    "psid": (_PSI_PA, _PA),
    "N": (1.0, _N),
    "kN": (1e3, _N),
    "J": (1.0, _J),
    "W": (1.0, _W),
    "kW": (1e3, _W),
    "L": (1e-3, _M3),
    "l": (1e-3, _M3),
    "mL": (1e-6, _M3),
    "ml": (1e-6, _M3),
    "cc": (1e-6, _M3),
    "gal": (_US_GALLON_M3, _M3),
    "lpm": (1e-3 / 60.0, (0, 3, -1, 0, 0)),
    "gpm": (_US_GALLON_M3 / 60.0, (0, 3, -1, 0, 0)),
    "cSt": (1e-6, (0, 2, -1, 0, 0)),
    "cP": (1e-3, (1, -1, -1, 0, 0)),
}
"""Known unit names: SI factor and dimensions."""

_OFFSET_UNITS = ("degC", "degF", "°C", "°F")
_TOKEN = re.compile(r"\s*(\(|\)|/|\*|·|\^-?\d+|\*\*-?\d+|[A-Za-zµ%°][A-Za-zµ°]*\d*|-|\d+)")


def _tokens(unit: str) -> list[str]:
    out, pos = [], 0
    text = unit.strip()
    while pos < len(text):
        m = _TOKEN.match(text, pos)
        if m is None or not m.group(1):
            raise ValueError(f"cannot read {text[pos:]!r}")
        out.append(m.group(1))
        pos = m.end()
    return out


def _parse(tokens: list[str], i: int) -> tuple[float, list[int], int]:
    """Product of factors from ``tokens[i]`` up to a ``)`` or the end: (factor, dims, next)."""
    factor, dims = 1.0, [0, 0, 0, 0, 0]
    sign = 1
    while i < len(tokens) and tokens[i] != ")":
        tok = tokens[i]
        if tok in ("*", "·"):
            i += 1
            continue
        if tok == "/":
            sign = -1
            i += 1
            continue
        if tok == "(":
            f, d, i = _parse(tokens, i + 1)
            if i >= len(tokens) or tokens[i] != ")":
                raise ValueError("unbalanced parentheses")
            i += 1
        else:
            name, digits = re.fullmatch(r"(.*?)(\d*)", tok).groups()  # type: ignore[union-attr]
            if name == "" and digits == "1":
                f, d = 1.0, list(_NONE)
            elif name in UNITS:
                f, dd = UNITS[name]
                d = list(dd)
                if digits:  # m3, m2
                    f, d = f ** int(digits), [x * int(digits) for x in d]
            else:
                raise ValueError(f"unknown unit {tok!r}")
            i += 1
        power = 1
        if i < len(tokens) and (tokens[i].startswith("^") or tokens[i].startswith("**")):
            power = int(tokens[i].lstrip("^*"))
            i += 1
        power *= sign
        factor *= f**power
        dims = [a + b * power for a, b in zip(dims, d, strict=True)]
        sign = 1  # "/" applies to the next factor (or parenthesised group) only
    return factor, dims, i


def parse_unit(unit: str) -> tuple[float, Dims]:
    """SI factor and dimensions of ``unit``; ValueError when it cannot be read.

    >>> parse_unit("rpm")[0] == 2 * math.pi / 60, parse_unit("m^3/(s Pa)")[1]
    (True, (-1, 4, 1, 0, 0))
    """
    tokens = _tokens(unit)
    if not tokens:
        return 1.0, _NONE
    factor, dims, i = _parse(tokens, 0)
    if i != len(tokens):
        raise ValueError("unbalanced parentheses")
    return factor, (dims[0], dims[1], dims[2], dims[3], dims[4])


def _same(a: str, b: str) -> bool:
    return " ".join(a.split()) == " ".join(b.split())


def si_factor(path: str, unit: object, si_unit: str) -> float:
    """Factor from ``unit`` to the table's ``si_unit`` for the entry at ``path``.

    >>> round(si_factor("pump.speed_rad_s", "rpm", "rad/s") * 5000, 3)
    523.599
    >>> si_factor("pump.speed_rad_s", "Pa", "rad/s")
    Traceback (most recent call last):
    pcm_phm.errors.InputError: pump.speed_rad_s.unit='Pa' is not valid: rad/s or a unit of the same dimension (Pa is not one)
    """
    if not isinstance(unit, str):
        raise InputError(f"{path}.unit", unit, f"a unit string such as {si_unit!r}")
    if _same(unit, si_unit):
        return 1.0
    if unit.strip() in _OFFSET_UNITS or si_unit.strip() in _OFFSET_UNITS or "," in si_unit:
        raise InputError(f"{path}.unit", unit, f"exactly {si_unit!r} (no conversion for it)")
    try:
        f_from, d_from = parse_unit(unit)
        f_to, d_to = parse_unit(si_unit)
    except ValueError as exc:
        raise InputError(
            f"{path}.unit", unit, f"{si_unit} or a unit convertible to it ({exc}; known: "
            f"{', '.join(sorted(UNITS))})",
        ) from None  # fmt: skip
    if d_from != d_to:
        raise InputError(
            f"{path}.unit", unit, f"{si_unit} or a unit of the same dimension ({unit} is not one)"
        )
    return f_from / f_to
