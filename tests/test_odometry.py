"""3D-Odometry and the standard method: the Python API, the fork kinematics against the simulator,
online against batch, and bad input. (The paper's Fig. 3/4 experiments are in progress, issue #4.)"""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

import solero
from solero import InputError, _core
from solero import evaluate as ev
from solero.experiments.odometry import WHEEL_NAMES
from solero.sim import Rover, SensorNoise, Terrain, load_geometry


@pytest.fixture(scope="module")
def flat_log():
    return Rover(Terrain.flat(0.8), seed=0).drive([(1.5, 0.0)], speed=0.1)


def test_both_methods_track_a_straight_run_on_flat_ground(flat_log):
    for method in ("3d", "standard"):
        g = ev.goal_error(solero.odometry.run(flat_log, method), flat_log.truth)
        print(f"{method}: x {g['x']:.2f} %, y {g['y']:.2f} %, z {g['z']:.2f} % of {g['path_length']:.2f} m")
        assert max(g["x"], g["y"]) < 1.0
    assert ev.goal_error(solero.odometry.run(flat_log, "standard"), flat_log.truth)["z"] < 1.0


def test_3d_odometry_keeps_z_on_flat_ground(flat_log):
    """With the simulator's sensor noise (angle sensors, encoder quantisation): the anchored ground
    direction keeps 3D-Odometry's height from drifting (it drifted 2 % of the distance before)."""
    z = ev.goal_error(solero.odometry.run(flat_log, "3d"), flat_log.truth)["z"]
    print(f"\n3D-Odometry on flat ground: z error at the goal {z:.2f} % of the path")
    assert z < 1.0


def test_online_odometry_equals_the_batch_run(flat_log):
    geom = load_geometry()
    batch = solero.odometry.run(flat_log, "3d")
    odo = solero.odometry.Odometry(geom, "3d", np.asarray(flat_log.meta["initial_pose"])[None, :])
    log = flat_log
    for k in range(len(log.encoders.t)):
        out = odo.update(
            float(log.encoders.t[k]),
            log.encoders.wheel_angle[k].tolist(),
            log.joints.bogie[k].tolist(),
            float(log.joints.fork[k]),
            log.joints.steering[k].tolist(),
            float(log.inclinometer.roll[k]),
            float(log.inclinometer.pitch[k]),
        )
    assert np.allclose(out["pose"], batch.poses[-1], atol=1e-12)


def test_fork_four_bar_matches_the_simulator():
    """The front wheel centre from the fork angle, against MuJoCo's linkage at several angles."""
    rover = Rover(Terrain.flat(0.8), seed=0)
    m, d = rover.model, rover.data
    m.opt.gravity[:] = 0  # hold the rover still in the air
    # A static solve of the linkage: a short step and stiff equalities close the loop tightly (the
    # simulator's 5 ms step and 10 ms solref leave ~1.7 mm of soft-constraint violation here).
    m.opt.timestep = 0.002
    m.eq_solref[:, 0] = 0.004
    geom = rover.geometry
    q_adr = {
        j: m.jnt_qposadr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, j)]
        for j in ("fork_upper", "fork_lower", "fork_coupler")
    }
    wheel = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "wheel_front")
    chassis = rover._chassis
    errs = []
    for q in np.linspace(-0.6, 0.3, 10):  # the fork's travel (its four-bar flips near +0.36 rad)
        # Close the loop at this upper-link angle by letting MuJoCo solve the equality constraints.
        mujoco.mj_resetData(m, d)
        d.qpos[rover._root_q + 2] = 1.0  # in the air
        for _ in range(300):
            d.qpos[q_adr["fork_upper"]] = q
            d.qvel[:] = 0
            mujoco.mj_step(m, d)
        mujoco.mj_kinematics(m, d)
        r = d.xmat[chassis].reshape(3, 3)
        true = r.T @ (d.xpos[wheel] - d.xpos[chassis])
        est = _core.fork_front_wheel(geom, float(d.qpos[q_adr["fork_upper"]]))
        errs.append(np.linalg.norm(est - true))
    print(f"fork four-bar: max error of the front wheel centre {max(errs) * 1e3:.2f} mm over 10 angles")
    assert max(errs) < 1.5e-3


def test_standing_still_gives_no_motion_and_no_nan():
    log = Rover(Terrain.flat(0.8), seed=0, noise=SensorNoise.exact()).run(1.0, (0.0, 0.0))
    res = solero.odometry.run_with_contacts(log, "3d")
    p = res.trajectory.positions
    assert np.all(np.isfinite(p)) and np.all(np.isfinite(res.contact_angle))
    assert np.linalg.norm(p[-1] - p[0]) < 1e-3


@pytest.mark.parametrize("method", ["2d", "", None])
def test_unknown_methods_are_refused(flat_log, method):
    with pytest.raises(InputError, match="method"):
        solero.odometry.run(flat_log, method)


def test_bad_readings_are_refused(flat_log):
    geom = load_geometry()
    n = 5
    good = dict(
        t=np.arange(n) * 0.02,
        wheel_angle=np.zeros((n, 6)),
        bogie=np.zeros((n, 2)),
        fork=np.zeros(n),
        steering=np.zeros((n, 2)),
        roll=np.zeros(n),
        pitch=np.zeros(n),
    )
    assert _core.odometry_run(geom, "3d", **good)["poses"].shape == (n, 7)
    bad_nan = {**good, "pitch": np.array([0, 0, np.nan, 0, 0.0])}
    with pytest.raises(InputError, match="finite"):
        _core.odometry_run(geom, "3d", **bad_nan)
    with pytest.raises(InputError, match="shape"):
        _core.odometry_run(geom, "3d", **{**good, "wheel_angle": np.zeros((n, 4))})
    with pytest.raises(InputError, match="rows"):
        _core.odometry_run(geom, "3d", **{**good, "fork": np.zeros(n - 1)})
    with pytest.raises(InputError, match="increasing"):
        _core.odometry_run(geom, "3d", **{**good, "t": np.array([0, 0.02, 0.02, 0.04, 0.06])})
    with pytest.raises(InputError, match="min_step_m"):
        _core.odometry_run(geom, "3d", **good, min_step_m=-1.0)
    with pytest.raises(InputError, match="stream"):
        solero.odometry.run(
            solero.SensorLog({"imu": {"t": [0.0], "gyro": np.zeros((1, 3)), "accel": np.zeros((1, 3))}})
        )


def test_a_geometry_with_a_zero_link_is_refused():
    d = load_geometry().to_dict()
    d["wheel_radius_m"] = 0.0
    with pytest.raises(InputError, match="wheel_radius_m"):
        _core.RoverGeometry(**d)
    d = load_geometry().to_dict()
    d["fork_upper_pin"] = d["fork_upper_pivot"]
    with pytest.raises(InputError, match="fork upper link length"):
        _core.RoverGeometry(**d)


@pytest.fixture(scope="module")
def sharp_edges(tmp_path_factory):
    # The paper's Fig. 3 claim, #4's Must item: the full experiment (5 block heights, 3 sensor-noise
    # seeds each, about 15 s), its verdict and the numbers it printed.
    from solero.experiments import Context
    from solero.experiments.odometry import run_sharp_edges

    result = run_sharp_edges(Context(tmp_path_factory.mktemp("sharp"), quick=False))
    print(result.claims[0].measured)
    return result


def test_3d_odometry_beats_the_standard_method_on_every_sharp_edge(sharp_edges):
    rows = sharp_edges.metrics["heights"]
    assert all(r["completed"] for r in rows)
    for r in rows:
        assert r["3d"]["rms_x_m"] < r["standard"]["rms_x_m"], r["height_m"]
        assert r["3d"]["rms_z_m"] < r["standard"]["rms_z_m"], r["height_m"]
    gaps = sharp_edges.metrics["x_gap_m"]
    assert gaps[3] > 3 * gaps[0], "the x gap grows from the 2 cm to the 11.6 cm block"


def test_the_x_gap_grows_with_every_higher_sharp_edge(sharp_edges):
    """The paper's Fig. 3 claim in full. At the 5 ms physics step (issue #18) the x gap at the 13 cm
    block is 120.0 mm against 109.0 mm at 11.6 cm, so it holds; at the 2 ms step it was 112.3 against
    113.4 mm (an xfail then). Marginal either way: moving the block by 0-8 mm spreads the 13 cm gap
    over 111-116 mm at 2 ms and 114-121 mm at 5 ms (docs/notes/NOTES-simspeed.md), as wide as the difference."""
    claim = sharp_edges.claims[0]
    assert claim.holds, claim.measured


@pytest.fixture(scope="module")
def full_3d(tmp_path_factory):
    # The paper's Fig. 4 claim, #4's Must item: εx 1.4, εy 2, εz 2.8 %, εψ 4 % (of the heading change),
    # twice each; the experiment also drives the path over five other hills (about 20 s in all).
    from solero.experiments import Context
    from solero.experiments.odometry import run_full_3d

    result = run_full_3d(Context(tmp_path_factory.mktemp("full3d"), quick=False))
    print(result.claims[0].measured)
    return result


def test_full_3d_goal_error_is_within_twice_the_papers_in_x_y_and_z(full_3d):
    from solero.experiments.odometry import PAPER_FULL_3D

    r = full_3d.metrics["methods"]["3d"]
    assert full_3d.metrics["completed"]
    for axis in ("x", "y", "z"):
        assert r[axis] <= 2 * PAPER_FULL_3D[axis], (axis, r[axis])


@pytest.mark.xfail(
    strict=True,
    reason="issue #16: with the geometric track (the paper's kinematics) the run's heading error is 4.7° = 10.8 % "
    "of its 44° turn (twice the paper's 4 % is 8 %): SOLERO's four fixed bogie wheels scrub sideways in every turn, "
    "and their left/right difference over-reports it by 5-8 % on flat ground (1 and 0.67 m radius) (7-16 % on random ground); with the "
    "effective track calibrated on flat ground it is 2.5° = 5.7 % (the next test)",
)
def test_full_3d_heading_error_is_within_twice_the_papers(full_3d):
    from solero.experiments.odometry import PAPER_FULL_3D

    r = full_3d.metrics["methods"]["3d"]
    assert r["yaw_pct"] <= 2 * PAPER_FULL_3D["yaw"], r["yaw_pct"]
    assert full_3d.claims[0].holds


def test_full_3d_with_the_calibrated_track_is_within_twice_the_papers_on_every_axis(full_3d):
    """3D-Odometry with the effective track fitted to a drive on flat ground against the rover's own
    gyro (``odometry.calibrate_track_scale``; not the hills): the heading error falls from 10.8 % to
    5.7 % of the turn (measured), within twice the paper's 4 %, and the other axes stay within twice
    the paper's; on the five other hills the median heading error falls too (3.5° to 1.2°)."""
    from solero.experiments.odometry import PAPER_FULL_3D

    m = full_3d.metrics
    r, rc = m["methods"]["3d"], m["methods"]["3d_calibrated"]
    assert 1.01 < m["track_calibration"]["track_scale"] < 1.2, m["track_calibration"]
    assert rc["yaw"] < 0.7 * r["yaw"], (r["yaw"], rc["yaw"])
    for axis in ("x", "y", "z"):
        assert rc[axis] <= 2 * PAPER_FULL_3D[axis], (axis, rc[axis])
    assert rc["yaw_pct"] <= 2 * PAPER_FULL_3D["yaw"], rc["yaw_pct"]
    plain = [o["yaw"] for o in m["other_terrains"]["runs"]]
    calibrated = [o["yaw"] for o in m["other_terrains"]["calibrated_runs"]]
    assert np.median(calibrated) < np.median(plain), (plain, calibrated)


@pytest.fixture(scope="module")
def calibration_drive():
    from solero.experiments.odometry import track_calibration_log

    return track_calibration_log(3)


def test_the_track_calibration_against_the_gyro_agrees_with_the_truth(calibration_drive):
    """Fitted against the IMU's z gyro (its bias fitted with it) and against the truth, the effective
    track agrees up to the gyro's own scale error, which a gyro-based calibration inherits (the gyro
    reads ``(1 + s) w``: measured 1.0424 against 1.0512 at seed 3), the bias is the gyro's, and the
    track is wider than the geometry's: the bogie wheels scrub in turns."""
    log = calibration_drive
    by_gyro = solero.odometry.calibrate_track_scale(log, reference="imu")
    by_truth = solero.odometry.calibrate_track_scale(log, reference="truth")
    print(f"\n{by_gyro}\n{by_truth}\ntrue z-gyro bias {log.meta['imu_errors']['gyro_bias'][2]:.2e}")
    assert by_truth.track_scale > 1.02
    gyro_scale = log.meta["imu_errors"]["gyro_scale"][2]
    assert abs(by_gyro.track_scale * (1 + gyro_scale) / by_truth.track_scale - 1) < 3e-3
    assert abs(by_gyro.gyro_bias_rad_s - log.meta["imu_errors"]["gyro_bias"][2]) < 5e-4
    assert by_gyro.turned_rad > np.radians(200)


def test_the_calibrated_track_cuts_the_heading_error_on_a_path_it_was_not_fitted_on(calibration_drive):
    """Calibrated on the two circles against the gyro, 3D-Odometry and the standard method turn truer
    on another path and another noise seed (a sharper S-bend on flat ground): the heading error at
    the goal falls by at least a third (measured 7.98° -> 4.32° and 7.94° -> 4.28°; the scrub grows
    with the curvature, 5 % at 1 m radius and 8 % at 0.67 m, so one ratio leaves some)."""
    scale = solero.odometry.calibrate_track_scale(calibration_drive).track_scale
    log = Rover(Terrain.flat(), seed=11).drive([(1.0, 0.0), (2.0, 0.6), (3.0, 0.0)], speed=0.1)
    assert log.meta["completed"], log.meta["reason"]
    for method in ("3d", "standard"):
        plain = ev.goal_error(solero.odometry.run(log, method), log.truth)["yaw"]
        fitted = ev.goal_error(solero.odometry.run(log, method, track_scale=scale), log.truth)["yaw"]
        print(f"{method}: heading error at the goal {plain:.2f}° -> {fitted:.2f}° (track_scale {scale:.4f})")
        assert fitted < 0.67 * plain, (method, plain, fitted)


def test_a_track_calibration_refuses_drives_that_cannot_fit_it(calibration_drive, flat_log):
    with pytest.raises(InputError, match=r"turns .* in all"):
        solero.odometry.calibrate_track_scale(flat_log)
    one_turn = Rover(Terrain.flat(), seed=0).run(20.0, (0.1, 1.0))
    with pytest.raises(InputError, match="cannot be told from the gyro's bias"):
        solero.odometry.calibrate_track_scale(one_turn, reference="imu")
    assert solero.odometry.calibrate_track_scale(one_turn, reference="truth").track_scale > 1.0
    with pytest.raises(InputError, match="reference"):
        solero.odometry.calibrate_track_scale(calibration_drive, reference="gps")
    sensors_only = solero.SensorLog(
        {n: calibration_drive[n] for n in ("encoders", "joints", "inclinometer")}, meta=calibration_drive.meta
    )
    for reference in ("imu", "truth"):
        with pytest.raises(InputError, match=f"reference: '{reference}' needs an? '{reference}' stream"):
            solero.odometry.calibrate_track_scale(sensors_only, reference=reference)
    with pytest.raises(InputError, match="window_s"):
        solero.odometry.calibrate_track_scale(calibration_drive, window_s=0.0)
    with pytest.raises(InputError, match="track_scale"):
        solero.odometry.calibrate_track_scale(calibration_drive, track_scale=1.1)
    for bad in (0.0, -1.0, float("nan")):
        with pytest.raises(InputError, match="track_scale"):
            solero.odometry.run(flat_log, "3d", track_scale=bad)
    cal = solero.odometry.calibrate_track_scale
    with pytest.raises(InputError, match="at least 10"):
        cal(calibration_drive, window_s=10.0)  # 5 windows for the 2 unknowns
    circling = Rover(Terrain.flat(), seed=0).run(120.0, (0.1, 2.0))  # about 0.17 rad/s for 2 minutes
    with pytest.raises(InputError, match=r"window_s: a window of 11 s turns"):
        cal(circling, window_s=11.0, reference="truth")  # its headings would wrap within a window
    with pytest.raises(InputError, match="heading_from_steering"):
        cal(calibration_drive, heading_from_steering=True)
    with pytest.raises(InputError, match="min_step"):
        cal(calibration_drive, min_step=0.01)  # not a setting (min_step_m is)
    assert cal(calibration_drive, window_s=np.float32(1.0)).windows >= 10
    streams = {n: calibration_drive[n] for n in calibration_drive.streams}
    tilted = dict(streams)
    incl = calibration_drive.inclinometer
    tilted["inclinometer"] = {"t": incl.t, "roll": np.asarray(incl.roll) + 0.2, "pitch": np.asarray(incl.pitch)}
    with pytest.raises(InputError, match="level ground"):
        cal(solero.SensorLog(tilted, meta=calibration_drive.meta))
    with pytest.raises(InputError, match="unit quaternion"):
        cal(solero.SensorLog(streams, meta={**calibration_drive.meta, "body_from_imu": [0, 0, 0, 2, 0, 0, 0]}))


def test_3d_odometry_on_random_ground_beats_the_standard_z_profile_within_twice_the_papers_goal_error():
    # Issue #16: ground no experiment was tuned on (Terrain.random, six seeds at its defaults, an
    # S-bend of 3 m). The paper's Fig. 4 numbers, twice each: εx 2.8 %, εy 4 %, εz 5.6 %.
    # With the effective track as the experiment calibrates it (flat ground, the gyro) the heading
    # at the goal, median over the seeds, is better than the geometric track's.
    from solero.experiments.odometry import PAPER_FULL_3D, random_ground_run, track_calibration

    scale = track_calibration(0).track_scale
    rows = [random_ground_run(seed, scale) for seed in range(6)]
    for r in rows:
        print(
            f"seed {r['seed']}: z RMS 3D {r['3d']['z_rms_m'] * 1e3:.1f} / standard {r['standard']['z_rms_m'] * 1e3:.1f} mm, "
            f"3D goal εx {r['3d']['x']:.2f} εy {r['3d']['y']:.2f} εz {r['3d']['z']:.2f} %, εψ {r['3d']['yaw']:.1f}° "
            f"({r['3d_calibrated']['yaw']:.1f}° calibrated), beyond the travel {r['beyond_travel']:.0%}"
        )
    assert all(r["outcome"] == "reached" for r in rows)
    better = np.mean([r["3d"]["z_rms_m"] < r["standard"]["z_rms_m"] for r in rows])
    assert better >= 0.8
    for r in rows:
        for axis in ("x", "y", "z"):
            assert r["3d"][axis] <= 2 * PAPER_FULL_3D[axis], (r["seed"], axis, r["3d"][axis])
    yaw = [r["3d"]["yaw"] for r in rows]
    yaw_calibrated = [r["3d_calibrated"]["yaw"] for r in rows]
    print(f"median heading error at the goal {np.median(yaw):.2f}° -> {np.median(yaw_calibrated):.2f}° calibrated")
    assert np.median(yaw_calibrated) < np.median(yaw)


def test_the_true_motion_reference_follows_the_wheel_centres_path_and_holds_through_a_stall():
    """contact_angles_from_true_motion on a made-up log: the body yawed 90° (its x axis is the
    world's y) and pitched 10° nose up, one wheel rolling 0.07 m/s along the flat, then up a 30°
    ramp, then spinning in place (the rolling goes on, the centre does not move: the last angle is
    held), then rolling back down the ramp. The angles are against the body's x axis: -10° on the
    flat, 20° on the ramp (not its reverse when rolling back); the wheels that do not move stay 0."""
    from solero import _core
    from solero.experiments.odometry import contact_angles_from_true_motion

    t = np.arange(0, 4, 0.02)
    speed, ramp, pitch = 0.07, np.radians(30), np.radians(10)
    travel = np.where(t < 1, speed * t, speed)  # along the flat, then along the ramp
    up = np.clip(np.where(t < 2, t - 1, 1.0), 0, None) * speed - np.clip(t - 3, 0, None) * speed
    centre = np.zeros((len(t), 6, 3))
    centre[:, 0, 1] = travel + up * np.cos(ramp)  # world y: the body's forward
    centre[:, 0, 2] = up * np.sin(ramp)
    rolled = np.where(t < 3, speed * t, speed * (6 - t))  # on through the stall, then back
    wheel_angle = np.zeros((len(t), 6))
    wheel_angle[:, 0] = rolled / 0.058
    # z-y-x Euler: yaw 90°, pitch -10° (a rotation about +y by -10° lifts the nose)
    quat = _core.quat_from_euler_zyx(np.array([[0.0, -pitch, np.pi / 2]]))[0]
    poses = np.hstack([np.zeros((len(t), 3)), np.tile(quat, (len(t), 1))])
    zeros = np.zeros((len(t), 6))
    log = solero.SensorLog(
        {
            "wheels": {"t": t, "centre": centre, "slip": zeros, "normal_force": zeros + 1},
            "truth": {"t": t, "poses": poses},
            "encoders": {"t": t, "wheel_angle": wheel_angle},
        },
        meta={"geometry": {"wheel_radius_m": 0.058}},
    )
    angles = np.degrees(contact_angles_from_true_motion(log))
    for (t0, t1), expected in {(0.2, 0.98): -10.0, (1.1, 1.98): 20.0, (2.1, 3.0): 20.0, (3.1, 3.98): 20.0}.items():
        sel = (t > t0) & (t < t1)
        np.testing.assert_allclose(angles[sel, 0], expected, atol=1e-6, err_msg=f"{t0}-{t1} s")
    np.testing.assert_array_equal(angles[:, 1:], 0.0)


def test_the_true_motion_reference_needs_the_simulators_wheel_centres():
    from solero.experiments.odometry import contact_angles_from_true_motion

    t = np.arange(0, 1, 0.02)
    zeros = np.zeros((len(t), 6))
    wheels = {"t": t, "slip": zeros, "normal_force": zeros}
    with pytest.raises(InputError, match="needs a 'truth' stream"):
        contact_angles_from_true_motion(solero.SensorLog({"wheels": wheels}))
    poses = np.tile([0, 0, 0, 1.0, 0, 0, 0], (len(t), 1))
    streams = {"wheels": wheels, "truth": {"t": t, "poses": poses}, "encoders": {"t": t, "wheel_angle": zeros}}
    with pytest.raises(InputError, match="wheel centres"):
        contact_angles_from_true_motion(solero.SensorLog(streams))


@pytest.fixture(scope="module")
def contact_angles(tmp_path_factory):
    from solero.experiments import Context
    from solero.experiments.odometry import run_contact_angles

    result = run_contact_angles(Context(tmp_path_factory.mktemp("contacts"), quick=False))
    print(result.notes)
    return result.metrics


@pytest.mark.xfail(
    strict=True,
    reason="issue #16's Must: contact angles within 5° RMS on the block and the hills; measured 12.7-20.5° "
    "(block) and 2.8-18.3° (hills) per wheel, their medians 0.4-3°: the top tenth of the samples carries "
    "80-96 % of the squared error (a wheel stalled against a face, a landing after a drop, slip), exact "
    "sensors leave it as large (the next test), and on the block even the wheels' true motion gives 7.0-13.7° "
    "(test_the_block_s_contact_angles_are_beyond_the_wheels_true_motion)",
)
def test_contact_angles_are_within_5_degrees_rms_on_the_block_and_the_hills(contact_angles):
    worst = max(max(r.values()) for r in contact_angles["rms_deg"].values())
    assert worst <= 5.0, contact_angles["rms_deg"]


def test_contact_angle_errors_are_the_kinematics_not_the_sensors(contact_angles):
    """The premise of the xfail above: with exact sensors the contact angles are about as wrong
    (measured: the mean over the wheels 15.5° against 15.9° on the block, 8.3° against 9.2° on the
    hills), so it is 3D-Odometry's no-slip kinematics at faces, landings and slip, not noise, that
    the 5° would have to overcome."""
    for terrain, noisy in contact_angles["rms_deg"].items():
        exact = contact_angles["rms_deg_exact_sensors"][terrain]
        ratio = np.mean(list(exact.values())) / np.mean(list(noisy.values()))
        print(f"{terrain}: exact / simulated sensors {ratio:.2f}")
        assert ratio > 0.8, (terrain, exact, noisy)


def test_the_block_s_contact_angles_are_beyond_the_wheels_true_motion(contact_angles):
    """The premise of the xfail above, for the block: 3D-Odometry's contact angle is the direction
    of a wheel centre's motion, and even the simulator's true motion misses the 5° at every wheel
    over the block (measured 7.0-13.7°: a wheel stalled against the face does not move, a landing
    moves the wheel along no ground), while over the hills it meets it (1.6-3.1°: there the
    information is in the motion)."""
    reference = contact_angles["rms_deg_from_the_true_motion"]
    print(reference)
    assert min(reference["block 11.6 cm"][w] for w in WHEEL_NAMES) > 5.0, reference
    assert max(reference["hills"][w] for w in WHEEL_NAMES) <= 5.0, reference


def test_contact_angles_meet_5_degrees_on_most_other_hills(contact_angles):
    """Over hills the experiment was not built on (the full-3D experiment's five other seeds, the
    same straight path), 3D-Odometry's contact angles are within 5° RMS at every wheel on most:
    the median over the runs of the worst wheel is at most 5° (measured 3.8-5.9° worst wheel, median
    4.1°; the experiment's own hills, 18.3°, is the family's outlier: its error is in a stretch
    where the rover rests on its front and rear wheels with the four bogie wheels in the air)."""
    others = contact_angles["other_hills"]
    assert len(others) == 5
    worst = [max(r["rms_deg"].values()) for r in others]
    print("worst wheel per other hills:", [f"{w:.1f}" for w in worst])
    assert np.median(worst) <= 5.0, others


def test_contact_angles_are_within_5_degrees_where_the_kinematics_holds_on_the_hills(contact_angles):
    """Where 3D-Odometry's premises hold (six wheels loaded, none slipping over 5 %, the fork off
    its stops) its contact angles meet the 5° over the hills (measured 2.2-4.6° per wheel, over
    76 % of the run): the hills' excess is the stretch where the rover rests on its front and rear
    wheels with the four bogie wheels in the air. Over the block the same mask leaves 5.0-9.2°
    (the faces' transitions), which this test reports and does not bound."""
    domain = contact_angles["rms_deg_where_the_kinematics_holds"]
    print(domain)
    hills = domain["hills"]
    assert hills["share_of_the_run"] >= 0.7, hills
    assert max(hills[w] for w in WHEEL_NAMES) <= 5.0, hills
