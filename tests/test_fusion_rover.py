"""The rover filter (the paper's state and sensors) against filterpy, on a simulator log, on the
model's own Monte Carlo, and on the EuRoC IMU with position fixes."""

from __future__ import annotations

import numpy as np
import pytest

from solero import InputError, _core
from solero import fusion as F
from solero.reference.filterpy_ekf import ReferenceEKF, model_monte_carlo

pytest.importorskip("filterpy.kalman", reason="filterpy is a dependency of solero")


@pytest.fixture(scope="module")
def step_log():
    """6 s over a 5 cm step: the IMU, inclinometer and odometry of a sharp edge."""
    from solero.sim import Rover, Terrain

    return Rover(Terrain.steps([0.05], [0.35], lengths=0.5), seed=2).drive([(0.8, 0.0)], speed=0.1, timeout=6)


def _events(log, with_vme=True):
    """The log's measurements in time order, as (t, kind, args); VME and fixes made from the truth
    with noise (their model is what is checked here, not VME itself)."""
    rng = np.random.default_rng(5)
    ev = []
    imu = log.imu
    for t, g, a in zip(imu.t, imu.gyro, imu.accel, strict=True):
        ev.append((t, 0, "imu", (g, a)))
    incl = log.inclinometer
    for t, r, p in zip(incl.t, incl.roll, incl.pitch, strict=True):
        ev.append((t, 1, "inclinometer", (float(r), float(p))))
    from solero import odometry

    t_odo, odo = F.odometry_measurements(odometry.run(log, "3d"), 5)
    for t, m in zip(t_odo, odo, strict=True):
        ev.append((t, 2, "odometry", (m[:3], float(m[3]))))
    truth = log.truth
    if with_vme:
        times = np.arange(truth.t[0] + 0.5, truth.t[-1], 0.5)
        poses = truth.interpolate(times)
        mats = poses.matrices()
        cov = np.diag([1e-6] * 3 + [1e-6] * 3)
        ev.append((times[0], 5, "image", ()))
        for k in range(1, len(times)):
            rel = np.linalg.inv(mats[k - 1]) @ mats[k]
            from scipy.spatial.transform import Rotation

            rv = Rotation.from_matrix(rel[:3, :3]).as_rotvec()
            z = np.concatenate([rel[:3, 3], rv]) + rng.normal(0, 1e-3, 6)
            ev.append((times[k], 4, "vme", (times[k - 1], z[:3], z[3:], cov)))
    for t in np.arange(truth.t[0] + 1.0, truth.t[-1], 1.0):
        p = truth.interpolate([t]).positions[0] + rng.normal(0, 0.01, 3)
        ev.append((t, 3, "position", (p, np.eye(3) * 1e-4)))
    ev.sort(key=lambda e: (e[0], e[1]))
    return ev


def _apply(f, e):
    t, _, kind, args = e
    if kind == "imu":
        return f.update_imu(t, *args)
    if kind == "inclinometer":
        return f.update_inclinometer(t, *args)
    if kind == "odometry":
        return f.update_odometry(t, *args)
    if kind == "position":
        return f.update_position(t, *args)
    if kind == "image":
        return f.mark_image(t)
    t0, tr, rv, cov = args
    return f.update_vme(t0, t, tr, rv, cov)


#: The reference has no still detector: the core's motion constraints and window noise off.
NO_CONSTRAINTS = {"zero_velocity": False, "nonholonomic": False, "accel_noise_from_window": False}


@pytest.mark.parametrize(
    "gyro_input, accel_input", [(True, False), (False, False), (True, True)], ids=["default", "paper", "strapdown"]
)
def test_the_eif_matches_the_filterpy_ekf_at_every_step(step_log, gyro_input, accel_input):
    # nonzero bias means, so that both filters' reversion of the biases to them is compared too; a
    # mounting rotation and a GNSS antenna away from the IMU, so that both are compared
    q = np.array([0.98, 0.1, -0.12, 0.13])
    q /= np.linalg.norm(q)
    params = F.params_for(
        step_log,
        gate_vme=None,
        gyro_bias_mean_x=3e-3,
        gyro_bias_mean_z=-2e-3,
        accel_bias_mean_y=0.02,
        gyro_input=gyro_input,
        accel_input=accel_input,
        imu_qw=q[0],
        imu_qx=q[1],
        imu_qy=q[2],
        imu_qz=q[3],
        antenna_x=0.1,
        antenna_z=0.3,
        **NO_CONSTRAINTS,
    )
    x0, P0 = F.initial_state(step_log.meta["initial_pose"], params=params)
    t0 = min(step_log.imu.t[0], step_log.inclinometer.t[0]) - 0.01
    eif = F.RoverFilter(t0, x0, P0, params)
    ekf = ReferenceEKF(t0, x0, P0, params)
    events = _events(step_log)
    worst_x = worst_p = 0.0
    for e in events:
        _apply(eif, e)
        _apply(ekf, e)
        x, P = ekf.x, ekf.P
        sd = np.sqrt(np.diag(P))
        worst_x = max(worst_x, float(np.max(np.abs(eif.x - x) / np.maximum(np.abs(x), sd))))
        worst_p = max(worst_p, float(np.max(np.abs(eif.P - P) / np.outer(sd, sd))))
    kinds = {e[2] for e in events}
    print(
        f"\nEIF vs filterpy EKF over {len(events)} events ({sorted(kinds)}): state {worst_x:.1e}, "
        f"covariance {worst_p:.1e} (max relative: state to max(|x|, sigma), covariance to sigma_i sigma_j)"
    )
    assert kinds == {"imu", "inclinometer", "odometry", "position", "image", "vme"}
    assert worst_x < 1e-6 and worst_p < 1e-6


@pytest.mark.parametrize("gyro_input", [True, False], ids=["default", "paper"])
def test_the_velocitys_turn_matches_the_reference(gyro_input):
    """``velocity_turns_with_heading`` against the filterpy reference, which has it too: a rover
    turning at 0.3 rad/s for 20 s with odometry every 0.05 s from the start (so that the
    non-holonomic constraint, on as the turn needs, never applies; the reference has none) and
    accelerometers well inside their sigma (so that the core's manoeuvre test, which the reference
    lacks, never opens the acceleration): state and covariance at every step to 1e-6 (the comparison
    above runs with the constraint off, which turns the term off)."""
    rng = np.random.default_rng(3)
    params = F.FilterParams(
        gyro_input=gyro_input,
        zero_velocity=False,
        accel_noise_from_window=False,
        accel_sigma=0.1,
        gyro_bias_mean_z=-2e-3,
    )
    assert params.to_dict()["velocity_turns_with_heading"] and params.to_dict()["nonholonomic"]
    x0, P0 = F.initial_state([0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0], velocity=[0.2, 0.0, 0.0], params=params)
    eif, ekf = F.RoverFilter(0.0, x0, P0, params), ReferenceEKF(0.0, x0, P0, params)
    worst_x = worst_p = 0.0
    for k in range(1, 2001):
        t = k * 0.01
        gyro = np.array([0.01, -0.02, 0.3]) + rng.normal(0, 0.01, 3)
        accel = np.array([0.0, 0.06, 9.81]) + rng.normal(0, 0.02, 3)
        for f in (eif, ekf):
            if k % 5 == 1:
                f.update_odometry(t - 0.005, np.array([0.2, 0.0, 0.0]), 0.3)
            f.update_imu(t, gyro, accel)
        x, P = ekf.x, ekf.P
        sd = np.sqrt(np.diag(P))
        worst_x = max(worst_x, float(np.max(np.abs(eif.x - x) / np.maximum(np.abs(x), sd))))
        worst_p = max(worst_p, float(np.max(np.abs(eif.P - P) / np.outer(sd, sd))))
    print(f"\nthe velocity's turn, EIF vs reference over 20 s: state {worst_x:.1e}, covariance {worst_p:.1e}")
    assert worst_x < 1e-6 and worst_p < 1e-6
    # and the turn is in there: the velocity turned with the heading (6 rad), its speed kept
    v = eif.x[F.STATE["v"]]
    assert abs(np.linalg.norm(v[:2]) - 0.2) < 0.05


def _vertical_velocity_after_impulse(pulse_m_s2, **params) -> float:
    """A filter at rest fed 100 Hz IMU samples (no constraints), with ``pulse_m_s2`` added to the
    vertical specific force of consecutive samples from t = 2 s; its vertical velocity 0.5 s later."""
    p = _core.FilterParams(zero_velocity=False, nonholonomic=False, **params)
    P0 = np.eye(30) * 1e-6
    P0[F.STATE["v"], F.STATE["v"]] = np.eye(3) * 1e-4
    f = _core.RoverFilter(0.0, np.zeros(30), P0, p)
    for k in range(250):
        accel = np.array([0.0, 0.0, 9.81])
        if 200 <= k < 200 + len(pulse_m_s2):
            accel[2] += pulse_m_s2[k - 200]
        f.update_imu(round((k + 1) * 0.01, 6), np.zeros(3), accel)
    return float(f.x[F.STATE["v"]][2])


@pytest.mark.parametrize("tau", [0.05, 0.3])
def test_an_impulse_s_delta_v_is_taken_whole_by_the_acceleration_state(tau):
    """The accelerometer as a measurement of the Gauss-Markov acceleration state loses nothing of a
    landing's impulse: one sample of +20 m/s² (0.2 m/s over its 10 ms), or four adding to 0.384 m/s
    (the 11.6 cm block's landing), leave the vertical velocity at their delta-v to 1 mm/s. With
    the accelerometer noise read from the window's variance, which then contains the impulse, the
    filter takes less: measured 28 and 53 % with the simulated SOLERO's time constant (0.05 s), 49
    and 85 % with the default (0.3 s). That is where a hard landing's velocity goes (the notes of
    issue #15's stops)."""
    for pulse in ([20.0], [10.1, 20.4, 6.6, 1.3]):
        dv = 0.01 * sum(pulse)
        whole = _vertical_velocity_after_impulse(pulse, acceleration_tau_s=tau, accel_noise_from_window=False)
        assert abs(whole - dv) < 1e-3, (pulse, whole)
        windowed = _vertical_velocity_after_impulse(pulse, acceleration_tau_s=tau, accel_noise_from_window=True)
        print(f"tau {tau}: {pulse} -> {whole:.3f} m/s whole, {windowed:.3f} with the window's noise ({dv:.3f})")
        assert windowed < 0.9 * dv, (pulse, windowed)


def test_the_batch_run_equals_the_online_filter(step_log):
    """solero.fusion.run (one call into Rust) gives what the online object gives, event by event
    (the still detector and its constraints included)."""
    params = F.params_for(step_log)
    t0 = float(step_log.encoders.t[0]) - 0.01
    x0, P0 = F.initial_state(step_log.meta["initial_pose"], params=params)
    res = F.run(step_log, params=params, t0=t0, x0=x0, P0=P0)
    f = F.RoverFilter(t0, x0, P0, params)
    events = [e for e in _events(step_log, with_vme=False) if e[2] != "position"]
    last = {}
    for e in events:
        _apply(f, e)
        last[e[0]] = f.x
    common = [k for k, t in enumerate(res.trajectory.t) if t in last]
    assert len(common) > 0.9 * len(res.trajectory)
    diff = max(float(np.max(np.abs(res.states[k] - last[res.trajectory.t[k]]))) for k in common)
    assert diff < 1e-9, diff
    accel = res.sensor("accel")
    assert len(accel["t"]) == len(step_log.imu.t) and accel["dim"][0] == 3


def test_nees_is_inside_its_95_percent_bounds_on_the_models_own_monte_carlo():
    """20 runs of 30 s drawn from the model itself: the run-averaged NEES of position, velocity and
    attitude (9 dof) stays inside the two-sided 95% chi-square bounds of the 20-run average at
    least 90% of the time (a wrong Jacobian, discretisation or information update fails this)."""
    params = F.FilterParams(rate_sigma=0.2, acceleration_sigma=0.2, gyro_bias_sigma=0.005, accel_bias_sigma=0.05)
    mc = model_monte_carlo(params, runs=20, duration=30.0)
    print(
        f"\nNEES (9 dof, {mc['runs']} runs): mean {mc['nees'].mean():.2f}, bounds [{mc['lo']:.2f}, {mc['hi']:.2f}], "
        f"inside {mc['inside']:.0%} of the time"
    )
    assert mc["inside"] >= 0.9


@pytest.mark.parametrize(
    "call, match",
    [
        (lambda f: f.update_imu(0.5, np.zeros(3), np.array([0, 0, np.nan])), "accel"),
        (lambda f: f.update_imu(0.5, np.zeros(4), np.zeros(3)), "gyro"),
        (
            lambda f: (f.update_imu(1.0, np.zeros(3), np.array([0, 0, 9.81])), f.update_inclinometer(0.5, 0, 0)),
            "before",
        ),
        (lambda f: f.update_vme(0.0, 1.0, np.zeros(3), np.zeros(3), np.eye(6)), "clone"),
        (lambda f: f.update_odometry(0.5, np.zeros(3), float("inf")), "yaw_rate"),
        (lambda f: f.update_position(0.5, np.zeros(3), -np.eye(3)), "positive definite"),
        (lambda f: f.update(0.7, np.zeros(1), np.zeros(1), np.zeros((1, 30)), np.eye(1)), "predict_to"),
    ],
)
def test_bad_input_is_refused(call, match):
    x0, P0 = F.initial_state()
    f = F.RoverFilter(0.0, x0, P0)
    with pytest.raises(InputError, match=match):
        call(f)


def test_bad_parameters_and_shapes_are_refused():
    with pytest.raises(InputError, match="rate_tau_s"):
        F.FilterParams(rate_tau_s=0.0)
    with pytest.raises(InputError, match="unknown parameter"):
        F.FilterParams(rate_tau=1.0)
    with pytest.raises(InputError, match="gate_vme"):
        F.FilterParams(gate_vme=-1.0)
    with pytest.raises(InputError, match="x0"):
        F.RoverFilter(0.0, np.zeros(29), np.eye(30))
    with pytest.raises(InputError, match="P0"):
        F.RoverFilter(0.0, np.zeros(30), -np.eye(30))
    with pytest.raises(InputError, match="sensors"):
        F.run(None, sensors=("sonar",))


# --- real data: EuRoC V1_01 IMU with 1 Hz position fixes from the ground truth -----------------

#: EuRoC's IMU has x up; the filter's Euler angles want z up: body = this rotation of the IMU frame.
BODY_FROM_IMU = np.array([[0.0, 0.0, -1.0], [0.0, 1.0, 0.0], [1.0, 0.0, 0.0]])


def test_euroc_imu_with_position_fixes_tracks_attitude_and_gyro_biases(shared_data):
    d = shared_data / "euroc_v1_01_easy"
    if not (d / "groundtruth" / "V1_01_easy.csv").is_file():
        pytest.skip(f"{d} has no groundtruth/V1_01_easy.csv")
    imu = np.loadtxt(d / "mav0" / "imu0" / "data.csv", delimiter=",", comments="#")
    gt = np.loadtxt(d / "groundtruth" / "V1_01_easy.csv", delimiter=",", comments="#")
    t_imu = (imu[:, 0] - imu[0, 0]) * 1e-9
    t_gt = (gt[:, 0] - imu[0, 0]) * 1e-9
    gyro, acc = imu[:, 1:4] @ BODY_FROM_IMU.T, imu[:, 4:7] @ BODY_FROM_IMU.T
    r_gt = _core.quat_to_rotation_matrix(np.ascontiguousarray(gt[:, 4:8])) @ BODY_FROM_IMU.T
    q_gt = _core.rotation_matrix_to_quat(np.ascontiguousarray(r_gt))
    bg_gt = gt[:, 11:14] @ BODY_FROM_IMU.T
    # static initialisation: the MAV sits still for its first second; the gyro mean is the turn-on
    # bias, which the Gauss-Markov bias reverts to (with the default zero mean, ADIS16448's 0.077 rad/s
    # on one axis is pulled towards zero at 8e-5 rad/s per second: measured, 4.7 deg RMS instead of 0.8).
    bias0 = gyro[t_imu < 1.0].mean(axis=0)
    # a MAV's IMU: propeller vibration at ~20 Hz (measured at rest: 0.02-0.08 rad/s and 0.16-1.1 m/s²)
    # dominates the sensors' own noise densities; a MAV's rates and accelerations do not revert to rest
    # within a second, so they are near random walks (tau 1e4 s; sigma = sqrt(q tau / 2) with
    # q = 15 rad²/s³ and 4 m²/s⁵). The accelerometers' 4 m/s² per sample (0.28 m/s²/sqrt(Hz)) is
    # where the attitude error is flat (0.80-0.86 deg for 3 to 5 m/s²).
    params = F.FilterParams(
        rate_tau_s=1e4, rate_sigma=274.0, acceleration_tau_s=1e4, acceleration_sigma=141.0,
        gyro_sigma=0.14, accel_sigma=4.0, gyro_bias_sigma=3e-3, accel_bias_tau_s=1e5, accel_bias_sigma=0.5,
        gyro_bias_mean_x=bias0[0], gyro_bias_mean_y=bias0[1], gyro_bias_mean_z=bias0[2], velocity_noise=1e-3,
        nonholonomic=False, zero_velocity=False,  # a MAV, not a wheeled rover: sideways and up as it likes; its
        # gyro and accelerometer sigmas are its propeller vibration, against which the still detector would
        # take a hover for rest
    )  # fmt: skip
    x0, P0 = F.initial_state(np.concatenate([gt[0, 1:4], q_gt[0]]), params=params, attitude_sigma=0.05, yaw_sigma=0.05)
    x0[F.STATE["bg"]] = bias0
    P0[F.STATE["bg"], F.STATE["bg"]] = np.eye(3) * 2e-3**2
    P0[F.STATE["ba"], F.STATE["ba"]] = np.eye(3) * 0.2**2  # the turn-on accelerometer bias is unknown
    f = F.RoverFilter(t_imu[0], x0, P0, params)
    H = np.zeros((3, 30))
    H[:, F.STATE["p"]] = np.eye(3)
    err, tilt, bias, times = [], [], [], []
    next_fix = 1.0
    for k in range(1, len(t_imu)):
        if t_imu[k] >= next_fix and next_fix <= t_gt[-1]:
            j = int(np.searchsorted(t_gt, next_fix))
            if f.t <= t_gt[j] <= t_imu[k]:
                f.predict_to(t_gt[j])
                r = _core.quat_to_rotation_matrix(_core.quat_from_euler_zyx(f.x[None, 6:9]))[0]
                d_r = r.T @ r_gt[j]
                err.append(np.degrees(np.arccos(np.clip((np.trace(d_r) - 1) / 2, -1, 1))))
                tilt.append(np.degrees(np.arccos(np.clip(r[:, 2] @ r_gt[j][:, 2], -1, 1))))
                bias.append(f.x[F.STATE["bg"]] - bg_gt[j])
                times.append(t_gt[j])
                f.update(f.t, gt[j, 1:4], f.x[F.STATE["p"]], H, np.eye(3) * 1e-4)
            next_fix += 1.0
        f.update_imu(t_imu[k], gyro[k], acc[k])
    times, err, tilt, bias = map(np.asarray, (times, err, tilt, bias))
    late = times > 30.0
    rms = lambda v: float(np.sqrt(np.mean(np.square(v))))  # noqa: E731
    print(
        f"\nEuRoC V1_01 IMU + 1 Hz fixes, after 30 s: attitude RMS {rms(err[late]):.2f}° (max {err[late].max():.2f}°), "
        f"tilt RMS {rms(tilt[late]):.2f}° (max {tilt[late].max():.2f}°); gyro bias - ground truth: "
        f"mean |.| {np.abs(bias[late]).mean(axis=0).round(4)} rad/s"
    )
    assert rms(err[late]) < 1.0, "the attitude error after convergence (issue #7: below 1 degree)"
    assert rms(tilt[late]) < 1.0
    assert np.all(np.abs(bias[late]).mean(axis=0) < 2e-3), "gyro biases against vicon2gt's recomputed ones"


def test_a_lower_output_rate_records_the_same_states(step_log):
    full = F.run(step_log)
    every = F.run(step_log, output_every=20)
    idx = np.searchsorted(full.trajectory.t, every.trajectory.t)
    assert np.array_equal(full.trajectory.t[idx], every.trajectory.t)
    assert np.array_equal(full.states[idx], every.states)
    assert len(every.trajectory) == len(range(0, len(full.trajectory), 20)) + ((len(full.trajectory) - 1) % 20 != 0)
    assert len(every.diagnostics["t"]) == len(full.diagnostics["t"]), "the diagnostics keep every update"
    with pytest.raises(InputError, match="output_every"):
        F.run(step_log, output_every=0)


def test_a_million_imu_samples_keep_the_filter_positive_definite():
    """Issue #9's long run: 10^6 IMU samples (83 min at 200 Hz) with the inclinometer and odometry
    through the batch filter, 1.35 million updates (the gyros drive the prediction; the accelerometers,
    the inclinometer, odometry and the motion constraints update). A failed Cholesky factorisation of the
    information matrix (not positive definite) is an error of the run; every recorded state is
    finite and every variance positive. About 80 s here (``benches/bench_fusion_long.py`` times it)."""
    import sys
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benches"))
    from bench_fusion import long_log

    log, odo = long_log(1_000_000 / 200.0 / 60.0)
    assert len(log.imu.t) == 1_000_000
    res = F.run(log, ("imu", "inclinometer", "odometry"), odometry=odo, output_every=5000)
    print(f"\n{len(log.imu.t)} IMU samples, {len(res.diagnostics['t'])} updates, {len(res.trajectory)} outputs")
    n_odo = len(F.odometry_measurements(odo, 5)[0])
    assert len(res.diagnostics["t"]) >= len(log.imu.t) + len(log.inclinometer.t) + n_odo, "every measurement updated"
    assert np.all(np.isfinite(res.states)) and np.all(np.isfinite(res.std))
    assert np.all(res.std > 0)
    assert np.all(res.diagnostics["accepted"]), "no update refused: the estimate stayed consistent with the readings"
