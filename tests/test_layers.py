"""The layer contract (tools/check_layers.py, run by ``make lint``): the package keeps it, the
architecture document shows its order, and the checker fails on what it must refuse."""

from __future__ import annotations

import importlib.util
import re
import subprocess
import sys
import textwrap
from pathlib import Path
from types import ModuleType

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "src" / "pcm_phm"


def _load_checker() -> ModuleType:
    spec = importlib.util.spec_from_file_location(
        "check_layers", ROOT / "tools" / "check_layers.py"
    )
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # dataclasses look their module up
    spec.loader.exec_module(module)
    return module


cl = _load_checker()


def _package(tmp_path: Path, files: dict[str, str]) -> Path:
    """A package ``pkg`` under ``tmp_path`` with the given files (path -> source)."""
    root = tmp_path / "pkg"
    for name, source in {"__init__.py": "", **files}.items():
        path = root / name
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(textwrap.dedent(source), encoding="utf-8")
    return root


def test_pcm_phm_keeps_its_layers() -> None:
    report = cl.check(PACKAGE, cl.LAYERS, cl.PENDING)
    assert report.violations == []


def test_the_command_line_passes_on_pcm_phm() -> None:
    out = subprocess.run(
        [sys.executable, str(ROOT / "tools" / "check_layers.py"), str(PACKAGE)],
        capture_output=True,
        text=True,
    )
    assert out.returncode == 0, out.stderr
    assert "keeps its layers" in out.stdout


def test_the_architecture_document_lists_the_layers_in_their_order() -> None:
    doc = (ROOT / "docs" / "architecture.md").read_text(encoding="utf-8")
    block = doc.split("```", 2)[1]  # the package layout, the document's first code block
    names = re.findall(r"^  (\w+)(?:/|\.py)\s", block, flags=re.MULTILINE)
    assert names == [*cl.LAYERS, "__init__"]  # the root __init__ is the top


def test_a_cycle_between_two_packages_fails_naming_both_imports(tmp_path: Path) -> None:
    pkg = _package(
        tmp_path,
        {
            "low/__init__.py": "",
            "low/a.py": """
                def f():
                    from pkg.high.b import g  # an in-function import counts
                    return g
            """,
            "high/__init__.py": "",
            "high/b.py": "from ..low import a\n",  # relative, resolved to pkg.low.a
        },
    )
    report = cl.check(pkg, ("low", "high"))
    text = "\n".join(report.violations)
    assert "pkg.low.a imports pkg.high.b: layer 'low' (#0) must not import 'high' (#1)" in text
    assert "import cycle between layers 'high' and 'low'" in text
    assert "pkg.high.b imports pkg.low.a" in text
    assert re.search(r"low[/\\]a\.py:3", text)  # where: file and line


def test_an_upward_import_fails_and_a_downward_one_passes(tmp_path: Path) -> None:
    pkg = _package(
        tmp_path,
        {
            "base.py": "X = 1\n",
            "top/__init__.py": "from pkg.base import X\n",
            "mid.py": """
                from typing import TYPE_CHECKING
                if TYPE_CHECKING:
                    from pkg import top
            """,
        },
    )
    assert cl.check(pkg, ("base", "mid", "top")).violations == [
        f"{pkg / 'mid.py'}:4: pkg.mid imports pkg.top: layer 'mid' (#1) must not import 'top' "
        "(#2), a higher layer"
    ]
    assert cl.check(pkg, ("base", "top", "mid")).violations == []


def test_the_root_package_is_the_top(tmp_path: Path) -> None:
    pkg = _package(
        tmp_path,
        {
            "__init__.py": "def __getattr__(name):\n    from pkg import api\n",
            "_version.py": "V = '1'\n",
            "api.py": "from pkg import V\n",  # not a submodule: the root package itself
        },
    )
    text = "\n".join(cl.check(pkg, ("_version", "api")).violations)
    assert "pkg.api imports pkg: layer 'api' (#1) must not import 'pkg' (#2)" in text
    assert "cycle between layers 'api' and 'pkg'" in text
    fixed = _package(
        tmp_path / "b", {"_version.py": "V = '1'\n", "api.py": "from pkg._version import V\n"}
    )
    assert cl.check(fixed, ("_version", "api")).violations == []


def test_a_package_outside_the_contract_and_a_stale_entry_fail(tmp_path: Path) -> None:
    pkg = _package(tmp_path, {"a.py": "", "new/__init__.py": "", "new/x.py": "import pkg.a\n"})
    text = "\n".join(cl.check(pkg, ("a", "gone")).violations)
    assert "pkg.new is in no layer" in text
    assert "layer 'gone' of the contract has no module in pkg" in text


def test_a_pending_import_is_tolerated_until_it_goes(tmp_path: Path) -> None:
    pkg = _package(tmp_path, {"a.py": "import pkg.b\n", "b.py": ""})
    pending = {("pkg.a", "pkg.b"): "being moved"}
    report = cl.check(pkg, ("a", "b"), pending)
    assert report.violations == [] and "tolerated: being moved" in report.tolerated[0]
    (pkg / "a.py").write_text("")
    assert cl.check(pkg, ("a", "b"), pending).violations == [
        "PENDING lists pkg.a -> pkg.b, which no longer occurs: remove the entry"
    ]


def test_the_command_line_fails_with_the_message(tmp_path: Path) -> None:
    pkg = _package(tmp_path, {"errors.py": "from pkg.cli import main\n", "cli.py": ""})
    out = subprocess.run(
        [sys.executable, str(ROOT / "tools" / "check_layers.py"), str(pkg)],
        capture_output=True,
        text=True,
    )
    assert out.returncode == 1
    assert "pkg.errors imports pkg.cli: layer 'errors'" in out.stderr
    assert "violation(s) of the layer contract" in out.stderr


@pytest.mark.parametrize("source", ["from ... import x\n", "from .... import x\n"])
def test_a_relative_import_beyond_the_package_is_an_error(tmp_path: Path, source: str) -> None:
    pkg = _package(tmp_path, {"a.py": source})
    with pytest.raises(SyntaxError, match="relative import beyond pkg"):
        cl.check(pkg, ("a",))
