"""Test helper: ROS 1 and ROS 2 bags written with rosbags' own writer from plain numbers.

``write_bag(path, fmt, topics)`` with ``fmt`` one of :data:`FORMATS` and ``topics`` ``{topic:
(msgtype, [(record_ns, fields), ...])}``; ``fields`` are the keyword arguments of the ``make_*``
builders below (which know ROS 1's ``header.seq``).
"""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
from rosbags.rosbag1 import Writer as Writer1
from rosbags.rosbag2 import StoragePlugin
from rosbags.rosbag2 import Writer as Writer2
from rosbags.typesys import Stores, get_typestore

#: Bag kinds: ROS 1 (.bag), ROS 2 with sqlite3 (.db3) and with MCAP storage.
FORMATS = ("ros1", "ros2-sqlite3", "ros2-mcap")


def typestore(fmt: str):
    return get_typestore(Stores.ROS1_NOETIC if fmt == "ros1" else Stores.ROS2_HUMBLE)


def bag_path(base: Path, fmt: str) -> Path:
    """Where to write: ``base.bag`` for ROS 1, the directory ``base`` for ROS 2."""
    return base.with_suffix(".bag") if fmt == "ros1" else base


def _header(ts, stamp_ns: int, frame_id: str, seq: int = 0):
    T = ts.types
    stamp = T["builtin_interfaces/msg/Time"](sec=stamp_ns // 10**9, nanosec=stamp_ns % 10**9)
    H = T["std_msgs/msg/Header"]
    if "seq" in H.__dataclass_fields__:
        return H(seq=seq, stamp=stamp, frame_id=frame_id)
    return H(stamp=stamp, frame_id=frame_id)


def _v3(ts, v):
    return ts.types["geometry_msgs/msg/Vector3"](x=float(v[0]), y=float(v[1]), z=float(v[2]))


def _quat(ts, q_wxyz):
    w, x, y, z = (float(c) for c in q_wxyz)
    return ts.types["geometry_msgs/msg/Quaternion"](x=x, y=y, z=z, w=w)


def make_imu(ts, stamp_ns, gyro, accel, orientation=None, frame_id="imu_link"):
    cov = np.zeros(9)
    if orientation is None:
        orientation, cov = (0.0, 0.0, 0.0, 0.0), cov.copy()
        cov[0] = -1.0  # ROS: no orientation estimate
    return ts.types["sensor_msgs/msg/Imu"](
        header=_header(ts, stamp_ns, frame_id),
        orientation=_quat(ts, orientation),
        orientation_covariance=cov,
        angular_velocity=_v3(ts, gyro),
        angular_velocity_covariance=np.zeros(9),
        linear_acceleration=_v3(ts, accel),
        linear_acceleration_covariance=np.zeros(9),
    )


def make_fix(ts, stamp_ns, lat, lon, alt, cov, status=2, cov_type=3, frame_id="gps"):
    T = ts.types
    return T["sensor_msgs/msg/NavSatFix"](
        header=_header(ts, stamp_ns, frame_id),
        status=T["sensor_msgs/msg/NavSatStatus"](status=int(status), service=1),
        latitude=float(lat),
        longitude=float(lon),
        altitude=float(alt),
        position_covariance=np.asarray(cov, dtype=np.float64).reshape(9),
        position_covariance_type=int(cov_type),
    )


def make_joints(ts, stamp_ns, names, position, frame_id=""):
    return ts.types["sensor_msgs/msg/JointState"](
        header=_header(ts, stamp_ns, frame_id),
        name=list(names),
        position=np.asarray(position, dtype=np.float64),
        velocity=np.zeros(0),
        effort=np.zeros(0),
    )


def make_image(ts, stamp_ns, pixels, encoding="mono8", frame_id="cam", pad=0):
    """``pixels`` (H, W) or (H, W, C) uint8 in the channel order ``encoding`` names; ``pad`` bytes per row."""
    h, w = pixels.shape[:2]
    rows = pixels.reshape(h, -1)
    if pad:
        rows = np.hstack([rows, np.full((h, pad), 7, np.uint8)])
    return ts.types["sensor_msgs/msg/Image"](
        header=_header(ts, stamp_ns, frame_id),
        height=h,
        width=w,
        encoding=encoding,
        is_bigendian=0,
        step=rows.shape[1],
        data=np.ascontiguousarray(rows).reshape(-1),
    )


def make_png(ts, stamp_ns, pixels, frame_id="cam"):
    ok, buf = cv2.imencode(".png", pixels)
    assert ok
    return ts.types["sensor_msgs/msg/CompressedImage"](
        header=_header(ts, stamp_ns, frame_id), format="mono8; png compressed", data=buf.reshape(-1)
    )


def make_odometry(ts, stamp_ns, pose, cov, frame_id="map", child_frame_id="base_link"):
    T = ts.types
    p = T["geometry_msgs/msg/Pose"](
        position=T["geometry_msgs/msg/Point"](x=float(pose[0]), y=float(pose[1]), z=float(pose[2])),
        orientation=_quat(ts, pose[3:]),
    )
    zero = _v3(ts, (0, 0, 0))
    return T["nav_msgs/msg/Odometry"](
        header=_header(ts, stamp_ns, frame_id),
        child_frame_id=child_frame_id,
        pose=T["geometry_msgs/msg/PoseWithCovariance"](pose=p, covariance=np.asarray(cov, float).reshape(36)),
        twist=T["geometry_msgs/msg/TwistWithCovariance"](
            twist=T["geometry_msgs/msg/Twist"](linear=_v3(ts, (0.1, 0, 0)), angular=zero), covariance=np.zeros(36)
        ),
    )


def make_string(ts, text):
    return ts.types["std_msgs/msg/String"](data=text)


def write_bag(path: Path, fmt: str, topics: dict) -> Path:
    """Write ``{topic: (msgtype, [(record_ns, message), ...])}`` in record-time order per topic."""
    ts = typestore(fmt)
    if fmt == "ros1":
        writer = Writer1(path)
        ser = ts.serialize_ros1
    else:
        plugin = StoragePlugin.MCAP if fmt == "ros2-mcap" else StoragePlugin.SQLITE3
        writer = Writer2(path, version=9, storage_plugin=plugin)
        ser = ts.serialize_cdr
    with writer as w:
        for topic, (msgtype, messages) in topics.items():
            conn = w.add_connection(topic, msgtype, typestore=ts)
            for record_ns, msg in messages:
                w.write(conn, int(record_ns), ser(msg, msgtype))
    return path
