"""The pcm-phm command line: a thin layer over the Python API (pcm_phm.api).

Each sub-command lives in its own module of this package and exposes
``register(subparsers)``, which adds its parser and sets ``func`` (``args -> int``).
Conventions (``pcm_phm.cli._util``): every ``--help`` shows defaults and ends with an
example; ``--out`` is the main output, ``--plot`` a figure, ``--json FILE|-``; existing
outputs are refused without ``--overwrite``. Bare ``pcm-phm`` (or ``pcm-phm database``)
prints the help and exits 0. User mistakes (:class:`pcm_phm.errors.InputError`) print one
line naming the flag as typed, with a "did you mean" for a near miss, and exit with code 2.
"""

from __future__ import annotations

import argparse
import difflib
import importlib
import os
import re
import sys
import warnings
from collections.abc import Sequence
from typing import Any, NoReturn

from pcm_phm._version import __version__
from pcm_phm.cli._util import HelpFormatter, print_help
from pcm_phm.errors import InputError
from pcm_phm.registry import PLUGINS_ENV, load_plugins

# Sub-command modules, in the order they appear in ``--help``.
COMMAND_MODULES = (
    "simulate",
    "mission",
    "filter_curve",
    "database",
    "features",
    "detect",
    "prognose",
    "assess",
    "validate",
    "maintenance",
    "faults",
    "study",
    "fleet",
)

EXAMPLE = f"""\
examples:
  pcm-phm simulate --occlusion 0.4 --condition hover --out snap.parquet --plot snap.png
  pcm-phm study --quick --out quick-study
  pcm-phm --plugin my_detectors detect --detector my_rule ...
  pcm-phm COMMAND --help

plug-ins (modules that register detectors, features, degradation models, sensors): --plugin
MODULE, the environment variable {PLUGINS_ENV} (comma-separated) and the entry points of
group pcm_phm.plugins of installed packages.
"""

_INVALID_CHOICE = re.compile(r"invalid choice: '([^']*)' \(choose from (.*)\)")


def did_you_mean(value: Any, allowed: str) -> str:
    """`` (did you mean 'x'?)`` when ``value`` is close to a quoted name of ``allowed``.

    >>> did_you_mean("hoover", "one of ['cruise', 'hover']")
    " (did you mean 'hover'?)"
    >>> did_you_mean("xyz", "one of ['cruise', 'hover']")
    ''
    """
    if not isinstance(value, str):
        return ""
    names = re.findall(r"'([^']+)'", allowed)
    close = difflib.get_close_matches(value, names, n=1, cutoff=0.6)
    return f" (did you mean {close[0]!r}?)" if close and close[0] != value else ""


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> NoReturn:  # argparse's own usage errors: exit 2, no traceback
        m = _INVALID_CHOICE.search(message)
        if m:
            message += did_you_mean(m.group(1), m.group(2))
        self.print_usage(sys.stderr)
        self.exit(2, f"{self.prog}: error: {message}\n")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="pcm-phm",
        description=__doc__.splitlines()[0] if __doc__ else None,
        epilog=EXAMPLE,
        formatter_class=HelpFormatter,
    )
    parser.add_argument("--version", action="version", version=f"pcm-phm {__version__}")
    parser.add_argument(
        "--plugin", action="append", metavar="MODULE",
        help="import MODULE first: its detectors, features, models and sensors join the "
        "registries (repeatable)",
    )  # fmt: skip
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    parser.set_defaults(func=print_help(parser))
    for name in COMMAND_MODULES:
        try:
            module = importlib.import_module(f"pcm_phm.cli.{name}")
        except ModuleNotFoundError as exc:  # a stage not built yet
            if exc.name == f"pcm_phm.cli.{name}":
                continue
            raise
        module.register(sub)
    return parser


def _leaf_parser(parser: argparse.ArgumentParser, args: argparse.Namespace) -> Any:
    """The (sub-)sub-command parser that parsed ``args``."""
    current = parser
    for dest in ("command", "database_command", "features_command", "fleet_command"):
        choice = getattr(args, dest, None)
        if choice is None:
            continue
        for action in current._actions:
            if isinstance(action, argparse._SubParsersAction) and choice in action.choices:
                current = action.choices[choice]
                break
    return current


def flag_names(parser: argparse.ArgumentParser, args: argparse.Namespace) -> dict[str, str]:
    """Parameter name -> the flag (``fs_db`` -> ``--fs-db``, ``files`` -> ``FILE``), from the
    parser's actions and the command's ``field_flags`` (API names that differ from the dest)."""
    names: dict[str, str] = {}
    for action in _leaf_parser(parser, args)._actions:
        if action.option_strings:
            long = [o for o in action.option_strings if o.startswith("--")]
            names[action.dest] = (long or action.option_strings)[0]
        elif not isinstance(action, argparse._SubParsersAction):
            names[action.dest] = str(action.metavar or action.dest.upper())
    names.update(getattr(args, "field_flags", {}) or {})
    return names


def user_message(exc: InputError, names: dict[str, str]) -> str:
    """The one-line message of ``exc`` with parameter names turned into the flags."""
    field = names.get(exc.field, exc.field)
    allowed = exc.allowed
    for name, flag in names.items():
        allowed = re.sub(rf"\b{re.escape(name)}=True\b", flag, allowed)
        if "_" in name:
            allowed = re.sub(rf"(?<![\w-]){re.escape(name)}\b", flag, allowed)
    hint = "" if "did you mean" in allowed else did_you_mean(exc.value, allowed)
    return f"{field}={exc.value!r} is not valid: {allowed}{hint}"


def _plugins(argv: Sequence[str] | None) -> list[str]:
    """The ``--plugin`` modules of ``argv`` (read before the parser is built: its help lists
    the registered names)."""
    pre = argparse.ArgumentParser(add_help=False)
    pre.add_argument("--plugin", action="append", default=[])
    known, _ = pre.parse_known_args(argv)
    return list(known.plugin)


def main(argv: Sequence[str] | None = None) -> int:
    try:
        load_plugins(_plugins(argv))
    except InputError as exc:
        print(f"pcm-phm: error: {user_message(exc, {'plugins': '--plugin'})}", file=sys.stderr)
        return 2
    parser = build_parser()
    args = parser.parse_args(argv)
    prefix = f"pcm-phm {args.command}" if args.command else "pcm-phm"

    def show(message: Any, category: Any, *_: Any, **__: Any) -> None:
        print(f"{prefix}: warning: {message}", file=sys.stderr)

    try:
        with warnings.catch_warnings():
            warnings.simplefilter("default", UserWarning)
            warnings.showwarning = show
            return int(args.func(args) or 0)
    except InputError as exc:
        print(f"{prefix}: error: {user_message(exc, flag_names(parser, args))}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"{prefix}: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # `pcm-phm ... | head`: the reader left, not an error of ours
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 141


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
