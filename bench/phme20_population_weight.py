"""Choose the population weight of the recorded-run prognosis on the PHME20 training runs only.

Leave one condition out on the 24 training runs (each condition's 4 runs assessed by the
Monitor trained on the other 20), for each weight w of the pooled prediction
(``AssessConfig.population_weight``: w for the training runs' similarity posterior, 1 − w for the
particle filter); the held-out validation runs are never read. Prints the λ-point headline,
coverage and α-λ of the pooled method for every w, and the baselines once.

    python bench/phme20_population_weight.py --weights 0 0.25 0.5 0.75 1
"""

from __future__ import annotations

import argparse
import os
import time

from pcm_phm.records.assess import AssessConfig
from pcm_phm.records.phme20 import VALIDATION_PARTICLES, validate_phme20

KEYS = ("ra_lambda", "ra_lambda_0.25", "ra_lambda_0.5", "ra_lambda_0.75", "ra_mean_0.9",
        "coverage_90", "alpha_lambda_pass_rate")  # fmt: skip


def _row(label: str, s: dict) -> str:
    cells = "".join(f"{'-' if s.get(k) is None else format(s[k], '.3f'):>14}" for k in KEYS)
    return f"  {label:<22}{cells}"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--weights", type=float, nargs="+", default=[0.0, 0.25, 0.5, 0.75, 1.0])
    ap.add_argument("--particles", type=int, default=VALIDATION_PARTICLES)
    ap.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    args = ap.parse_args()
    print("PHME20 leave one condition out, training runs only")
    print(f"  {'predictor':<22}" + "".join(f"{k[:12]:>14}" for k in KEYS))
    for i, w in enumerate(args.weights):
        t0 = time.perf_counter()
        cfg = AssessConfig(n_particles=args.particles, predict_every=2.0, population_weight=w)
        res = validate_phme20(None, config=cfg, loco=True, validation=False, workers=args.workers)
        s = res["loco"]
        print(_row(f"pooled w={w:g}", s["method"]) + f"   ({time.perf_counter() - t0:.0f} s)")
        if i == len(args.weights) - 1:
            for name, b in s["baselines"].items():
                print(_row(name, b))


if __name__ == "__main__":
    main()
