"""``pcm-phm validate phme20``: the recorded-data prognosis on the PHME20 runs, beside the baselines.

Trains on the 24 training runs, assesses the 8 validation runs and leave-one-condition-out on
training; prints RA at λ = 0.25/0.5/0.75, α-λ, 90 % coverage and MAE for the particle filter
and for the three baselines; ``--json`` and ``--plot`` write the results.
:func:`pcm_phm.api.validate_phme20`.
"""

from __future__ import annotations

import argparse
import contextlib
import sys
import time
from typing import Any

from pcm_phm.api import validate_phme20
from pcm_phm.cli._util import (
    add_command,
    add_json,
    add_overwrite,
    check_new,
    human,
    int_at_least,
    seed_arg,
    write_json_and_plot,
)

REFERENCE_SECONDS = 43.0
"""Wall time of the default validation (4000 particles, LOCO) on the 2-core reference machine [s]."""


def run(args: argparse.Namespace) -> int:
    check_new("--json", args.json, args.overwrite)
    check_new("--plot", args.plot, args.overwrite)
    estimate = REFERENCE_SECONDS * (0.25 if args.no_loco else 1.0) * args.particles / 4000
    print(
        f"pcm-phm validate: 8 validation runs{'' if args.no_loco else ' and 24 LOCO runs'} with "
        f"{args.particles} particles, about {max(estimate, 5):.0f} s (reference machine)",
        file=sys.stderr,
    )
    t0 = time.perf_counter()
    with contextlib.redirect_stdout(sys.stderr):  # per-split progress lines
        result = validate_phme20(
            args.data, particles=args.particles, seed=args.seed, loco=not args.no_loco,
            progress=True,
        )  # fmt: skip
    print(result.table(), file=human(args))
    print(f"done in {time.perf_counter() - t0:.0f} s", file=sys.stderr)
    write_json_and_plot(args, result.to_dict(), result.plot)  # strict JSON: NaN -> null
    return 0


def register(subparsers: Any) -> None:
    p = add_command(
        subparsers, "validate", "validate the prognosis on real recorded data",
        "pcm-phm validate phme20 --json phme20.json --plot phme20.png",
    )  # fmt: skip
    p.add_argument("dataset", choices=("phme20",), help="data set")
    p.add_argument(
        "--data", metavar="DIR",
        help="data folder (default: ../shared/data/phme20, else /work/shared/data/phme20)",
    )  # fmt: skip
    add_json(p, "the results")
    p.add_argument("--plot", metavar="FILE", help="RUL figure of the validation runs (.png)")
    p.add_argument("--particles", type=int_at_least(2), default=4000, help="particles")
    p.add_argument("--seed", type=seed_arg, default=0, help="random seed")
    p.add_argument("--no-loco", action="store_true", help="skip leave-one-condition-out")
    add_overwrite(p)
    p.set_defaults(func=run, field_flags={"data_dir": "--data"})
