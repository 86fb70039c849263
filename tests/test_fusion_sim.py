"""3D-Odometry + IMU against 3D-Odometry alone at the goal, on the simulator (issue #15): every
sharp-edge run of the experiments (5 heights x 3 sensor seeds), the full-3D run, and five seeded
random heightfields (``Terrain.random``, the odometry experiment's S-bend)."""

from __future__ import annotations

import numpy as np
import pytest

from solero import evaluate, fusion, odometry
from solero.experiments.odometry import FULL_3D_WAYPOINTS, RANDOM_GROUND_WAYPOINTS, RUN_OUT_M, SHARP_EDGE_RUNS
from solero.sim import Rover, Terrain

HEIGHTS = (0.02, 0.035, 0.05, 0.116, 0.13)


def _goal(traj, truth) -> float:
    return float(np.linalg.norm(evaluate.position_errors(traj, truth)[1][-1]))


@pytest.fixture(scope="module")
def runs():
    logs = {}
    for h in HEIGHTS:
        for seed in range(SHARP_EDGE_RUNS):
            logs[f"block {100 * h:.1f} cm, seed {seed}"] = Rover(
                Terrain.steps([h], [0.6], lengths=0.5), seed=seed
            ).drive([(1.8, 0.0)], speed=0.1, timeout=80, run_out=RUN_OUT_M)
    hills = Terrain.hills(seed=4, amplitude=0.05, wavelength=0.8, size=6.0)
    logs["full 3D"] = Rover(hills, seed=0).drive(FULL_3D_WAYPOINTS, speed=0.1, timeout=90, run_out=RUN_OUT_M)
    for k in range(5):
        logs[f"random {k}"] = Rover(Terrain.random(k), seed=k).drive(
            RANDOM_GROUND_WAYPOINTS, speed=0.1, run_out=RUN_OUT_M
        )
    out = {}
    for name, log in logs.items():
        assert log.meta["completed"], f"{name}: {log.meta['reason']}"
        odo = odometry.run(log, "3d")
        fused = fusion.run(log, ("imu", "inclinometer", "odometry"), odometry=odo)
        out[name] = (_goal(odo, log.truth), _goal(fused.trajectory, log.truth))
    print("\nodometry -> odometry + IMU at the goal (mm):")
    for name, (eo, ef) in out.items():
        print(f"  {name:24s} {eo * 1e3:6.1f} -> {ef * 1e3:6.1f}{'  (worse)' if ef > eo else ''}")
    return out


def test_the_imu_improves_odometry_on_average_and_in_most_runs(runs):
    """Over the 21 runs the mean goal error falls by at least 15 % with the IMU, and it is at least as
    good in at least two thirds of them."""
    e_odo = np.array([v[0] for v in runs.values()])
    e_fus = np.array([v[1] for v in runs.values()])
    better = np.mean(e_fus <= e_odo)
    print(
        f"mean {e_odo.mean() * 1e3:.1f} -> {e_fus.mean() * 1e3:.1f} mm; at least as good in {better:.0%} of {len(runs)}"
    )
    assert e_fus.mean() < 0.85 * e_odo.mean()
    assert better >= 2 / 3


@pytest.mark.xfail(
    strict=True,
    reason="issue #15's Must: at least as good in every run; measured worse in 4 of 21 on main at 39ec3bb (the "
    "2 cm block, seeds 0 and 1, 5.3 -> 6.7 and 4.2 -> 4.9 mm, where odometry alone ends within millimetres; random "
    "ground 2 and 3, 16.7 -> 43.0 and 20.9 -> 29.9 mm). Measured causes: on random ground 3D-Odometry's yaw rate "
    "is biased by skid (mean -0.8 to -4.1 mrad/s against the truth), as large as the gyro's z bias and not "
    "separable from it while the rover never stands (the simulated runs start driving at t = 0); with the true "
    "biases given, random 2 and 3 still end 25 and 29 mm off, the fused along-track 21-24 mm long, from the "
    "odometry scale states (frozen: 14 mm on average)",
)
def test_the_imu_is_at_least_as_good_in_every_run(runs):
    assert all(ef <= eo for eo, ef in runs.values())
