"""``pcm-phm prognose``: particle-filter prognosis of a testing database, scored with the Saxena metrics.

Reads both databases, fits the feature model and the measurement model on the feature-selection
database, runs detection on the testing database, prognoses every detected faulty history and
writes ``OUT/predictions.parquet``, ``OUT/tracks.parquet``, ``OUT/metrics.json``,
``OUT/measurement_model.json`` and figures under ``OUT/figures/``; an earlier prognose's outputs
in OUT are refused without ``--overwrite``, and all of them replaced with it.
:func:`pcm_phm.api.prognose`.
"""

from __future__ import annotations

import argparse
from typing import Any

from pcm_phm.api import hazard_from_manifest as hazard_from_manifest
from pcm_phm.api import prognose
from pcm_phm.cli._util import add_command, add_databases, add_overwrite, int_at_least, seed_arg


def register(subparsers: Any) -> None:
    """Add the ``prognose`` sub-command."""
    p = add_command(
        subparsers, "prognose", "particle-filter prognosis of a testing database",
        "pcm-phm prognose --fs-db fs-db --test-db test-db --feature F_co --out prognosis-F_co",
    )  # fmt: skip
    add_databases(p)
    p.add_argument("--feature", required=True, help="feature name, e.g. F_co or F_AS")
    p.add_argument(
        "--out", required=True, metavar="DIR",
        help="output folder (predictions, tracks, metrics, figures)",
    )  # fmt: skip
    p.add_argument("--particles", type=int_at_least(2), default=1000, help="number of particles")
    p.add_argument("--seed", type=seed_arg, default=0, help="master seed")
    p.add_argument(
        "--detector", default="ninety_ninety", help="detector: ninety_ninety, cusum or ks"
    )
    p.add_argument(
        "--method",
        default="first_passage",
        choices=["first_passage", "orchard"],
        help="RUL from the first passage of each particle's projection over the threshold, or "
        "Orchard's hazard-zone probability of failure",
    )
    p.add_argument(
        "--no-tune-noise",
        action="store_true",
        help="keep the growth random-walk std at its prior (no innovation-based tuning)",
    )
    p.add_argument(
        "--threshold",
        default="critical",
        choices=["critical", "zone"],
        help="failure threshold: the critical occlusion, or drawn from the hazard zone",
    )
    p.add_argument("--no-figures", action="store_true", help="skip the PNG figures")
    p.add_argument(
        "--no-covariates",
        action="store_true",
        help="measurement model without the operating-condition covariates",
    )
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    add_overwrite(p, "the outputs of an earlier prognose in --out (all of them)")
    p.set_defaults(
        func=run,
        field_flags={
            "out_dir": "--out",
            "tune_noise": "--no-tune-noise",
            "covariates": "--no-covariates",
        },
    )


def run(args: argparse.Namespace) -> int:
    """Run the sub-command; returns the exit code."""
    result = prognose(
        args.fs_db,
        args.test_db,
        args.feature,
        out_dir=args.out,
        particles=args.particles,
        seed=args.seed,
        detector=args.detector,
        method=args.method,
        threshold=args.threshold,
        tune_noise=not args.no_tune_noise,
        covariates=not args.no_covariates,
        figures=not args.no_figures,
        overwrite=args.overwrite,
        progress=not args.quiet,
    )
    m = result.metrics
    print(
        f"prognose {args.feature}: {m['n_histories_prognosed']} histories, "
        f"RA mean {m['ra_mean']:.3f}, α-λ pass {m['alpha_lambda_pass_rate']:.2f}, "
        f"coverage90 {m['coverage_90']:.2f} -> {args.out}"
    )
    return 0
