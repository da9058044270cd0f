"""The fleet's filter life (docs/missions.md): end of life of the testing plan's units, flying an
independent condition every hour (``usage = "conditions"``: the paper's one-source model, the
actuators' debris through a fixed LP pass) and flying missions (``usage = "missions"``: the pump,
the actuators and the servicing fluid as debris sources, capture by size), against the
replacement interval; what each source contributes; and how the life depends on the mission.

    python bench/fleet_life.py [--units 100] [--seed 0] [--workers 2]

Prints per fleet the median, mean (bootstrap 95 % interval), coefficient of variation and range
of the lives [h], the share clogged by the 3000 h interval, and the seconds per unit; for the
mission fleet the mean share [min, max] of each source in the debris the HP filter holds at end
of life. Then, for the nominal unit (nominal parameters and debris parameters, intensities 1, each
phase at its condition's mean oil temperature), its debris per operating hour by source and its
life flying one mission only, each mission of the library. The lives are the database histories'
own (the same random streams).
"""

from __future__ import annotations

import argparse
import math
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import replace

import numpy as np

from pcm_phm.scenarios.debris import INTERVAL_FH, DebrisModel
from pcm_phm.scenarios.debris_sources import SOURCES


def unit_life(args: tuple[dict, int, int, int]) -> tuple[float, list[float]]:
    """(end of life [h], debris the HP filter holds of each source then [m^3]) of unit ``i`` of a
    testing plan of ``units`` units, seed ``seed`` and ``[testing]`` config ``cfg``: the database
    history's own draws (``args`` = (cfg, units, seed, i); a conditions fleet holds no sources)."""
    from pcm_phm.campaigns.plans import testing_plan
    from pcm_phm.campaigns.trajectories import _trajectory, _unit

    cfg, units, seed, i = args
    plan = testing_plan(units, 0, seed=seed, config={"testing": cfg})
    unit, _, phi_crit, streams = _unit(plan, i)
    flown, _, _, _, eol, _ = _trajectory(plan, i, unit, streams[3], phi_crit)
    if flown is None:
        return eol, []
    log = flown[1]
    t_end = eol if math.isfinite(eol) else float(log.knots_fh[-1])
    return eol, log.captured_at(t_end).tolist()


def _nominal_by_mission() -> None:
    from pcm_phm.campaigns.calibration import _mission_wear_coefficient
    from pcm_phm.campaigns.debris_rates import phase_source_rates
    from pcm_phm.campaigns.plan_config import _context, _fleet_constants
    from pcm_phm.physics.fluid import get_fluid
    from pcm_phm.scenarios.debris import debris_for_occlusion
    from pcm_phm.scenarios.debris_sources import (
        default_debris_sources,
        effective_diameter,
        film_factor,
        source_transport,
    )
    from pcm_phm.scenarios.missions import UnitUsage, default_missions
    from pcm_phm.scenarios.usage import mission_rate

    params, conditions, _, debris = _context()
    src, lib = default_debris_sources(), default_missions()
    phi_crit = float(_fleet_constants(params)["phi_crit"])
    k = _mission_wear_coefficient(phi_crit)
    fluid = get_fluid(params.fluid.name)
    mu_ref = float(fluid.dynamic_viscosity_pa_s(src.film_reference_c))
    capture, d32 = source_transport(src)
    ingress = src.external_leak_m3_per_fh * src.fluid_particle_volume_fraction
    print("nominal unit, one mission only (debris per operating hour [mm^3/1000 h]; life):")
    for name in sorted(lib.missions):
        usage = UnitUsage({name: 1.0}, 1.0, 1.0)
        raw = phase_source_rates(params, conditions, src, lib, usage, 20261216, k * np.ones(2), 4)
        rates = {}
        for (m, p), r in raw.items():
            t_c = conditions[lib.mission(m).phases[p].condition].oil_temperature_mean_c
            mu = float(fluid.dynamic_viscosity_pa_s(t_c))
            rates[(m, p)] = r * float(film_factor(mu, mu_ref, src.film_exponent))
        gen = np.append(np.asarray(mission_rate(lib.mission(name), rates)), ingress)  # type: ignore[arg-type]
        held = capture * gen
        d = float(effective_diameter(held, d32, float(d32.max())))
        life = (
            debris_for_occlusion(phi_crit, params, replace(debris, particle_diameter_m=d))
            / held.sum()
        )
        parts = ", ".join(
            f"{s} {g * 1e12:.2f} generated / {h * 1e12:.2f} held"
            for s, g, h in zip(SOURCES, gen, held, strict=True)
        )
        print(f"  {name}: {parts}; life {life:.0f} h")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--units", type=int, default=100)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--workers", type=int, default=2)
    args = ap.parse_args()
    print(
        f"nominal life {DebrisModel().target_eol_fh:.0f} h; replacement interval (AC 43.13-1B "
        f"pressure filter) {INTERVAL_FH:.0f} h"
    )
    fleets = {
        "conditions, closed-form debris (the paper's one-source model)": {},
        "missions (debris sources)": {"usage": "missions"},
    }
    rng = np.random.default_rng(args.seed)
    for name, cfg in fleets.items():
        t0 = time.perf_counter()
        with ProcessPoolExecutor(args.workers) as pool:
            out = list(
                pool.map(unit_life, [(cfg, args.units, args.seed, i) for i in range(args.units)])
            )
        dt = (time.perf_counter() - t0) / args.units * args.workers
        lives = np.array([o[0] for o in out])
        ok = lives[np.isfinite(lives)]
        boot = [rng.choice(ok, len(ok)).mean() for _ in range(2000)]
        lo, hi = np.percentile(boot, [2.5, 97.5])
        clogged = int(np.sum(lives <= INTERVAL_FH))
        print(
            f"{name}: n {len(ok)} (censored {len(lives) - len(ok)}), median {np.median(ok):.0f} h, "
            f"mean {ok.mean():.0f} h [{lo:.0f}, {hi:.0f}], cv {ok.std(ddof=1) / ok.mean():.2f}, "
            f"range {ok.min():.0f}-{ok.max():.0f} h, clogged by {INTERVAL_FH:.0f} h: "
            f"{clogged}/{len(lives)}, {dt:.2f} s/unit"
        )
        if out[0][1]:
            held = np.array([o[1] for o in out])
            frac = held / held.sum(axis=1, keepdims=True)
            print(
                "  held at end of life by source (mean [min, max]): "
                + ", ".join(
                    f"{s} {frac[:, j].mean():.3f} [{frac[:, j].min():.3f}, {frac[:, j].max():.3f}]"
                    for j, s in enumerate(SOURCES)
                )
            )
    _nominal_by_mission()


if __name__ == "__main__":
    main()
