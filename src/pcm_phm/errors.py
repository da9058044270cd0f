"""User-facing errors.

Every mistake a user can make (a bad option value, a malformed file, a database of another
configuration in the target folder) raises :class:`InputError`, which names the field, the
value received and what is allowed. The CLI turns it into a one-line message and exit code 2.
"""

from __future__ import annotations

import numbers
from typing import Any


class InputError(ValueError):
    """Bad user input: ``field`` got ``value``; ``allowed`` says what would be accepted."""

    def __init__(self, field: str, value: Any, allowed: str) -> None:
        self.field = field
        self.value = value
        self.allowed = allowed
        super().__init__(f"{field}={value!r} is not valid: {allowed}")


def require_fields(
    obj: Any, names: tuple[str, ...], lower: float, strict: bool, allowed: str
) -> None:
    """:class:`InputError` for the first field of ``obj`` among ``names`` that is not above
    ``lower`` (``strict``) or at least ``lower``; NaN fails both.

    >>> class P:
    ...     a, b = 1.0, -2.0
    >>> require_fields(P(), ("a", "b"), 0.0, True, "a positive number")
    Traceback (most recent call last):
    pcm_phm.errors.InputError: b=-2.0 is not valid: a positive number
    """
    for name in names:
        value = getattr(obj, name)
        if not (value > lower if strict else value >= lower):
            raise InputError(name, value, allowed)


def is_number(value: Any) -> bool:
    """True for a real number that is not a bool: Python ``int``/``float`` and numpy scalars
    (``np.float32(0.3)``, ``np.int64(5)``), which register as :class:`numbers.Real`.

    >>> import numpy as np
    >>> is_number(np.float32(0.3)), is_number(2), is_number(True), is_number("1")
    (True, True, False, False)
    """
    return isinstance(value, numbers.Real) and not isinstance(value, bool | _np_bool())


def is_integer(value: Any) -> bool:
    """True for an integer that is not a bool: Python ``int`` and numpy integer scalars.

    >>> import numpy as np
    >>> is_integer(np.int64(5)), is_integer(5.0), is_integer(False)
    (True, False, False)
    """
    return isinstance(value, numbers.Integral) and not isinstance(value, bool | _np_bool())


def _np_bool() -> type:
    """numpy's bool scalar type if numpy is already imported (``import pcm_phm`` stays light)."""
    import sys

    np = sys.modules.get("numpy")
    return np.bool_ if np is not None else bool  # type: ignore[no-any-return]
