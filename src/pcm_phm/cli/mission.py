"""``pcm-phm mission``: one drawn flight of a mission, its phases and actuator commands, as a
figure; :func:`pcm_phm.api.mission_commands`."""

from __future__ import annotations

import argparse

from pcm_phm.api import mission_commands
from pcm_phm.cli._util import add_command, add_overwrite, output_path, seed_arg


def _step(text: str) -> float:
    try:
        return float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None


def register(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    p = add_command(
        sub,
        "mission",
        "draw a mission's phases over time and its actuator commands",
        "pcm-phm mission training --out training.png --seed 3",
    )
    p.add_argument(
        "name", metavar="NAME",
        help="mission of scenarios/missions.toml: offshore, ems_sar, training, utility",
    )  # fmt: skip
    p.add_argument("--out", required=True, metavar="FILE", help="figure to write (.png)")
    p.add_argument("--seed", type=seed_arg, default=0, help="random seed (durations, commands)")
    p.add_argument("--step", type=_step, default=0.1, help="sample step of the commands [s]")
    add_overwrite(p)
    p.set_defaults(func=run, field_flags={"mission": "NAME"})


def run(args: argparse.Namespace) -> int:
    # lazy: the mission table (about 30 ms); not at the CLI's start-up
    from pcm_phm.scenarios.missions import get_mission

    get_mission(args.name)  # a bad name before any work
    out = output_path("--out", args.out, (".png",), args.overwrite)
    cmd = mission_commands(args.name, args.seed, plot=out, step=args.step)
    flight_s = cmd.phases[-1].start_s + cmd.phases[-1].duration_s
    print(
        f"{out}: mission {cmd.mission}, {len(cmd.phases)} phases, {flight_s / 60.0:.1f} min; "
        "phases: " + ", ".join(dict.fromkeys(fp.phase.name for fp in cmd.phases))
    )
    return 0
