"""``pcm-phm database``: build the two simulation databases, or summarise one.

- ``pcm-phm database feature-selection --out DIR [--levels 21] [--per-level 200] [--hazard-levels 4] [--seed S]``
- ``pcm-phm database testing --out DIR [--histories 50] [--healthy-histories N] [--seed S]``
- ``pcm-phm database info DIR [--json [FILE|-]]`` (``--json`` alone: stdout)

Both builds take ``--workers N`` (local processes, default every CPU) or ``--scheduler
tcp://host:port`` (a Dask cluster), ``--overwrite``, ``--quiet``, ``--config FILE`` (a TOML
table handed to the plan) and ``--chunk-size N``. A build resumes where an interrupted one
stopped; rerunning a complete one does nothing. The builds are
:func:`pcm_phm.api.build_feature_selection_database` and
:func:`pcm_phm.api.build_testing_database`.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

from pcm_phm.api import build_feature_selection_database, build_testing_database, database_info
from pcm_phm.cli._util import (
    add_command,
    add_command_group,
    add_json,
    add_overwrite,
    add_workers,
    check_new,
    int_at_least,
    seed_arg,
    write_json,
)

_positive_int = int_at_least(1)
_non_negative_int = int_at_least(0)


def _add_build_options(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--out", required=True, metavar="DIR", help="database folder")
    parser.add_argument("--seed", type=seed_arg, default=0, help="master seed")
    add_workers(
        parser,
        "local worker processes (default: every CPU; 1 = in-process)",
        "Dask scheduler address (tcp://host:port) to run the build on a cluster",
    )
    parser.add_argument(
        "--overwrite", action="store_true", help="replace a database of another config in DIR"
    )
    parser.add_argument("--quiet", action="store_true", help="no progress bar")
    parser.add_argument(
        "--config", default=None, metavar="FILE", help="TOML file of configuration overrides"
    )
    parser.add_argument(
        "--chunk-size", type=_positive_int, default=None, metavar="N",
        help="tasks per Parquet chunk (default: about 100 chunks)",
    )  # fmt: skip
    parser.set_defaults(field_flags={"out_dir": "--out"})


def register(subparsers: Any) -> None:
    """Add ``database`` and its sub-commands to the ``pcm-phm`` parser."""
    sub = add_command_group(
        subparsers, "database", "build the simulation databases or summarise one",
        "pcm-phm database feature-selection --out fs-db --levels 5 --per-level 12\n"
        "pcm-phm database testing --out test-db --histories 4 --healthy-histories 2\n"
        "pcm-phm database info fs-db",
        description="Build the simulation databases (resumable: rerun an interrupted build to "
        "continue it; local pool or Dask), or summarise one.",
    )  # fmt: skip

    fs = add_command(
        sub, "feature-selection", "occlusion levels x simulations per level",
        "pcm-phm database feature-selection --out fs-db --levels 5 --per-level 12 --workers 2",
    )  # fmt: skip
    fs.add_argument("--levels", type=int_at_least(2), default=21, help="occlusion levels")
    fs.add_argument("--per-level", type=_positive_int, default=200, help="simulations per level")
    fs.add_argument(
        "--hazard-levels", type=int_at_least(0), default=None, metavar="N",
        help="extra levels evenly across the hazard band (default: the config's, else 4)",
    )  # fmt: skip
    _add_build_options(fs)
    fs.set_defaults(func=run_feature_selection)

    test = add_command(
        sub, "testing", "run-to-failure histories (and healthy ones)",
        "pcm-phm database testing --out test-db --histories 4 --healthy-histories 2",
    )  # fmt: skip
    test.add_argument(
        "--histories", type=_non_negative_int, default=50, help="run-to-failure histories"
    )
    test.add_argument(
        "--healthy-histories", type=_non_negative_int, default=25, metavar="N",
        help="histories without debris growth",
    )  # fmt: skip
    test.add_argument(
        "--usage", choices=("conditions", "missions"), default=None,
        help="'missions': units fly their missions, wear from the simulated phases, snapshots "
        "at the ground run and in flight (default: the config's, else 'conditions')",
    )  # fmt: skip
    _add_build_options(test)
    test.set_defaults(func=run_testing)

    info = add_command(
        sub, "info", "summary of a database folder", "pcm-phm database info fs-db --json -"
    )
    info.add_argument("dir", metavar="DIR", help="database folder")
    add_json(info, "the whole summary", optional_value=True)
    add_overwrite(info, "an existing --json FILE")
    info.set_defaults(func=run_info, field_flags={"path": "DIR"})


def _build(args: argparse.Namespace, builder: Any, **plan: Any) -> int:
    # lazy: the executors (pandas; about 0.5 s) only when a build runs, not at the CLI's start-up
    from pcm_phm.campaigns.executors import BuildError, TaskError

    try:
        report = builder(
            args.out,
            **plan,
            seed=args.seed,
            config=args.config,
            workers=args.workers,
            scheduler=args.scheduler,
            overwrite=args.overwrite,
            quiet=args.quiet,
            chunk_size=args.chunk_size,
        )
    except (BuildError, TaskError) as exc:
        print(f"pcm-phm database: error: {exc}", file=sys.stderr)
        return 1
    if not report.already_complete or args.quiet:
        print(report.summary())
    return 0


def run_feature_selection(args: argparse.Namespace) -> int:
    """Build the feature-selection database."""
    return _build(
        args, build_feature_selection_database, levels=args.levels, per_level=args.per_level,
        hazard_levels=args.hazard_levels,
    )  # fmt: skip


def run_testing(args: argparse.Namespace) -> int:
    """Build the testing database."""
    return _build(
        args,
        build_testing_database,
        histories=args.histories,
        healthy_histories=args.healthy_histories,
        usage=args.usage,
    )


def size_text(n_bytes: int) -> str:
    value = float(n_bytes)
    for unit in ("B", "kB", "MB", "GB"):
        if value < 1000 or unit == "GB":
            return f"{value:.0f} {unit}" if unit == "B" else f"{value:.1f} {unit}"
        value /= 1000
    return f"{value:.1f} GB"  # pragma: no cover


def run_info(args: argparse.Namespace) -> int:
    """Print the summary of a database folder."""
    check_new("--json", args.json, args.overwrite)
    info = database_info(args.dir)
    if args.json:
        write_json(args.json, json.loads(json.dumps(info, default=str)))
        return 0
    engine_keys = {
        "format", "kind", "config", "config_hash", "seed", "package_version", "created",
        "updated", "complete", "n_records", "n_tasks", "chunk_size", "n_chunks", "chunks_done",
        "path", "chunk_files", "size_bytes", "columns", "builds",
    }  # fmt: skip
    state = "complete" if info["complete"] else "INCOMPLETE (run the build again to resume)"
    rows: list[tuple[str, str]] = [
        ("database", str(Path(info["path"]))),
        ("kind", str(info["kind"])),
        ("state", state),
        ("records", str(info["n_records"])),
        (
            "tasks",
            f"{info['n_tasks']} in {info['n_chunks']} chunks of {info['chunk_size']} "
            f"({len(info['chunks_done'])} done, {info['chunk_files']} files, "
            f"{size_text(info['size_bytes'])})",
        ),
        ("seed", str(info["seed"])),
        ("config hash", str(info["config_hash"])),
        ("package", f"pcm-phm {info['package_version']}"),
        ("created", f"{info['created']}  updated {info['updated']}"),
    ]
    for build in info.get("builds", [])[-3:]:
        rows.append(
            (
                "build",
                f"{build['finished']}: {build['chunks_written']} chunks, "
                f"{build['records_written']} records in {build['seconds']:.1f} s "
                f"({build['executor']})",
            )
        )
    for key, value in info.items():
        if key not in engine_keys:
            rows.append((key, json.dumps(value, default=str)))
    rows.append(("columns", ", ".join(info["columns"]) if info["columns"] else "(none yet)"))
    width = max(len(label) for label, _ in rows) + 1
    lines = [f"{label:<{width}} {value}" for label, value in rows]
    print("\n".join(lines))
    return 0
