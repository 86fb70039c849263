"""``solero fuse`` end to end on small synthetic bags: bag (or .npz) -> SensorLog -> fusion -> TUM or bag,
and bad input as one line on stderr with exit status 2, never a traceback."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest
from bagmaker import bag_path, make_fix, make_imu, typestore, write_bag

import solero.io
from solero import Trajectory
from solero.cli import fusion_arguments, main

T0_NS = 1_700_000_000_000_000_000
ORIGIN = (52.2141819785, 4.40046094116667, 6.27)


def still_rover_bag(path, fmt="ros1", seconds=5, imu_hz=100):
    """A rover at rest: IMU reading gravity, 1 Hz fixes (1 cm) at one place."""
    ts = typestore(fmt)
    n = seconds * imu_hz
    imu = [
        (T0_NS + k * 10**9 // imu_hz, make_imu(ts, T0_NS + k * 10**9 // imu_hz, (0, 0, 0), (0, 0, 9.81)))
        for k in range(n)
    ]
    cov = np.eye(3) * 1e-4
    fixes = [(T0_NS + k * 10**9, make_fix(ts, T0_NS + k * 10**9, *ORIGIN, cov)) for k in range(seconds)]
    return write_bag(
        bag_path(path, fmt),
        fmt,
        {"/imu/data": ("sensor_msgs/msg/Imu", imu), "/fix": ("sensor_msgs/msg/NavSatFix", fixes)},
    )


@pytest.fixture
def bag(tmp_path):
    return still_rover_bag(tmp_path / "still")


def fails(capsys, argv, message):
    """The command exits 2 with exactly one line, naming the problem, on stderr."""
    assert main([*argv, "--no-progress"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("solero: error: "), err
    assert message in err[0], err[0]


def test_fuse_a_bag_to_tum_on_the_bags_clock(bag, tmp_path, capsys):
    """IMU + GNSS of a rover at rest: 500 poses (one per distinct time), within a centimetre of the
    fixes, stamped in seconds of the bag's clock; --relative-time starts them at 0."""
    out = tmp_path / "fused.tum"
    assert main(["fuse", str(bag), "--sensors", "imu,gnss", "--out", str(out), "--no-progress"]) == 0
    assert f"fused 500 poses over 5.0 s (imu+gnss) -> {out}" in capsys.readouterr().out
    traj = Trajectory.from_tum(out)
    assert len(traj) == 500 and np.max(np.linalg.norm(traj.positions, axis=1)) < 0.01
    assert abs(traj.t[0] - T0_NS / 1e9) < 1e-6 and abs(traj.duration - 4.99) < 1e-6
    rel = tmp_path / "rel.tum"
    assert main(["fuse", str(bag), "--out", str(rel), "--relative-time", "--no-progress"]) == 0
    again = Trajectory.from_tum(rel)
    assert again.t[0] == 0.0 and np.array_equal(again.poses, traj.poses)


def test_fuse_writes_bags_that_read_back_as_the_tum(bag, tmp_path):
    """--out x.bag (ROS 1) and --out-format ros2-mcap hold the same poses as the TUM file, and the
    bag's stamps are the input's to the nanosecond."""
    tum, ros1, ros2 = tmp_path / "f.tum", tmp_path / "f.bag", tmp_path / "f_ros2"
    assert main(["fuse", str(bag), "--out", str(tum), "--no-progress"]) == 0
    assert main(["fuse", str(bag), "--out", str(ros1), "--no-progress"]) == 0
    assert main(["fuse", str(bag), "--out", str(ros2), "--out-format", "ros2-mcap", "--no-progress"]) == 0
    a = Trajectory.from_tum(tum)
    b = solero.io.read_trajectory_bag(ros1)
    c = solero.io.read_trajectory_bag(ros2)
    assert np.array_equal(a.poses, b.poses) and np.array_equal(b.poses, c.poses)
    assert np.array_equal(b.t, c.t) and np.max(np.abs(a.t - b.t)) < 1e-6
    exact = solero.io.read_trajectory_bag(ros1, time_origin_ns=T0_NS)  # float64 seconds since T0 keep the ns
    assert np.array_equal(np.rint(exact.t * 1e9).astype(np.int64), np.arange(500) * 10**7)
    assert solero.io.read_rosbag(ros1).meta["rosbag"]["frames"]["reference"] == "map"
    assert list(ros2.glob("*.mcap"))


def test_fuse_a_ros2_bag_with_named_topics_and_a_saved_log(tmp_path):
    """A ROS 2 sqlite3 bag with --topics, and the same log saved as .npz: the same trajectory."""
    bag = still_rover_bag(tmp_path / "still2", "ros2-sqlite3")
    a, b = tmp_path / "a.tum", tmp_path / "b.tum"
    args = ["--topics", "imu=/imu/data,gnss=/fix", "--time", "message", "--no-progress"]
    assert main(["fuse", str(bag), "--out", str(a), *args]) == 0
    log = solero.io.read_rosbag(bag, {"imu": "/imu/data", "gnss": "/fix"}, time="message")
    log.save(tmp_path / "log.npz")
    assert main(["fuse", str(tmp_path / "log.npz"), "--out", str(b), "--no-progress"]) == 0
    ta, tb = Trajectory.from_tum(a), Trajectory.from_tum(b)
    assert np.array_equal(ta.poses, tb.poses) and np.array_equal(ta.t, tb.t)


def test_gnss_is_fused_as_position_fixes(bag):
    """The command line's sensors reach fusion.run unchanged; its 'gnss' is the log's fixes through
    gnss_fixes: the same estimate as 'position' with fixes=gnss_fixes(log)."""
    log = solero.io.read_rosbag(bag)
    assert fusion_arguments(log, ("imu", "gnss")) == (("imu", "gnss"), {})
    from solero import fusion

    direct = fusion.run(log, ("imu", "gnss"))
    by_hand = fusion.run(log, ("imu", "position"), fixes=solero.io.gnss_fixes(log))
    assert np.array_equal(direct.states, by_hand.states)


def test_progress_bar_while_reading(bag, tmp_path, capsys):
    assert main(["fuse", str(bag), "--out", str(tmp_path / "p.tum")]) == 0
    assert "reading still.bag" in capsys.readouterr().err


def test_bad_input_is_one_line(bag, tmp_path, capsys):
    fails(capsys, ["fuse", str(bag), "--out", str(tmp_path)], f"--out: {tmp_path} is an existing directory")
    fails(capsys, ["fuse", str(tmp_path / "none.bag"), "--out", "x.tum"], "none.bag: no such file or directory")
    fails(capsys, ["fuse", str(bag), "--sensors", "imu,lidar", "--out", "x.tum"], "--sensors: expected distinct names")
    fails(capsys, ["fuse", str(bag), "--sensors", "imu,imu", "--out", "x.tum"], "--sensors: expected distinct names")
    fails(capsys, ["fuse", str(bag), "--topics", "imu", "--out", "x.tum"], "--topics: expected KEY=VALUE pairs")
    fails(
        capsys,
        ["fuse", str(bag), "--topics", "imu=/nope", "--out", "x.tum"],
        "topics['imu']: the bag has no topic '/nope'",
    )
    fails(
        capsys,
        ["fuse", str(bag), "--topics", "imu=/imu/data", "--out", str(tmp_path / "x.tum")],
        "needs a 'gnss' stream",
    )
    fails(capsys, ["fuse", str(bag), "--out", "x.bag", "--out-format", "tum"], "ends in .bag but --out-format is tum")
    for bad in ("0", "-1", "nan", "inf"):
        fails(capsys, ["fuse", str(bag), "--track-scale", bad, "--out", "x.tum"], "--track-scale: expected a ratio > 0")
    fails(
        capsys, ["fuse", str(bag), "--track-scale", "1.05", "--out", "x.tum"], "--track-scale: applies to the odometry"
    )
    fails(
        capsys,
        ["fuse", str(bag), "--sensors", "imu,odometry", "--track-scale", "1.05", "--out", str(tmp_path / "o.tum")],
        "odometry needs a 'encoders' stream",
    )
    foreign = tmp_path / "junk.bag"
    foreign.write_text("junk")
    fails(capsys, ["fuse", str(foreign), "--out", "x.tum"], "junk.bag: not a readable ROS bag")
    npz = tmp_path / "log.npz"
    solero.io.read_rosbag(bag).save(npz)
    fails(
        capsys, ["fuse", str(npz), "--topics", "imu=/imu", "--out", "x.tum"], "--topics and --joint-names apply to bags"
    )
    assert not (tmp_path / "x.tum").exists()


def test_the_command_prints_no_traceback(tmp_path):
    """As a user runs it: a missing input is one line on stderr and exit status 2."""
    r = subprocess.run(
        [sys.executable, "-m", "solero.cli", "fuse", str(tmp_path / "missing.bag"), "--out", str(tmp_path / "o.tum")],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert r.returncode == 2 and "Traceback" not in r.stderr
    assert r.stderr.strip() == f"solero: error: {tmp_path / 'missing.bag'}: no such file or directory"


def test_fuse_help_names_the_inputs(capsys):
    with pytest.raises(SystemExit) as e:
        main(["fuse", "--help"])
    assert e.value.code == 0
    text = " ".join(capsys.readouterr().out.split())  # argparse wraps lines
    assert "LOG_OR_BAG" in text and "--topics" in text and "imu, inclinometer, odometry, gnss" in text


def test_fuse_a_rover_log_with_the_calibrated_track(tmp_path, capsys):
    """A simulator drive saved as .npz, fused with odometry: ``--track-scale`` hands the filter
    3D-Odometry with that effective track (the same as ``fusion.run(..., odometry=odometry.run(log,
    "3d", track_scale=...))``), and it changes the fused heading."""
    from solero import fusion, odometry
    from solero.sim import Rover, Terrain

    log = Rover(Terrain.flat(), seed=1).run(12.0, lambda t: (0.1, 0.0 if t < 4 else 1.0))
    npz = tmp_path / "drive.npz"
    log.save(npz)
    outs = {}
    for scale in ("1.0", "1.05"):
        outs[scale] = tmp_path / f"fused_{scale}.tum"
        argv = ["fuse", str(npz), "--sensors", "imu,inclinometer,odometry", "--track-scale", scale]
        assert main([*argv, "--out", str(outs[scale]), "--no-progress"]) == 0
    a, b = (Trajectory.from_tum(outs[k]) for k in ("1.0", "1.05"))
    direct = fusion.run(log, ("imu", "inclinometer", "odometry"), odometry=odometry.run(log, "3d", track_scale=1.05))
    assert np.allclose(b.positions, direct.trajectory.positions, atol=1e-9)
    assert not np.allclose(a.quaternions, b.quaternions, atol=1e-6)
