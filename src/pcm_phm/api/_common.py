"""Types and helpers shared by the public API modules."""

from __future__ import annotations

import math
import os
from typing import Any

PathLike = str | os.PathLike[str]
"""A file or folder path: ``str`` or :class:`os.PathLike`."""


def finite_or_none(v: Any) -> Any:
    """NaN/inf -> None, numpy scalars -> Python numbers (JSON-ready).

    >>> finite_or_none(float("nan")) is None, finite_or_none(2.5)
    (True, 2.5)
    """
    if isinstance(v, float) and not math.isfinite(v):
        return None
    return v.item() if hasattr(v, "item") else v
