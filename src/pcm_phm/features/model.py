"""The fitted feature model: ``K_feat`` and reference values per feature, saved as JSON.

``FeatureModel.fit(fs_df)`` learns, on the healthy records of the feature-selection database
(``occlusion == 0``), the parameters of every registered feature (see
:mod:`pcm_phm.features.definitions`): ``K`` of ``F_co``, ``F_AS`` and ``F_true_flow`` as the
``k_quantile`` (default 0.99) quantile of the negative term ``mu_th Q / dP_f`` [m^3], and the
reference flow/viscosity and exponents of ``dp_corrected``. ``.compute(df)`` returns one column per
feature, aligned with ``df``'s index. Persistence is plain JSON (never pickle).
"""

from __future__ import annotations

import json
import os
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pandas as pd

from pcm_phm.errors import InputError
from pcm_phm.features.definitions import FEATURES, get_feature
from pcm_phm.io import write_text_atomic
from pcm_phm.physics.fluid import get_fluid, theoretical_viscosity_pa_s

FORMAT_VERSION = 1


def healthy_records(fs_df: pd.DataFrame) -> pd.DataFrame:
    """The records of a clean filter (``occlusion == 0``) of a feature-selection table."""
    if "occlusion" not in fs_df.columns:
        raise InputError("fs_records", "no 'occlusion' column", "a feature-selection table")
    healthy = fs_df[np.isclose(np.asarray(fs_df["occlusion"], dtype=float), 0.0, atol=1e-12)]
    if healthy.empty:
        raise InputError("fs_records", "no record at occlusion 0", "a healthy level (occlusion 0)")
    return healthy


def missing_columns(df: pd.DataFrame, names: Iterable[str]) -> list[str]:
    """Columns of ``names`` absent from ``df``."""
    return [c for c in names if c not in df.columns]


@dataclass(frozen=True)
class FeatureModel:
    """Fitted parameters of the registered features.

    Attributes
    ----------
    fluid : str
        Fluid of the theoretical viscosity law (e.g. ``"MIL-PRF-5606"``).
    params : mapping of str to mapping of str to float
        Per feature name, its fitted parameters (``K`` [m^3] for the ``K - mu_th Q/dP``
        features; ``leak_c0_m3s`` [m^3/s] and ``leak_c1_m3`` [m^3] of the leakage model of
        ``F_AS_leak``; ``alpha`` [-], ``beta`` [-], ``mu_ref_pa_s`` [Pa s], ``q_ref_m3s`` [m^3/s]
        for ``dp_corrected``; empty for parameter-free features).
    k_quantile : float
        Quantile of the healthy negative term used for ``K`` [-].
    n_healthy : int
        Number of healthy records the model was fitted on.
    """

    fluid: str
    params: Mapping[str, Mapping[str, float]] = field(default_factory=dict)
    k_quantile: float = 0.99
    n_healthy: int = 0

    @property
    def names(self) -> list[str]:
        """Names of the fitted features, in registry order."""
        return [n for n in FEATURES if n in self.params]

    @property
    def k(self) -> dict[str, float]:
        """``K_feat`` [m^3] per feature that has one."""
        return {n: float(p["K"]) for n, p in self.params.items() if "K" in p}

    @classmethod
    def fit(
        cls,
        fs_df: pd.DataFrame,
        fluid: str = "MIL-PRF-5606",
        *,
        k_quantile: float = 0.99,
        features: Iterable[str] | None = None,
    ) -> FeatureModel:
        """Fit every registered feature (or ``features``) on the healthy records of ``fs_df``.

        Features whose columns are absent (e.g. truth columns in recorded data) are skipped
        unless named explicitly in ``features`` (then :class:`InputError`).
        """
        get_fluid(fluid)  # validates the name
        if not 0.5 <= k_quantile <= 1.0:
            raise InputError("k_quantile", k_quantile, "a quantile in [0.5, 1]")
        healthy = healthy_records(fs_df)
        mu_th = theoretical_viscosity_pa_s(np.asarray(healthy["t_oil_c"], dtype=float), fluid)
        explicit = features is not None
        names = list(features) if features is not None else list(FEATURES)
        params: dict[str, dict[str, float]] = {}
        for name in names:
            spec = get_feature(name)
            missing = missing_columns(healthy, spec.columns + spec.fit_columns)
            if missing:
                if explicit:
                    raise InputError("columns", missing, f"columns needed by feature {name}")
                continue
            params[name] = spec.fit(healthy, mu_th, {"k_quantile": k_quantile})
        return cls(fluid=fluid, params=params, k_quantile=k_quantile, n_healthy=len(healthy))

    def compute(self, df: pd.DataFrame, features: Iterable[str] | None = None) -> pd.DataFrame:
        """Feature values, one column per feature name, indexed like ``df``.

        Without ``features``, every fitted feature whose columns ``df`` holds is computed.
        """
        explicit = features is not None
        names = list(features) if features is not None else self.names
        mu_th: np.ndarray | None = None
        out: dict[str, np.ndarray] = {}
        for name in names:
            spec = get_feature(name)
            if name not in self.params:
                raise InputError("feature", name, f"one of the fitted features {self.names}")
            missing = missing_columns(df, spec.columns)
            if missing:
                if explicit:
                    raise InputError("columns", missing, f"columns needed by feature {name}")
                continue
            if mu_th is None and "t_oil_c" in df.columns:
                mu_th = theoretical_viscosity_pa_s(
                    np.asarray(df["t_oil_c"], dtype=float), self.fluid
                )
            mu = mu_th if mu_th is not None else np.full(len(df), np.nan)
            out[name] = np.asarray(spec.evaluate(df, mu, self.params[name]), dtype=float)
        return pd.DataFrame(out, index=df.index)

    def to_dict(self) -> dict[str, Any]:
        """A JSON-ready dictionary."""
        return {
            "format_version": FORMAT_VERSION,
            "fluid": self.fluid,
            "k_quantile": self.k_quantile,
            "n_healthy": self.n_healthy,
            "params": {n: dict(p) for n, p in self.params.items()},
            "descriptions": {n: FEATURES[n].description for n in self.params if n in FEATURES},
        }

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> FeatureModel:
        """Inverse of :meth:`to_dict`."""
        try:
            params = {
                str(n): {str(k): float(v) for k, v in p.items()} for n, p in data["params"].items()
            }
            return cls(
                fluid=str(data["fluid"]),
                params=params,
                k_quantile=float(data.get("k_quantile", 0.99)),
                n_healthy=int(data.get("n_healthy", 0)),
            )
        except (KeyError, AttributeError, TypeError, ValueError) as exc:
            raise InputError("feature_model", repr(exc), "a FeatureModel JSON document") from None

    def to_json(self, path: str | os.PathLike[str]) -> None:
        """Write the model as JSON to ``path`` (atomically)."""
        write_text_atomic(path, json.dumps(self.to_dict(), indent=2))

    @classmethod
    def from_json(cls, path: str | os.PathLike[str]) -> FeatureModel:
        """Read a model written by :meth:`to_json`."""
        try:
            with open(os.fspath(path), encoding="utf-8") as fh:
                data = json.load(fh)
        except (OSError, json.JSONDecodeError) as exc:
            raise InputError(
                "feature_model", os.fspath(path), f"a readable JSON file ({exc})"
            ) from None
        return cls.from_dict(data)


def compute_features(df: pd.DataFrame, model: FeatureModel) -> pd.DataFrame:
    """``model.compute(df)`` (the functional form named in docs/architecture.md)."""
    return model.compute(df)


def with_features(records: pd.DataFrame, model: FeatureModel) -> pd.DataFrame:
    """``records`` with the feature columns of ``model.compute(records)`` appended (or replaced)."""
    feats = model.compute(records)
    keep = records.drop(columns=[c for c in feats.columns if c in records.columns])
    return pd.concat([keep, feats], axis=1)
