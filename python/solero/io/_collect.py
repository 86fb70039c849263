"""Message collectors of :func:`solero.io.read_rosbag`: one per solero stream kind.

Each collector takes deserialised messages one at a time (``add(topic, stamp_ns, msg)``) into
preallocated columns, so that a bag is read in one pass without holding its messages, and at the end
(``finish()``) gives the streams it fills (timestamps still in integer nanoseconds) and what it
dropped or could not map, for the log's ``meta``.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from .. import _core
from ..errors import FileFormatError, InputError
from ._images import compressed_to_grey, image_to_grey
from .geodetic import _check_geodetic

WHEEL_NAMES: tuple[str, ...] = tuple(_core.WHEEL_NAMES)

#: The solero joints a ``joint_names`` mapping may name, by the stream they fill.
JOINT_KEYS: dict[str, tuple[str, ...]] = {
    "encoders": tuple(f"wheel_{w}" for w in WHEEL_NAMES),
    "joints": ("bogie_left", "bogie_right", "fork", "steering_front", "steering_rear"),
}
ALL_JOINT_KEYS: tuple[str, ...] = JOINT_KEYS["encoders"] + JOINT_KEYS["joints"]


def stamp_ns(msg: object) -> int:
    """A message's ``header.stamp`` in integer nanoseconds."""
    s = msg.header.stamp  # type: ignore[attr-defined]
    return int(s.sec) * 1_000_000_000 + int(s.nanosec)


class Order:
    """The time policy: within each destination, a stamp must be after the last one kept.

    ``disorder="drop"`` drops (and counts) a message whose stamp equals or precedes the last kept
    one; ``"error"`` raises, saying where.
    """

    def __init__(self, disorder: str, time: str) -> None:
        self.disorder, self.time = disorder, time
        self.last: dict[str, int] = {}
        self.dropped: dict[str, int] = {}
        self.seen: dict[str, int] = {}

    def accept(self, dest: str, topic: str, stamp: int) -> bool:
        i = self.seen.get(dest, 0)
        self.seen[dest] = i + 1
        last = self.last.get(dest)
        if last is not None and stamp <= last:
            if self.disorder == "error":
                what = "repeats" if stamp == last else "precedes"
                raise FileFormatError(
                    f"{topic}: message {i} of the {dest!r} stream has time {stamp} ns (time={self.time!r}), which "
                    f"{what} the previous message's {last} ns; timestamps must increase strictly within a stream "
                    "(pass disorder='drop' to drop and count such messages)"
                )
            self.dropped[dest] = self.dropped.get(dest, 0) + 1
            return False
        self.last[dest] = stamp
        return True


class Columns:
    """Rows appended into preallocated arrays (capacity: the topic's message count, grown if short)."""

    def __init__(self, capacity: int) -> None:
        self.capacity = max(int(capacity), 1)
        self.n = 0
        self.data: dict[str, np.ndarray] = {}

    def add(self, **row: object) -> None:
        if self.n == self.capacity:
            self.capacity *= 2
            for k, a in self.data.items():
                grown = np.empty((self.capacity, *a.shape[1:]), a.dtype)
                grown[: self.n] = a[: self.n]
                self.data[k] = grown
        for k, v in row.items():
            a = self.data.get(k)
            if a is None:
                v = np.asarray(v)
                a = self.data[k] = np.empty((self.capacity, *v.shape), v.dtype)
            a[self.n] = v
        self.n += 1

    def __getitem__(self, key: str) -> np.ndarray:
        return self.data[key][: self.n]


class Collector:
    """Base: the order policy, the first frame id seen, and the streams' notes for ``meta``."""

    key = ""

    def __init__(self, topics: tuple[str, ...], counts: Mapping[str, int], order: Order) -> None:
        self.topics = topics
        self.order = order
        self.cols = Columns(sum(counts.get(t, 0) for t in topics))
        self.frames: dict[str, str] = {}
        self.notes: dict[str, object] = {}

    def frame(self, dest: str, msg: object) -> None:
        if dest not in self.frames:
            self.frames[dest] = str(msg.header.frame_id)  # type: ignore[attr-defined]

    def empty(self, what: str) -> InputError:
        dropped = {k: v for k, v in self.order.dropped.items() if v}
        return InputError(
            f"topics[{self.key!r}]: {', '.join(self.topics)} gave no usable {what} "
            f"(messages seen per stream: {self.order.seen or 0}; dropped: {dropped or 'none'}; notes: {self.notes or 'none'})"
        )


def _vec(v: object) -> tuple[float, float, float]:
    return (v.x, v.y, v.z)  # type: ignore[attr-defined]


class ImuCollector(Collector):
    """``sensor_msgs/Imu`` -> ``imu``: ``gyro``, ``accel`` (IMU frame), and ``orientation``
    (``q_wxyz``, the driver's own estimate) when every kept message carries one."""

    key = "imu"

    def add(self, topic: str, stamp: int, msg: object) -> None:
        if not self.order.accept("imu", topic, stamp):
            return
        self.frame("imu", msg)
        q = msg.orientation  # type: ignore[attr-defined]
        quat = (q.w, q.x, q.y, q.z)
        # ROS: orientation_covariance[0] = -1 says "no orientation"; some drivers leave a zero quaternion.
        has = float(msg.orientation_covariance[0]) != -1.0 and any(c != 0.0 for c in quat)  # type: ignore[attr-defined]
        self.cols.add(
            stamp=stamp,
            gyro=_vec(msg.angular_velocity),  # type: ignore[attr-defined]
            accel=_vec(msg.linear_acceleration),  # type: ignore[attr-defined]
            orientation=quat,
            has=has,
        )

    def finish(self) -> dict[str, dict[str, np.ndarray]]:
        c = self.cols
        if c.n == 0:
            raise self.empty("IMU samples")
        out = {"t": c["stamp"], "gyro": c["gyro"], "accel": c["accel"]}
        has = c["has"]
        if has.all():
            out["orientation"] = c["orientation"]
        self.notes["orientation"] = (
            "kept"
            if has.all()
            else ("absent" if not has.any() else f"in {int(has.sum())} of {c.n} messages only: dropped")
        )
        return {"imu": out}


class GnssCollector(Collector):
    """``sensor_msgs/NavSatFix`` -> ``gnss``. Messages with ``status.status < 0`` (STATUS_NO_FIX)
    or a non-finite position carry no fix: dropped and counted (``no_fix``)."""

    key = "gnss"

    def add(self, topic: str, stamp: int, msg: object) -> None:
        lat, lon, alt = float(msg.latitude), float(msg.longitude), float(msg.altitude)  # type: ignore[attr-defined]
        status = int(msg.status.status)  # type: ignore[attr-defined]
        if status < 0 or not np.all(np.isfinite([lat, lon, alt])):
            self.notes["no_fix"] = int(self.notes.get("no_fix", 0)) + 1
            return
        if not self.order.accept("gnss", topic, stamp):
            return
        self.frame("gnss", msg)
        self.cols.add(
            stamp=stamp,
            latitude=lat,
            longitude=lon,
            altitude=alt,
            cov=np.asarray(msg.position_covariance, dtype=np.float64).reshape(3, 3),  # type: ignore[attr-defined]
            status=np.int8(status),
            cov_type=np.uint8(msg.position_covariance_type),  # type: ignore[attr-defined]
        )

    def finish(self) -> dict[str, dict[str, np.ndarray]]:
        c = self.cols
        if c.n == 0:
            raise self.empty("fixes")
        _check_geodetic(
            c["latitude"], c["longitude"], c["altitude"], ("gnss.latitude", "gnss.longitude", "gnss.altitude")
        )
        keys = ("latitude", "longitude", "altitude", "cov", "status", "cov_type")
        return {"gnss": {"t": c["stamp"], **{k: c[k] for k in keys}}}


class JointsCollector(Collector):
    """``sensor_msgs/JointState`` -> ``encoders`` (``wheel_angle``, :data:`WHEEL_NAMES` order) and
    ``joints`` (``bogie`` [left, right], ``fork``, ``steering`` [front, rear]).

    ``mapping`` maps solero joint keys (:data:`ALL_JOINT_KEYS`) to the rover's joint names; ``None``
    takes the keys themselves as names and produces whichever stream the topic fully names. A stream
    is produced only when all its keys are mapped; a message feeds it only when it names all of
    them (others count as ``incomplete``), so wheel and suspension joints may come in separate
    messages on one topic.
    """

    key = "joints"

    def __init__(self, topics, counts, order, mapping: Mapping[str, str] | None, unwrap_wheels: bool) -> None:
        super().__init__(topics, counts, order)
        self.explicit = mapping is not None
        if mapping is None:
            mapping = {k: k for k in ALL_JOINT_KEYS}
        self.mapping = dict(mapping)
        self.unwrap = unwrap_wheels
        self.streams = [s for s, keys in JOINT_KEYS.items() if all(k in self.mapping for k in keys)]
        self.partial = {
            s: [k for k in keys if k not in self.mapping]
            for s, keys in JOINT_KEYS.items()
            if s not in self.streams and any(k in self.mapping for k in keys)
        }
        capacity = self.cols.capacity
        self.cols_by = {s: Columns(capacity) for s in self.streams}
        self.index_cache: dict[tuple[str, ...], dict[str, np.ndarray | None]] = {}
        self.names_seen: set[str] = set()
        self.incomplete = dict.fromkeys(self.streams, 0)

    def _indices(self, names: tuple[str, ...]) -> dict[str, np.ndarray | None]:
        found = self.index_cache.get(names)
        if found is None:
            self.names_seen.update(names)
            where = {n: i for i, n in enumerate(names)}
            found = {}
            for s in self.streams:
                wanted = [self.mapping[k] for k in JOINT_KEYS[s]]
                found[s] = np.array([where[n] for n in wanted]) if all(n in where for n in wanted) else None
            self.index_cache[names] = found
        return found

    def add(self, topic: str, stamp: int, msg: object) -> None:
        names = tuple(msg.name)  # type: ignore[attr-defined]
        position = np.asarray(msg.position, dtype=np.float64)  # type: ignore[attr-defined]
        for s, idx in self._indices(names).items():
            if idx is None or len(position) != len(names):
                self.incomplete[s] += 1
                continue
            if not self.order.accept(s, topic, stamp):
                continue
            self.frame(s, msg)
            self.cols_by[s].add(stamp=stamp, q=position[idx])

    def finish(self) -> dict[str, dict[str, np.ndarray]]:
        out: dict[str, dict[str, np.ndarray]] = {}
        seen = sorted(self.names_seen)
        shown = seen if len(seen) <= 40 else [*seen[:40], "..."]
        missing: dict[str, list[str]] = {}
        for s in self.streams:
            c = self.cols_by[s]
            if c.n == 0:
                missing[s] = [self.mapping[k] for k in JOINT_KEYS[s] if self.mapping[k] not in self.names_seen]
                continue
            q = c["q"]
            if s == "encoders":
                wheel = np.unwrap(q, axis=0) if self.unwrap else q
                out[s] = {"t": c["stamp"], "wheel_angle": wheel}
            else:
                out[s] = {"t": c["stamp"], "bogie": q[:, 0:2], "fork": q[:, 2], "steering": q[:, 3:5]}
        if self.explicit and missing:
            s, names = next(iter(missing.items()))
            raise InputError(
                f"joint_names: the {s!r} stream's joints {names or '(each named, never all in one message)'} do not "
                f"appear together in {', '.join(self.topics)}; its messages name {shown}"
            )
        unmapped = {s: [f"{k} (unmapped)" for k in keys] for s, keys in self.partial.items()}
        unmapped.update({s: [f"{self.mapping[k]} (not in the topic)" for k in JOINT_KEYS[s]] for s in missing})
        if not out:
            raise InputError(
                f"joint_names: no solero joint stream could be filled from {', '.join(self.topics)}, whose messages "
                f"name {shown}; pass joint_names={{solero key: joint name}} with the keys {list(ALL_JOINT_KEYS)} "
                "(all six wheel_* keys fill 'encoders'; bogie_left, bogie_right, fork, steering_front, steering_rear "
                "fill 'joints')"
            )
        if unmapped:
            self.notes["unmapped"] = unmapped
        incomplete = {s: n for s, n in self.incomplete.items() if n}
        if incomplete:
            self.notes["incomplete"] = incomplete
        self.notes["streams"] = sorted(out)
        return out


class StereoCollector(Collector):
    """Two ``sensor_msgs/Image`` or ``CompressedImage`` topics -> ``stereo`` (``left``, ``right``
    grey uint8, and ``right_offset`` s: the right image's time minus the left's).

    A left and a right image pair when their times differ by at most ``tolerance_ns``, each image
    in at most one pair (two pointers over the two time-ordered lists: with a tolerance below half
    the frame period every pair is the nearest one). Unpaired images are counted.
    """

    key = "stereo"

    def __init__(self, topics, counts, order, tolerance_ns: int) -> None:
        super().__init__(topics, counts, order)
        self.tol = tolerance_ns
        self.sides = {t: Columns(counts.get(t, 0)) for t in topics}
        self.names = dict(zip(topics, ("left", "right"), strict=True))

    def add(self, topic: str, stamp: int, msg: object) -> None:
        side = self.names[topic]
        if not self.order.accept(f"stereo.{side}", topic, stamp):
            return
        self.frame(f"stereo.{side}", msg)
        cols = self.sides[topic]
        where = f"{topic}: message {cols.n}"
        img = compressed_to_grey(msg, where) if hasattr(msg, "format") else image_to_grey(msg, where)
        if cols.n and img.shape != cols.data["img"].shape[1:]:
            raise FileFormatError(
                f"{where}: image is {img.shape[0]}x{img.shape[1]}, but the topic's first is "
                f"{cols.data['img'].shape[1]}x{cols.data['img'].shape[2]}; a stream's images share one size"
            )
        cols.add(stamp=stamp, img=img)

    def finish(self) -> dict[str, dict[str, np.ndarray]]:
        left, right = (self.sides[t] for t in self.topics)
        if left.n == 0 or right.n == 0:
            raise self.empty("image pairs (a side has no images)")
        tl, tr = left["stamp"], right["stamp"]
        il, ir = [], []
        i = j = 0
        while i < len(tl) and j < len(tr):
            d = int(tr[j]) - int(tl[i])
            if abs(d) <= self.tol:
                il.append(i)
                ir.append(j)
                i += 1
                j += 1
            elif d > 0:
                i += 1
            else:
                j += 1
        self.notes["unpaired"] = {"left": left.n - len(il), "right": right.n - len(ir)}
        if not il:
            raise self.empty(f"image pairs within {self.tol} ns")
        a, b = left["img"], right["img"]
        if a.shape[1:] != b.shape[1:]:
            raise FileFormatError(
                f"{', '.join(self.topics)}: left images are {a.shape[1]}x{a.shape[2]}, right ones "
                f"{b.shape[1]}x{b.shape[2]}; a stereo pair shares one size"
            )
        il_a, ir_a = np.array(il), np.array(ir)
        # Index only when something is unpaired: a view costs no copy of the images.
        left_img = a if len(il) == left.n else a[il_a]
        right_img = b if len(ir) == right.n else b[ir_a]
        t = tl[il_a]
        offset = (tr[ir_a] - t).astype(np.float64) / 1e9
        return {"stereo": {"t": t, "left": left_img, "right": right_img, "right_offset": offset}}


class PoseCollector(Collector):
    """``nav_msgs/Odometry``, ``geometry_msgs/PoseWithCovarianceStamped`` or ``PoseStamped`` -> a
    ``reference`` (or ``truth``) stream: ``poses`` ``x y z qw qx qy qz`` (header frame from child
    frame), ``covariance`` (6, 6) over (x, y, z, rotation about the fixed x, y, z axes) as ROS gives
    it (the Trajectory convention to first order), and for Odometry ``twist`` (6,) ``[vx, vy, vz,
    wx, wy, wz]`` in the child frame with ``twist_covariance`` (6, 6)."""

    def __init__(self, topics, counts, order, key: str) -> None:
        super().__init__(topics, counts, order)
        self.key = key

    def add(self, topic: str, stamp: int, msg: object) -> None:
        if not self.order.accept(self.key, topic, stamp):
            return
        self.frame(self.key, msg)
        row: dict[str, object] = {"stamp": stamp}
        pose = msg.pose  # type: ignore[attr-defined]
        if hasattr(pose, "covariance"):  # Odometry, PoseWithCovarianceStamped
            row["covariance"] = np.asarray(pose.covariance, dtype=np.float64).reshape(6, 6)
            pose = pose.pose
        p, q = pose.position, pose.orientation
        row["poses"] = (p.x, p.y, p.z, q.w, q.x, q.y, q.z)
        if hasattr(msg, "twist"):
            tw = msg.twist  # type: ignore[attr-defined]
            row["twist"] = (*_vec(tw.twist.linear), *_vec(tw.twist.angular))
            row["twist_covariance"] = np.asarray(tw.covariance, dtype=np.float64).reshape(6, 6)
            if "child_frame_id" not in self.notes:
                self.notes["child_frame_id"] = str(msg.child_frame_id)  # type: ignore[attr-defined]
        self.cols.add(**row)

    def finish(self) -> dict[str, dict[str, np.ndarray]]:
        c = self.cols
        if c.n == 0:
            raise self.empty("poses")
        norms = np.linalg.norm(c["poses"][:, 3:], axis=1)
        if np.any(norms < 1e-9):
            i = int(np.argmax(norms < 1e-9))
            raise FileFormatError(f"{', '.join(self.topics)}: message {i} has a zero quaternion; expected a rotation")
        return {self.key: {"t": c["stamp"], **{k: c[k] for k in c.data if k != "stamp"}}}
