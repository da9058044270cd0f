"""The layer contract of pcm_phm, checked on the import graph (``make lint`` runs it).

``LAYERS`` lists the second-level packages and top modules of ``pcm_phm`` from the bottom up; it
is the one place the order is declared (docs/architecture.md shows the same order). A module may
import its own layer and any layer below it, never one above: a downstream stage imports an
upstream one, never the reverse. The root ``pcm_phm/__init__.py`` is the top (it lazily exposes
the API), so no module of the package imports ``pcm_phm`` itself; ``pcm_phm._version`` holds the
version for the layers below.

Every module is parsed with :mod:`ast`; every import counts, at module level, inside functions or
under ``if TYPE_CHECKING:``, relative or absolute. ``from pcm_phm.x import y`` is an import of the
submodule ``pcm_phm.x.y`` when that exists, else of ``pcm_phm.x``. A module whose layer is not in
``LAYERS`` (a new package) is an error too, so the contract cannot fall behind the code.

Usage: ``python tools/check_layers.py [PACKAGE_DIR]`` (default ``src/pcm_phm``); exit 1 and one
line per offending import when the contract is broken.
"""

from __future__ import annotations

import ast
import sys
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

# Bottom to top. `pcm_phm` (the root __init__) is implicitly above every layer.
LAYERS: tuple[str, ...] = (
    "_version",  # the package version (the root and every layer read it here)
    "errors",  # InputError
    "reprs",  # short representations of result objects
    "registry",  # named registries (detectors, features, models, sensors) and plug-in loading
    "io",  # atomic writes
    "parallel",  # process pools
    "physics",  # fluid and component laws, network, integrator
    "scenarios",  # operating conditions, uncertainty, debris, missions
    "simulation",  # simulate(): physics + a condition + sensors
    "campaigns",  # databases
    "features",  # feature definitions, FeatureModel, ranking
    "detection",  # baseline, detectors
    "prognosis",  # generic prognosis (knows nothing of the PCM)
    "evaluation",  # scores only (of RUL distributions)
    "pcm",  # the PCM side of the prognosis
    "pipeline",  # measurement model -> detection -> prognosis
    "studies",  # the chain under changed inputs: fault study, sensor study
    "maintenance",  # decisions
    "records",  # recorded data, online Monitor, PHME20
    "station",  # the fleet ground station: store, ingest, update, plan, dashboard
    "report",  # figures, HTML report
    "study",  # the whole chain
    "api",  # the public Python API
    "cli",  # the command line over the API
)

# Imports the contract tolerates until the file holding them changes hands: (importer, imported)
# -> why. Each one is still printed as a note; one that no longer occurs is an error, so this
# list can only shrink.
PENDING: dict[tuple[str, str], str] = {}


@dataclass(frozen=True)
class Import:
    """One import statement of one module: ``importer`` imports ``imported`` at ``path:line``."""

    importer: str
    imported: str
    path: Path
    line: int


@dataclass
class Report:
    """What :func:`check` found: ``violations`` (one message each, naming the modules and their
    layers; the contract holds when there is none) and the ``tolerated`` pending imports."""

    violations: list[str]
    tolerated: list[str]


def module_names(package_dir: Path) -> dict[str, Path]:
    """Dotted module name -> file, for every ``.py`` file of the package rooted at ``package_dir``."""
    root = package_dir.name
    names: dict[str, Path] = {}
    for path in sorted(package_dir.rglob("*.py")):
        parts = [root, *path.relative_to(package_dir).with_suffix("").parts]
        if parts[-1] == "__init__":
            parts = parts[:-1]
        names[".".join(parts)] = path
    return names


def _resolve(name: str, modules: dict[str, Path]) -> str:
    """The longest prefix of ``name`` that is a module of the package (else ``name``)."""
    parts = name.split(".")
    for k in range(len(parts), 0, -1):
        candidate = ".".join(parts[:k])
        if candidate in modules:
            return candidate
    return name


def imports_of(module: str, path: Path, modules: dict[str, Path]) -> Iterator[Import]:
    """Every import of ``module`` (anywhere in the file) of a module of the same package."""
    root = module.split(".")[0]
    is_package = path.name == "__init__.py"
    tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            targets = [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = module.split(".") if is_package else module.split(".")[:-1]
                up = node.level - 1
                if up > len(base) - 1:
                    raise SyntaxError(f"{path}:{node.lineno}: relative import beyond {root}")
                base = base[: len(base) - up]
                stem = ".".join([*base, node.module] if node.module else base)
            else:
                stem = node.module or ""
            # `from a import b`: the submodule a.b when there is one, else the module a
            targets = [f"{stem}.{alias.name}" for alias in node.names] or [stem]
        else:
            continue
        for target in targets:
            if target == root or target.startswith(root + "."):
                yield Import(module, _resolve(target, modules), path, node.lineno)


def layer_of(module: str) -> str:
    """The layer of a dotted module name: its second component, or the root package itself."""
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else parts[0]


def imports(package_dir: Path) -> list[Import]:
    """Every import between modules of the package at ``package_dir`` (one per statement and
    imported module)."""
    modules = module_names(package_dir)
    found = {imp for module, path in modules.items() for imp in imports_of(module, path, modules)}
    return sorted(found, key=lambda i: (i.importer, i.line, i.imported))


def check(
    package_dir: Path,
    layers: Sequence[str] = LAYERS,
    pending: Mapping[tuple[str, str], str] | None = None,
) -> Report:
    """The violations of the layer contract ``layers`` (bottom first) in ``package_dir``; the
    imports of ``pending`` are tolerated (and reported as such)."""
    package_dir = Path(package_dir)
    pending = {} if pending is None else dict(pending)
    root = package_dir.name
    rank = {name: k for k, name in enumerate(layers)}
    rank[root] = len(layers)  # the root __init__ is the top
    report = Report([], [])
    present = {layer_of(m) for m in module_names(package_dir)}
    for layer in sorted(present - set(rank)):
        report.violations.append(
            f"{root}.{layer} is in no layer: add it to the layer contract (LAYERS in "
            f"tools/check_layers.py) above what it imports and below what imports it"
        )
    for layer in layers:
        if layer not in present:
            report.violations.append(f"layer {layer!r} of the contract has no module in {root}")
    edges: dict[tuple[str, str], Import] = {}
    used: set[tuple[str, str]] = set()
    for imp in imports(package_dir):
        a, b = layer_of(imp.importer), layer_of(imp.imported)
        if a == b or a not in rank or b not in rank:
            continue
        if (imp.importer, imp.imported) in pending:
            used.add((imp.importer, imp.imported))
            report.tolerated.append(
                f"{_where(imp)}: {imp.importer} imports {imp.imported} (tolerated: "
                f"{pending[imp.importer, imp.imported]})"
            )
            continue
        edges.setdefault((a, b), imp)
        if rank[b] > rank[a]:
            report.violations.append(
                f"{_where(imp)}: {imp.importer} imports {imp.imported}: layer {a!r} "
                f"(#{rank[a]}) must not import {b!r} (#{rank[b]}), a higher layer"
            )
    for (a, b), imp in sorted(edges.items()):
        back = edges.get((b, a))
        if back is not None and a < b:
            report.violations.append(
                f"import cycle between layers {a!r} and {b!r}: {imp.importer} imports "
                f"{imp.imported} ({_where(imp)}) and {back.importer} imports {back.imported} "
                f"({_where(back)})"
            )
    for importer, imported in sorted(set(pending) - used):
        report.violations.append(
            f"PENDING lists {importer} -> {imported}, which no longer occurs: remove the entry"
        )
    return report


def _where(imp: Import) -> str:
    try:
        shown = imp.path.relative_to(Path.cwd())
    except ValueError:
        shown = imp.path
    return f"{shown}:{imp.line}"


def main(argv: Sequence[str] | None = None) -> int:
    args = sys.argv[1:] if argv is None else list(argv)
    package_dir = Path(args[0]) if args else Path(__file__).resolve().parents[1] / "src" / "pcm_phm"
    report = check(package_dir, LAYERS, PENDING)
    for line in report.tolerated:
        print(f"note: {line}", file=sys.stderr)
    for line in report.violations:
        print(line, file=sys.stderr)
    order = " < ".join([*LAYERS, package_dir.name])
    if report.violations:
        print(
            f"check_layers: {len(report.violations)} violation(s) of the layer contract "
            f"(tools/check_layers.py LAYERS, bottom to top: {order})",
            file=sys.stderr,
        )
        return 1
    print(f"check_layers: {package_dir.name} keeps its layers ({order})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
