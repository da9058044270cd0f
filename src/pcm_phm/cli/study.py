"""``pcm-phm study``: the whole chain, from the databases to the HTML report."""

from __future__ import annotations

import argparse
import sys
import time
from typing import Any


def register(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    p = sub.add_parser("study", help="run the whole PHM design study and write its report")
    p.add_argument("--config", default=None, help="study configuration (TOML)")
    p.add_argument("--out", default="study-output", help="output folder (default study-output)")
    p.add_argument("--quick", action="store_true", help="a small version for smoke tests")
    g = p.add_mutually_exclusive_group()
    g.add_argument("--workers", type=int, default=None, help="local worker processes")
    g.add_argument("--scheduler", default=None, help="Dask scheduler address tcp://host:port")
    p.add_argument("--quiet", action="store_true", help="no progress bars")
    p.add_argument(
        "--overwrite",
        action="store_true",
        help="replace databases in --out that were built with another configuration",
    )
    p.set_defaults(func=run)


def _fig(m: dict[str, Any], key: str) -> str:
    """``0.863 [0.841, 0.884]``: a figure of the summary with its interval when it has one."""
    v, ci = m.get(key), m.get(f"{key}_ci")
    if not isinstance(v, int | float):
        return "n/a"
    return f"{v:.3f}" + (f" [{ci[0]:.3f}, {ci[1]:.3f}]" if isinstance(ci, list) else "")


def run(args: argparse.Namespace) -> int:
    from pcm_phm.errors import InputError
    from pcm_phm.study import load_config, run_study

    if args.workers is not None and args.workers < 1:
        raise InputError("--workers", args.workers, "an integer >= 1")
    cfg = load_config(args.config, quick=args.quick)
    t0 = time.perf_counter()
    summary = run_study(
        args.out,
        cfg,
        workers=args.workers,
        scheduler=args.scheduler,
        quiet=args.quiet,
        overwrite=args.overwrite,
        log=lambda s: print(s, file=sys.stderr),
    )
    dev = summary.get("development", {}).get("features", {})
    for fleet, features in (("evaluation", summary["features"]), ("development", dev)):
        for feat, m in features.items():
            print(
                f"{fleet} {feat}: RA mean {_fig(m, 'ra_mean')}, detection at "
                f"{_fig(m, 'detection_degradation_median')} of critical, false alarms "
                f"{_fig(m, 'false_alarm_rate')} (upper 95 % {_fig(m, 'false_alarm_rate_upper95')})"
            )
    print(f"study done in {time.perf_counter() - t0:.0f} s: {args.out}/report.html")
    return 0
