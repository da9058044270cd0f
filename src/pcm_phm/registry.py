"""Named registries and plug-ins: how a detector, a feature, a degradation model or a sensor
joins the chain from outside the package.

:class:`Registry` is the one mapping type of every registry (``pcm_phm.detection.DETECTORS``,
``pcm_phm.features.FEATURES``, ``pcm_phm.pcm.MODELS``, ``pcm_phm.physics.SENSORS``): a name →
entry mapping whose :meth:`~Registry.resolve` raises :class:`~pcm_phm.errors.InputError` naming
the parameter, the allowed names and a near miss ("did you mean"), so the API, the CLI and the
study's configuration check a name the same way. Each registry lives in the layer that owns its
concept and has its own ``register_*`` function.

A plug-in is a module that registers its pieces when imported. The Python API sees whatever the
process registered; a fresh process (``pcm-phm ...``, the study's processes) imports plug-ins by
name with :func:`load_plugins`: the ``--plugin MODULE`` option of ``pcm-phm``, the environment
variable :data:`PLUGINS_ENV` (comma-separated module names), the study's ``[study] plugins`` and
the entry points of group :data:`PLUGINS_GROUP` of installed distributions (as pytest and
ProgPy find theirs).
"""

from __future__ import annotations

import difflib
import importlib
import os
import types
from collections.abc import Callable, Iterable, Iterator, Mapping, MutableMapping
from typing import Any, TypeVar

from pcm_phm.errors import InputError

T = TypeVar("T")

PLUGINS_ENV = "PCM_PHM_PLUGINS"
"""Environment variable: comma-separated modules :func:`load_plugins` imports."""
PLUGINS_GROUP = "pcm_phm.plugins"
"""Entry-point group of installed plug-ins: each entry a module, or a function without arguments
that registers the plug-in's pieces."""


def suggest(value: Any, names: Iterable[str]) -> str:
    """`` (did you mean 'x'?)`` when ``value`` is close to one of ``names``, else ``""``.

    >>> suggest("cusm", ["cusum", "ks"])
    " (did you mean 'cusum'?)"
    """
    if not isinstance(value, str):
        return ""
    close = difflib.get_close_matches(value, list(names), n=1, cutoff=0.6)
    return f" (did you mean {close[0]!r}?)" if close and close[0] != value else ""


class Registry(MutableMapping[str, T]):
    """Entries of one kind by name, in registration order.

    Parameters
    ----------
    field : str
        The parameter a name is given as (``"detector"``, ``"feature"``, ``"model"``,
        ``"sensor"``): the :class:`~pcm_phm.errors.InputError` of an unknown name names it.
    what : str
        What an entry is, for ``repr``.

    Examples
    --------
    >>> colours = Registry("colour", "colours")
    >>> colours.register("red", 1)
    1
    >>> colours.resolve("rde")
    Traceback (most recent call last):
    pcm_phm.errors.InputError: colour='rde' is not valid: one of ['red'] (did you mean 'red'?)
    """

    def __init__(self, field: str, what: str) -> None:
        self.field = field
        self.what = what
        self._entries: dict[str, T] = {}

    def __getitem__(self, name: str) -> T:
        return self._entries[name]

    def __setitem__(self, name: str, entry: T) -> None:
        if not isinstance(name, str) or not name:
            raise InputError(self.field, name, f"a non-empty name for one of the {self.what}")
        self._entries[name] = entry

    def __delitem__(self, name: str) -> None:
        del self._entries[name]

    def __iter__(self) -> Iterator[str]:
        return iter(self._entries)

    def __len__(self) -> int:
        return len(self._entries)

    def __contains__(self, name: object) -> bool:
        return isinstance(name, str) and name in self._entries

    def __repr__(self) -> str:
        return f"<{self.what} registry: {', '.join(self._entries)}>"

    def register(self, name: str, entry: T) -> T:
        """Add ``entry`` as ``name`` (replacing an entry of that name) and return it."""
        self[name] = entry
        return entry

    def resolve(self, name: Any, field: str | None = None) -> T:
        """The entry ``name``; :class:`~pcm_phm.errors.InputError` (the registry's ``field``, or
        ``field``) for an unknown name, listing the names and a near miss."""
        if name not in self:
            names = sorted(self._entries)
            raise InputError(field or self.field, name, f"one of {names}{suggest(name, names)}")
        return self._entries[name]


K = TypeVar("K")
V = TypeVar("V")


class RegistryView(Mapping[K, V]):
    """A read-only mapping computed from registries at each access (e.g. feature → its sensors):
    it sees entries registered after it was made, where a dict built at import would not.

    >>> colours = Registry("colour", "colours")
    >>> lengths = RegistryView(lambda: {k: len(k) for k in colours})
    >>> _ = colours.register("red", 1)
    >>> dict(lengths)
    {'red': 3}
    """

    def __init__(self, compute: Callable[[], Mapping[K, V]]) -> None:
        self._compute = compute

    def __getitem__(self, key: K) -> V:
        return self._compute()[key]

    def __iter__(self) -> Iterator[K]:
        return iter(self._compute())

    def __len__(self) -> int:
        return len(self._compute())

    def __repr__(self) -> str:
        return repr(dict(self._compute()))


_LOADED: dict[str, Any] = {}


def _import(name: str, field: str) -> Any:
    try:
        return importlib.import_module(name)
    except ImportError as exc:
        raise InputError(
            field, name, f"an importable module that registers pcm-phm plug-ins ({exc})"
        ) from None


def plugin_modules(environ: Mapping[str, str] | None = None) -> list[str]:
    """The module names of :data:`PLUGINS_ENV` (comma-separated; blanks ignored)."""
    env = os.environ if environ is None else environ
    return [m.strip() for m in env.get(PLUGINS_ENV, "").split(",") if m.strip()]


def load_plugins(
    modules: Iterable[str] = (),
    *,
    environment: bool = True,
    entry_points: bool = True,
    field: str = "plugins",
) -> list[str]:
    """Import the plug-ins ``modules``, those of :data:`PLUGINS_ENV` (``environment``) and the
    entry points of :data:`PLUGINS_GROUP` (``entry_points``); each once per process. Returns the
    names loaded by this call. An unimportable module is an
    :class:`~pcm_phm.errors.InputError` naming ``field`` and the module."""
    names = [*modules, *(plugin_modules() if environment else [])]
    done: list[str] = []
    for name in names:
        if not isinstance(name, str) or not name.strip():
            raise InputError(field, name, "the name of a module to import")
        if name not in _LOADED:
            _LOADED[name] = _import(name, field)
            done.append(name)
    if entry_points:
        # lazy: importlib.metadata (about 10 ms), only when plug-ins are looked for
        from importlib.metadata import entry_points as find

        for ep in find(group=PLUGINS_GROUP):
            key = f"{PLUGINS_GROUP}:{ep.name}"
            if key in _LOADED:
                continue
            obj = ep.load()
            if callable(obj) and not isinstance(obj, types.ModuleType):
                obj()
            _LOADED[key] = obj
            done.append(key)
    return done
