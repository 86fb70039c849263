"""Stereo visual motion estimation (issue #6, the paper's Sect. 5 VME): the motion stage against known
motions, degenerate inputs, real EuRoC and KITTI pairs, and rendered rover sequences against the
OpenCV reference on the same frames."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import cv2
import numpy as np
import pytest

import solero
from solero import vision
from solero.errors import InputError

CAM = vision.StereoCamera(580.0, 580.0, 319.5, 239.5, 0.10, 640, 480)
CHI2_6_95 = 12.592  # 95 % quantile of chi-square with 6 degrees of freedom


def rotation(rx: float, ry: float, rz: float) -> np.ndarray:
    return cv2.Rodrigues(np.array([rx, ry, rz]))[0]


def rotvec(r: np.ndarray) -> np.ndarray:
    return cv2.Rodrigues(r)[0][:, 0]


def project(cam: vision.StereoCamera, p: np.ndarray) -> np.ndarray:
    x, y, z = p.T
    return np.c_[cam.fx * x / z + cam.cx, cam.fx * (x - cam.baseline_m) / z + cam.cx, cam.fy * y / z + cam.cy]


def scene(rng: np.random.Generator, n: int, r: np.ndarray, t: np.ndarray, outliers: float = 0.0):
    """Observations of n points (frame b) at a and b under a_from_b = (r, t), a fraction replaced by
    gross outliers (random rows anywhere in the image)."""
    pts = []
    while len(pts) < n:
        p = np.c_[rng.uniform(-1.5, 1.5, n), rng.uniform(-1.0, 1.0, n), rng.uniform(1.0, 5.0, n)]
        oa, ob = project(CAM, p @ r.T + t), project(CAM, p)
        inside = np.all((oa[:, :2] > 0) & (oa[:, :2] < 640) & (ob[:, :2] > 0) & (ob[:, :2] < 640), axis=1)
        pts.extend(p[inside])
    p = np.array(pts[:n])
    oa, ob = project(CAM, p @ r.T + t), project(CAM, p)
    k = round(outliers * n)
    u = rng.uniform(20, 620, k)
    oa[:k] = np.c_[u, u - rng.uniform(2, 60, k), rng.uniform(20, 460, k)]
    return oa, ob, k


R_TRUE = rotation(0.02, -0.05, 0.03)
T_TRUE = np.array([0.04, -0.01, 0.12])


# ------------------------------------------------------------------------------- estimate_motion
def test_estimate_motion_recovers_a_known_motion_exactly_from_noise_free_observations_with_30pct_outliers():
    rng = np.random.default_rng(0)
    oa, ob, k = scene(rng, 150, R_TRUE, T_TRUE, outliers=0.3)
    e = vision.estimate_motion(oa, ob, CAM)
    assert e.ok and e.reliable, e.reason
    print(f"|dt| = {np.linalg.norm(e.translation - T_TRUE):.2e} m, |dR| = {np.abs(e.rotation - R_TRUE).max():.2e}")
    assert np.allclose(e.translation, T_TRUE, atol=1e-9)
    assert np.allclose(e.rotation, R_TRUE, atol=1e-9)
    assert e.inliers[k:].all() and e.inliers[:k].sum() <= 2
    assert e.rms_px < 1e-6
    # The convention: p_a = R p_b + t, and the 4x4 matrix is a_from_b.
    assert np.allclose(e.matrix[:3, :3], R_TRUE, atol=1e-9)
    assert np.allclose(solero._core.quat_to_rotation_matrix(e.quaternion_wxyz[None])[0], R_TRUE, atol=1e-9)


def test_estimate_motion_errors_follow_the_predicted_covariance_chi_square_with_30pct_outliers():
    rng = np.random.default_rng(1)
    sigma, trials, chi2 = 0.5, 300, []
    for i in range(trials):
        oa, ob, _ = scene(rng, 100, R_TRUE, T_TRUE)
        oa += rng.normal(0, sigma, oa.shape)
        ob += rng.normal(0, sigma, ob.shape)
        k = 30
        u = rng.uniform(20, 620, k)
        oa[:k] = np.c_[u, u - rng.uniform(2, 60, k), rng.uniform(20, 460, k)]
        e = vision.estimate_motion(oa, ob, CAM, {"pixel_sigma": sigma, "seed": i})
        assert e.ok, e.reason
        err = np.r_[T_TRUE - e.translation, rotvec(R_TRUE @ e.rotation.T)]
        chi2.append(err @ np.linalg.solve(e.covariance, err))
    chi2 = np.array(chi2)
    above = np.mean(chi2 > CHI2_6_95)
    print(
        f"{trials} trials, 30 % outliers: mean chi2 {chi2.mean():.2f} (6 expected), {above:.1%} above the 95 % quantile"
    )
    assert 5.2 < chi2.mean() < 6.9
    assert above < 0.09


def test_estimate_motion_with_too_few_points_returns_no_motion_and_says_why():
    rng = np.random.default_rng(2)
    oa, ob, _ = scene(rng, 4, R_TRUE, T_TRUE)
    e = vision.estimate_motion(oa, ob, CAM)
    assert not e.ok and e.rotation is None and e.translation is None and e.covariance is None
    assert "too few" in e.reason
    at_infinity = np.tile([300.0, 300.0, 200.0], (50, 1))
    e = vision.estimate_motion(at_infinity, at_infinity, CAM)
    assert not e.ok and "disparity" in e.reason


def test_estimate_motion_with_few_inliers_is_unreliable_and_its_covariance_inflated():
    rng = np.random.default_rng(3)
    oa, ob, _ = scene(rng, 20, R_TRUE, T_TRUE)
    oa += rng.normal(0, 0.3, oa.shape)
    ob += rng.normal(0, 0.3, ob.shape)
    strict = vision.estimate_motion(oa, ob, CAM, {"min_tracked3": 10})
    loose = vision.estimate_motion(oa, ob, CAM, {"min_tracked3": 30})
    assert strict.reliable and not loose.reliable and loose.ok
    factor = 10.0 * 30 / loose.n_inliers
    assert np.allclose(loose.covariance, strict.covariance * factor)
    assert "unreliable" in loose.reason


@pytest.mark.parametrize(
    ("a", "b", "match"),
    [
        (np.zeros((10, 2)), np.zeros((10, 2)), "obs_a"),
        (np.zeros((10, 3)), np.zeros((9, 3)), "obs_b"),
        (np.full((10, 3), np.nan), np.zeros((10, 3)), "obs_a"),
        ("rows", np.zeros((10, 3)), "obs_a"),
    ],
)
def test_estimate_motion_refuses_bad_arrays(a, b, match):
    with pytest.raises(InputError, match=match):
        vision.estimate_motion(a, b, CAM)


def test_bad_settings_and_cameras_are_refused():
    oa = np.tile([300.0, 290.0, 200.0], (10, 1))
    with pytest.raises(InputError, match="unknown setting"):
        vision.estimate_motion(oa, oa, CAM, {"pixel_sigmaa": 1.0})
    with pytest.raises(InputError, match="pixel_sigma"):
        vision.estimate_motion(oa, oa, CAM, {"pixel_sigma": -1.0})
    with pytest.raises(InputError, match="camera"):
        vision.estimate_motion(oa, oa, "camera")
    with pytest.raises(InputError, match="baseline_m"):
        vision.StereoCamera(500.0, 500.0, 320.0, 240.0, 0.0, 640, 480)
    with pytest.raises(InputError, match="cx"):
        vision.StereoCamera(500.0, 500.0, 900.0, 240.0, 0.1, 640, 480)


# ------------------------------------------------------------------------------ rendered rover runs
def rendered(tmp_path_factory, name: str) -> solero.SensorLog:
    """A rendered rover run over rough ground, stereo at the simulator's 2 Hz, cached per session."""
    path = tmp_path_factory.getbasetemp() / f"vision_{name}.npz"
    if not path.exists():
        from solero.sim import Rover, Terrain

        terrain, waypoints, seed = {
            # about 3 m over rocks, a gentle bend
            "rocks": (Terrain.rocks(seed=3, size=8.0), [(1.5, 0.0), (3.0, 0.3)], 0),
            # about 2.4 m over hills with a 60 degree turn (the odometry experiment's surface)
            "hills": (
                Terrain.hills(seed=4, amplitude=0.05, wavelength=0.8, size=6.0),
                [(0.6, 0.0), (1.2, 0.1), (1.7, 0.35), (2.1, 0.7)],
                1,
            ),
            # over an 11.6 cm block: the rover tilts by 10-25 degrees between frames as it climbs
            "block": (Terrain.steps([0.116], [0.6], lengths=0.5), [(1.8, 0.0)], 0),
        }[name]
        rover = Rover(terrain, stereo=True, seed=seed)
        log = rover.drive(waypoints, speed=0.1, timeout=90)
        rover.close()
        log.save(path)
    return solero.SensorLog.load(path)


@pytest.fixture(scope="session")
def rover_run(tmp_path_factory):
    return rendered(tmp_path_factory, "rocks")


def drift_pct(traj: solero.Trajectory, truth: solero.Trajectory) -> float:
    """Final position error as a percentage of the distance travelled."""
    return 100 * float(np.linalg.norm(traj.positions[-1] - truth.positions[-1])) / truth.path_length


@pytest.mark.parametrize("terrain", ["rocks", "hills"])
def test_rendered_rough_terrain_drift_is_within_2pct_and_no_worse_than_opencv(tmp_path_factory, terrain):
    from solero.reference import opencv_vme

    log = rendered(tmp_path_factory, terrain)
    truth = log.truth.interpolate(log.stereo.t)
    assert 2.0 <= truth.path_length <= 4.0
    res = vision.run(log)
    ref, _ = opencv_vme.run(log)
    ours, theirs = drift_pct(res.trajectory, truth), drift_pct(ref, truth)
    print(
        f"{terrain}: {log.stereo.n} pairs over {truth.path_length:.2f} m: drift solero {ours:.3f} %, OpenCV {theirs:.3f} % "
        f"of the distance; held {res.held}"
    )
    assert ours <= 2.0
    assert ours <= theirs
    assert res.held == [] and all(e.ok for e in res.estimates[1:])
    # A motion flagged reliable is never far off (at most 5 mm over a 50 mm step).
    body_from_cam = vision._matrix_from_pose(log.meta["stereo_camera"]["body_from_left"], "b")
    cams = truth.matrices() @ body_from_cam
    for k, e in enumerate(res.estimates[1:], start=1):
        true = np.linalg.inv(cams[k - 1]) @ cams[k]
        assert not e.reliable or np.linalg.norm(true[:3, 3] - e.translation) < 5e-3, k


def test_rendered_run_counts_three_image_tracks_and_motions_follow_their_covariance(rover_run):
    log = rover_run
    res = vision.run(log, frame="camera")
    truth = log.truth.interpolate(log.stereo.t)
    body_from_cam = vision._matrix_from_pose(log.meta["stereo_camera"]["body_from_left"], "b")
    cams = truth.matrices() @ body_from_cam
    chi2 = []
    for k, e in enumerate(res.estimates[1:], start=1):
        true = np.linalg.inv(cams[k - 1]) @ cams[k]
        err = np.r_[true[:3, 3] - e.translation, rotvec(true[:3, :3] @ e.rotation.T)]
        chi2.append(err @ np.linalg.solve(e.covariance, err))
    n3 = [e.n_tracked3 for e in res.estimates[2:]]
    print(f"points tracked across three images: min {min(n3)}, median {np.median(n3):.0f}; "
          f"per-motion chi2 against the truth: median {np.median(chi2):.2f} (5.35 expected), max {max(chi2):.1f}")  # fmt: skip
    assert res.estimates[1].n_tracked3 == 0  # the first motion has no third image
    assert min(n3) >= 30 and all(e.reliable for e in res.estimates[2:])
    assert np.median(chi2) < 3 * 5.35, "the covariance is not overconfident"


def test_zone_c_fewer_than_30_three_image_tracks_marks_the_estimate_unreliable(rover_run):
    s = rover_run.stereo
    cam = vision.StereoCamera.from_calibration(rover_run.meta["stereo_camera"])
    # Skipping frames leaves fewer points tracked across three images (a fast view change).
    est = {}
    for step in (1, 6):
        vme = vision.StereoVME(cam)
        est[step] = [vme.process(s.t[k], s.left[k], s.right[k]) for k in (0, step, 2 * step)][2]
    print(f"three-image tracks: {est[1].n_tracked3} with consecutive frames, {est[6].n_tracked3} skipping 5 frames")
    assert est[6].n_tracked3 < est[1].n_tracked3
    # The paper's threshold, raised above the count: flagged, covariance inflated, motion kept.
    vme = vision.StereoVME(cam, {"min_tracked3": est[1].n_tracked3 + 1})
    e = [vme.process(s.t[k], s.left[k], s.right[k]) for k in (0, 1, 2)][2]
    assert e.ok and not e.reliable and "three images" in e.reason
    assert np.allclose(e.translation, est[1].translation)
    factor = 10.0 * (est[1].n_tracked3 + 1) / e.n_tracked3
    assert np.allclose(e.covariance, est[1].covariance * factor)


@pytest.fixture(scope="session")
def block_run(tmp_path_factory):
    return rendered(tmp_path_factory, "block")


def test_zone_c_on_a_block_climb_the_few_track_estimates_are_flagged_and_they_are_the_bad_ones(block_run):
    """The paper's zone C: when the rover tilts fast, fewer than 30 points survive three images; those
    estimates are flagged unreliable (or give no motion), and they carry the large errors."""
    from solero.reference import opencv_vme

    log = block_run
    res = vision.run(log, frame="camera")
    truth = log.truth.interpolate(log.stereo.t)
    cams = truth.matrices() @ vision._matrix_from_pose(log.meta["stereo_camera"]["body_from_left"], "b")
    good, flagged = [], []
    for k, e in enumerate(res.estimates[2:], start=2):
        if e.n_tracked3 < 30:
            assert not e.reliable and (not e.ok or "three images" in e.reason)
        if not e.ok:
            assert e.translation is None and e.reason
            continue
        true = np.linalg.inv(cams[k - 1]) @ cams[k]
        (good if e.reliable else flagged).append(np.linalg.norm(true[:3, 3] - e.translation))
    body = vision.run(log).trajectory
    ref, _ = opencv_vme.run(log)
    ours, theirs = drift_pct(body, truth), drift_pct(ref, truth)
    print(
        f"block climb: {len(flagged)} unreliable and {len(res.held)} failed of {len(res.estimates) - 1} motions; "
        f"median translation error {np.median(good) * 1e3:.2f} mm reliable vs {np.median(flagged) * 1e3:.2f} mm "
        f"unreliable; drift solero {ours:.2f} %, OpenCV {theirs:.2f} %"
    )
    assert len(flagged) >= 5, "the climb shows zone C"
    # the flagged carry the larger errors: 1.65x the reliable ones' median since the fork's stops changed the
    # climb (2.1x before; issue #16)
    assert np.median(flagged) > 1.5 * np.median(good)


@pytest.mark.xfail(
    strict=True,
    reason="measured after the fork's stops changed the 11.6 cm climb (issue #16): solero's VME drifts 3.86 % "
    "against OpenCV's 2.54 % over the block climb (2026-12-17, 2ba3aa8; it was the lower before); on rocks it "
    "stays 0.093 % against 0.48 % (S5.vme_better)",
)
def test_vme_drifts_no_more_than_opencv_over_a_block_climb(block_run):
    from solero.reference import opencv_vme

    log = block_run
    truth = log.truth.interpolate(log.stereo.t)
    ours = drift_pct(vision.run(log).trajectory, truth)
    theirs = drift_pct(opencv_vme.run(log)[0], truth)
    assert ours <= theirs


# ------------------------------------------------------------------------------- degenerate input
@pytest.fixture(scope="module")
def pair(rover_run):
    s = rover_run.stereo
    return vision.StereoCamera.from_calibration(rover_run.meta["stereo_camera"]), s.left[0], s.right[0], s


@pytest.mark.parametrize("fill", [0, 128])
def test_black_or_textureless_images_give_no_motion_and_say_why(pair, fill):
    cam, left, right, s = pair
    vme = vision.StereoVME(cam)
    vme.process(0.0, left, right)
    flat = np.full_like(left, fill)
    e = vme.process(0.5, flat, flat)
    assert not e.ok and e.translation is None and "no interest points" in e.reason
    # The flat frame does not become the reference: the next pair is measured from the first.
    e = vme.process(1.0, s.left[1], s.right[1])
    assert e.ok and e.reliable and e.t0 == 0.0 and e.t1 == 1.0


def test_identical_frames_are_flagged_not_trusted(pair):
    cam, left, right, _ = pair
    vme = vision.StereoVME(cam)
    vme.process(0.0, left, right)
    e = vme.process(0.5, left.copy(), right.copy())
    assert e.ok and not e.reliable and "identical" in e.reason
    assert np.linalg.norm(e.translation) < 1e-6


def test_bad_images_are_refused_with_the_argument_named(pair):
    cam, left, right, _ = pair
    vme = vision.StereoVME(cam)
    with pytest.raises(InputError, match="left: expected a uint8"):
        vme.process(0.0, left.astype(float), right)
    with pytest.raises(InputError, match="left: expected a grey image"):
        vme.process(0.0, np.stack([left] * 3, axis=-1), right)
    with pytest.raises(InputError, match="right: expected the left image's shape"):
        vme.process(0.0, left, right[:, :600])
    with pytest.raises(InputError, match="camera's image shape"):
        vme.process(0.0, left[:400], right[:400])
    with pytest.raises(InputError, match="left: expected a uint8 numpy image"):
        vme.process(0.0, left.tolist(), right)
    with pytest.raises(InputError, match="t: expected a finite"):
        vme.process(float("nan"), left, right)
    vme.process(1.0, left, right)
    with pytest.raises(InputError, match="t: expected a time after"):
        vme.process(1.0, left, right)


def test_images_are_read_in_place_and_any_layout_gives_the_same_motion(pair):
    cam, _, _, s = pair
    a, b = vision.StereoVME(cam), vision.StereoVME(cam)
    wide = [np.zeros((480, 700), np.uint8) for _ in range(4)]
    for w, img in zip(wide, (s.left[0], s.right[0], s.left[1], s.right[1]), strict=True):
        w[:, :640] = img
    a.process(0.0, s.left[0], s.right[0])
    b.process(0.0, wide[0][:, :640], wide[1][:, :640])  # strided views
    ea, eb = a.process(0.5, s.left[1], s.right[1]), b.process(0.5, wide[2][:, :640], wide[3][:, :640])
    assert ea.ok and np.array_equal(ea.translation, eb.translation)


def test_two_threads_give_the_same_estimates_as_one(rover_run):
    """``threads=2`` splits detection, the stereo search and tracking over both cores; the motions
    are the same bits as with one thread, over the first pairs of the rocks run."""
    s = rover_run.stereo
    cam = vision.StereoCamera.from_calibration(rover_run.meta["stereo_camera"])
    one, two = vision.StereoVME(cam), vision.StereoVME(cam, threads=2)
    assert (one.threads, two.threads) == (1, 2)
    for k in range(6):
        a = one.process(float(s.t[k]), s.left[k], s.right[k])
        b = two.process(float(s.t[k]), s.left[k], s.right[k])
        assert a.ok == b.ok and a.n_inliers == b.n_inliers
        if a.ok:
            assert np.array_equal(a.translation, b.translation) and np.array_equal(a.covariance, b.covariance)
    for bad in (0, 3, 1.5, True):
        with pytest.raises(InputError, match="threads"):
            vision.StereoVME(cam, threads=bad)


def test_vision_imports_without_mujoco():
    code = "import sys, solero.vision; assert 'mujoco' not in sys.modules and 'solero.sim' not in sys.modules"
    subprocess.run([sys.executable, "-c", code], check=True)


# ------------------------------------------------------------------------------------- real data
def euroc_pairs(root: Path):
    d = root / "euroc_v1_01_easy" / "mav0"
    if not d.is_dir():
        pytest.skip(f"{d} is absent: the EuRoC still pairs are needed")
    names = sorted(p.name for p in (d / "cam0" / "data").glob("*.png"))
    cam = vision.StereoCamera.from_euroc(d / "cam0" / "sensor.yaml", d / "cam1" / "sensor.yaml")
    for n in names:
        left = cv2.imread(str(d / "cam0" / "data" / n), cv2.IMREAD_GRAYSCALE)
        right = cv2.imread(str(d / "cam1" / "data" / n), cv2.IMREAD_GRAYSCALE)
        yield cam, int(n[:-4]) * 1e-9, *cam.rectify(left, right)


def test_euroc_still_pairs_give_every_translation_below_5mm(shared_data):
    est, vme = [], None
    for cam, t, left, right in euroc_pairs(shared_data):
        vme = vme or vision.StereoVME(cam)
        est.append(vme.process(t, left, right))
    moves = [np.linalg.norm(e.translation) for e in est[1:] if e.ok]
    print(
        f"EuRoC V1_01 still pairs (baseline {cam.baseline_m:.4f} m, f {cam.fx:.1f} px): {len(moves)} motions, "
        f"max |t| {max(moves) * 1e3:.2f} mm, median {np.median(moves) * 1e3:.2f} mm; "
        f"inliers min {min(e.n_inliers for e in est[1:])}"
    )
    assert len(moves) == len(est) - 1 == 19
    assert abs(cam.baseline_m - 0.1101) < 1e-3
    assert max(moves) < 5e-3


def test_kitti_depths_agree_with_opencv_sgbm(shared_data):
    d = shared_data / "kitti00_stereo_pair"
    if not d.is_dir():
        pytest.skip(f"{d} is absent: the KITTI pair is needed")
    cam = vision.StereoCamera.from_kitti(d / "calib.txt")
    left = cv2.imread(str(d / "image_0" / "000000.png"), cv2.IMREAD_GRAYSCALE)
    right = cv2.imread(str(d / "image_1" / "000000.png"), cv2.IMREAD_GRAYSCALE)
    assert left.shape == (cam.height, cam.width)
    pts = vision.stereo_match(left, right, cam)
    sgbm = cv2.StereoSGBM_create(minDisparity=0, numDisparities=160, blockSize=7, P1=8 * 49, P2=32 * 49,
                                 uniquenessRatio=10, speckleWindowSize=100, speckleRange=2, mode=cv2.STEREO_SGBM_MODE_HH)  # fmt: skip
    disp = sgbm.compute(left, right).astype(np.float64) / 16.0
    u, v = np.round(pts.pixels).astype(int).T
    d_sgbm = disp[v, u]
    both = d_sgbm > 1.0
    z_sgbm = cam.fx * cam.baseline_m / d_sgbm[both]
    z_ours = pts.points[both, 2]
    rel = np.abs(z_ours - z_sgbm) / z_sgbm
    d_diff = np.abs((pts.obs[both, 0] - pts.obs[both, 1]) - d_sgbm[both])
    print(
        f"KITTI 00 pair: {len(pts.points)} stereo points of {pts.n_features} corners, {both.sum()} with an SGBM "
        f"disparity; median depth difference {np.median(rel):.2%} ({np.median(np.abs(z_ours - z_sgbm)):.3f} m), "
        f"median disparity difference {np.median(d_diff):.3f} px, {np.mean(rel < 0.05):.1%} within 5 %"
    )
    assert both.sum() > 200
    assert np.median(rel) < 0.02 and np.median(d_diff) < 0.5
    assert np.mean(rel < 0.05) > 0.85
    # The per-point covariance follows the stereo error model: depth sd grows with depth squared.
    sd = np.sqrt(pts.covariances[:, 2, 2])
    assert np.allclose(sd, pts.points[:, 2] ** 2 / (cam.fx * cam.baseline_m) * np.sqrt(2) * 0.5, rtol=1e-9)
