"""A long run through the EIF: 10^6 IMU samples (83 min at 200 Hz) with the inclinometer and
odometry, in one batch call. Checks that every recorded state is finite and every variance positive
(the information matrix stayed symmetric positive definite: a failed Cholesky factorisation is an
error), and reports the time and the peak memory with a low output rate.

Run: python3 benches/bench_fusion_long.py [--samples 1000000] [--output-every 2000]
"""

from __future__ import annotations

import argparse
import resource
import time

import numpy as np
from bench_fusion import long_log

from solero import fusion


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--samples", type=int, default=1_000_000)
    ap.add_argument("--output-every", type=int, default=2000)
    args = ap.parse_args()
    log, odo = long_log(args.samples / 200.0 / 60.0)
    rss0 = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    t0 = time.perf_counter()
    res = fusion.run(log, ("imu", "inclinometer", "odometry"), odometry=odo, output_every=args.output_every)
    dt = time.perf_counter() - t0
    peak = (resource.getrusage(resource.RUSAGE_SELF).ru_maxrss - rss0) / 1024
    finite = bool(np.all(np.isfinite(res.states)) and np.all(np.isfinite(res.std)))
    positive = bool(np.all(res.std > 0))
    print(
        f"{len(log.imu.t)} IMU samples, {len(res.diagnostics['t'])} updates in {dt:.1f} s; {len(res.trajectory)} "
        f"outputs all finite: {finite}, all variances > 0: {positive}; peak memory +{peak:.0f} MB"
    )
    return 0 if finite and positive else 1


if __name__ == "__main__":
    raise SystemExit(main())
