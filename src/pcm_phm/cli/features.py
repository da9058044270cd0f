"""``pcm-phm features rank``: rank the candidate features on the two databases.

Fits the :class:`~pcm_phm.features.FeatureModel` on the feature-selection database, computes every
feature on both databases, prints the ranking table (features that need simulation truth are
listed after the ranked ones as references, without a rank) and optionally writes it as a JSON
list (one object per feature) and the fitted model as JSON; :func:`pcm_phm.api.rank_features`.
"""

from __future__ import annotations

import argparse
from typing import Any

import pandas as pd

from pcm_phm.api import rank_features
from pcm_phm.cli._util import (
    add_command,
    add_command_group,
    add_databases,
    add_json,
    add_overwrite,
    check_new,
    human,
    write_json,
)


def run_rank(args: argparse.Namespace) -> int:
    for flag, value in (
        ("--json", args.json),
        ("--model-out", args.model_out),
        ("--plot", args.plot),
    ):
        check_new(flag, value, args.overwrite)
    ranking = rank_features(args.fs_db, args.test_db)
    with pd.option_context("display.width", 160, "display.max_columns", 20):
        text = ranking.table.to_string(index=False, float_format=lambda v: f"{v:.4g}")
    print(text, file=human(args))
    if args.json:
        write_json(args.json, ranking.to_json())
    if args.model_out:
        ranking.model.to_json(args.model_out)
    if args.plot:
        ranking.plot(args.plot)
    return 0


def register(subparsers: Any) -> None:
    sub = add_command_group(
        subparsers, "features", "feature ranking on the two databases",
        "pcm-phm features rank --fs-db fs-db --test-db test-db --json ranking.json",
    )  # fmt: skip
    rank = add_command(
        sub, "rank", "rank the candidate features (table and JSON)",
        "pcm-phm features rank --fs-db fs-db --test-db test-db --json - --plot ranking.png",
    )  # fmt: skip
    add_databases(rank)
    add_json(rank, "the ranking (a list, one object per feature)")
    rank.add_argument("--model-out", metavar="FILE", help="write the fitted FeatureModel (JSON)")
    rank.add_argument("--plot", metavar="FILE", help="bar chart of the ranking (.png)")
    add_overwrite(rank)
    rank.set_defaults(func=run_rank)
