"""ROS bags in and out: ROS 1 ``.bag`` and ROS 2 bags (sqlite3 ``.db3`` or ``.mcap`` storage), through
the ``rosbags`` library (pure Python; it reads the message definitions the bag carries, so no ROS
installation is needed).

Reading (:func:`read_rosbag`) maps solero stream names to topics:

==============  ====================================  ==================================================
key             message types                         streams (see :mod:`solero.log`)
==============  ====================================  ==================================================
``imu``         sensor_msgs/Imu                       ``imu``: ``gyro``, ``accel``; ``orientation``
                                                      (``q_wxyz``) when every message has one
``gnss``        sensor_msgs/NavSatFix                 ``gnss``: ``latitude``, ``longitude``,
                                                      ``altitude``, ``cov``, ``status``, ``cov_type``
``joints``      sensor_msgs/JointState                ``encoders`` (``wheel_angle``) and ``joints``
                                                      (``bogie``, ``fork``, ``steering``), through
                                                      ``joint_names``
``stereo``      two sensor_msgs/Image or              ``stereo``: ``left``, ``right`` (uint8 grey),
                CompressedImage topics (left, right)  ``right_offset`` (s)
``reference``,  nav_msgs/Odometry,                    the same name: ``poses`` (7,); ``covariance``
``truth``       geometry_msgs/PoseWithCovariance-     (6, 6) with a covariance; ``twist`` (6,),
                Stamped or PoseStamped                ``twist_covariance`` (6, 6) for Odometry
==============  ====================================  ==================================================

Time: ``time="header"`` takes each message's ``header.stamp`` (when the sensor measured),
``"message"`` the bag's record time (when the recorder received it). Timestamps are integers of
nanoseconds in the bag; a log's are float seconds since ``time_origin`` (default the earliest kept
stamp of the streams read, so that float64 keeps sub-nanosecond resolution), recorded in
``meta["rosbag"]["time_origin_ns"]``: absolute time is ``time_origin_ns + round(t * 1e9)``.

Order: within each stream a time must be after the previous one. With ``disorder="drop"`` (the
default) a message whose time equals or precedes the last kept one is dropped and counted in
``meta["rosbag"]["dropped"]`` (drivers repeat stamps; recorders reorder by a few microseconds);
``disorder="error"`` raises :class:`~solero.errors.FileFormatError` at the first one instead.

Writing (:func:`write_rosbag`) stores a :class:`~solero.Trajectory` as nav_msgs/Odometry with its
pose covariance (zeros, ROS's "unknown", when it has none); :func:`read_trajectory_bag` reads it
back. Writes are atomic: the bag is written beside the target and renamed over it.
"""

from __future__ import annotations

import math
import os
import shutil
import sqlite3
import struct
import tempfile
import zlib
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np

from ..errors import FileFormatError, InputError, SoleroError
from ..log import SensorLog
from ..trajectory import Trajectory
from ._collect import (
    ALL_JOINT_KEYS,
    GnssCollector,
    ImuCollector,
    JointsCollector,
    Order,
    PoseCollector,
    StereoCollector,
    stamp_ns,
)
from .geodetic import _origin

__all__ = ["MESSAGE_TYPES", "read_rosbag", "read_trajectory_bag", "write_rosbag"]

PathLike = str | os.PathLike[str]

_POSE_TYPES = (
    "nav_msgs/msg/Odometry",
    "geometry_msgs/msg/PoseWithCovarianceStamped",
    "geometry_msgs/msg/PoseStamped",
)
#: The message types each ``topics`` key accepts (rosbags' names, ``package/msg/Type``).
MESSAGE_TYPES: dict[str, tuple[str, ...]] = {
    "imu": ("sensor_msgs/msg/Imu",),
    "gnss": ("sensor_msgs/msg/NavSatFix",),
    "joints": ("sensor_msgs/msg/JointState",),
    "stereo": ("sensor_msgs/msg/Image", "sensor_msgs/msg/CompressedImage"),
    "reference": _POSE_TYPES,
    "truth": _POSE_TYPES,
}
#: Keys found by message type when ``topics`` is None (a stereo pair cannot be told left from right).
_AUTO_KEYS = ("imu", "gnss", "joints", "reference")


# -------------------------------------------------------------------------------------- opening
def _bag_location(path: PathLike) -> tuple[Path, str]:
    """The path rosbags opens and the bag's kind: ``(file.bag, "ros1")`` or ``(directory, "ros2")``.

    A ROS 2 bag is a directory holding ``metadata.yaml`` and its storage files; one of those files
    (``.db3``, ``.mcap``) given instead stands for its directory.
    """
    p = Path(path)
    if not p.exists():
        raise FileNotFoundError(f"{p}: no such file or directory")
    if p.is_dir():
        if not (p / "metadata.yaml").is_file():
            raise FileFormatError(f"{p}: a directory without metadata.yaml is not a ROS 2 bag")
        return p, "ros2"
    if p.suffix == ".bag":
        return p, "ros1"
    if p.suffix in (".db3", ".mcap"):
        if (p.parent / "metadata.yaml").is_file():
            return p.parent, "ros2"
        raise FileFormatError(
            f"{p}: a {p.suffix} file without the metadata.yaml of its ROS 2 bag directory beside it; "
            "rosbags reads ROS 2 bags as directories (ros2 bag reindex writes a missing metadata.yaml)"
        )
    raise FileFormatError(f"{p}: expected a ROS 1 .bag file or a ROS 2 bag directory (with metadata.yaml)")


def _storage(loc: Path, kind: str) -> str:
    if kind == "ros1":
        return "bag"
    # Storage files are <name>.db3 or <name>.mcap, with .zstd after it when compressed whole.
    return "mcap" if any(".mcap" in f.suffixes for f in loc.iterdir()) else "sqlite3"


def _read_errors() -> tuple[type[BaseException], ...]:
    """What rosbags (and what it uses) raises on a truncated, corrupt or foreign bag."""
    from rosbags.highlevel import AnyReaderError
    from rosbags.rosbag1 import ReaderError as Reader1Error
    from rosbags.rosbag2 import ReaderError as Reader2Error
    from rosbags.serde import SerdeError

    extra: tuple[type[BaseException], ...] = ()
    try:  # rosbags reads sqlite3 storage through apsw, whose errors are not sqlite3's
        import apsw

        extra = (apsw.Error,)
    except ImportError:  # pragma: no cover - an older rosbags without apsw
        pass
    return (
        *extra,
        AnyReaderError,
        Reader1Error,
        Reader2Error,
        SerdeError,
        sqlite3.Error,
        struct.error,
        zlib.error,
        EOFError,
        UnicodeDecodeError,
        KeyError,
        IndexError,
        ValueError,
        TypeError,
        AssertionError,
        OSError,
    )


# -------------------------------------------------------------------------------------- reading
def _check_topics(topics: object) -> dict[str, str | tuple[str, str]] | None:
    if topics is None:
        return None
    if not isinstance(topics, Mapping) or not topics:
        raise InputError(f"topics: expected a non-empty mapping {{stream key: topic}}, got {topics!r}")
    out: dict[str, str | tuple[str, str]] = {}
    for key, value in topics.items():
        if key not in MESSAGE_TYPES:
            raise InputError(f"topics: expected keys from {list(MESSAGE_TYPES)}, got {key!r}")
        if key == "stereo":
            if (
                isinstance(value, (str, bytes))
                or not isinstance(value, Sequence)
                or len(value) != 2
                or not all(isinstance(v, str) and v for v in value)
                or value[0] == value[1]
            ):
                raise InputError(f"topics['stereo']: expected two different topics (left, right), got {value!r}")
            out[key] = (value[0], value[1])
        elif not isinstance(value, str) or not value:
            raise InputError(f"topics[{key!r}]: expected a topic name, got {value!r}")
        else:
            out[key] = value
    return out


def _check_joint_names(joint_names: object) -> dict[str, str] | None:
    if joint_names is None:
        return None
    if not isinstance(joint_names, Mapping):
        raise InputError(
            f"joint_names: expected a mapping {{solero key: joint name}}, got {type(joint_names).__name__}"
        )
    for key, name in joint_names.items():
        if key not in ALL_JOINT_KEYS:
            raise InputError(f"joint_names: expected keys from {list(ALL_JOINT_KEYS)}, got {key!r}")
        if not isinstance(name, str) or not name:
            raise InputError(f"joint_names[{key!r}]: expected a joint name, got {name!r}")
    names = list(joint_names.values())
    if len(set(names)) != len(names):
        raise InputError(f"joint_names: expected each joint named once, got {dict(joint_names)}")
    return dict(joint_names)


def _auto_topics(available: Mapping[str, str]) -> dict[str, str | tuple[str, str]]:
    found: dict[str, str | tuple[str, str]] = {}
    for key in _AUTO_KEYS:
        cands = sorted(t for t, typ in available.items() if typ in MESSAGE_TYPES[key])
        if len(cands) > 1:
            raise InputError(
                f"topics: the bag has {len(cands)} {'/'.join(MESSAGE_TYPES[key])} topics {cands}; say which one is "
                f"{key!r} with topics={{{key!r}: ...}}"
            )
        if cands:
            found[key] = cands[0]
    if not found:
        raise InputError(f"topics: found no topic of a type solero reads; the bag has {dict(available)}")
    return found


def read_rosbag(
    path: PathLike,
    topics: Mapping[str, str | Sequence[str]] | None = None,
    *,
    time: str = "header",
    joint_names: Mapping[str, str] | None = None,
    time_origin: str | int = "first",
    pair_tolerance_s: float = 0.005,
    disorder: str = "drop",
    enu_origin: object | None = None,
    unwrap_wheels: bool = False,
    window_s: tuple[float, float] | None = None,
    progress: bool = False,
) -> SensorLog:
    """A ROS 1 or ROS 2 bag as a :class:`~solero.SensorLog` (streams as in the module docstring).

    The bag is read in one pass, message by message, into preallocated arrays.

    Args:
        path: a ROS 1 ``.bag`` file, a ROS 2 bag directory, or a ``.db3``/``.mcap`` file inside one.
        topics: ``{key: topic}`` with keys from :data:`MESSAGE_TYPES` (``"stereo"``: a pair ``(left,
            right)``). ``None`` finds ``imu``, ``gnss``, ``joints`` and ``reference`` by message type
            (each must then be the only topic of its type).
        time: ``"header"`` (the messages' stamps) or ``"message"`` (the bag's record times).
        joint_names: ``{solero key: the rover's joint name}`` for ``joints``; keys ``wheel_<w>`` for
            each ``w`` in :data:`solero.WHEEL_NAMES` (all six fill ``encoders``), ``bogie_left``,
            ``bogie_right``, ``fork``, ``steering_front``, ``steering_rear`` (all five fill
            ``joints``). A partial mapping fills the streams it names fully; the others are listed in
            ``meta["rosbag"]["notes"]["joints"]["unmapped"]``. ``None``: the keys are the names.
        time_origin: ``"first"`` (the earliest kept time of the streams read) or integer nanoseconds
            (0: seconds since the epoch of the bag's clock).
        pair_tolerance_s: the largest time difference of a stereo pair, seconds.
        disorder: ``"drop"`` or ``"error"``: what a non-increasing time within a stream does.
        enu_origin: ``(lat_deg, lon_deg, alt_m)`` for ``meta["enu_origin"]``; default the first fix.
        unwrap_wheels: unwrap wheel angles that the driver wraps to (-π, π].
        window_s: ``(start, stop)``: read only the messages recorded in ``[start, stop)`` seconds
            after the bag's first record (record time, whatever ``time`` says; the storage's index
            skips the rest, so a slice of a large bag costs only its own messages).
        progress: show a progress bar (tqdm) over the messages read.

    Returns:
        The log; ``meta["source"]`` names the bag, ``meta["rosbag"]`` holds its path, kind
        (``ros1``/``ros2``), storage, the topics and their types, the time choice and origin, the
        frame ids, the dropped counts and per-key notes (IMU orientation kept or not, fixes without a
        fix, unpaired images, unmapped or incomplete joints); ``meta["enu_origin"]`` with a ``gnss``
        stream.

    Raises:
        FileNotFoundError: no such path.
        FileFormatError: not a bag, truncated or corrupt, an undecodable message or image, a
            non-increasing time with ``disorder="error"``.
        InputError: a bad argument, a topic the bag does not have or of the wrong type, joints that
            cannot be mapped, or a topic that gives no usable message.
    """
    if time not in ("header", "message"):
        raise InputError(f"time: expected 'header' (the messages' stamps) or 'message' (record times), got {time!r}")
    if disorder not in ("drop", "error"):
        raise InputError(f"disorder: expected 'drop' or 'error', got {disorder!r}")
    if time_origin != "first" and (
        isinstance(time_origin, bool) or not isinstance(time_origin, (int, np.integer)) or time_origin < 0
    ):
        raise InputError(f"time_origin: expected 'first' or integer nanoseconds >= 0, got {time_origin!r}")
    if window_s is not None:
        try:
            w0, w1 = (float(v) for v in window_s)  # type: ignore[union-attr]
        except (TypeError, ValueError):
            raise InputError(f"window_s: expected (start, stop) seconds, got {window_s!r}") from None
        if not (math.isfinite(w0) and math.isfinite(w1) and 0 <= w0 < w1):
            raise InputError(f"window_s: expected finite seconds 0 <= start < stop, got {window_s!r}")
    if isinstance(pair_tolerance_s, bool) or not (
        isinstance(pair_tolerance_s, (int, float)) and math.isfinite(pair_tolerance_s) and pair_tolerance_s >= 0
    ):
        raise InputError(f"pair_tolerance_s: expected a finite number of seconds >= 0, got {pair_tolerance_s!r}")
    wanted = _check_topics(topics)
    mapping = _check_joint_names(joint_names)
    if enu_origin is not None:
        enu_origin = list(_origin(enu_origin, "enu_origin"))
    loc, kind = _bag_location(path)
    from rosbags.highlevel import AnyReader

    errors = _read_errors()
    try:
        with AnyReader([loc]) as reader:
            available = {name: info.msgtype for name, info in reader.topics.items()}
            if wanted is None:
                wanted = _auto_topics(available)
            counts = {name: info.msgcount for name, info in reader.topics.items()}
            order = Order(disorder, time)
            collectors = []
            for key, value in wanted.items():
                names = value if isinstance(value, tuple) else (value,)
                for i, t in enumerate(names):
                    label = f"topics[{key!r}]" + (f"[{i}]" if len(names) > 1 else "")
                    if t not in available:
                        raise InputError(
                            f"{label}: the bag has no topic {t!r}; it has {dict(sorted(available.items()))}"
                        )
                    if available[t] not in MESSAGE_TYPES[key]:
                        raise InputError(
                            f"{label}: {t} holds {available[t]}; expected {' or '.join(MESSAGE_TYPES[key])}"
                        )
                if key == "imu":
                    collectors.append(ImuCollector(names, counts, order))
                elif key == "gnss":
                    collectors.append(GnssCollector(names, counts, order))
                elif key == "joints":
                    collectors.append(JointsCollector(names, counts, order, mapping, bool(unwrap_wheels)))
                elif key == "stereo":
                    collectors.append(StereoCollector(names, counts, order, round(pair_tolerance_s * 1e9)))
                else:
                    collectors.append(PoseCollector(names, counts, order, key))
            if mapping is not None and "joints" not in wanted:
                raise InputError("joint_names: given, but no 'joints' topic is read (topics={'joints': ...})")
            route: dict[str, list] = {}
            for c in collectors:
                for t in c.topics:
                    route.setdefault(t, []).append(c)
            conns = [c for t in route for c in reader.topics[t].connections]
            total = sum(counts[t] for t in route)
            from tqdm import tqdm

            start = stop = None
            if window_s is not None:
                start, stop = (reader.start_time + round(v * 1e9) for v in window_s)
                total = None  # unknown until read
            bar = tqdm(total=total, unit="msg", desc=f"reading {loc.name}", disable=not progress, leave=False)
            try:
                for conn, record_ns, raw in reader.messages(connections=conns, start=start, stop=stop):
                    msg = reader.deserialize(raw, conn.msgtype)
                    stamp = stamp_ns(msg) if time == "header" else int(record_ns)
                    if stamp == 0 and time == "header":
                        # An unstamped message (a driver that leaves the header empty): as a time it
                        # would put the log's origin at 1970 and every later time at 1.7e9 s.
                        raise FileFormatError(
                            f"{conn.topic}: a message has header stamp 0 (its driver did not stamp it); "
                            "read with time='message' to use the bag's record times"
                        )
                    for c in route[conn.topic]:
                        c.add(conn.topic, stamp, msg)
                    bar.update()
            finally:
                bar.close()
    except SoleroError:
        raise
    except FileNotFoundError:
        raise
    except errors as exc:
        hint = "; a ROS 1 bag from an interrupted recording needs `rosbag reindex`" if kind == "ros1" else ""
        raise FileFormatError(
            f"{loc}: not a readable ROS bag: truncated, corrupt or foreign ({type(exc).__name__}: {exc}){hint}"
        ) from None

    streams_ns: dict[str, dict[str, np.ndarray]] = {}
    for c in collectors:
        for name, stream in c.finish().items():
            streams_ns[name] = stream
    origin = int(min(int(s["t"][0]) for s in streams_ns.values())) if time_origin == "first" else int(time_origin)
    streams = {name: {**s, "t": (s["t"] - np.int64(origin)).astype(np.float64) / 1e9} for name, s in streams_ns.items()}
    frames: dict[str, str] = {}
    notes: dict[str, object] = {}
    for c in collectors:
        frames.update(c.frames)
        if c.notes:
            notes[c.key] = c.notes
    meta: dict[str, object] = {
        "source": f"ROS bag {loc}",
        "rosbag": {
            "path": str(loc.resolve()),
            "format": kind,
            "storage": _storage(loc, kind),
            "topics": {k: list(v) if isinstance(v, tuple) else v for k, v in wanted.items()},
            "msgtypes": {t: available[t] for t in route},
            "time": time,
            "time_origin_ns": origin,
            "window_s": None if window_s is None else [w0, w1],
            "disorder": disorder,
            "dropped": {k: v for k, v in order.dropped.items() if v},
            "frames": frames,
            "notes": notes,
        },
    }
    if "gnss" in streams:
        g = streams["gnss"]
        meta["enu_origin"] = (
            enu_origin
            if enu_origin is not None
            else [float(g["latitude"][0]), float(g["longitude"][0]), float(g["altitude"][0])]
        )
    return SensorLog(streams, meta)


def read_trajectory_bag(
    path: PathLike,
    topic: str | None = None,
    *,
    time: str = "header",
    time_origin_ns: int = 0,
    disorder: str = "error",
    name: str | None = None,
) -> Trajectory:
    """A pose topic (nav_msgs/Odometry, PoseWithCovarianceStamped, PoseStamped) as a
    :class:`~solero.Trajectory`, the inverse of :func:`write_rosbag`.

    Args:
        topic: the topic; default the bag's only pose topic.
        time: ``"header"`` or ``"message"``, as :func:`read_rosbag`.
        time_origin_ns: subtracted from the bag's nanoseconds (default 0: the bag's clock, as
            :func:`write_rosbag` writes by default).
        disorder: as :func:`read_rosbag` (default ``"error"``: a trajectory file with repeated times
            is refused, as :meth:`Trajectory.from_tum` does).
        name: the trajectory's name (default the topic).

    Returns:
        The poses; the covariance when the messages carry one that is not all zeros (ROS's
        "unknown"), else none.

    Raises:
        as :func:`read_rosbag`.
    """
    if topic is None:
        loc, _ = _bag_location(path)
        from rosbags.highlevel import AnyReader

        try:
            with AnyReader([loc]) as reader:
                cands = sorted(t for t, info in reader.topics.items() if info.msgtype in _POSE_TYPES)
        except _read_errors() as exc:
            raise FileFormatError(f"{loc}: not a readable ROS bag ({type(exc).__name__}: {exc})") from None
        if len(cands) != 1:
            raise InputError(
                f"topic: expected the bag to have one pose topic ({', '.join(_POSE_TYPES)}) when none is named; it has {cands}"
            )
        topic = cands[0]
    log = read_rosbag(path, {"reference": topic}, time=time, time_origin=time_origin_ns, disorder=disorder)
    s = log.reference
    cov = s["covariance"] if "covariance" in s and np.any(s["covariance"] != 0.0) else None
    try:
        return Trajectory(s.t, s.poses, cov, name=topic if name is None else name)
    except InputError as exc:
        raise FileFormatError(f"{path}: {topic}: {exc}") from None


# -------------------------------------------------------------------------------------- writing
def _odometry_messages(typestore, traj: Trajectory, stamps: np.ndarray, frame_id: str, child_frame_id: str, ros1: bool):
    types = typestore.types
    Time = types["builtin_interfaces/msg/Time"]
    Header = types["std_msgs/msg/Header"]
    Point, Quaternion = types["geometry_msgs/msg/Point"], types["geometry_msgs/msg/Quaternion"]
    Pose, PoseCov = types["geometry_msgs/msg/Pose"], types["geometry_msgs/msg/PoseWithCovariance"]
    Vector3, Twist = types["geometry_msgs/msg/Vector3"], types["geometry_msgs/msg/Twist"]
    TwistCov, Odometry = types["geometry_msgs/msg/TwistWithCovariance"], types["nav_msgs/msg/Odometry"]
    zero = Vector3(x=0.0, y=0.0, z=0.0)
    # ROS: an all-zero covariance says "unknown"; the twist is not estimated here.
    twist = TwistCov(twist=Twist(linear=zero, angular=zero), covariance=np.zeros(36))
    cov = traj.covariance
    for i, (ns, pose) in enumerate(zip(stamps.tolist(), traj.poses, strict=True)):
        stamp = Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)
        header = Header(seq=i, stamp=stamp, frame_id=frame_id) if ros1 else Header(stamp=stamp, frame_id=frame_id)
        x, y, z, qw, qx, qy, qz = (float(v) for v in pose)
        p = Pose(position=Point(x=x, y=y, z=z), orientation=Quaternion(x=qx, y=qy, z=qz, w=qw))
        c = np.zeros(36) if cov is None else np.ascontiguousarray(cov[i], dtype=np.float64).reshape(36)
        yield (
            ns,
            Odometry(header=header, child_frame_id=child_frame_id, pose=PoseCov(pose=p, covariance=c), twist=twist),
        )


def write_rosbag(
    path: PathLike,
    trajectory: Trajectory,
    topic: str = "/solero/odometry",
    *,
    frame_id: str = "world",
    child_frame_id: str = "base_link",
    version: str = "ros1",
    storage: str = "sqlite3",
    time_origin_ns: int = 0,
) -> None:
    """Write a trajectory as nav_msgs/Odometry messages on ``topic``, atomically.

    Each pose is ``frame_id`` from ``child_frame_id`` (``world_from_body``); the pose covariance is
    the trajectory's ``(6, 6)`` over (x, y, z, rx, ry, rz), which is ROS's order and, to first order,
    its fixed-axis rotation convention; all zeros (ROS's "unknown") without one. The twist is left
    zero with an all-zero ("unknown") covariance. Header stamp and record time are both
    ``time_origin_ns + round(t * 1e9)``.

    Args:
        path: ``version="ros1"``: a file ending in ``.bag``; ``"ros2"``: a directory (not ending in
            ``.bag``). An existing file, or ROS 2 bag directory, is replaced; any other existing
            directory is refused.
        version: ``"ros1"`` (bag format 2.0, noetic message definitions) or ``"ros2"`` (rosbag2
            format 9, humble definitions).
        storage: for ROS 2, ``"sqlite3"`` (``.db3``) or ``"mcap"``.
        time_origin_ns: nanoseconds added to the trajectory's times (e.g. a log's
            ``meta["rosbag"]["time_origin_ns"]``, to write on the bag's own clock).

    Raises:
        InputError: not a Trajectory, a bad option, a path of the wrong kind, times that are negative
            in nanoseconds or that round to the same nanosecond.
    """
    if not isinstance(trajectory, Trajectory):
        raise InputError(f"trajectory: expected a solero.Trajectory, got {type(trajectory).__name__}")
    for label, value in (("topic", topic), ("frame_id", frame_id), ("child_frame_id", child_frame_id)):
        if not isinstance(value, str) or not value or any(ch.isspace() for ch in value):
            raise InputError(f"{label}: expected a non-empty name without spaces, got {value!r}")
    if version not in ("ros1", "ros2"):
        raise InputError(f"version: expected 'ros1' or 'ros2', got {version!r}")
    if storage not in ("sqlite3", "mcap"):
        raise InputError(f"storage: expected 'sqlite3' or 'mcap' (ROS 2), got {storage!r}")
    if isinstance(time_origin_ns, bool) or not isinstance(time_origin_ns, (int, np.integer)) or time_origin_ns < 0:
        raise InputError(f"time_origin_ns: expected integer nanoseconds >= 0, got {time_origin_ns!r}")
    target = Path(path)
    if version == "ros1" and target.suffix != ".bag":
        raise InputError(f"path: a ROS 1 bag is a file ending in .bag, got {target}")
    if version == "ros2" and target.suffix == ".bag":
        raise InputError(f"path: a ROS 2 bag is a directory; {target} ends in .bag, which readers take for ROS 1")
    if target.is_dir() and (version == "ros1" or not (target / "metadata.yaml").is_file()):
        raise InputError(
            f"path: {target} is an existing directory" + (" that is not a ROS 2 bag" if version == "ros2" else "")
        )
    rel = np.rint(trajectory.t * 1e9)
    if np.any(np.abs(rel) > 9.2e18):
        raise InputError("trajectory.t: times too large for int64 nanoseconds")
    stamps = rel.astype(np.int64) + np.int64(time_origin_ns)
    if stamps[0] < 0:
        raise InputError(
            f"trajectory.t: ROS time cannot be negative; t[0] = {float(trajectory.t[0])!r} s with time_origin_ns = "
            f"{time_origin_ns} gives {int(stamps[0])} ns (pass a larger time_origin_ns)"
        )
    if np.any(np.diff(stamps) <= 0):
        i = int(np.argmax(np.diff(stamps) <= 0)) + 1
        raise InputError(
            f"trajectory.t: poses {i - 1} and {i} round to the same nanosecond; a bag's times are integer ns"
        )

    from rosbags.typesys import Stores, get_typestore

    target.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{target.name}.", suffix=".tmp", dir=target.parent))
    try:
        staged = tmp / target.name
        msgtype = "nav_msgs/msg/Odometry"
        if version == "ros1":
            from rosbags.rosbag1 import Writer

            ts = get_typestore(Stores.ROS1_NOETIC)
            with Writer(staged) as w:
                conn = w.add_connection(topic, msgtype, typestore=ts)
                for ns, msg in _odometry_messages(ts, trajectory, stamps, frame_id, child_frame_id, True):
                    w.write(conn, ns, ts.serialize_ros1(msg, msgtype))
            files = [staged]
        else:
            from rosbags.rosbag2 import StoragePlugin, Writer

            ts = get_typestore(Stores.ROS2_HUMBLE)
            plugin = StoragePlugin.MCAP if storage == "mcap" else StoragePlugin.SQLITE3
            with Writer(staged, version=9, storage_plugin=plugin) as w:
                conn = w.add_connection(topic, msgtype, typestore=ts)
                for ns, msg in _odometry_messages(ts, trajectory, stamps, frame_id, child_frame_id, False):
                    w.write(conn, ns, ts.serialize_cdr(msg, msgtype))
            files = list(staged.iterdir())
        for f in files:  # on disk before the rename makes them visible
            with open(f, "rb") as fh:
                os.fsync(fh.fileno())
        if version == "ros2" and target.exists():
            # A directory cannot be renamed over another: move the old bag aside, and back on failure.
            os.replace(target, tmp / ".replaced")
            try:
                os.replace(staged, target)
            except BaseException:
                os.replace(tmp / ".replaced", target)
                raise
        else:
            os.replace(staged, target)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
