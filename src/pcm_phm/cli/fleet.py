"""``pcm-phm fleet``: the fleet ground station (:mod:`pcm_phm.api.station`; docs/station.md).

- ``fleet init --store DIR --failure-dp 70 --dp-unit psid --test-db DIR [--units FILE]``
- ``fleet register --store DIR UNIT... [--units FILE] [--installed-at FH]``
- ``fleet ingest --store DIR FILE...`` (a refused file is moved to ``DIR/rejected/``; exit 2)
- ``fleet update --store DIR [--workers N | --scheduler tcp://host:port] [--rebuild]``
- ``fleet replace --store DIR UNIT --at FH``
- ``fleet status --store DIR``, ``fleet plan --store DIR --next-inspection FH``
- ``fleet dashboard --store DIR --out page.html``

Every command takes ``--json FILE|-`` for its result (except ``dashboard``).
"""

from __future__ import annotations

import argparse
import math
import sys
from typing import Any

from pcm_phm.cli._util import (
    add_command,
    add_command_group,
    add_json,
    add_overwrite,
    add_workers,
    check_new,
    human,
    int_at_least,
    seed_arg,
    write_json,
)

FIELD_FLAGS = {
    "units_file": "--units", "files": "FILE", "unit": "UNIT", "rated_flow_m3s": "--rated-flow",
    "inspection_interval_fh": "--inspection-interval", "margin_fh": "--margin",
    "failure_dp_pa": "--failure-dp", "block_fh": "--block-fh",
}  # fmt: skip


def _store(p: argparse.ArgumentParser) -> None:
    p.add_argument("--store", required=True, metavar="DIR", help="the station's store folder")


def _json(p: argparse.ArgumentParser, what: str) -> None:
    add_json(p, what)
    add_overwrite(p, "an existing --json FILE")


def _inspection(text: str) -> Any:
    try:
        return float(text)
    except ValueError:
        return text  # a file of unit_id, next_inspection_fh


def register(subparsers: Any) -> None:
    """Add ``fleet`` and its sub-commands to the ``pcm-phm`` parser."""
    sub = add_command_group(
        subparsers, "fleet", "the fleet ground station: records in, filter states and a plan out",
        "pcm-phm fleet init --store st --failure-dp 70 --dp-unit psid --test-db test-db "
        "--units units.txt\n"
        "pcm-phm fleet ingest --store st inbox/*.parquet\n"
        "pcm-phm fleet update --store st --workers 2\n"
        "pcm-phm fleet plan --store st --next-inspection 2500 --json -\n"
        "pcm-phm fleet dashboard --store st --out fleet.html",
        description="The fleet ground station: every flight's records in, every filter's state "
        "and a replacement plan out (a store folder: Parquet records, SQLite state).",
    )  # fmt: skip

    p = add_command(
        sub,
        "init",
        "create a store and learn its prior once",
        "pcm-phm fleet init --store st --failure-dp 70 --dp-unit psid --test-db test-db",
    )
    _store(p)
    p.add_argument("--failure-dp", type=float, required=True, help="failure filter dP (--dp-unit)")
    p.add_argument(
        "--dp-unit",
        required=True,
        choices=("pa", "kpa", "bar", "psi", "psid"),
        help="unit of --failure-dp and of recording-format pressure columns",
    )
    p.add_argument(
        "--test-db",
        default=None,
        metavar="DIR",
        help="testing database whose failing histories train the prior",
    )
    p.add_argument(
        "--train",
        nargs="+",
        action="extend",
        default=[],
        metavar="FILE",
        help="run-to-failure record files (also or instead of --test-db)",
    )
    p.add_argument(
        "--dp-reference",
        choices=("rated", "raw"),
        default="rated",
        help="testing-format dP referred to rated flow and 40 degC, or raw",
    )
    p.add_argument(
        "--rated-flow",
        type=float,
        default=None,
        metavar="M3S",
        help="rated flow [m3/s] (default: the testing database's, else 2.5e-4)",
    )
    p.add_argument("--fluid", default=None, help="fluid (default: the testing database's)")
    p.add_argument("--block-fh", type=float, default=25.0, help="monitor block length [fh]")
    p.add_argument("--particles", type=int_at_least(2), default=500, help="particles a filter")
    p.add_argument("--seed", type=seed_arg, default=0, help="master seed")
    p.add_argument("--risk", type=float, default=0.05, help="risk threshold p of the decision")
    p.add_argument("--margin", type=float, default=25.0, metavar="FH", help="look-ahead margin")
    p.add_argument("--fh-per-day", type=float, default=2.0, help="flight hours between checks")
    p.add_argument(
        "--inspection-interval",
        type=float,
        default=100.0,
        metavar="FH",
        help="flight hours between inspections",
    )
    p.add_argument("--time-col", default="time_fh", help="recording format: time column")
    p.add_argument("--time-unit", default="h", help="recording format: unit of --time-col")
    p.add_argument("--dp-col", default=None, help="recording format: dP column (default dp)")
    p.add_argument("--p-up-col", default=None, help="recording format: upstream pressure")
    p.add_argument("--p-down-col", default=None, help="recording format: downstream pressure")
    p.add_argument("--flow-col", default=None, help="recording format: flow column")
    p.add_argument("--temperature-col", default=None, help="recording format: temperature [degC]")
    p.add_argument("--units", default=None, metavar="FILE", help="units to register")
    _json(p, "the store's settings and training")
    p.set_defaults(func=run_init, field_flags=FIELD_FLAGS)

    p = add_command(
        sub,
        "register",
        "register units (records of others are refused)",
        "pcm-phm fleet register --store st F-HABC F-HABD",
    )
    _store(p)
    p.add_argument("units", nargs="*", metavar="UNIT", help="unit ids")
    p.add_argument(
        "--units",
        dest="units_file",
        default=None,
        metavar="FILE",
        help="a file of unit ids (one a line, or a unit_id column)",
    )
    p.add_argument(
        "--installed-at",
        type=float,
        default=None,
        metavar="FH",
        help="flight hours at which the first element was installed",
    )
    _json(p, "the registered units")
    p.set_defaults(func=run_register, field_flags=FIELD_FLAGS)

    p = add_command(
        sub,
        "ingest",
        "append per-flight record files (each all or nothing)",
        "pcm-phm fleet ingest --store st inbox/*.parquet",
    )
    _store(p)
    p.add_argument("files", nargs="+", metavar="FILE", help="record files (CSV or Parquet)")
    _json(p, "what was accepted, skipped and refused")
    p.set_defaults(func=run_ingest, field_flags=FIELD_FLAGS)

    p = add_command(
        sub,
        "update",
        "advance every filter with new records, write its status",
        "pcm-phm fleet update --store st --workers 2",
    )
    _store(p)
    add_workers(
        p,
        "local worker processes (default: 1, in-process)",
        "Dask scheduler address (tcp://host:port); its workers must reach --store",
    )
    p.add_argument("--rebuild", action="store_true", help="replay every element from its records")
    p.add_argument(
        "--flush", action="store_true",
        help="also feed held-back samples (they close no block yet; no row changes)",
    )  # fmt: skip
    p.add_argument(
        "--chunk-size",
        type=int_at_least(1),
        default=None,
        metavar="N",
        help="elements per worker task and commit (default: about 4 a worker, <= 16)",
    )
    p.add_argument("--quiet", action="store_true", help="no line per committed chunk")
    _json(p, "the counts and timing")
    p.set_defaults(func=run_update, field_flags=FIELD_FLAGS)

    p = add_command(
        sub,
        "replace",
        "log a filter replacement (a new element from --at)",
        "pcm-phm fleet replace --store st F-HABC --at 2412",
    )
    _store(p)
    p.add_argument("unit", metavar="UNIT", help="the unit")
    p.add_argument("--at", type=float, required=True, metavar="FH", help="flight-hour reading")
    p.add_argument("--note", default="", help="free text for the maintenance log")
    _json(p, "the logged replacement")
    p.set_defaults(func=run_replace, field_flags=FIELD_FLAGS)

    p = add_command(sub, "status", "every unit's status", "pcm-phm fleet status --store st")
    _store(p)
    _json(p, "the statuses")
    p.set_defaults(func=run_status, field_flags=FIELD_FLAGS)

    p = add_command(
        sub,
        "plan",
        "the filters to replace at the next inspection, with their risk",
        "pcm-phm fleet plan --store st --next-inspection 2500 --json -",
    )
    _store(p)
    p.add_argument(
        "--next-inspection",
        type=_inspection,
        required=True,
        metavar="FH|FILE",
        help="flight-hour reading of the next inspection, or a file of unit_id, next_inspection_fh",
    )
    _json(p, "the plan")
    p.set_defaults(func=run_plan, field_flags=FIELD_FLAGS)

    p = add_command(
        sub,
        "dashboard",
        "write the fleet's self-contained web page",
        "pcm-phm fleet dashboard --store st --out fleet.html",
    )
    _store(p)
    p.add_argument("--out", required=True, metavar="FILE", help="the page (.html)")
    p.add_argument(
        "--next-inspection",
        type=_inspection,
        default=None,
        metavar="FH|FILE",
        help="as for plan (default: each unit's latest record + the interval)",
    )
    add_overwrite(p, "an existing --out page")
    p.set_defaults(func=run_dashboard, field_flags=FIELD_FLAGS)


def _num(v: Any, digits: int = 0) -> str:
    return (
        "-" if v is None or (isinstance(v, float) and not math.isfinite(v)) else f"{v:.{digits}f}"
    )


def run_init(args: argparse.Namespace) -> int:
    """``fleet init``."""
    from pcm_phm.api import fleet_init

    check_new("json", args.json, args.overwrite)
    info = fleet_init(
        args.store, args.failure_dp, dp_unit=args.dp_unit, test_db=args.test_db,
        train=args.train, dp_reference=args.dp_reference, rated_flow_m3s=args.rated_flow,
        fluid=args.fluid, block_fh=args.block_fh, particles=args.particles, seed=args.seed,
        risk=args.risk, margin_fh=args.margin, fh_per_day=args.fh_per_day,
        inspection_interval_fh=args.inspection_interval, time_col=args.time_col,
        dp_col=args.dp_col, p_up_col=args.p_up_col, p_down_col=args.p_down_col,
        flow_col=args.flow_col, temperature_col=args.temperature_col, time_unit=args.time_unit,
        units_file=args.units,
    )  # fmt: skip
    t = info.training
    print(f"store {args.store}: prior from {len(t['runs'])} run(s) (lives "
          f"{min(t['lives_fh']):.0f}-{max(t['lives_fh']):.0f} fh), {len(t['left_out'])} left out "
          f"(no end of life); {info.counts['units']} unit(s) registered", file=human(args))  # fmt: skip
    if args.json:
        write_json(args.json, info.to_dict())
    return 0


def run_register(args: argparse.Namespace) -> int:
    """``fleet register``."""
    from pcm_phm.api import fleet_register

    check_new("json", args.json, args.overwrite)
    out = fleet_register(args.store, args.units, units_file=args.units_file,
                         installed_at=args.installed_at)  # fmt: skip
    print(f"registered {len(out['registered'])} unit(s); {len(out['known'])} already known",
          file=human(args))  # fmt: skip
    if args.json:
        write_json(args.json, out)
    return 0


def run_ingest(args: argparse.Namespace) -> int:
    """``fleet ingest``: exit 2 when a file was refused (the others are in)."""
    from pcm_phm.station.ingest import ingest_files
    from pcm_phm.station.store import Store

    check_new("json", args.json, args.overwrite)
    out = human(args)

    def show(kind: str, name: str, detail: Any) -> None:
        if kind == "accepted":
            print(f"ingested {name}: {detail['flights']} flight(s), {detail['rows']} row(s) of "
                  f"{', '.join(detail['units'])}", file=out, flush=True)  # fmt: skip
        elif kind == "duplicate":
            print(f"already stored {name}: nothing new", file=out, flush=True)
        else:
            print(f"pcm-phm fleet ingest: error: FILE={name!r} is not valid: {detail} "
                  "(moved to the store's rejected/)", file=sys.stderr, flush=True)  # fmt: skip

    report = ingest_files(Store(args.store), args.files, show)
    print(f"{len(report.accepted)} file(s) ingested, {len(report.duplicates)} with nothing new, "
          f"{len(report.rejected)} refused", file=out)  # fmt: skip
    if args.json:
        write_json(args.json, report.to_dict())
    return 2 if report.rejected else 0


def run_update(args: argparse.Namespace) -> int:
    """``fleet update``."""
    from pcm_phm.api import fleet_update

    check_new("json", args.json, args.overwrite)
    rep = fleet_update(args.store, workers=args.workers if args.workers else 1,
                       scheduler=args.scheduler, rebuild=args.rebuild,
                       flush=args.flush, chunk_size=args.chunk_size,
                       progress=not args.quiet)  # fmt: skip
    print(f"updated {rep.elements} element(s) of {rep.units} unit(s), {rep.rows} row(s), "
          f"{rep.held} held back (no block closed), {rep.stale} left for the next update, in "
          f"{rep.elapsed_s:.1f} s ({rep.executor})", file=human(args))  # fmt: skip
    if args.json:
        write_json(args.json, rep.to_dict())
    return 0


def run_replace(args: argparse.Namespace) -> int:
    """``fleet replace``."""
    from pcm_phm.api import fleet_replace

    check_new("json", args.json, args.overwrite)
    out = fleet_replace(args.store, args.unit, args.at, note=args.note)
    print(f"{out['unit_id']}: element {out['removed_element']} removed, element "
          f"{out['element']} installed at {out['at_fh']:g} fh", file=human(args))  # fmt: skip
    if args.json:
        write_json(args.json, out)
    return 0


def _table(rows: list[dict[Any, Any]], cols: list[tuple[str, str, int]]) -> str:
    head = "  ".join(f"{title:>14}" for title, _, _ in cols)
    body = [
        "  ".join(f"{(_num(r[k], d) if d >= 0 else str(r[k])):>14}" for _, k, d in cols)
        for r in rows
    ]
    return "\n".join([head, *body])


def run_status(args: argparse.Namespace) -> int:
    """``fleet status``."""
    from pcm_phm.api import fleet_status

    check_new("json", args.json, args.overwrite)
    status = fleet_status(args.store)
    rows = status.to_pandas().to_dict("records")
    cols = [("unit", "unit_id", -1), ("element", "element", -1), ("data until fh", "data_until_fh", 0),
            ("decision", "decision", -1), ("RUL median fh", "rul_median_fh", 0),
            ("RUL p05 fh", "rul_p05_fh", 0), ("replace before", "replace_before_fh", 0)]  # fmt: skip
    print(_table(rows, cols), file=human(args))
    if args.json:
        write_json(args.json, status.to_dict())
    return 0


def run_plan(args: argparse.Namespace) -> int:
    """``fleet plan``."""
    from pcm_phm.api import fleet_plan

    check_new("json", args.json, args.overwrite)
    plan = fleet_plan(args.store, args.next_inspection)
    rows = plan.to_pandas().to_dict("records")
    out = human(args)
    print(f"{len(rows)} of {plan.units} filter(s) to replace ({plan.rule})", file=out)
    if rows:
        cols = [("unit", "unit_id", -1), ("inspection fh", "next_inspection_fh", 0),
                ("replace before", "replace_before_fh", 0), ("RUL p05 fh", "rul_p05_fh", 0),
                ("risk", "risk_before_inspection", 3), ("decision", "decision", -1)]  # fmt: skip
        print(_table(rows, cols), file=out)
    if args.json:
        write_json(args.json, plan.to_dict())
    return 0


def run_dashboard(args: argparse.Namespace) -> int:
    """``fleet dashboard``."""
    from pcm_phm.api import fleet_dashboard

    path = fleet_dashboard(args.store, args.out, next_inspection=args.next_inspection,
                           overwrite=args.overwrite)  # fmt: skip
    print(f"dashboard -> {path}")
    return 0
