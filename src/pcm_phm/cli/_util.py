"""Helpers shared by the CLI modules: one set of conventions for every sub-command.

- every parser shows its defaults and choices and ends with an example (:func:`add_command`);
- ``--out`` is the main output (its kind said in the help), ``--plot`` a PNG figure,
  ``--json FILE|-`` JSON to a file or, with ``-``, to stdout (the human lines then go to stderr);
- an existing output is refused without ``--overwrite`` (:func:`check_new`);
- errors name the flag as typed: the library raises :class:`~pcm_phm.errors.InputError` with its
  parameter's name and :func:`pcm_phm.cli.main` translates it with the parser's flags.

Atomic writes: :mod:`pcm_phm.io`.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path
from typing import Any, TextIO

from pcm_phm.errors import InputError


class HelpFormatter(argparse.RawDescriptionHelpFormatter):
    """Keeps the description's and epilog's line breaks; adds ``(default: X)`` to every option
    with a default worth showing (not None, not False) unless its help already names one."""

    def _get_help_string(self, action: argparse.Action) -> str:
        text = action.help or ""
        default = action.default
        if (
            default is None
            or default is False
            or default is argparse.SUPPRESS
            or "default" in text
            or action.option_strings == []
        ):
            return text
        return f"{text} (default: %(default)s)"


def add_command(
    subparsers: Any, name: str, help: str, example: str, description: str | None = None
) -> argparse.ArgumentParser:
    """A sub-command parser with :class:`HelpFormatter` and an ``example:`` epilog."""
    examples = "\n".join(f"  {line}" for line in example.strip().splitlines())
    parser: argparse.ArgumentParser = subparsers.add_parser(
        name,
        help=help,
        description=description or help[0].upper() + help[1:] + ".",
        epilog=f"example:\n{examples}",
        formatter_class=HelpFormatter,
    )
    return parser


def add_command_group(
    subparsers: Any, name: str, help: str, example: str, description: str | None = None
) -> Any:
    """A command with sub-commands (:func:`add_command`; bare, it prints its help): returns its
    subparsers (``dest`` ``NAME_command``), to :func:`add_command` the sub-commands to."""
    parser = add_command(subparsers, name, help, example, description)
    sub = parser.add_subparsers(dest=f"{name}_command", metavar="SUBCOMMAND")
    parser.set_defaults(func=print_help(parser))
    return sub


def print_help(parser: argparse.ArgumentParser) -> Any:
    """A ``func`` that prints ``parser``'s help and returns 0 (a bare command or group)."""

    def run(args: argparse.Namespace) -> int:
        parser.print_help()
        return 0

    return run


def add_json(parser: argparse.ArgumentParser, what: str, optional_value: bool = False) -> None:
    """``--json FILE|-``: ``what`` as JSON to FILE, or to stdout with ``-``."""
    kwargs: dict[str, Any] = {"nargs": "?", "const": "-"} if optional_value else {}
    parser.add_argument(
        "--json", metavar="FILE|-", help=f"write {what} as JSON to FILE ('-' = stdout)", **kwargs
    )


def add_overwrite(parser: argparse.ArgumentParser, what: str = "existing output files") -> None:
    parser.add_argument("--overwrite", action="store_true", help=f"replace {what}")


def add_databases(parser: argparse.ArgumentParser) -> None:
    """``--fs-db DIR`` and ``--test-db DIR``: the two simulation databases, both required."""
    parser.add_argument("--fs-db", required=True, metavar="DIR", help="feature-selection database")
    parser.add_argument("--test-db", required=True, metavar="DIR", help="testing database")


def add_workers(parser: argparse.ArgumentParser, workers_help: str, scheduler_help: str) -> None:
    """``--workers N`` (local processes, an integer >= 1) or ``--scheduler ADDRESS`` (a Dask
    cluster), one or the other; both default to None."""
    where = parser.add_mutually_exclusive_group()
    where.add_argument(
        "--workers", type=int_at_least(1), default=None, metavar="N", help=workers_help
    )
    where.add_argument("--scheduler", default=None, metavar="ADDRESS", help=scheduler_help)


def human(args: argparse.Namespace) -> TextIO:
    """Where the human-readable lines go: stderr when ``--json -`` owns stdout."""
    return sys.stderr if getattr(args, "json", None) == "-" else sys.stdout


def write_json(dest: str, payload: Any) -> None:
    """Strict JSON (NaN -> null) to ``dest``, atomically, or to stdout when ``dest`` is ``-``."""
    # lazy: pcm_phm.io imports numpy; `import pcm_phm.cli` does not
    from pcm_phm.io import json_safe, write_json_atomic

    if dest == "-":
        print(json.dumps(json_safe(payload), indent=2, allow_nan=False))
    else:
        write_json_atomic(dest, payload)


def write_json_and_plot(args: argparse.Namespace, payload: Any, plot: Any) -> None:
    """A command's last outputs: ``payload`` to ``--json`` (:func:`write_json`), then the figure
    ``plot(path)`` draws to ``--plot``, each only when asked for."""
    if args.json:
        write_json(args.json, payload)
    if args.plot:
        plot(args.plot)


def seed_arg(text: str) -> int:
    """argparse type of every ``--seed``: an integer >= 0 (numpy's SeedSequence range)."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not an integer: {text!r}") from None
    if value < 0:
        raise argparse.ArgumentTypeError(f"{value} is negative: a seed is an integer >= 0")
    return value


def int_at_least(minimum: int) -> Any:
    """argparse type: an integer >= ``minimum``."""

    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not an integer") from None
        if value < minimum:
            raise argparse.ArgumentTypeError(f"{value} is not >= {minimum}")
        return value

    parse.__name__ = f"integer >= {minimum}"
    return parse


def add_setting(parser: argparse.ArgumentParser, f: Any) -> tuple[str, bool]:
    """The flag of the :class:`~pcm_phm.pipeline.PipelineConfig` field ``f`` (its metadata:
    flag, help, choices, registered names, minimum; :mod:`pcm_phm.pipeline.config`), with the
    field's default; returns (the argparse dest, whether the flag turns the setting off)."""
    meta = f.metadata
    flag = str(meta["flag"])
    text = str(meta["help"])
    if flag.startswith("--no-"):
        parser.add_argument(flag, action="store_true", help=f"turn off (default on): {text}")
        return flag[2:].replace("-", "_"), True
    kwargs: dict[str, Any] = {"default": f.default}
    if meta.get("choices"):
        kwargs["choices"] = list(meta["choices"])
    if meta.get("names") is not None:
        text += f" (registered: {', '.join(meta['names']())})"
    if meta.get("minimum") is not None:
        # every --seed reads as a seed (its own message); other integers by their least value
        kwargs["type"] = seed_arg if f.name == "seed" else int_at_least(int(meta["minimum"]))
        kwargs["metavar"] = "N"
    if meta.get("unit"):
        text += f" [{meta['unit']}]"
    parser.add_argument(flag, help=text, **kwargs)
    return flag[2:].replace("-", "_"), False


def setting_values(args: argparse.Namespace, dests: dict[str, tuple[str, bool]]) -> dict[str, Any]:
    """Field name -> the value parsed by the flags :func:`add_setting` added (``dests``)."""
    return {name: (not getattr(args, d)) if off else getattr(args, d) for name, (d, off) in
            dests.items()}  # fmt: skip


def output_path(field: str, value: str, suffixes: tuple[str, ...], overwrite: bool = False) -> Path:
    """Check an output file path before any work: allowed suffix, existing writable folder, and
    no existing file unless ``overwrite``."""
    p = Path(value)
    if p.suffix.lower() not in suffixes:
        raise InputError(field, value, f"a file name ending in {' or '.join(suffixes)}")
    folder = p.parent if str(p.parent) not in ("",) else Path(".")
    if not folder.is_dir():
        raise InputError(field, value, "a path whose folder exists")
    if not os.access(folder, os.W_OK | os.X_OK):
        raise InputError(field, value, "a path in a writable folder")
    check_new(field, value, overwrite)
    return p


def check_new(field: str, value: str | None, overwrite: bool) -> None:
    """:class:`InputError` if the output ``value`` exists and ``overwrite`` is off (``-`` and
    None are never files)."""
    if value is None or value == "-" or overwrite:
        return
    if os.path.exists(value):
        raise InputError(field, value, "a path that does not exist yet (--overwrite replaces it)")
