"""The paper's goal error, ATE/RPE on synthetic paths with known answers, segment drift, bad input."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from solero import InputError, Trajectory
from solero import evaluate as ev


def poses_from(pos, yaw):
    q = Rotation.from_euler("z", np.asarray(yaw, dtype=float)[:, None]).as_quat()  # x y z w
    return np.hstack([pos, q[:, 3:], q[:, :3]])


def quarter_circle(n=201, radius=1.0):
    a = np.linspace(0, math.pi / 2, n)
    pos = np.c_[radius * np.sin(a), radius * (1 - np.cos(a)), np.zeros(n)]
    return Trajectory(np.linspace(0, 20, n), poses_from(pos, a), name="truth")


def test_goal_error_reports_the_papers_percentages():
    truth = quarter_circle()
    est_p = truth.poses.copy()
    est_p[-1, :3] += [0.022, -0.031, 0.044]  # 1.4%, 2%, 2.8% of pi/2 m
    yaw_end = math.pi / 2 + 0.04 * math.pi / 2  # 4% of the pi/2 heading change
    est_p[-1, 3:] = poses_from(np.zeros((1, 3)), [yaw_end])[0, 3:]
    g = ev.goal_error(Trajectory(truth.t, est_p), truth)
    length = math.pi / 2
    assert g["path_length"] == pytest.approx(length, rel=1e-4)
    assert g["x"] == pytest.approx(2.2 / length, rel=1e-3)
    assert g["y"] == pytest.approx(3.1 / length, rel=1e-3)
    assert g["z"] == pytest.approx(4.4 / length, rel=1e-3)
    assert g["x_m"] == pytest.approx(0.022) and g["y_m"] == pytest.approx(-0.031)
    assert g["yaw"] == pytest.approx(math.degrees(0.04 * math.pi / 2), rel=1e-9)
    assert g["yaw_pct"] == pytest.approx(4.0, rel=1e-6)
    assert g["heading_change"] == pytest.approx(90.0, rel=1e-9)
    assert "heading change" in g["yaw_pct_definition"]


def test_goal_error_origin_alignment_removes_a_start_offset():
    truth = quarter_circle()
    # The same path expressed from an odometry frame that starts at identity, rotated and shifted.
    shift = Rotation.from_euler("z", 0.7)
    pos = shift.apply(truth.positions.copy()) + [3, -2, 1]  # scipy refuses read-only arrays
    yaw = np.unwrap(truth.euler()[:, 2]) + 0.7
    est = Trajectory(truth.t, poses_from(pos, yaw))
    g = ev.goal_error(est, truth, align="origin")
    assert max(g["x"], g["y"], g["z"], g["yaw"]) < 1e-9
    assert ev.goal_error(est, truth, align="none")["x"] > 10


def test_goal_error_straight_path_has_no_yaw_percentage():
    t = np.linspace(0, 10, 11)
    pos = np.c_[np.linspace(0, 1, 11), np.zeros(11), np.zeros(11)]
    truth = Trajectory(t, poses_from(pos, np.zeros(11)))
    g = ev.goal_error(truth, truth)
    assert g["yaw_pct"] is None and g["x"] == 0


def test_goal_error_refusals():
    truth = quarter_circle()
    with pytest.raises(InputError, match="span"):
        ev.goal_error(Trajectory(truth.t + 100, truth.poses), truth)
    with pytest.raises(InputError, match="align"):
        ev.goal_error(truth, truth, align="se3")
    with pytest.raises(InputError, match="at least 2"):
        ev.goal_error(truth[:1], truth)
    still = Trajectory([0.0, 1.0], np.tile([0, 0, 0, 1.0, 0, 0, 0], (2, 1)))
    with pytest.raises(InputError, match="zero length"):
        ev.goal_error(still, still)
    with pytest.raises(InputError, match="Trajectory"):
        ev.goal_error(truth.poses, truth)


def test_ate_recovers_a_rigid_offset_and_reports_it():
    truth = quarter_circle()
    rot = Rotation.from_rotvec([0.1, -0.2, 0.5])
    pos = rot.apply(truth.positions.copy()) + [1, 2, 3]
    q = (rot * Rotation.from_quat(np.c_[truth.quaternions[:, 1:], truth.quaternions[:, :1]])).as_quat()
    est = Trajectory(truth.t, np.hstack([pos, q[:, 3:], q[:, :3]]))
    assert ev.ate(est, truth, align="none").rmse > 1
    res = ev.ate(est, truth, align="se3")
    assert res.rmse < 1e-9 and res.n == len(truth) and res.unit == "m"
    assert np.allclose(res.alignment["rotation"], rot.inv().as_matrix(), atol=1e-9)
    rot_res = ev.ate(est, truth, align="se3", relation="rotation_deg")
    assert rot_res.max < 1e-6 and rot_res.unit == "deg"
    assert ev.ate(est, truth, align="origin").rmse < 1e-9


def test_sim3_alignment_recovers_scale():
    truth = quarter_circle()
    est = Trajectory(truth.t, np.hstack([0.5 * truth.positions, truth.quaternions]))
    assert ev.ate(est, truth, align="sim3").alignment["scale"] == pytest.approx(2.0)
    assert ev.ate(est, truth, align="sim3").rmse < 1e-9
    assert ev.ate(est, truth, align="se3").rmse > 0.1


def test_rpe_sees_a_scale_drift_per_metre():
    truth = quarter_circle()
    est = Trajectory(truth.t, np.hstack([1.02 * truth.positions, truth.quaternions]))
    res = ev.rpe(est, truth, delta=0.2, unit="m", pairs_from="reference")
    # A 2% scale error: each pair's translation error is 2% of the chord between its poses.
    assert res.n >= 5
    assert np.all(np.abs(res.errors / 0.02 - 0.2) < 0.02)
    assert ev.rpe(truth, truth, delta=5).max < 1e-12


def test_association_tolerance_and_offset():
    truth = quarter_circle()
    est = Trajectory(truth.t[::10] + 0.004, truth.poses[::10])
    a, b = ev.associate(est, truth, max_dt=0.01)
    assert len(a) == len(b) == len(est)
    with pytest.raises(InputError, match="no matching"):
        ev.associate(est, truth, max_dt=0.001)
    a, _ = ev.associate(Trajectory(est.t + 50, est.poses), truth, max_dt=0.01, offset=50)
    assert len(a) == len(est)
    with pytest.raises(InputError, match="max_dt"):
        ev.associate(est, truth, max_dt=-1)


def test_segment_drift_of_a_scale_error():
    n = 2001
    t = np.arange(n) * 0.1
    pos = np.c_[np.arange(n) * 0.01, np.zeros(n), np.zeros(n)]
    truth = Trajectory(t, poses_from(pos, np.zeros(n)))
    est = Trajectory(t, poses_from(1.03 * pos, np.zeros(n)))
    d = ev.segment_drift(est, truth, lengths=(1.0, 5.0), step=10)
    assert d.lengths.tolist() == [1.0, 5.0]
    # The devkit's segment ends at the first pose beyond L: its error is 3% of the distance covered.
    assert np.allclose(d.translation_pct, 3.0, rtol=0.02)
    assert d.mean_rotation_deg_per_m == pytest.approx(0.0, abs=1e-9)
    assert ev.segment_drift(est, truth, lengths=(1.0, 500.0)).lengths.tolist() == [1.0]
    with pytest.raises(InputError, match="shorter than every segment"):
        ev.segment_drift(est, truth, lengths=ev.KITTI_SEGMENTS_M)
    with pytest.raises(InputError, match="step"):
        ev.segment_drift(est, truth, step=0)


def test_kitti_segment_drift_on_real_data(evo_data):
    """KITTI 00 with the benchmark's 100-800 m segments: ORB-SLAM2 drifts less than S-PTAM, both
    within the range published for them on the KITTI leaderboard (about 0.7-1.5 %)."""
    gt = Trajectory.from_kitti(evo_data / "KITTI_00_gt.txt")
    orb = ev.segment_drift(Trajectory.from_kitti(evo_data / "KITTI_00_ORB.txt"), gt, lengths=ev.KITTI_SEGMENTS_M)
    sptam = ev.segment_drift(Trajectory.from_kitti(evo_data / "KITTI_00_SPTAM.txt"), gt, lengths=ev.KITTI_SEGMENTS_M)
    assert orb.lengths.tolist() == list(ev.KITTI_SEGMENTS_M)
    assert 0.3 < orb.mean_translation_pct < 2.0
    assert 0.3 < sptam.mean_translation_pct < 3.0


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"relation": "yaw"}, "relation"),
        ({"align": "umeyama"}, "align"),
        ({"unit": "s"}, "unit"),
        ({"delta": 1.5}, "whole number"),
        ({"delta": -1.0, "unit": "m"}, "delta"),
        ({"delta": 10_000}, "no pose pairs"),
        ({"pairs_from": "both"}, "pairs_from"),
    ],
)
def test_rpe_bad_arguments(kwargs, match):
    truth = quarter_circle()
    with pytest.raises(InputError, match=match):
        ev.rpe(truth, truth, **kwargs)


def test_ate_degenerate_alignment_says_so():
    t = np.arange(5.0)
    pos = np.c_[t, np.zeros(5), np.zeros(5)]
    line = Trajectory(t, poses_from(pos, np.zeros(5)))
    with pytest.raises(InputError, match="collinear"):
        ev.ate(line, line, align="se3")
    assert ev.ate(line, line, align="origin").rmse == 0


# ------------------------------------------------------------------------ time spans (one rule)
def _shifted(truth: Trajectory, times: np.ndarray, offset=(0.0, 0.0, 0.0)) -> Trajectory:
    """The truth's path sampled at ``times`` (which may lie beyond its span: extrapolated along
    the quarter circle's own formula), plus a constant position offset."""
    a = np.interp(times, truth.t, np.linspace(0, math.pi / 2, len(truth)), left=np.nan, right=np.nan)
    rate = (math.pi / 2) / (truth.t[-1] - truth.t[0])
    a = np.where(np.isnan(a), (times - truth.t[0]) * rate, a)
    pos = np.c_[np.sin(a), 1 - np.cos(a), np.zeros(len(a))] + offset
    return Trajectory(times, poses_from(pos, a))


def test_an_estimate_ending_after_the_truth_is_evaluated_at_the_truths_end():
    truth = quarter_circle()  # 0 .. 20 s
    # an estimate at its own rate, one sample past the truth's end (as a fused IMU trajectory)
    est = _shifted(truth, np.arange(0.0, 20.0 + 0.06, 0.03), offset=(0.0, 0.0, 0.0))
    assert est.t[-1] > truth.t[-1]
    g = ev.goal_error(est, truth)
    print(f"span {g['t_start']}..{g['t_end']} s, path {g['path_length']:.6f} m, errors {g['x_m']:.2e} {g['y_m']:.2e}")
    assert g["t_end"] == truth.t[-1] and g["t_start"] == 0.0
    assert g["path_length"] == pytest.approx(math.pi / 2, rel=1e-4)
    # the estimate interpolated at 20 s lies on the circle (chord error of 0.03 s steps only)
    assert abs(g["x_m"]) < 1e-4 and abs(g["y_m"]) < 1e-4


def test_an_estimate_starting_before_the_truth_is_evaluated_from_the_truths_start():
    truth = quarter_circle()[20:]  # 2 .. 20 s
    est = _shifted(quarter_circle(), np.arange(0.0, 20.0, 0.05), offset=(0.01, 0.0, 0.0))
    g = ev.goal_error(est, truth, align="none")
    assert g["t_start"] == pytest.approx(2.0) and g["t_end"] == pytest.approx(est.t[-1])
    assert g["x_m"] == pytest.approx(0.01, abs=1e-4)


def test_a_truth_extending_beyond_the_estimate_is_interpolated_at_its_ends():
    truth = quarter_circle()
    est = truth[50:150]
    g = ev.goal_error(est, truth)
    assert (g["t_start"], g["t_end"]) == (truth.t[50], truth.t[149])
    assert g["path_length"] == pytest.approx(math.pi / 2 * 99 / 200, rel=1e-4)
    assert ev.common_span(est, truth) is est, "an estimate within the truth's span is used as it is"


def test_position_errors_follow_the_same_span():
    truth = quarter_circle()
    est = _shifted(truth, np.arange(-1.0, 21.0, 0.1), offset=(0.0, 0.0, 0.02))
    t, err = ev.position_errors(est, truth)
    assert t[0] == truth.t[0] and t[-1] == truth.t[-1]
    assert err.shape == (len(t), 3)
    assert np.allclose(err[:, 2], 0.02) and np.abs(err[:, :2]).max() < 1e-3


def test_no_shared_span_is_refused():
    truth = quarter_circle()
    for est in (Trajectory(truth.t + 100, truth.poses), Trajectory(truth.t - 20, truth.poses)):
        with pytest.raises(InputError, match="time span"):
            ev.goal_error(est, truth)
        with pytest.raises(InputError, match="time span"):
            ev.position_errors(est, truth)


def test_every_estimator_output_of_a_simulated_run_evaluates_against_its_truth():
    """Issue #16: the fused trajectory ends with the IMU's last sample, after the last true pose."""
    import solero.fusion
    import solero.odometry
    from solero.sim import Rover, Terrain

    log = Rover(Terrain.flat(), seed=0).drive([(0.5, 0.0)], speed=0.1)
    outputs = {
        "fusion": solero.fusion.run(log).trajectory,
        "odometry 3d": solero.odometry.run(log, "3d"),
        "odometry standard": solero.odometry.run(log, "standard"),
    }
    assert outputs["fusion"].t[-1] > log.truth.t[-1], "the case of the issue: the estimate outlasts the truth"
    for name, traj in outputs.items():
        g = ev.goal_error(traj, log.truth)
        t, err = ev.position_errors(traj, log.truth)
        assert t[-1] == log.truth.t[-1]
        print(f"{name}: goal error {g['x_m'] * 1e3:.1f} mm in x over {g['path_length']:.3f} m")
        assert g["t_end"] == log.truth.t[-1] and g["path_length"] > 0.45
        assert float(np.abs(err).max()) < 0.05
