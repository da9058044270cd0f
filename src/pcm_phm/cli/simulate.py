"""``pcm-phm simulate``: one PCM snapshot to Parquet (and optionally a figure); :func:`pcm_phm.api.simulate`."""

from __future__ import annotations

import argparse
import math
import sys

from pcm_phm.api import simulate, simulation_size_bytes
from pcm_phm.cli._util import add_command, add_overwrite, output_path, seed_arg
from pcm_phm.cli.database import size_text
from pcm_phm.errors import InputError
from pcm_phm.io import atomic_path
from pcm_phm.physics.faults import FAULT_KINDS, SENSOR_PLACES, fault_table
from pcm_phm.physics.params import load_params

LARGE_OUTPUT_BYTES = 100e6
"""Above this estimated table size [B] simulate warns before it starts."""
SECONDS_PER_SIMULATED_S = 0.017
"""Wall time per simulated second on the 2-core reference machine [s/s] (2000 s took 34 s)."""


def _float(text: str) -> float:
    try:
        return float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None


def _fault_help() -> list[str]:
    """One ``KIND[:WHERE] [low, high] unit`` entry per fault kind, for ``--help``."""
    rows = []
    for row in fault_table():
        kind = FAULT_KINDS[row["kind"]]
        sensor = kind.component == "sensor"
        where = (":SENSOR" if sensor else ":{" + ",".join(kind.places) + "}") if kind.places else ""
        if kind.scale == "span":
            allowed = f"[{kind.low:g}, {kind.high:g}] x span"
        elif kind.scale == "sensor_range":
            allowed = "in the sensor's range"
        else:
            allowed = f"[{row['low']:.3g}, {row['high']:.3g}]"
        rows.append(f"{row['kind']}{where} {allowed} {row['unit']}")
    rows.append("SENSOR one of " + ", ".join(SENSOR_PLACES))
    return rows


def register(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    p = add_command(
        sub,
        "simulate",
        "simulate one PCM snapshot with a clogging HP filter",
        "pcm-phm simulate --occlusion 0.4 --condition hover --duration 2 --out snap.parquet "
        "--plot snap.png\n"
        "pcm-phm simulate --occlusion 0.4 --mission ems_sar --phase winch_hover --out snap.parquet\n"
        "pcm-phm simulate --occlusion 0.2 --fault actuator_leak:mra2:5e-13 "
        "--fault sensor_bias:dp_hp_filter:2000 --out snap.parquet",
    )
    p.add_argument(
        "--occlusion", type=_float, required=True, help="HP-filter layer-1 occlusion in [0, 1] [-]"
    )
    p.add_argument(
        "--condition",
        default="cruise",
        help="operating condition: ground, takeoff_climb, hover, cruise, manoeuvre, "
        "descent_landing",
    )
    p.add_argument(
        "--mission", default=None,
        help="mission of scenarios/missions.toml (offshore, ems_sar, training, utility): with "
        "--phase, a snapshot of that phase (its condition replaces --condition; pilot and "
        "gust-stabilisation commands)",
    )  # fmt: skip
    p.add_argument(
        "--phase", default=None,
        help="phase of --mission (e.g. winch_hover); `pcm-phm mission NAME` draws them",
    )  # fmt: skip
    p.add_argument("--duration", type=_float, default=2.0, help="simulated time [s]")
    p.add_argument("--seed", type=seed_arg, default=0, help="random seed (commands, sensor noise)")
    p.add_argument(
        "--temperature", type=_float, default=None,
        help="oil temperature [degC] (default: the condition's mean)",
    )  # fmt: skip
    p.add_argument(
        "--params", default=None, metavar="FILE",
        help="parameter table (TOML) (default: the packaged physics/params.toml)",
    )  # fmt: skip
    p.add_argument(
        "--fault", dest="faults", action="append", default=None,
        metavar="KIND[:WHERE]:SEVERITY",
        help="inject a fault (repeatable; severity in the kind's unit, 0 = healthy): "
        + "; ".join(_fault_help()),
    )  # fmt: skip
    p.add_argument("--out", required=True, metavar="FILE", help="output table (.parquet)")
    p.add_argument("--plot", default=None, metavar="FILE", help="figure of the snapshot (.png)")
    add_overwrite(p)
    p.set_defaults(func=run, field_flags={"temperature_c": "--temperature"})


def run(args: argparse.Namespace) -> int:
    if not math.isfinite(args.duration) or args.duration <= 0:
        raise InputError("--duration", args.duration, "a number of seconds > 0")
    out = output_path("--out", args.out, (".parquet",), args.overwrite)
    plot = output_path("--plot", args.plot, (".png",), args.overwrite) if args.plot else None
    params = load_params(args.params) if args.params else None
    size = simulation_size_bytes(args.duration, params)
    if size > LARGE_OUTPUT_BYTES:
        print(
            f"pcm-phm simulate: warning: --duration {args.duration:g} s gives a table of about "
            f"{size_text(size)} in memory (rows x columns x 8 bytes) and takes about "
            f"{args.duration * SECONDS_PER_SIMULATED_S:.0f} s; --duration is in seconds",
            file=sys.stderr,
        )
    res = simulate(
        args.occlusion, args.condition, args.duration, args.seed,
        temperature_c=args.temperature, params=params, mission=args.mission, phase=args.phase,
        faults=args.faults,
    )  # fmt: skip
    df = res.to_pandas()
    with atomic_path(out) as tmp:
        df.to_parquet(tmp, index=False)
    if plot is not None:
        res.plot(plot)  # written atomically
    where = (
        res.condition if args.mission is None else f"{args.mission}/{args.phase} ({res.condition})"
    )
    if res.info.get("faults"):
        where += ", faults " + ", ".join(res.info["faults"])
    print(
        f"{out}: {len(df)} rows x {df.shape[1]} columns, {where}, occlusion {res.occlusion:.3f}; "
        f"mean HP-filter dP {df['dp_hp_filter_pa'].mean() / 1e5:.4f} bar, "
        f"mean filter flow {df['true_q_hp_filter_m3s'].mean() * 6e4:.2f} L/min, "
        f"mean supply {df['p_supply_pa'].mean() / 1e5:.1f} bar"
    )
    return 0
