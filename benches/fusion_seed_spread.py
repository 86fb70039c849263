"""Is a run where odometry + IMU ends farther from the goal than odometry alone bad luck or the
ground? (issue #15's per-run Must, the strict xfail in ``tests/test_fusion_sim.py``.) The runs that
fail it, driven again over the same terrain with other sensor-noise seeds (``Rover(terrain,
seed=s)``): where the fused error is worse at every seed the terrain decides it, where the two means
agree it is noise.

Beside them, 3D-Odometry's own motion re-integrated with the simulator's true attitude (each
step's body-frame displacement turned by the true rotation instead of odometry's): what a perfect
attitude alone does for odometry. A diagnostic, not a bound: where it ends farther from the goal
than odometry alone, odometry's attitude errors cancel its slip there, and a better attitude does
not help; a filter that also corrects the distance (or whose attitude errors happen to cancel the
slip too) can still end closer, as the fused runs over the 2 cm block do.

And the fused run started from the true pose with the simulator's true gyro bias known to
1e-4 rad/s (``known_bias_goal_error_mm``): what a perfect still start would give, the bias being
what a driving rover's filter cannot learn from odometry whose yaw errors are slow (their
0.5 s residuals correlate 0.4-0.8 from one window to the next on random ground).

    python3 benches/fusion_seed_spread.py              # seeds 0-7, about 40 s
    python3 benches/fusion_seed_spread.py --seeds 4
    python3 benches/fusion_seed_spread.py --test-runs  # the 21 runs of tests/test_fusion_sim.py, about 25 s
    python3 benches/fusion_seed_spread.py --test-runs --still-s 20  # each run after 20 s at rest

Measured 2026-12-17 (seeds 0-7; odometry / odometry with the true attitude / fused / fused with
the bias known, mm): random ground 2, 16.3 +- 1.7 / 20.3 +- 0.6 / 34.0 +- 11.2 / 25.7 +- 5.3,
worse at 7 / 8 / 8 of 8 seeds; random ground 3, 19.5 +- 2.4 / 19.3 +- 1.7 / 38.1 +- 16.6 /
24.6 +- 5.0, 2 / 8 / 7 of 8; the 2 cm block, 5.7 +- 1.5 / 5.3 +- 0.4 / 5.9 +- 2.1 / 6.1 +- 3.1,
3 / 3 / 4 of 8. Over the 21 test runs
(``--test-runs``) the true attitude ends worse than odometry alone in 3 (the 2 cm block at seeds
1 and 2, random ground 2), the fused in 3 (the 2 cm block at seed 0, random ground 2 and 3), and
the fused with the bias known in the same 3 (5.3, 23.1 and 23.5 mm against odometry's 5.3, 16.7
and 20.9), though its mean is 15.9 mm against the fused 22.2 (odometry alone 39.3). With a 20 s
still start before each run (``--still-s 20``, about 60 s) the static alignment finds the bias as
well as the oracle's (fused mean 15.5 mm, the bias known 15.3; the z bias at the first motion
0.14 mrad/s RMS from the simulator's, at most 0.22) and 6 runs end worse than odometry
alone (three of the 2 and 3.5 cm blocks, where odometry ends within 6 mm, the 13 cm block at
seed 1, random ground 2 and 3).
"""

from __future__ import annotations

import argparse

import numpy as np

from solero import evaluate, fusion, odometry
from solero.experiments.fusion import imu_odometry_comparison_runs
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


def true_attitude_goal_error_mm(odo, truth) -> float:
    """3D-Odometry's steps turned by the true attitude instead of its own: each step's body-frame
    displacement ``R_odo^T dp`` re-integrated as ``R_true dp_body``; its error at the goal, mm."""
    inside = (odo.t >= truth.t[0]) & (odo.t <= truth.t[-1])
    t, p = odo.t[inside], odo.positions[inside]
    r_odo = odo.rotation_matrices()[inside]
    r_true = truth.interpolate(t).rotation_matrices()
    step_body = np.einsum("nji,nj->ni", r_odo[:-1], np.diff(p, axis=0))
    end = p[0] + np.einsum("nij,nj->i", r_true[:-1], step_body)
    return float(np.linalg.norm(end - truth.interpolate(t[-1:]).positions[0])) * 1e3


#: The known-bias diagnostic's gyro-bias standard deviation, rad/s: what a still start of about
#: 25 s gives with the simulator's gyro (5e-4 rad/s/sqrt(Hz)).
KNOWN_BIAS_SIGMA = 1e-4


def known_bias_goal_error_mm(log, odo) -> float:
    """Odometry + IMU started from the true pose with the simulator's gyro bias known to
    :data:`KNOWN_BIAS_SIGMA`: about what a perfect still start would give (the bias taken is its
    value at the log's end, which the simulator records; it drifts about 1e-4 rad/s over a run).
    Its error at the goal, mm."""
    truth = log.truth
    params = fusion.params_for(log)
    pose = np.concatenate([truth.positions[0], truth.quaternions[0]])
    bias = np.asarray(log.meta["imu_errors"]["gyro_bias"], dtype=float)
    x0, p0 = fusion.initial_state(pose, gyro_bias=bias, gyro_bias_sigma=KNOWN_BIAS_SIGMA, params=params)
    fused = fusion.run(
        log,
        ("imu", "inclinometer", "odometry"),
        odometry=odo,
        params=params,
        x0=x0,
        P0=p0,
        t0=float(truth.t[0]),
        static_init=False,
    )
    return goal_error_mm(fused.trajectory, truth)


def still_bias_error(log, fused) -> float:
    """The fused z-gyro bias where the still start's alignment ends (``fused``, the run of
    :func:`errors_mm`), less the simulator's bias there (``log.meta["gyro_bias_at_first_motion"]``,
    which :func:`main` records), rad/s."""
    k = int(np.searchsorted(fused.trajectory.t, fused.start["alignment"]["t_end"]))
    return float(fused.states[k, fusion.STATE["bg"]][2] - log.meta["gyro_bias_at_first_motion"][2])


def errors_mm(log) -> tuple[tuple[float, float, float, float], fusion.FusionResult]:
    """(odometry, odometry with the true attitude, odometry + IMU, odometry + IMU with the gyro
    bias known) at the goal, mm, and the odometry + IMU run."""
    odo = odometry.run(log, "3d")
    fused = fusion.run(log, ("imu", "inclinometer", "odometry"), odometry=odo)
    errors = (
        goal_error_mm(odo, log.truth),
        true_attitude_goal_error_mm(odo, log.truth),
        goal_error_mm(fused.trajectory, log.truth),
        known_bias_goal_error_mm(log, odo),
    )
    return errors, fused


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seeds", type=int, default=8, help="sensor-noise seeds 0..N-1 (default 8)")
    ap.add_argument("--test-runs", action="store_true", help="the 21 runs of tests/test_fusion_sim.py, one seed each")
    ap.add_argument("--still-s", type=float, default=0.0, help="stand still this long before driving (s; default 0)")
    args = ap.parse_args()

    def drive(terrain, seed: int, waypoints, kw: dict):
        rover = Rover(terrain, seed=seed)
        for _ in range(round(args.still_s * rover.rates.control_hz)):
            rover.step(0.0, 0.0)
        bias = rover._imu.state()["gyro_bias"]  # the simulator's, at the first motion
        log = rover.drive(waypoints, speed=0.1, run_out=RUN_OUT_M, **kw)
        log.meta["gyro_bias_at_first_motion"] = bias.tolist()
        return log

    if args.test_runs:
        print(f"{'run':24s} {'odometry':>9s} {'true att.':>9s} {'fused':>9s} {'bias known':>10s}  (mm at the goal)")
        worse = np.zeros(3, int)
        totals, still_errors = [], []
        for name, (terrain, seed, waypoints, kw) in imu_odometry_comparison_runs().items():
            log = drive(terrain, seed, waypoints, kw)
            if not log.meta["completed"]:
                print(f"  {name}: {log.meta['reason']} (left out)")
                continue
            e, fused = errors_mm(log)
            is_worse = np.array(e[1:]) > e[0]
            worse += is_worse
            labels = ("true attitude", "fused", "bias known")
            flags = "".join(f"  {k} worse" for k, w in zip(labels, is_worse, strict=True) if w)
            still = ""
            if args.still_s > 0:
                still_errors.append(still_bias_error(log, fused))
                still = f"  z bias at the first motion {still_errors[-1] * 1e3:+.3f} mrad/s"
            print(f"{name:24s} {e[0]:9.1f} {e[1]:9.1f} {e[2]:9.1f} {e[3]:10.1f}{flags}{still}")
            totals.append(e)
        mean = np.mean(totals, axis=0)
        print(
            f"worse than odometry alone: with the true attitude {worse[0]}, fused {worse[1]}, fused with the bias "
            f"known {worse[2]}; means {mean[0]:.1f} / {mean[1]:.1f} / {mean[2]:.1f} / {mean[3]:.1f} mm"
        )
        if still_errors:
            err = np.abs(still_errors) * 1e3
            print(
                f"z-gyro bias at the first motion: RMS {np.sqrt(np.mean(err**2)):.3f}, largest {err.max():.3f} mrad/s"
            )
        return
    print(
        f"{'terrain':16s} {'odometry, mm':>16s} {'true attitude, mm':>18s} {'fused, mm':>16s} {'bias known, mm':>16s}"
        "  worse: true att. / fused / bias known"
    )
    for name, (terrain, waypoints, kw) in CASES.items():
        rows = []
        for seed in range(args.seeds):
            log = drive(terrain(), seed, waypoints, kw)
            if not log.meta["completed"]:
                print(f"  {name}, seed {seed}: {log.meta['reason']} (left out)")
                continue
            rows.append(errors_mm(log)[0])
        r = np.array(rows)
        print(
            f"{name:16s} {r[:, 0].mean():8.1f} +- {r[:, 0].std():4.1f} {r[:, 1].mean():10.1f} +- {r[:, 1].std():4.1f}"
            f" {r[:, 2].mean():8.1f} +- {r[:, 2].std():4.1f} {r[:, 3].mean():8.1f} +- {r[:, 3].std():4.1f}"
            f"  {int(np.sum(r[:, 1] > r[:, 0]))} / {int(np.sum(r[:, 2] > r[:, 0]))} / {int(np.sum(r[:, 3] > r[:, 0]))}"
            f" of {len(r)}"
        )


if __name__ == "__main__":
    main()
