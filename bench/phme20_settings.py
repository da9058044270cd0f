"""Choose the PHME20 HI-model settings by leave-one-condition-out on the training runs only.

The PHME20 validation runs are a held-out test set: this script never reads them. For every
combination of the grid below it runs leave-one-condition-out (learn the prior on 20 training
runs of five conditions, assess the 4 runs of the sixth causally with the online Monitor, for
each of the six conditions) and prints RA at λ = 0.25/0.5/0.75, the α-λ pass rate and the 90 %
coverage, each mean over the 24 runs with its 95 % bootstrap interval. Rule: among the settings whose
LOCO 90 % coverage is at least 0.85 (calibrated intervals first), the one with the highest
LOCO RA(λ = 0.5) is confirmed against the default of
:func:`pcm_phm.records.hi_model.fit_hi_prior` on ``CONFIRM_SEEDS`` more filter seeds (a maximum
over 36 figures, each with a Monte-Carlo spread of about ±0.01 at 1000 particles, is biased
upwards); it replaces the default only if its mean RA(0.5) over all seeds exceeds the
default's by more than twice the standard error of that difference. The decision is printed
last.

    .venv/bin/python bench/phme20_settings.py [--particles 1000] [--quick]
"""

from __future__ import annotations

import argparse
import itertools
import time

import numpy as np

from pcm_phm.records.assess import AssessConfig
from pcm_phm.records.phme20 import validate_phme20

GRID = {
    "noise_inflation": (1.5, 2.0, 3.0),
    "rate_walk": (0.05, 0.15, 0.3),
    "switch_per_life": (0.0, 1.0),
    "clock_noise": (0.01, 0.02),
}
QUICK_GRID = {"noise_inflation": (2.0, 3.0), "rate_walk": (0.15,), "switch_per_life": (1.0,)}
MIN_COVERAGE_90 = 0.85
CONFIRM_SEEDS = (1, 2, 3)
DEFAULT = {"noise_inflation": 2.0, "rate_walk": 0.15, "switch_per_life": 1.0, "clock_noise": 0.02}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--particles", type=int, default=1000)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--quick", action="store_true", help="a 2-point grid (smoke run)")
    args = ap.parse_args()
    grid = QUICK_GRID if args.quick else GRID
    names = list(grid)
    config = AssessConfig(n_particles=args.particles, predict_every=2.0, seed=args.seed)
    print(f"LOCO on the 24 PHME20 training runs, {args.particles} particles; grid {grid}")
    header = "  ".join(f"{n:>15}" for n in names)
    print(
        f"{header}  {'RA0.25':>6} {'RA0.5 [95% CI]':>21} {'RA0.75':>6} {'a-l':>5} {'cov90':>5} {'s':>5}"
    )
    results = []
    for values in itertools.product(*(grid[n] for n in names)):
        options = dict(zip(names, values, strict=True))
        t0 = time.perf_counter()
        res = validate_phme20(config=config, loco=True, validation=False, prior_options=options)
        s = res["loco"]["method"]
        ci = s["ra_lambda_0.5_ci"]
        results.append((options, s))
        cells = "  ".join(f"{v:>15g}" for v in values)
        print(
            f"{cells}  {s['ra_lambda_0.25']:6.3f} {s['ra_lambda_0.5']:6.3f} "
            f"[{ci[0]:.3f}, {ci[1]:.3f}] {s['ra_lambda_0.75']:6.3f} "
            f"{s['alpha_lambda_pass_rate_0.5']:5.2f} {s['coverage_90']:5.2f} "
            f"{time.perf_counter() - t0:5.1f}",
            flush=True,
        )
    ok = [r for r in results if r[1]["coverage_90"] >= MIN_COVERAGE_90] or results
    best = max(ok, key=lambda r: r[1]["ra_lambda_0.5"])
    default = next((r for r in results if r[0] == {k: DEFAULT[k] for k in names}), None)
    print(f"best (max LOCO RA(0.5) with coverage_90 >= {MIN_COVERAGE_90}): {best[0]}")
    print(f"  LOCO RA(0.5) {best[1]['ra_lambda_0.5']:.3f} {best[1]['ra_lambda_0.5_ci']}")
    if default is None or best[0] == default[0]:
        print("the best is the default: keep it")
        return
    pair = {"best": [best[1]["ra_lambda_0.5"]], "default": [default[1]["ra_lambda_0.5"]]}
    for seed in CONFIRM_SEEDS:
        cfg = AssessConfig(n_particles=args.particles, predict_every=2.0, seed=seed)
        for label, options in (("best", best[0]), ("default", default[0])):
            res = validate_phme20(config=cfg, loco=True, validation=False, prior_options=options)
            pair[label].append(res["loco"]["method"]["ra_lambda_0.5"])
        print(f"seed {seed}: best {pair['best'][-1]:.3f}, default {pair['default'][-1]:.3f}")
    diff = np.array(pair["best"]) - np.array(pair["default"])
    se = float(diff.std(ddof=1) / np.sqrt(diff.size))
    change = float(diff.mean()) > 2.0 * se
    print(
        f"mean gain of the best over {diff.size} seeds {diff.mean():+.4f} (2 SE {2 * se:.4f}) -> "
        + ("change the default to the best" if change else f"keep the default {DEFAULT}")
    )


if __name__ == "__main__":
    main()
