"""Throughput of the causal online Monitor on a PHME20 run: one call, chunks, sample by sample.

For a training-run prior (23 runs) and one held-out training run (Sample01, 325 s at 10 Hz), it
prints the wall time of assessing the whole run fed in one call, in 1-s chunks (10 samples) and
sample by sample, the samples per second, and the ratio to real time (how many such filters one
core could monitor live). All three give the same rows (checked here too).

    .venv/bin/python bench/monitor_speed.py [--particles 1000] [--repeats 3]
"""

from __future__ import annotations

import argparse
import time

import pandas as pd

from pcm_phm.records.assess import AssessConfig, Monitor, learn_prior
from pcm_phm.records.phme20 import find_data_dir
from pcm_phm.records.readers import load_phme20


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--particles", type=int, default=1000)
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args()
    data = load_phme20(find_data_dir(None))
    run = next(r for r in data.training if r.meta["sample"] == 1)
    train = [r for r in data.training if r is not run]
    cfg = AssessConfig(n_particles=args.particles, predict_every=2.0)
    prior = learn_prior(train, data.failure_dp_pa, cfg)
    flow = run.flow
    assert flow is not None
    duration = float(run.time[-1] - run.time[0])

    def feed(chunk: int) -> pd.DataFrame:
        mon = Monitor(data.failure_dp_pa, prior, cfg)
        n = run.time.size
        step = n if chunk <= 0 else chunk
        for k in range(0, n, step):
            mon.update(run.time[k : k + step], run.dp_pa[k : k + step], flow[k : k + step])
        return mon.rows

    reference = feed(0)
    print(f"{run.name}: {run.time.size} samples, {duration:.0f} s, {args.particles} particles")
    print(f"{'feeding':>16} {'best [s]':>9} {'samples/s':>10} {'x real time':>12}")
    for label, chunk in (("one call", 0), ("1-s chunks", 10), ("sample by sample", 1)):
        best = float("inf")
        for _ in range(args.repeats):
            t0 = time.perf_counter()
            rows = feed(chunk)
            best = min(best, time.perf_counter() - t0)
        pd.testing.assert_frame_equal(rows, reference)
        print(f"{label:>16} {best:9.3f} {run.time.size / best:10.0f} {duration / best:12.0f}")


if __name__ == "__main__":
    main()
