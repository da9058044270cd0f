"""The public Python API (:mod:`pcm_phm.api`): real signatures, every parameter documented,
lazy exports, result objects."""

from __future__ import annotations

import inspect
import re
import subprocess
import sys

import numpy as np
import pandas as pd
import pytest

import pcm_phm
from pcm_phm import api
from pcm_phm.errors import InputError


def _documented_parameters(doc: str) -> set[str]:
    """Names in the numpydoc ``Parameters`` section (``name : type`` lines, ``a, b`` allowed)."""
    m = re.search(
        r"\n\s*Parameters\n\s*-+\n(.*?)(?:\n\s*\n\s*(?:Returns|Yields|Raises)\n|\Z)", doc, re.S
    )
    assert m, "no Parameters section"
    names: set[str] = set()
    indent = None
    for line in m.group(1).splitlines():
        if not line.strip():
            continue
        lead = len(line) - len(line.lstrip())
        indent = lead if indent is None else indent
        if lead == indent:
            head = line.strip().split(" : ")[0]
            names.update(n.strip() for n in head.split(","))
    return names


@pytest.mark.parametrize("name", pcm_phm.API_FUNCTIONS)
def test_every_public_function_documents_every_parameter(name: str) -> None:
    fn = getattr(pcm_phm, name)
    assert fn is getattr(api, name)
    sig = inspect.signature(fn)
    kinds = {p.kind for p in sig.parameters.values()}
    assert inspect.Parameter.VAR_POSITIONAL not in kinds  # no *args / **kwargs
    assert inspect.Parameter.VAR_KEYWORD not in kinds
    doc = inspect.getdoc(fn) or ""
    assert set(sig.parameters) == _documented_parameters("\n" + doc), name
    for section in ("Returns\n-------", "Examples\n--------"):
        assert section in doc, f"{name}: no {section.splitlines()[0]}"
    assert sig.return_annotation is not inspect.Signature.empty


def test_the_docstring_parser_sees_a_missing_parameter() -> None:
    doc = "\nf.\n\nParameters\n----------\na : int\n    The a.\nb, c : float\n    Both.\n\nReturns\n-------\nx\n"
    assert _documented_parameters(doc) == {"a", "b", "c"}


def test_import_is_lazy_and_fast() -> None:
    code = (
        "import sys, pcm_phm; heavy = [m for m in ('numpy', 'pandas', 'pcm_phm.api', "
        "'pcm_phm.records.monitor') if m in sys.modules]; print(heavy)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"
    assert {"Monitor", "AssessConfig", "prognose", "assess"} <= set(dir(pcm_phm))
    with pytest.raises(AttributeError):
        pcm_phm.nope  # noqa: B018


def test_simulate_has_a_real_signature_and_checks_its_input() -> None:
    res = pcm_phm.simulate(occlusion=0.2, condition="hover", duration=0.02, seed=2)
    assert list(inspect.signature(pcm_phm.simulate).parameters)[:4] == [
        "occlusion", "condition", "duration", "seed",
    ]  # fmt: skip
    df = res.to_pandas()
    assert len(df) == 20 and "dp_hp_filter_pa" in df
    with pytest.raises(InputError, match="condition='hoover'"):
        pcm_phm.simulate(condition="hoover")
    with pytest.raises(InputError, match="seed"):
        pcm_phm.simulate(seed=-1)
    assert api.simulation_size_bytes(2000.0) > 100e6  # the 2000 s typed for ms


def test_filter_curve_figures(tmp_path) -> None:  # type: ignore[no-untyped-def]
    fc = pcm_phm.filter_curve(tmp_path / "f.png")
    assert (tmp_path / "f.png").stat().st_size > 1000
    lo, hi = fc.hazard_occlusions
    assert 0 < lo < fc.phi_crit < hi < 1
    assert fc.to_pandas().shape == (1, 5)


def _exponential_run(path, seed: int, eol: float = 250.0) -> None:  # type: ignore[no-untyped-def]
    rng = np.random.default_rng(seed)
    t = np.arange(0.0, eol + 0.05, 0.1)
    dp = 0.5e5 * np.exp(np.log(10.0) / eol * t) * (1 + 0.02 * rng.standard_normal(t.size))
    pd.DataFrame({"time_s": t, "dp_kpa": dp / 1e3}).to_csv(path, index=False)


def test_assess_same_columns_units_and_weak_prior_warning(tmp_path) -> None:  # type: ignore[no-untyped-def]
    _exponential_run(tmp_path / "a.csv", 1)
    _exponential_run(tmp_path / "tr.csv", 2)
    kw = dict(time_col="time_s", dp_unit="kPa", dp_col="dp_kpa", particles=200)
    with pytest.warns(UserWarning, match="prior is weak.*15 %"):
        weak = pcm_phm.assess([tmp_path / "a.csv"], 500.0, **kw)  # type: ignore[arg-type]
    assert weak.weak_prior
    assert list(weak.to_pandas().columns) == list(api.assess_columns("s"))
    assert set(weak.table["run"]) == {"a"}  # a run column with one file too
    trained = pcm_phm.assess(
        [tmp_path / "a.csv"],
        500.0,
        train=[tmp_path / "tr.csv"],
        time_unit="s",
        **kw,  # type: ignore[arg-type]
    )
    assert not trained.weak_prior and list(trained.table.columns) == list(weak.table.columns)
    t = trained.table
    capped = t["rul_capped"].to_numpy(dtype=bool)
    assert np.array_equal(capped, t["rul_censored_fraction"].fillna(0).to_numpy() >= 0.5)
    trained.plot(tmp_path / "rul.png")
    assert (tmp_path / "rul.png").stat().st_size > 1000
    with pytest.raises(InputError, match="dp_unit"):
        pcm_phm.assess(
            [tmp_path / "a.csv"], 500.0, time_col="time_s", dp_unit="mmHg", dp_col="dp_kpa"
        )
    with pytest.raises(InputError, match="time_unit"):
        pcm_phm.assess([tmp_path / "a.csv"], 5.0, time_unit="s!", **kw)  # type: ignore[arg-type]
