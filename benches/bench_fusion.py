"""Fusion speed: solero's EIF against the filterpy EKF of the same model, and a long log in batch.

1. One filter cycle (predict + IMU update + odometry update), online from Python: solero's
   ``RoverFilter`` against ``solero.reference.filterpy_ekf.ReferenceEKF`` on the same synthetic
   readings, in the same process; median time per cycle and the ratio. Goal: at least 50x faster.
2. A 10-minute 200 Hz log (120 000 IMU samples, inclinometer 50 Hz, odometry 10 Hz) through
   ``solero.fusion.run`` (one call into Rust). Goal: under 2 s.

Run: python3 benches/bench_fusion.py [--cycles 2000] [--repeat 5] [--minutes 10]
"""

from __future__ import annotations

import argparse
import os
import platform
import resource
import statistics
import time

import numpy as np

import solero
from solero import fusion
from solero.log import SensorLog
from solero.reference.filterpy_ekf import ReferenceEKF
from solero.trajectory import Trajectory


def readings(n: int, rate: float) -> dict[str, np.ndarray]:
    """A rover-like motion: forward at 0.1 m/s with pitching and a slow turn."""
    t = np.arange(1, n + 1) / rate
    gyro = np.c_[0.02 * np.sin(0.7 * t), 0.05 * np.cos(1.3 * t), 0.02 + 0.01 * np.sin(0.2 * t)]
    accel = np.c_[0.1 * np.sin(1.1 * t), 0.02 * np.cos(0.9 * t), 9.81 + 0.05 * np.sin(2.0 * t)]
    return {"t": t, "gyro": gyro, "accel": accel}


def one_filter(f, r: dict, k: int) -> None:
    t = r["t"][k]
    f.update_imu(t, r["gyro"][k], r["accel"][k])
    f.update_odometry(t, np.array([0.1, 0.0, 0.0]), 0.02)


def per_cycle(make, r: dict, cycles: int, repeat: int) -> float:
    times = []
    for _ in range(repeat):
        f = make()
        t0 = time.perf_counter()
        for k in range(cycles):
            one_filter(f, r, k)
        times.append((time.perf_counter() - t0) / cycles)
    return statistics.median(times)


def long_log(minutes: float) -> tuple[SensorLog, Trajectory]:
    n = int(minutes * 60 * 200)
    r = readings(n, 200.0)
    t50 = r["t"][::4]
    streams = {
        "imu": {"t": r["t"], "gyro": r["gyro"], "accel": r["accel"]},
        "inclinometer": {"t": t50, "roll": 0.01 * np.sin(t50), "pitch": 0.02 * np.cos(t50)},
    }
    t_odo = r["t"][::4]
    poses = np.zeros((len(t_odo), 7))
    poses[:, 0] = 0.1 * t_odo
    poses[:, 3] = 1.0
    return SensorLog(streams, {}), Trajectory(t_odo, poses)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cycles", type=int, default=2000)
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--minutes", type=float, default=10.0)
    args = ap.parse_args()
    print(f"solero {solero.__version__}; {platform.machine()}, {os.cpu_count()} cores; median of {args.repeat}")
    r = readings(args.cycles, 100.0)
    x0, P0 = fusion.initial_state()
    eif = per_cycle(lambda: fusion.RoverFilter(0.0, x0, P0), r, args.cycles, args.repeat)
    ekf = per_cycle(lambda: ReferenceEKF(0.0, x0, P0), r, args.cycles, args.repeat)
    print(
        f"predict + IMU + odometry update: solero {eif * 1e6:8.1f} us, filterpy EKF {ekf * 1e6:8.1f} us, ratio {ekf / eif:5.1f}x"
    )
    log, odo = long_log(args.minutes)
    n_imu = len(log.imu.t)
    # output every 20th time first: the peak resident memory only grows, so the smaller run goes first
    for every in (20, 1):
        times = []
        rss0 = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
        for _ in range(max(1, args.repeat // 2)):
            t0 = time.perf_counter()
            res = fusion.run(log, ("imu", "inclinometer", "odometry"), odometry=odo, output_every=every)
            times.append(time.perf_counter() - t0)
        peak = (resource.getrusage(resource.RUSAGE_SELF).ru_maxrss - rss0) / 1024
        med = statistics.median(times)
        print(
            f"batch, output every {every:2d}: {args.minutes:g} min at 200 Hz ({n_imu} IMU samples, "
            f"{len(res.diagnostics['t'])} updates, {len(res.trajectory)} outputs) in {med:.2f} s "
            f"({n_imu / med / 1e3:.1f} k IMU samples/s); peak memory +{peak:.0f} MB"
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
