"""Torque optimiser speed: median time per control cycle, solero (Rust: its own dense simplex, clarabel
as the fallback) against the same problem solved with scipy (HiGHS LPs in a bisection on the ratio), in the same process.

The issue's goal is a median of 200 µs or less per cycle. The input is a sequence of states of a
rover driving over rolling ground at 50 Hz (slowly changing pitch, roll, bogie and fork angles and
contact angles), so the warm start sees what it would see in the control loop. The solero time is
the wall time of ``TorqueOptimizer.solve`` from Python (model, LPs and the numpy boundary); the
Rust-internal time (``solve_time_s``) is reported too. Both answers are compared: the ratio must
agree within 1e-6.

Run: python3 benches/bench_traction.py [--cycles 500] [--scipy-cycles 40]
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import sys
import time
from pathlib import Path

import numpy as np

import solero
from solero import traction as tr
from solero.sim import fork_spring, load_geometry, part_masses

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests"))
from test_traction import scipy_optimum  # the reference formulation, defined once


def states(n: int) -> list[tr.TractionState]:
    out = []
    spring = fork_spring()(0.0)
    for k in range(n):
        s = 0.1 * k * 0.02  # metres travelled at 0.1 m/s, 50 Hz
        out.append(
            tr.TractionState(
                bogie=[0.15 * np.sin(3 * s), 0.15 * np.sin(3 * s + 1)],
                fork=0.1 * np.sin(2 * s),
                steering=[0.0, 0.0],
                roll=0.08 * np.sin(1.3 * s),
                pitch=0.2 * np.sin(1.7 * s),
                contact_angle=0.2 * np.sin(2.5 * s + np.arange(6)),
                fork_spring_torque_nm=spring * (1 + 0.2 * np.sin(2 * s)),
            )
        )
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cycles", type=int, default=500)
    ap.add_argument("--scipy-cycles", type=int, default=40)
    args = ap.parse_args()
    geom = load_geometry()
    seq = states(args.cycles)
    print(f"solero {solero.__version__}; {platform.machine()}, {os.cpu_count()} cores; {args.cycles} cycles")
    for variant in ("paper", "full3d"):
        bench(geom, seq, variant, args.scipy_cycles)
    return 0


def measure(geom: solero.RoverGeometry, seq: list[tr.TractionState], variant: str, scipy_cycles: int) -> dict:
    """Median wall time per cycle of solero (warm-started, from Python) and of the scipy
    formulation on every ``len(seq) // scipy_cycles``-th state, with the LP counts and the largest
    difference of the optimum."""
    opt = tr.TorqueOptimizer(geom, part_masses(), variant=variant)
    wall, inner, lps, ratios = [], [], [], []
    for s in seq:
        t0 = time.perf_counter()
        r = opt.solve(s)
        wall.append(time.perf_counter() - t0)
        inner.append(r.solve_time_s)
        lps.append(r.lp_solves)
        ratios.append(r.ratio if r.ok else np.nan)
    W = geom.mass_kg * 9.81
    ref_wall, diffs = [], []
    step = max(1, len(seq) // scipy_cycles)
    for i in range(0, len(seq), step)[:scipy_cycles]:
        M, R = opt.model(seq[i])
        t0 = time.perf_counter()
        ref = scipy_optimum(M, R, geom.max_wheel_torque_nm, 5.0 * W, variant)
        ref_wall.append(time.perf_counter() - t0)
        if np.isfinite(ratios[i]):
            diffs.append(abs(ref - ratios[i]))
    return {
        "solero_s": statistics.median(wall),
        "solero_inner_s": statistics.median(inner),
        "scipy_s": statistics.median(ref_wall),
        "scipy_cycles": len(ref_wall),
        "lp_median": statistics.median(lps),
        "lp_mean": float(np.mean(lps)),
        "optimal_fraction": float(np.isfinite(ratios).mean()),
        "max_ratio_difference": max(diffs) if diffs else float("nan"),
    }


def bench(geom: solero.RoverGeometry, seq: list[tr.TractionState], variant: str, scipy_cycles: int) -> None:
    print(f"[variant {variant!r}]")
    m = measure(geom, seq, variant, scipy_cycles)
    med, med_in, med_ref = m["solero_s"], m["solero_inner_s"], m["scipy_s"]
    print(
        f"solero (warm-started, from Python) median {med * 1e6:8.1f} µs per cycle  (Rust inside: {med_in * 1e6:.1f} µs)"
    )
    print(
        f"  LPs per cycle: median {m['lp_median']:.0f}, mean {m['lp_mean']:.2f}; optimal in {m['optimal_fraction'] * 100:.0f} % of cycles"
    )
    print(f"scipy HiGHS bisection            median {med_ref * 1e6:8.1f} µs per cycle ({m['scipy_cycles']} cycles)")
    print(f"ratio scipy/solero: {med_ref / med:.1f}x; largest |ratio difference| {m['max_ratio_difference']:.2e}")


if __name__ == "__main__":
    raise SystemExit(main())
