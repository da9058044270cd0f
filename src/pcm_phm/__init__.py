"""pcm-phm: condition-based maintenance of the HP hydraulic filter of helicopter PCMs.

The pipeline, one subpackage a stage: ``physics`` (simulator) → ``scenarios`` (operating
conditions, uncertainty, debris) → ``campaigns`` (databases) → ``features`` → ``detection`` →
``prognosis`` → ``evaluation`` (metrics) → ``report``; ``records`` reads real sensor data.
"""

from __future__ import annotations

from typing import Any

__version__ = "0.1.0"

__all__ = ["__version__", "simulate", "Monitor", "AssessConfig"]


def simulate(*args: Any, **kwargs: Any) -> Any:
    """Simulate the PCM; see :func:`pcm_phm.simulation.simulate`."""
    from pcm_phm.simulation import simulate as _simulate

    return _simulate(*args, **kwargs)


def __getattr__(name: str) -> Any:
    """Lazy exports: :class:`~pcm_phm.records.monitor.Monitor` and its ``AssessConfig``."""
    if name in ("Monitor", "AssessConfig"):
        from pcm_phm.records import monitor

        return getattr(monitor, name)
    raise AttributeError(f"module 'pcm_phm' has no attribute {name!r}")
