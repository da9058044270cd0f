"""Short representations of result objects: ``print(result)`` shows what it holds, not its data.

Arrays and tables appear as their shape, mappings as their size and first keys, long strings
cut; the full data stays in the object (``result.to_pandas()`` and friends).
"""

from __future__ import annotations

import dataclasses
from typing import Any

MAX_ITEM_CHARS = 60
"""Longest rendering of one field [characters]."""


def summarise(value: Any) -> str:
    """One short string for ``value``.

    >>> import numpy as np
    >>> summarise(np.zeros((3, 2))), summarise({"a": 1, "b": 2}), summarise(2.5)
    ('ndarray(shape=(3, 2), dtype=float64)', 'dict(2 keys: a, b)', '2.5')
    """
    shape = getattr(value, "shape", None)
    if shape is not None and not isinstance(value, str | bytes | int | float):
        if hasattr(value, "columns"):  # a DataFrame
            return f"{type(value).__name__}({shape[0]} rows x {shape[1]} columns)"
        if hasattr(value, "dtype") and shape != ():
            return f"{type(value).__name__}(shape={tuple(shape)}, dtype={value.dtype})"
    if isinstance(value, dict):
        keys = ", ".join(str(k) for k in list(value)[:4])
        more = ", ..." if len(value) > 4 else ""
        return f"dict({len(value)} keys: {keys}{more})"
    if isinstance(value, list | tuple) and len(value) > 4:
        return f"{type(value).__name__}({len(value)} items)"
    text = repr(value)
    if len(text) > MAX_ITEM_CHARS:
        text = text[: MAX_ITEM_CHARS - 3] + "..."
    return text


def short_repr(obj: Any) -> str:
    """``Class(field=summary, ...)`` over a dataclass's fields (or its public attributes).

    >>> import numpy as np
    >>> from dataclasses import dataclass
    >>> @dataclass
    ... class R:
    ...     t: object
    ...     name: str
    >>> short_repr(R(np.arange(10**6), "x"))
    "R(t=ndarray(shape=(1000000,), dtype=int64), name='x')"
    """
    if dataclasses.is_dataclass(obj):
        names = [f.name for f in dataclasses.fields(obj) if f.repr]
    else:
        names = [k for k in vars(obj) if not k.startswith("_")]
    body = ", ".join(f"{n}={summarise(getattr(obj, n))}" for n in names)
    return f"{type(obj).__name__}({body})"
