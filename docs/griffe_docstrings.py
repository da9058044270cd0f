"""Griffe extension of the docs build (``mkdocs.yml``): pcm-phm's docstrings as Markdown.

Two things the source text alone does not give mkdocstrings:

* docstrings completed at import time: :mod:`pcm_phm.api.databases` writes the options both
  database builders share once (``_BUILD_OPTIONS``) and a decorator puts them in place of the
  ``{build_options}`` line of each builder's docstring, :mod:`pcm_phm.pipeline.config` the
  chain's settings in place of ``{settings}`` (``PipelineConfig``, ``pcm_phm.api.prognose``); a
  function's or class's docstring with such a placeholder line is replaced by the one Python has
  at run time (what ``help()`` shows);
* Sphinx roles (``:func:`~pcm_phm.api.simulate```, ``:class:`Monitor```), which the docstrings
  use for ``help()`` readers and Sphinx alike, become Markdown code spans (``simulate``,
  ``Monitor``; a ``~`` keeps the last name, as Sphinx shows it).
"""

from __future__ import annotations

import importlib
import inspect
import re
from typing import Any

import sys
from pathlib import Path

from griffe import Class, Extension, Function, Object

# The runtime docstrings are this checkout's (src/ first), not those of an installed pcm-phm.
SRC = str(Path(__file__).resolve().parents[1] / "src")
if SRC not in sys.path:
    sys.path.insert(0, SRC)

PLACEHOLDER = re.compile(r"^\s*\{[a-z_]+\}\s*$", re.MULTILINE)
ROLE = re.compile(r":(?:py:)?(?:func|class|meth|attr|mod|data|exc|obj|const):`(~?)([^`]+)`")


def _role(match: re.Match[str]) -> str:
    tilde, target = match.groups()
    if "<" in target and target.endswith(">"):  # :func:`title <target>`
        return f"`{target.split('<', 1)[0].strip()}`"
    return f"`{target.rsplit('.', 1)[-1] if tilde else target.lstrip('.')}`"


class PcmPhmDocstrings(Extension):
    """Runtime docstrings for placeholder lines; Sphinx roles as code spans."""

    def on_instance(self, *, obj: Object, **kwargs: Any) -> None:
        doc = obj.docstring
        if doc is None:
            return
        text = doc.value
        if isinstance(obj, Function | Class) and PLACEHOLDER.search(text):
            runtime = getattr(importlib.import_module(obj.module.path), obj.name).__doc__
            if runtime and not PLACEHOLDER.search(runtime):
                text = inspect.cleandoc(runtime)
        doc.value = ROLE.sub(_role, text)
