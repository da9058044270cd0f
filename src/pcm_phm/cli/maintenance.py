"""``pcm-phm maintenance``: filter-replacement policies compared in cost and risk on a study's
fleets; :func:`pcm_phm.api.run_maintenance`.

Writes ``OUT/maintenance.json`` (``policies``: one entry per policy and sweep point on the
evaluation fleet) and ``OUT/maintenance_risk_cost.png``; existing ones are refused without
``--overwrite``.
"""

from __future__ import annotations

import argparse
from typing import Any

from pcm_phm.api import run_maintenance
from pcm_phm.cli._util import (
    add_command,
    add_json,
    add_overwrite,
    check_new,
    human,
    int_at_least,
    seed_arg,
    write_json,
)


def _floats(text: str) -> list[float]:
    try:
        return [float(x) for x in text.split(",") if x.strip()]
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"not a comma-separated list of numbers: {text!r}"
        ) from None


def register(subparsers: Any) -> None:
    """Add the ``maintenance`` sub-command."""
    p = add_command(
        subparsers, "maintenance",
        "condition-based filter replacement against the scheduled interval, in cost and risk",
        "pcm-phm maintenance --study study-output --out study-output\n"
        "pcm-phm maintenance --study study-output --out maint --policies scheduled,condition_based",
    )  # fmt: skip
    p.add_argument("--study", required=True, metavar="DIR", help="a study folder (pcm-phm study)")
    p.add_argument(
        "--out", required=True, metavar="DIR",
        help="output folder (maintenance.json, maintenance_risk_cost.png)",
    )  # fmt: skip
    p.add_argument("--feature", default="F_co", help="feature whose predictions drive the CBM")
    p.add_argument(
        "--policies", default=None, metavar="A,B",
        help="policies to compare (default: all): scheduled, weibull_optimal, indicator, "
        "condition_based, oracle, oracle_inspection",
    )  # fmt: skip
    p.add_argument("--helicopters", type=int_at_least(1), default=100, help="fleet size")
    p.add_argument("--years", type=float, default=10.0, help="years of service simulated")
    p.add_argument(
        "--utilisation", type=float, default=600.0, metavar="FH_PER_YEAR",
        help="flight hours a year",
    )  # fmt: skip
    p.add_argument("--flying-days", type=float, default=300.0, help="flying days a year")
    p.add_argument(
        "--inspection-interval", type=float, default=100.0, metavar="FH",
        help="flight hours between inspections",
    )  # fmt: skip
    p.add_argument(
        "--intervals", type=_floats, default=None, metavar="T1,T2",
        help="scheduled intervals to sweep [fh] (default 1000-6000; 3000, 1500, 750 always in)",
    )  # fmt: skip
    p.add_argument(
        "--p-values", type=_floats, default=None, metavar="P1,P2",
        help="risk thresholds of the condition-based sweep (default 0.001-0.5)",
    )  # fmt: skip
    p.add_argument("--margin", type=float, default=50.0, metavar="FH", help="look-ahead margin")
    p.add_argument("--costs", default=None, metavar="FILE", help="cost table (TOML)")
    p.add_argument("--seed", type=seed_arg, default=0, help="seed of the fleet and bootstrap")
    add_json(p, "the result")
    add_overwrite(p, "maintenance.json and the figure in --out")
    p.set_defaults(
        func=run,
        field_flags={
            "out_dir": "--out", "utilisation_fh_per_year": "--utilisation",
            "flying_days_per_year": "--flying-days", "inspection_interval_fh": "--inspection-interval",
            "interval_fh": "--intervals", "intervals_fh": "--intervals", "margin_fh": "--margin",
            "p": "--p-values", "p_values": "--p-values",
        },
    )  # fmt: skip


def _fig(row: dict[str, Any], key: str, fmt: str) -> str:
    v, ci = row.get(key), row.get(f"{key}_ci")
    if v is None:
        return "n/a"
    return format(v, fmt) + (f" [{format(ci[0], fmt)}, {format(ci[1], fmt)}]" if ci else "")


def run(args: argparse.Namespace) -> int:
    """Run the sub-command; returns the exit code."""
    check_new("json", args.json, args.overwrite)
    result = run_maintenance(
        args.study, args.out, feature=args.feature, policies=args.policies,
        helicopters=args.helicopters, years=args.years, utilisation_fh_per_year=args.utilisation,
        flying_days_per_year=args.flying_days, inspection_interval_fh=args.inspection_interval,
        intervals_fh=args.intervals, p_values=args.p_values, margin_fh=args.margin,
        costs=args.costs, seed=args.seed, overwrite=args.overwrite,
    )  # fmt: skip
    out = human(args)
    payload = result.to_json()
    for row in payload["policies"]:
        par = "" if row["parameter"] is None else f" {row['parameter']:g}"
        mark = " (chosen on development)" if row.get("selected") else ""
        print(
            f"{row['name']}{par}{mark}: {_fig(row, 'cost_per_fh', '.3f')} EUR/fh, in-flight "
            f"{_fig(row, 'in_flight_events_per_1e5_fh', '.1f')} /1e5 fh, life used "
            f"{_fig(row, 'life_used_fraction', '.3f')}",
            file=out,
        )
    for s in payload["savings"]:
        if s.get("condition_based_p") is None:
            print(f"vs {s['against']}: {s.get('note')}", file=out)
            continue
        print(
            f"saving of condition-based p={s['condition_based_p']:g} vs {s['against']} "
            f"({s['against_parameter_fh']:.0f} fh): {_fig(s, 'saving_eur_per_fh', '.3f')} EUR/fh "
            f"({_fig(s, 'saving_fraction', '.2f')})",
            file=out,
        )
    if args.json:
        write_json(args.json, payload)
    print(f"maintenance -> {args.out}", file=out)
    return 0
