"""A real rover's path through solero.io: the ESA Katwijk HDPR recording (shared data, read in place)
as a ROS 1 bag -> read_rosbag -> SensorLog -> gnss_fixes -> the ENU track."""

from __future__ import annotations

import numpy as np
import pytest
from katwijk_bag import FIX_TOPIC, IMU_TOPIC, read_fixes, write_katwijk_bag

import solero.io


@pytest.fixture(scope="module")
def katwijk(shared_data):
    folder = shared_data / "katwijk_hdpr"
    if not folder.is_dir():
        pytest.skip(f"{folder} is absent: the Katwijk recording is needed for the real-rover path")
    return folder


@pytest.fixture(scope="module")
def katwijk_log(katwijk, tmp_path_factory):
    bag = write_katwijk_bag(katwijk, tmp_path_factory.mktemp("katwijk") / "katwijk.bag")
    return solero.io.read_rosbag(bag, {"imu": IMU_TOPIC, "gnss": FIX_TOPIC}, progress=False)


def test_the_bag_reads_as_the_recording(katwijk, katwijk_log):
    """Every IMU sample (37518 at 125 Hz) and every fix (one a line of the file) arrive, none dropped;
    the times start together at the first fix (the helper's clock choice)."""
    log = katwijk_log
    n_lines = sum(1 for line in (katwijk / "gps-latlong_raw_rtk.txt").read_text().split("\n") if line.strip())
    assert log.imu.n == 37518 and log.gnss.n == n_lines == 101
    assert log.imu.rate_hz == pytest.approx(125.0, rel=2e-3)
    assert log.meta["rosbag"]["dropped"] == {} and log.meta["rosbag"]["notes"]["imu"]["orientation"] == "absent"
    assert log.imu.t[0] == 0.0 and log.gnss.t[0] == 0.0
    assert log.meta["rosbag"]["time_origin_ns"] == 1_448_550_002_617_000_000  # 2015-11-26 15:00:02.617 UTC
    imu = np.loadtxt(katwijk / "imu.csv", delimiter=",", comments="#")
    assert np.array_equal(log.imu.gyro, imu[:, 1:4]) and np.array_equal(log.imu.accel, imu[:, 4:7])
    assert np.max(np.abs(log.imu.t - imu[:, 0])) < 1e-9  # stamps are whole nanoseconds


def test_the_enu_track_is_the_rovers_48_m(katwijk, katwijk_log):
    """The fixes in ENU at the first: a 48.7 m path (SOURCE.txt: ~48 m), 17 m east by 38 m north,
    a fix every 3.000 s (2.994-3.006 s: the receiver's millisecond stamps), sigmas as in the file."""
    t, pos, cov = solero.io.gnss_fixes(katwijk_log)
    length = float(np.linalg.norm(np.diff(pos, axis=0), axis=1).sum())
    horizontal = float(np.linalg.norm(np.diff(pos[:, :2], axis=0), axis=1).sum())
    print(f"Katwijk ENU track: {length:.3f} m (horizontal {horizontal:.3f} m) over {t[-1] - t[0]:.1f} s")
    assert length == pytest.approx(48.72, abs=0.05) and horizontal == pytest.approx(48.57, abs=0.05)
    assert np.allclose(pos[0], 0.0, atol=1e-9)
    assert np.ptp(pos[:, 0]) == pytest.approx(17.36, abs=0.05) and np.ptp(pos[:, 1]) == pytest.approx(37.97, abs=0.05)
    assert np.ptp(pos[:, 2]) < 0.5  # a flat beach
    steps = np.diff(t)
    assert np.median(steps) == pytest.approx(3.0, abs=1e-9) and 2.99 < steps.min() and steps.max() < 3.01
    assert t[-1] == pytest.approx(300.0, abs=0.01)
    fixes = read_fixes(katwijk)
    sigma = np.sqrt(np.diagonal(cov, axis1=1, axis2=2))
    assert np.allclose(sigma, fixes["sigma_neu"][:, [1, 0, 2]], atol=1e-9)  # east, north, up


def test_the_imu_clock_offset_is_the_helpers_choice(katwijk, tmp_path):
    """imu_to_gnss_s shifts only the IMU's stamps: with 2.8 s the IMU starts 2.8 s after the first fix."""
    bag = write_katwijk_bag(katwijk, tmp_path / "short.bag", imu_to_gnss_s=2.8, seconds=20.0)
    log = solero.io.read_rosbag(bag, {"imu": IMU_TOPIC, "gnss": FIX_TOPIC})
    assert log.gnss.t[0] == 0.0 and log.imu.t[0] == pytest.approx(2.8, abs=1e-9)
    assert log.gnss.n == 7 and log.imu.t[-1] < 20.0
