"""Is a run where odometry + IMU ends farther from the goal than odometry alone bad luck or the
ground? (issue #15's per-run Must, the strict xfail in ``tests/test_fusion_sim.py``.) The runs that
fail it, driven again over the same terrain with other sensor-noise seeds (``Rover(terrain,
seed=s)``): where the fused error is worse at every seed the terrain decides it, where the two means
agree it is noise.

    python3 benches/fusion_seed_spread.py              # seeds 0-7, about 35 s
    python3 benches/fusion_seed_spread.py --seeds 4

Measured 2026-12-17 (seeds 0-7): random ground 2, odometry 16.3 +- 1.7 mm against fused 37.1 +-
10.6 mm, worse at 8 of 8; random ground 3, 19.5 +- 2.4 against 38.7 +- 16.3 mm, 8 of 8; the 2 cm
block, 5.7 +- 1.5 against 5.8 +- 2.4 mm, 3 of 8.
"""

from __future__ import annotations

import argparse

import numpy as np

from solero import evaluate, fusion, odometry
from solero.experiments.odometry import RANDOM_GROUND_WAYPOINTS, RUN_OUT_M
from solero.sim import Rover, Terrain

#: The runs of tests/test_fusion_sim.py that were worse fused: terrain, waypoints, drive options.
CASES = {
    "random ground 2": (lambda: Terrain.random(2), RANDOM_GROUND_WAYPOINTS, {}),
    "random ground 3": (lambda: Terrain.random(3), RANDOM_GROUND_WAYPOINTS, {}),
    "2 cm block": (lambda: Terrain.steps([0.02], [0.6], lengths=0.5), [(1.8, 0.0)], {"timeout": 80}),
}


def goal_error_mm(traj, truth) -> float:
    return float(np.linalg.norm(evaluate.position_errors(traj, truth)[1][-1])) * 1e3


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seeds", type=int, default=8, help="sensor-noise seeds 0..N-1 (default 8)")
    args = ap.parse_args()
    print(f"{'terrain':16s} {'odometry, mm':>16s} {'fused, mm':>16s}  fused worse")
    for name, (terrain, waypoints, kw) in CASES.items():
        rows = []
        for seed in range(args.seeds):
            log = Rover(terrain(), seed=seed).drive(waypoints, speed=0.1, run_out=RUN_OUT_M, **kw)
            if not log.meta["completed"]:
                print(f"  {name}, seed {seed}: {log.meta['reason']} (left out)")
                continue
            odo = odometry.run(log, "3d")
            fused = fusion.run(log, ("imu", "inclinometer", "odometry"), odometry=odo)
            rows.append((goal_error_mm(odo, log.truth), goal_error_mm(fused.trajectory, log.truth)))
        r = np.array(rows)
        print(
            f"{name:16s} {r[:, 0].mean():8.1f} +- {r[:, 0].std():4.1f} {r[:, 1].mean():8.1f} +- {r[:, 1].std():4.1f}"
            f"  {int(np.sum(r[:, 1] > r[:, 0]))} of {len(r)}"
        )


if __name__ == "__main__":
    main()
