"""Test helper: the shared Katwijk HDPR recording (IMU CSV, RTK fix text file) as a ROS 1 bag, as a
rover would have recorded it (sensor_msgs/Imu on /imu/data, sensor_msgs/NavSatFix on /fix).

The data is read in place from the shared folder and the bag written to a temporary directory; nothing
of it enters the repository. See ``katwijk_hdpr/SOURCE.txt`` for what is known of the axes and clocks.
"""

from __future__ import annotations

import calendar
from pathlib import Path

import numpy as np
from bagmaker import make_fix, make_imu, typestore, write_bag

IMU_TOPIC, FIX_TOPIC = "/imu/data", "/fix"


def read_fixes(folder: Path) -> dict[str, np.ndarray]:
    """The RTK fixes: UTC nanoseconds, latitude/longitude (deg), height (m), sigmas north/east/up (m)."""
    utc, rows = [], []
    for line in (folder / "gps-latlong_raw_rtk.txt").read_text().split("\n"):
        if not line.strip():
            continue
        stamp, status, *numbers = line.split()
        assert status == "RTK_FIXED", status
        y, mo, d, h, mi, s, ms = (int(v) for v in stamp.split("_"))
        utc.append(calendar.timegm((y, mo, d, h, mi, s)) * 10**9 + ms * 10**6)
        rows.append([float(v) for v in numbers])
    r = np.array(rows)
    return {
        "utc_ns": np.array(utc, dtype=np.int64),
        "lat": r[:, 0],
        "lon": r[:, 1],
        "h": r[:, 2],
        "sigma_neu": r[:, 3:6],
    }


def write_katwijk_bag(folder: Path, path: Path, *, imu_to_gnss_s: float = 0.0, seconds: float | None = None) -> Path:
    """Write the recording as a ROS 1 bag at ``path``; header stamps equal record times.

    Time: the fixes carry UTC date-times, the IMU only seconds relative to its first sample. NaveGo's
    repackaging starts both relative clocks together (its interpolated GNSS reference has t = 0 at
    the first fix), so the IMU's t = 0 is put at the first fix's UTC. SOURCE.txt measures GNSS time
    ~ IMU time + 2.8 s (the heading fitted to the course over ground): the bag keeps the clocks as
    recorded (``imu_to_gnss_s = 0``), because estimating that offset is the filter side's job; pass
    2.8 to shift the IMU onto the GNSS clock here instead.

    Covariance: diagonal (NavSatFix COVARIANCE_TYPE_DIAGONAL_KNOWN) from the file's sigmas, reordered
    from north/east/up to NavSatFix's east/north/up; status STATUS_GBAS_FIX (RTK is ground-based
    augmentation).

    Args:
        seconds: keep only the first ``seconds`` of both (for short runs).
    """
    fixes = read_fixes(folder)
    imu = np.loadtxt(folder / "imu.csv", delimiter=",", comments="#")
    epoch = int(fixes["utc_ns"][0])
    imu_ns = epoch + np.rint((imu[:, 0] + imu_to_gnss_s) * 1e9).astype(np.int64)
    keep_imu = np.ones(len(imu), bool) if seconds is None else imu_ns < epoch + seconds * 1e9
    keep_fix = np.ones(len(fixes["lat"]), bool) if seconds is None else fixes["utc_ns"] < epoch + seconds * 1e9
    ts = typestore("ros1")
    imu_msgs = [
        (int(ns), make_imu(ts, int(ns), row[1:4], row[4:7], frame_id="hdpr_imu"))
        for ns, row in zip(imu_ns[keep_imu], imu[keep_imu], strict=True)
    ]
    fix_msgs = []
    for k in np.flatnonzero(keep_fix):
        sn, se, su = fixes["sigma_neu"][k]
        ns = int(fixes["utc_ns"][k])
        cov = np.diag([se**2, sn**2, su**2])
        fix_msgs.append(
            (ns, make_fix(ts, ns, fixes["lat"][k], fixes["lon"][k], fixes["h"][k], cov, status=2, cov_type=2))
        )
    return write_bag(
        path,
        "ros1",
        {IMU_TOPIC: ("sensor_msgs/msg/Imu", imu_msgs), FIX_TOPIC: ("sensor_msgs/msg/NavSatFix", fix_msgs)},
    )
