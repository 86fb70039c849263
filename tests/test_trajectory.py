"""Trajectory: construction rules, the TUM/KITTI/EuRoC formats, round trips and bad files."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from solero import FileFormatError, InputError, Trajectory


def helix(n=50, seed=0):
    rng = np.random.default_rng(seed)
    t = np.cumsum(rng.uniform(0.05, 0.15, n))
    a = np.linspace(0, 3, n)
    pos = np.c_[np.cos(a), np.sin(a), 0.1 * a]
    q_xyzw = Rotation.from_rotvec(rng.normal(size=(n, 3))).as_quat()
    return Trajectory(t, np.hstack([pos, q_xyzw[:, 3:], q_xyzw[:, :3]]), name="helix")


def test_quaternions_are_normalised_and_inputs_copied():
    t = np.array([0.0, 1.0])
    poses = np.array([[0, 0, 0, 2.0, 0, 0, 0], [1, 0, 0, 0, 0, 0, 3.0]])
    tr = Trajectory(t, poses)
    assert np.allclose(np.linalg.norm(tr.quaternions, axis=1), 1.0)
    assert poses[0, 3] == 2.0 and t.flags.writeable, "the caller's arrays are left alone"
    with pytest.raises(ValueError):
        tr.poses[0, 0] = 1.0  # read-only view


@pytest.mark.parametrize(
    ("t", "poses", "match"),
    [
        ([0.0, 1.0], np.zeros((2, 7)), "non-zero quaternions"),
        ([0.0, 0.0], np.tile([0, 0, 0, 1.0, 0, 0, 0], (2, 1)), "strictly increasing"),
        ([1.0, 0.5], np.tile([0, 0, 0, 1.0, 0, 0, 0], (2, 1)), "strictly increasing"),
        ([0.0, np.nan], np.tile([0, 0, 0, 1.0, 0, 0, 0], (2, 1)), "finite"),
        ([0.0, 1.0], np.tile([0, 0, 0, 1.0, 0, 0, 0], (3, 1)), r"shape \(2, 7\)"),
        ([0.0, 1.0], np.tile([0, 0, np.inf, 1.0, 0, 0, 0], (2, 1)), "finite"),
        ([], np.zeros((0, 7)), "at least 1"),
        ("abc", np.zeros((1, 7)), "float array"),
        ([0.0, 1.0], np.array([["a"] * 7] * 2), "dtype"),
    ],
)
def test_bad_construction_names_the_argument(t, poses, match):
    with pytest.raises(InputError, match=match):
        Trajectory(t, poses)


def test_covariance_rules():
    tr = helix(5)
    cov = np.tile(np.eye(6), (5, 1, 1))
    assert Trajectory(tr.t, tr.poses, cov).covariance.shape == (5, 6, 6)
    bad = cov.copy()
    bad[0, 0, 1] = 1.0
    with pytest.raises(InputError, match="symmetric"):
        Trajectory(tr.t, tr.poses, bad)
    bad = -cov
    with pytest.raises(InputError, match="positive semi-definite"):
        Trajectory(tr.t, tr.poses, bad)


def test_tum_round_trip_is_exact(tmp_path):
    tr = helix()
    tr.to_tum(tmp_path / "a.txt")
    back = Trajectory.from_tum(tmp_path / "a.txt")
    assert np.array_equal(back.t, tr.t)
    assert np.array_equal(back.poses, tr.poses)
    assert not list(tmp_path.glob(".*.tmp")), "no temporary file is left behind"


def test_kitti_round_trip(tmp_path):
    tr = helix()
    tr.to_kitti(tmp_path / "k.txt")
    back = Trajectory.from_kitti(tmp_path / "k.txt", times=tr.t)
    assert np.allclose(back.positions, tr.positions, atol=1e-12)
    # q and -q are the same rotation: compare rotation matrices.
    assert np.allclose(back.rotation_matrices(), tr.rotation_matrices(), atol=1e-12)
    numbered = Trajectory.from_kitti(tmp_path / "k.txt")
    assert np.array_equal(numbered.t, np.arange(len(tr), dtype=float))


def test_euroc_ground_truth(shared_data):
    path = shared_data / "evo_trajectories" / "V102_groundtruth.csv"
    if not path.is_file():
        pytest.skip(f"{path} is absent")
    tr = Trajectory.from_euroc(path)
    assert len(tr) == 16702
    raw = np.loadtxt(path, delimiter=",", comments="#")
    assert np.array_equal(tr.t, raw[:, 0] / 1e9)
    assert np.allclose(tr.positions, raw[:, 1:4])
    assert 80 < tr.duration < 90 and tr.path_length > 50


def test_euroc_vicon_against_openvins_copy(shared_data):
    """The two ground-truth files of V1_01 (EuRoC CSV and its TUM copy) are read to the same poses."""
    d = shared_data / "euroc_v1_01_easy" / "groundtruth"
    if not d.is_dir():
        pytest.skip(f"{d} is absent")
    tum = Trajectory.from_tum(d / "V1_01_easy.txt")
    csv_rows = np.loadtxt(d / "V1_01_easy.csv", delimiter=",", comments="#")
    assert len(tum) == len(csv_rows)
    assert np.allclose(tum.positions, csv_rows[:, 1:4], atol=1e-6)


@pytest.mark.parametrize(
    ("content", "match"),
    [
        ("", "no data rows"),
        ("1 2 3\n", "expected 8 numbers"),
        ("0 0 0 0 0 0 0 x\n", "expected 8 numbers"),
        ("0 0 0 0 0 0 0 1\n1 0 0 0 nan 0 0 1\n", "NaN"),
        ("1 0 0 0 0 0 0 1\n0 0 0 0 0 0 0 1\n", "strictly increasing"),
        ("0 0 0 0 0 0 0 1\n0 1 0 0 0 0 0 1\n", "repeat the timestamp"),
        ("0 0 0 0 0 0 0 0\n", "non-zero quaternion"),
    ],
)
def test_bad_tum_files_name_the_file(tmp_path, content, match):
    p = tmp_path / "bad.txt"
    p.write_text(content)
    with pytest.raises(FileFormatError, match=match) as info:
        Trajectory.from_tum(p)
    assert "bad.txt" in str(info.value)


def test_duplicate_policy(tmp_path):
    p = tmp_path / "dup.txt"
    p.write_text("0 0 0 0 0 0 0 1\n0 1 0 0 0 0 0 1\n1 2 0 0 0 0 0 1\n")
    assert Trajectory.from_tum(p, duplicates="first").positions[:, 0].tolist() == [0, 2]
    assert Trajectory.from_tum(p, duplicates="last").positions[:, 0].tolist() == [1, 2]
    with pytest.raises(InputError, match="duplicates"):
        Trajectory.from_tum(p, duplicates="mean")


def test_bad_kitti_files(tmp_path):
    p = tmp_path / "k.txt"
    p.write_text("1 0 0 0 0 1 0 0 0 0 -1 0\n")  # a reflection
    with pytest.raises(FileFormatError, match="rotation"):
        Trajectory.from_kitti(p)
    p.write_text("1 0 0 0 0 1 0 0 0 0 1\n")
    with pytest.raises(FileFormatError, match="12 numbers"):
        Trajectory.from_kitti(p)
    p.write_text("1 0 0 0 0 1 0 0 0 0 1 0\n")
    with pytest.raises(FileFormatError, match="1 poses but 2 timestamps"):
        Trajectory.from_kitti(p, times=[0.0, 1.0])
    with pytest.raises(FileNotFoundError):
        Trajectory.from_kitti(tmp_path / "missing.txt")


def test_bad_euroc_file(tmp_path):
    p = tmp_path / "e.csv"
    p.write_text("#t,x,y\n1,2,3\n")
    with pytest.raises(FileFormatError, match="8 comma-separated"):
        Trajectory.from_euroc(p)
    p.write_text("garbage\x00\x01")
    with pytest.raises(FileFormatError):
        Trajectory.from_euroc(p)


def test_views_against_scipy():
    tr = helix()
    q_xyzw = np.c_[tr.quaternions[:, 1:], tr.quaternions[:, :1]]
    rot = Rotation.from_quat(q_xyzw)
    assert np.allclose(tr.rotation_matrices(), rot.as_matrix(), atol=1e-12)
    # Z-Y-X intrinsic yaw-pitch-roll = scipy's "ZYX" -> (yaw, pitch, roll).
    ypr = rot.as_euler("ZYX")
    assert np.allclose(tr.euler(), ypr[:, ::-1], atol=1e-9)
    m = tr.matrices()
    assert np.allclose(m[:, :3, 3], tr.positions) and np.all(m[:, 3, 3] == 1)
    back = Trajectory.from_matrices(tr.t, m)
    assert np.allclose(back.rotation_matrices(), tr.rotation_matrices(), atol=1e-12)


def test_slicing_and_interpolation():
    tr = helix()
    sub = tr[5:10]
    assert len(sub) == 5 and np.array_equal(sub.t, tr.t[5:10])
    with pytest.raises(InputError, match="slice"):
        tr[3]
    mid = 0.5 * (tr.t[3] + tr.t[4])
    out = tr.interpolate([tr.t[3], mid])
    assert np.allclose(out.poses[0], tr.poses[3])
    assert np.allclose(out.positions[1], 0.5 * (tr.positions[3] + tr.positions[4]))
    with pytest.raises(InputError, match="span"):
        tr.interpolate([tr.t[-1] + 1.0])
    assert "helix" in repr(tr) and f"{len(tr)} poses" in repr(tr)


def test_path_length_and_distances():
    t = np.arange(4.0)
    p = np.zeros((4, 7))
    p[:, 3] = 1
    p[:, 0] = [0, 1, 1, 1]
    p[:, 1] = [0, 0, 2, 2]
    tr = Trajectory(t, p)
    assert tr.distances().tolist() == [0, 1, 3, 3]
    assert tr.path_length == 3 and tr.duration == 3
