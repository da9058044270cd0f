"""Where the nominal unit's life comes from: the share of the fleet that clogs by the replacement
interval (docs/missions.md "Life calibration").

    python bench/calibrate_interval.py [--units 120] [--seed 20261220] [--workers 2]

Flies ``--units`` units of a mission testing plan (the database histories' own draws,
:func:`pcm_phm.campaigns.plans.history_life`, a seed no study uses) with the packaged
``DebrisModel().target_eol_fh`` and prints their lives: the share that clogs by the interval
(``INTERVAL_FH``, 3000 h) with its Clopper-Pearson interval, the lives' quantile at each share of
the sensitivity (``CLOG_SHARES``: empirical and lognormal fit) and the nominal life that would put
each quantile at the interval. Every wear source scales with the Archard coefficient and the
servicing fluid's particles do not, so a life is not exactly inverse to it: the printed target is
the first-order one (rerun with it to check). The share by source of the captured debris at each
unit's end of life closes the table.
"""

from __future__ import annotations

import argparse
import math
import time
from concurrent.futures import ProcessPoolExecutor

import numpy as np
from fleet_life import unit_life  # the same per-unit life (bench/fleet_life.py, beside it)
from scipy import stats

from pcm_phm.evaluation.intervals import clopper_pearson
from pcm_phm.scenarios.debris import CLOG_SHARE, CLOG_SHARES, INTERVAL_FH, DebrisModel
from pcm_phm.scenarios.debris_sources import SOURCES


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--units", type=int, default=120)
    ap.add_argument("--seed", type=int, default=20261220)
    ap.add_argument("--workers", type=int, default=2)
    args = ap.parse_args()
    target = DebrisModel().target_eol_fh
    t0 = time.perf_counter()
    with ProcessPoolExecutor(args.workers) as pool:
        jobs = [({"usage": "missions"}, args.units, args.seed, i) for i in range(args.units)]
        out = list(pool.map(unit_life, jobs))
    lives = np.array([o[0] for o in out])
    captured = np.array([o[1] for o in out])
    ok = lives[np.isfinite(lives)]
    print(
        f"{args.units} units (seed {args.seed}), nominal life {target:.0f} h: lives median "
        f"{np.median(ok):.0f} h, mean {ok.mean():.0f} h, cv {ok.std(ddof=1) / ok.mean():.2f}, "
        f"range {ok.min():.0f}-{ok.max():.0f} h, censored {int(np.sum(~np.isfinite(lives)))}; "
        f"{time.perf_counter() - t0:.0f} s"
    )
    k = int(np.sum(lives <= INTERVAL_FH))
    lo, hi = clopper_pearson(k, len(lives))
    print(
        f"clogged by the {INTERVAL_FH:.0f} h interval: {k}/{len(lives)} = {k / len(lives):.3f} [{lo:.3f}, {hi:.3f}]"
    )
    mu, sd = float(np.mean(np.log(ok))), float(np.std(np.log(ok), ddof=1))
    for share in CLOG_SHARES:
        emp = float(np.quantile(ok, share))
        fit = math.exp(mu + sd * float(stats.norm.ppf(share)))
        mark = "  <- the default share" if share == CLOG_SHARE else ""
        print(
            f"share {share:.2f}: quantile {emp:.0f} h (lognormal fit {fit:.0f} h); nominal life "
            f"for it at the interval: {target * INTERVAL_FH / fit:.0f} h{mark}"
        )
    frac = captured / captured.sum(axis=1, keepdims=True)
    print(
        "captured debris by source at end of life (mean [min, max] share): "
        + ", ".join(
            f"{s} {frac[:, j].mean():.3f} [{frac[:, j].min():.3f}, {frac[:, j].max():.3f}]"
            for j, s in enumerate(SOURCES)
        )
    )


if __name__ == "__main__":
    main()
