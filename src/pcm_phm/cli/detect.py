"""``pcm-phm detect``: run a fault detector with one feature over the testing database.

Prints per history the detection time [fh] and the degradation at detection, then the
false-alarm rate and the median degradation at detection; ``--json`` writes
:meth:`DetectionResult.to_json`, ``--plot`` the Fig.-3-like figure of a representative history.
:func:`pcm_phm.api.detect`.
"""

from __future__ import annotations

import argparse
from typing import Any

import pandas as pd

from pcm_phm.api import detect
from pcm_phm.cli._util import (
    add_command,
    add_databases,
    add_json,
    add_overwrite,
    add_setting,
    check_new,
    human,
    write_json_and_plot,
)
from pcm_phm.errors import InputError
from pcm_phm.pipeline.config import settings


def run(args: argparse.Namespace) -> int:
    check_new("--json", args.json, args.overwrite)
    check_new("--plot", args.plot, args.overwrite)
    result = detect(
        args.fs_db,
        args.test_db,
        args.feature,
        args.detector,
        window=args.window,
        persistence=args.persistence,
        reference_records=_reference(args.reference_records),
        fa_resamples=args.fa_resamples,
    )
    out = human(args)
    cols = ["history_id", "healthy", "detection_time_fh", "degradation_at_detection", "alarmed"]
    with pd.option_context("display.width", 160):
        text = result.per_history[cols].to_string(index=False, float_format=lambda v: f"{v:.4g}")
    print(text, file=out)
    print(f"false_alarm_rate: {result.false_alarm_rate:.4g}", file=out)
    print(f"detection_degradation_median: {result.detection_degradation_median:.4g}", file=out)
    print(f"detection_rate: {result.detection_rate:.4g}", file=out)
    payload = result.to_json()
    if args.fa_resamples:
        rate = float(result.options["false_alarm_rate_resampled"])
        print(
            f"false_alarm_rate_resampled: {rate:.4g} ({args.fa_resamples} orders/history)",
            file=out,
        )
        payload["false_alarm_rate_resampled"] = rate
        payload["fa_resamples"] = args.fa_resamples
    write_json_and_plot(args, payload, result.plot)
    return 0


def _reference(text: str | None) -> int | str | None:
    if text is None or text == "auto":
        return text
    try:
        return int(text)
    except ValueError:
        raise InputError("reference_records", text, "an integer >= 0 or 'auto'") from None


def register(subparsers: Any) -> None:
    parser = add_command(
        subparsers, "detect", "fault detection over the testing database",
        "pcm-phm detect --fs-db fs-db --test-db test-db --feature F_co --json - --plot det.png",
    )  # fmt: skip
    add_databases(parser)
    parser.add_argument("--feature", required=True, help="feature name (e.g. F_co, F_AS)")
    add_setting(parser, next(f for f in settings() if f.name == "detector"))
    parser.add_argument(
        "--window", type=int, metavar="N",
        help="records in the running distribution (default: the detector's)",
    )  # fmt: skip
    parser.add_argument(
        "--persistence", type=int, metavar="N",
        help="consecutive fault records before the alarm (default: the detector's)",
    )  # fmt: skip
    parser.add_argument(
        "--reference-records", metavar="N|auto",
        help="records at each history start aligned with the baseline (0 = off; default: auto)",
    )  # fmt: skip
    parser.add_argument(
        "--fa-resamples", type=int, default=0, metavar="N",
        help="also estimate the false-alarm rate over N snapshot orders per healthy history "
        "(0 = off)",
    )  # fmt: skip
    add_json(parser, "the detection summary")
    parser.add_argument("--plot", metavar="FILE", help="Fig.-3-like figure (.png)")
    add_overwrite(parser)
    parser.set_defaults(func=run)
