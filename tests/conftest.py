"""Fixtures shared by several test modules."""

from __future__ import annotations

from pathlib import Path

import pytest

from pcm_phm.cli import main

# tests/plugins/ holds plug-in modules that register toys when imported (tests/test_plugins.py
# imports them, and removes them after): the doctest collection must not import them
collect_ignore = ["plugins"]


@pytest.fixture(scope="session")
def quick_study(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A quick study folder (``pcm-phm study --quick``, about 30 s), built once per session:
    tests/test_study.py checks it, tests/test_maintenance_cli.py reads its fleets."""
    out = tmp_path_factory.mktemp("study") / "out"
    assert main(["study", "--quick", "--out", str(out), "--quiet", "--workers", "2"]) == 0
    return out
