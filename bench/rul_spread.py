"""The calibration of the reported RUL intervals' width on the development fleet.

Each prediction's percentiles about its median, rescaled by f / f0 (f0 the spread factor the
study's predictions were made with, their ``settings.rul_spread``, 1 before the calibration):
the 50 % and 90 % coverage of the development fleet's predictions at each factor f of the grid,
and the factor whose mean 90 % coverage over the features is nearest 0.90 (the default
``pcm_phm.pipeline.config.RUL_SPREAD``). The spread map is monotone, so a percentile of the
rescaled distribution is the rescaled percentile: no prognosis is rerun. The evaluation fleet
is never read here.

    python bench/rul_spread.py --dir study-output
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
import pandas as pd


def coverages(pred: pd.DataFrame, factor: float) -> tuple[float, float]:
    """(50 %, 90 %) coverage of the rows with their spread about the median times ``factor``."""
    m, rt = pred["rul_median_fh"], pred["rul_true_fh"]

    def inside(lo: str, hi: str) -> float:
        a, b = m + factor * (pred[lo] - m), m + factor * (pred[hi] - m)
        return float(((rt >= a) & (rt <= b)).mean())

    return inside("rul_p25_fh", "rul_p75_fh"), inside("rul_p05_fh", "rul_p95_fh")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--dir", default="study-output", help="study folder (development/)")
    ap.add_argument("--features", nargs="+", default=["F_co", "F_AS"])
    ap.add_argument("--factors", nargs="+", type=float, default=[1.0, 0.9, 0.8, 0.7, 0.6])
    args = ap.parse_args()
    cov90: dict[float, list[float]] = {f: [] for f in args.factors}
    for feat in args.features:
        folder = Path(args.dir) / "development" / f"prognosis_{feat}"
        f0 = float(
            json.loads((folder / "metrics.json").read_text())["settings"].get("rul_spread", 1.0)
        )
        pred = pd.read_parquet(folder / "predictions.parquet")
        print(f"{feat} (predictions made with the factor {f0:g}, {len(pred)} rows)")
        for f in args.factors:
            c50, c90 = coverages(pred, f / f0)
            cov90[f].append(c90)
            print(f"  factor {f:4.2f}: coverage 50 % {c50:.3f}, 90 % {c90:.3f}")
    best = min(args.factors, key=lambda f: abs(float(np.mean(cov90[f])) - 0.90))
    print(f"factor whose mean 90 % coverage is nearest 0.90: {best:g} "
          f"({float(np.mean(cov90[best])):.3f})")  # fmt: skip


if __name__ == "__main__":
    main()
