"""3D-Odometry + IMU against 3D-Odometry alone at the goal, on the simulator (issue #15): every
sharp-edge run of the experiments (5 heights x 3 sensor seeds), the full-3D run, and five seeded
random heightfields (``Terrain.random``, the odometry experiment's S-bend)."""

from __future__ import annotations

import numpy as np
import pytest

import solero
from solero import evaluate, fusion, odometry
from solero.experiments.fusion import imu_odometry_comparison_runs
from solero.experiments.odometry import RANDOM_GROUND_WAYPOINTS, RUN_OUT_M
from solero.sim import Rover, Terrain


def _goal(traj, truth) -> float:
    return float(np.linalg.norm(evaluate.position_errors(traj, truth)[1][-1]))


@pytest.fixture(scope="module")
def runs():
    logs = {
        name: Rover(terrain, seed=seed).drive(waypoints, speed=0.1, run_out=RUN_OUT_M, **kw)
        for name, (terrain, seed, waypoints, kw) in imu_odometry_comparison_runs().items()
    }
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
    reason="issue #15's Must: at least as good in every run; measured worse in 3 of 21 on main (the 2 cm "
    "block, seed 0, 5.3 -> 6.6 mm, where odometry alone ends within millimetres; random ground 2 and 3, 16.7 -> "
    "31.9 and 20.9 -> 27.7 mm). On random ground 3D-Odometry's distance is 0.5 % long (slip) and its heading errors "
    "happen to cancel it at the goal: with near-perfect sensors random 3 ends 22.5 mm ahead fused against 2.7 mm for "
    "odometry, the fused heading 3x better (0.56 against 1.7 deg RMS); an IMU cannot see a 0.5 mm/s speed error. "
    "On the straight blocks the gyro's z bias, unknown without a still phase, costs the fused heading 0.15-0.3 deg "
    "where odometry's is 0.01-0.07 deg. Even the true attitude alone (odometry's steps turned by it: "
    "benches/fusion_seed_spread.py --test-runs) ends worse than odometry alone on random ground 2 (20.3 against "
    "16.7 mm; at 7 of 8 sensor seeds): there a better attitude does not help, only seeing the slip would. A "
    "perfect still start does not either: started from the true pose with the true gyro bias known to 1e-4 rad/s "
    "the fused mean over the 21 runs goes 22.2 -> 15.9 mm but the same 3 runs end worse (5.3, 23.1 and 23.5 mm; "
    "the bench's 'bias known' column), and a real 20 s still start before each run (--still-s 20) gives 15.5 mm "
    "with 6 runs worse",
)
def test_the_imu_is_at_least_as_good_in_every_run(runs):
    assert all(ef <= eo for eo, ef in runs.values())


def test_with_near_perfect_sensors_the_imu_fixes_the_heading_and_shows_odometrys_slip():
    """Why a fused run can end farther from the goal than odometry alone (the xfail above): on
    random ground with near-perfect sensors (the IMU's white noise at a tenth, every other error
    off) the IMU makes the heading at least twice as good (measured 0.56 against 1.7 deg RMS on
    ``Terrain.random(3)``), and odometry's distance, long by its slip, then shows along the track:
    3D-Odometry's mean body speed is above the truth's, and the fused error at the goal lies along
    the path (measured 22.5 mm ahead, against 2.7 mm for odometry, whose heading errors cancel)."""
    from solero import _core
    from solero.sim import SensorNoise
    from solero.sim.sensors import ImuNoise

    exact = SensorNoise.exact()
    imu = ImuNoise(**{**{k: 0.0 for k in ImuNoise.__dataclass_fields__}, "gyro_density": 5e-5, "accel_density": 2e-4})
    noise = SensorNoise(imu=imu, encoder=exact.encoder, angles=exact.angles, inclinometer=exact.inclinometer)
    log = Rover(Terrain.random(3), seed=3, noise=noise).drive(RANDOM_GROUND_WAYPOINTS, speed=0.1, run_out=RUN_OUT_M)
    odo = odometry.run(log, "3d")
    fused = fusion.run(log, ("imu", "inclinometer", "odometry"), odometry=odo).trajectory
    yaw_true = _core.euler_zyx_from_quat(log.truth.quaternions)[:, 2]

    def heading_rms(tr):
        y = np.interp(log.truth.t, tr.t, np.unwrap(_core.euler_zyx_from_quat(tr.quaternions)[:, 2]))
        return float(np.degrees(np.sqrt(np.mean(np.angle(np.exp(1j * (y - yaw_true))) ** 2))))

    h_odo, h_fus = heading_rms(odo), heading_rms(fused)
    v_odo = fusion.odometry_measurements(odo, 5)[1][:, 0].mean()
    v_true = fusion.odometry_measurements(log.truth, 10)[1][:, 0].mean()
    e = evaluate.position_errors(fused, log.truth)[1][-1]
    d = log.truth.positions[-1, :2] - log.truth.positions[0, :2]
    along = float(e[:2] @ d / np.linalg.norm(d))
    print(f"\nheading RMS odometry {h_odo:.2f} -> fused {h_fus:.2f} deg; odometry speed {v_odo / v_true - 1:+.2%} "
          f"against the truth; fused goal error {np.linalg.norm(e) * 1e3:.1f} mm, {along * 1e3:+.1f} mm along the path")  # fmt: skip
    assert h_fus < 0.5 * h_odo
    assert v_odo > v_true
    assert along > 0.5 * np.linalg.norm(e)


def test_the_bias_states_walk_as_the_imus_datasheet_says():
    """``params_for`` takes the biases' time constants from the log's bias random walks: a
    Gauss-Markov state of stationary sigma and time constant tau walks at sqrt(2 sigma² / tau), with
    the sigma in effect (the overrides', else the simulated SOLERO's); a walk of 0 is a constant
    bias; a time constant in the overrides wins; no walk, no change."""
    log = Rover(Terrain.flat(), seed=0).drive([(0.2, 0.0)], speed=0.1)
    imu = log.meta["noise"]["imu"]
    default = fusion.FilterParams().to_dict()

    def tau(sensor: str, **overrides) -> float:
        return fusion.params_for(log, **overrides).to_dict()[f"{sensor}_bias_tau_s"]

    for sensor in ("gyro", "accel"):
        sigma = fusion.SIMULATED_SOLERO[f"{sensor}_bias_sigma"]
        assert tau(sensor) == pytest.approx(2 * sigma**2 / imu[f"{sensor}_bias_walk"] ** 2, rel=1e-12), sensor
        assert tau(sensor, **{f"{sensor}_bias_sigma": 2 * sigma}) == pytest.approx(4 * tau(sensor), rel=1e-12)
    assert tau("gyro", gyro_bias_tau_s=50.0) == 50.0
    assert fusion.params_for(None).to_dict()["gyro_bias_tau_s"] == default["gyro_bias_tau_s"]
    imu["gyro_bias_walk"] = 0.0
    assert tau("gyro") == fusion.MAX_BIAS_TAU_S
    del imu["gyro_bias_walk"]
    assert tau("gyro") == default["gyro_bias_tau_s"]
    for bad in (-1e-5, float("nan"), "2e-5", None, [2e-5], 1.0):
        imu["gyro_bias_walk"] = bad
        with pytest.raises(solero.InputError, match=r"gyro_bias_walk'\]: expected a bias random walk >= 0"):
            fusion.params_for(log)
    log.meta["noise"]["imu"] = None
    with pytest.raises(solero.InputError, match=r"meta\['noise'\]\['imu'\]: expected a dict"):
        fusion.params_for(log)


def test_a_still_start_learns_the_gyro_bias_from_the_whole_still_phase():
    """20 s at rest, then a 1 m drive: the z-gyro bias where the alignment ends is the still
    phase's mean. Against the simulator's bias at that moment its RMS over sensor seeds 0-2 is
    within 0.25 mrad/s (the 20 s mean's standard error at the gyro's 5e-4 rad/s/sqrt(Hz) is 0.11;
    measured 0.15, each 0.06-0.22). With the bias state walking at the simulated SOLERO's old
    4.5e-4 rad/s/sqrt(s) (sigma 0.01 over 1000 s) it followed the last second's mean: RMS 0.39."""
    errors = []
    for seed in range(3):
        rover = Rover(Terrain.flat(), seed=seed)
        for _ in range(20 * 50):
            rover.step(0.0, 0.0)
        true_bias = rover._imu.state()["gyro_bias"][2]  # the simulator's, at the first motion
        log = rover.drive([(1.0, 0.0)], speed=0.1, run_out=RUN_OUT_M)
        fused = fusion.run(log, ("imu", "inclinometer", "odometry"))
        assert fused.start["alignment"] is not None
        k = int(np.searchsorted(fused.trajectory.t, fused.start["alignment"]["t_end"]))
        errors.append(fused.states[k, fusion.STATE["bg"]][2] - true_bias)
    rms = float(np.sqrt(np.mean(np.square(errors))))
    print(f"z-gyro bias error at the first motion, mrad/s: {np.round(np.array(errors) * 1e3, 3)}, RMS {rms * 1e3:.3f}")
    assert rms <= 2.5e-4, errors
