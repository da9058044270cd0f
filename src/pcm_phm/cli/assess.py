"""``pcm-phm assess``: detection and RUL prognosis on recorded runs (CSV or Parquet).

One output CSV with ``time, alarm, confidence, rul_mean, rul_median, rul_p05, rul_p95,
rul_censored`` (in the input's time unit; RUL empty before detection; ``rul_censored`` the share
of the RUL distribution cut at the horizon), and a leading ``run`` column when several files
are given. ``--train`` gives earlier run-to-failure runs to learn the priors from. Each run is
assessed causally by :class:`pcm_phm.records.monitor.Monitor`: a row at time t uses only the
samples before t, never the length or the end of the file.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from pcm_phm.cli._util import seed_arg
from pcm_phm.errors import InputError
from pcm_phm.io import atomic_path


def run(args: argparse.Namespace) -> int:
    from pcm_phm.records.assess import AssessConfig, assess_runs
    from pcm_phm.records.readers import ColumnSpec, dp_to_pa, read_runs

    out = Path(args.out)
    if out.suffix.lower() != ".csv":
        raise InputError("out", args.out, "a file name ending in .csv")
    if not out.parent.exists():
        raise InputError("out", args.out, "a path in an existing folder")
    if not args.failure_dp > 0:
        raise InputError("failure_dp", args.failure_dp, "a positive pressure in --dp-unit")
    spec = ColumnSpec(
        time_col=args.time_col,
        dp_unit=args.dp_unit,
        dp_col=args.dp_col,
        p_up_col=args.p_up_col,
        p_down_col=args.p_down_col,
        flow_col=args.flow_col,
        temperature_col=args.temperature_col,
    )
    failure_pa = float(dp_to_pa(args.failure_dp, args.dp_unit))
    runs = read_runs(args.files, spec)
    train = read_runs(args.train, spec) if args.train else []
    config = AssessConfig(
        n_particles=args.particles,
        seed=args.seed,
        predict_every=args.predict_every,
        baseline=args.baseline,
        baseline_span=args.baseline_span,
        block_dt=args.block_dt,
    )
    table = assess_runs(runs, failure_pa, train=train, config=config)
    with atomic_path(out) as tmp:
        table.to_csv(tmp, index=False, na_rep="")
    detected = table[table["alarm"]]
    print(f"assessed {len(runs)} run(s), {len(table)} rows -> {out}")
    if len(detected):
        last = table.iloc[-1]
        print(f"last row: time={last['time']:.6g} rul_median={last['rul_median']:.6g}")
    return 0


def register(subparsers: Any) -> None:
    p = subparsers.add_parser(
        "assess", help="detection and RUL prognosis on recorded runs (CSV/Parquet)"
    )
    p.add_argument("files", nargs="+", metavar="FILE", help="recorded runs (.csv or .parquet)")
    p.add_argument("--time-col", required=True, help="time column (its unit is kept)")
    p.add_argument("--dp-col", help="filter differential-pressure column")
    p.add_argument("--p-up-col", help="upstream pressure column (with --p-down-col)")
    p.add_argument("--p-down-col", help="downstream pressure column (with --p-up-col)")
    p.add_argument("--flow-col", help="flow column (samples with the pump off are skipped)")
    p.add_argument("--temperature-col", help="temperature column [degC] (read and checked)")
    p.add_argument("--dp-unit", required=True, help="unit of the pressure columns: pa, bar, psi")
    p.add_argument("--failure-dp", required=True, type=float, help="failure dP in --dp-unit")
    p.add_argument("--train", nargs="+", metavar="FILE", help="run-to-failure runs for the priors")
    p.add_argument("--out", required=True, help="output CSV")
    p.add_argument("--particles", type=int, default=1000, help="particles (default 1000)")
    p.add_argument("--predict-every", type=float, help="prediction interval [time unit]")
    p.add_argument(
        "--block-dt",
        type=float,
        help="block length [time unit] (default: the training runs', else 10 sample intervals)",
    )
    p.add_argument(
        "--baseline-span",
        type=float,
        help="healthy initial span of each run [time unit] (default: 15 %% of the shortest "
        "training life, else 30 blocks)",
    )
    p.add_argument(
        "--baseline", default="run", choices=("run", "train"), help="healthy baseline source"
    )
    p.add_argument("--seed", type=seed_arg, default=0, help="random seed")
    p.set_defaults(func=run)
