"""``pcm-phm filter-curve``: the HP-filter characteristic (the seed's Fig. 2); :func:`pcm_phm.api.filter_curve`."""

from __future__ import annotations

import argparse

from pcm_phm.api import filter_curve
from pcm_phm.cli._util import add_command, add_overwrite, output_path
from pcm_phm.errors import InputError


def register(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    p = add_command(
        sub,
        "filter-curve",
        "HP-filter dP versus flow at several temperatures and occlusions",
        "pcm-phm filter-curve --plot filter.png",
    )
    p.add_argument("--plot", metavar="FILE", help="figure (.png), required")
    p.add_argument("--out", dest="plot", help=argparse.SUPPRESS)  # the old name of --plot
    p.add_argument(
        "--params", default=None, metavar="FILE",
        help="parameter table (TOML) (default: the packaged physics/params.toml)",
    )  # fmt: skip
    add_overwrite(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    # lazy: physics.plots (scipy) for one unit; not at the CLI's start-up
    from pcm_phm.physics.plots import PSI_PA

    if args.plot is None:
        raise InputError("--plot", None, "the figure to write (.png)")
    out = output_path("--plot", args.plot, (".png",), args.overwrite)
    fc = filter_curve(out, params=args.params)
    dp, (lo, hi) = fc.clean_dp_pa, fc.hazard_occlusions
    print(
        f"clean HP-filter dP at rated flow {fc.rated_flow_m3s * 6e4:.1f} L/min and 40 degC: "
        f"{dp / 1e5:.3f} bar ({dp / PSI_PA:.2f} psid)"
    )
    print(
        f"critical occlusion (70 psid): {fc.phi_crit:.4f}; hazard band (60-80 psid): "
        f"[{lo:.4f}, {hi:.4f}]"
    )
    print(f"figure: {out}")
    return 0
