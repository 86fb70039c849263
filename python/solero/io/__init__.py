"""A real rover's recordings in, trajectories out: ROS bags and geodetic fixes.

- :func:`read_rosbag`: a ROS 1 ``.bag`` or ROS 2 bag (``.db3``, ``.mcap``) as a
  :class:`~solero.SensorLog` (IMU, GNSS fixes, joint states, stereo images, a reference pose topic);
  :func:`write_rosbag` and :func:`read_trajectory_bag`: a :class:`~solero.Trajectory` as
  nav_msgs/Odometry and back (TUM files: :meth:`Trajectory.to_tum`, :meth:`Trajectory.from_tum`).
- :func:`enu_from_geodetic`, :func:`enu_from_utm`, :func:`geodetic_from_utm`: WGS84 and UTM to a local
  east-north-up frame; :func:`gnss_fixes`: a log's ``gnss`` stream as the filter's position fixes.

With GNSS the world frame is local ENU at ``log.meta["enu_origin"]`` (x east, y north, z up), not
the simulator's "x along the initial heading".

>>> import solero.io
>>> enu = solero.io.enu_from_geodetic([52.0, 52.001], [4.0, 4.0], [0.0, 0.0])  # 0.001 deg north
>>> round(float(enu[1, 1]), 2)  # metres north of the first point
111.27
"""

from __future__ import annotations

from ._collect import ALL_JOINT_KEYS, JOINT_KEYS
from .geodetic import enu_from_geodetic, enu_from_utm, geodetic_from_utm, gnss_fixes
from .rosbag import MESSAGE_TYPES, read_rosbag, read_trajectory_bag, write_rosbag

__all__ = [
    "ALL_JOINT_KEYS",
    "JOINT_KEYS",
    "MESSAGE_TYPES",
    "enu_from_geodetic",
    "enu_from_utm",
    "geodetic_from_utm",
    "gnss_fixes",
    "read_rosbag",
    "read_trajectory_bag",
    "write_rosbag",
]
