"""solero.io.read_rosbag / write_rosbag: ROS 1 and ROS 2 (sqlite3, MCAP) bags written with rosbags' own
writer from synthetic messages read back into a SensorLog exactly; trajectories out and back (bag
and TUM); every refusal names what was expected."""

from __future__ import annotations

import shutil

import cv2
import numpy as np
import pytest
from bagmaker import (
    FORMATS,
    bag_path,
    make_fix,
    make_image,
    make_imu,
    make_joints,
    make_odometry,
    make_png,
    make_string,
    typestore,
    write_bag,
)

import solero
import solero.io
from solero import FileFormatError, InputError, SensorLog, Trajectory

T0_NS = 1_700_000_000_123_456_789  # an absolute ROS time (2023), with nanoseconds in it
ROVER_JOINTS = {  # the rover's own joint names, solero key -> name
    **{f"wheel_{w}": f"{w}_wheel_joint" for w in solero.WHEEL_NAMES},
    "bogie_left": "left_bogie_joint",
    "bogie_right": "right_bogie_joint",
    "fork": "fork_joint",
    "steering_front": "front_steer_joint",
    "steering_rear": "rear_steer_joint",
}


def unit_quats(rng, n):
    q = rng.normal(size=(n, 4))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    return q


def spd(rng, n, k, scale):
    a = rng.normal(size=(n, k, k)) * scale
    return a @ np.swapaxes(a, 1, 2) + np.eye(k) * scale**2


class Synthetic:
    """The numbers behind every synthetic bag: stamps (ns) and values per sensor, and record times
    that lag the stamps by a random delay (so that header and record time differ)."""

    def __init__(self, seed=0, n_imu=120, n_fix=12, n_joint=40, n_img=5, n_odo=25):
        rng = np.random.default_rng(seed)
        self.rng = rng
        self.imu_ns = T0_NS + 5_000_000 + np.arange(n_imu) * 10_000_000 + rng.integers(0, 1000, n_imu)
        self.gyro = rng.normal(size=(n_imu, 3))
        self.accel = rng.normal(size=(n_imu, 3)) + [0, 0, 9.81]
        self.orientation = unit_quats(rng, n_imu)
        self.fix_ns = T0_NS + np.arange(n_fix) * 100_000_000 + 17
        self.lat = 52.2141819785 + rng.normal(size=n_fix) * 1e-5
        self.lon = 4.40046094116667 + rng.normal(size=n_fix) * 1e-5
        self.alt = 6.27 + rng.normal(size=n_fix) * 0.01
        self.fix_cov = spd(rng, n_fix, 3, 0.01)
        self.joint_ns = T0_NS + 2_000_000 + np.arange(n_joint) * 30_000_000
        self.wheel = np.cumsum(rng.uniform(0, 0.05, (n_joint, 6)), axis=0)
        self.susp = rng.normal(size=(n_joint, 5)) * 0.1  # bogie L, R, fork, steering front, rear
        self.img_ns = T0_NS + 50_000_000 + np.arange(n_img) * 200_000_000
        self.left = rng.integers(0, 256, (n_img, 24, 32), dtype=np.uint8)
        self.right = rng.integers(0, 256, (n_img, 24, 32), dtype=np.uint8)
        self.right_lag_ns = 700_000  # 0.7 ms: paired within the default 5 ms
        self.odo_ns = T0_NS + 1_000 + np.arange(n_odo) * 50_000_000
        self.poses = np.column_stack([rng.normal(size=(n_odo, 3)), unit_quats(rng, n_odo)])
        self.odo_cov = spd(rng, n_odo, 6, 0.1)
        # a shuffled joint order with an extra joint the mapping ignores
        self.joint_order = [*ROVER_JOINTS.values(), "mast_pan_joint"]
        rng.shuffle(self.joint_order)

    def delay(self):
        return int(self.rng.integers(100_000, 900_000))  # 0.1-0.9 ms in the recorder's queue

    def topics(self, fmt):
        ts = typestore(fmt)
        values = {
            **{ROVER_JOINTS[f"wheel_{w}"]: i for i, w in enumerate(solero.WHEEL_NAMES)},
        }
        susp_names = ["left_bogie_joint", "right_bogie_joint", "fork_joint", "front_steer_joint", "rear_steer_joint"]
        self.record = {}

        def rec(name, stamps):
            r = np.array([int(s) + self.delay() for s in stamps])
            self.record[name] = r
            return r

        joints = []
        for k, ns in enumerate(self.joint_ns):
            pos = []
            for name in self.joint_order:
                if name in values:
                    pos.append(self.wheel[k, values[name]])
                elif name in susp_names:
                    pos.append(self.susp[k, susp_names.index(name)])
                else:
                    pos.append(0.5)
            joints.append(make_joints(ts, int(ns), self.joint_order, pos))
        return {
            "/imu/data": (
                "sensor_msgs/msg/Imu",
                list(
                    zip(
                        rec("imu", self.imu_ns),
                        [
                            make_imu(ts, int(s), g, a, q)
                            for s, g, a, q in zip(self.imu_ns, self.gyro, self.accel, self.orientation, strict=True)
                        ],
                        strict=True,
                    )
                ),
            ),
            "/fix": (
                "sensor_msgs/msg/NavSatFix",
                list(
                    zip(
                        rec("gnss", self.fix_ns),
                        [
                            make_fix(ts, int(s), la, lo, al, c)
                            for s, la, lo, al, c in zip(
                                self.fix_ns, self.lat, self.lon, self.alt, self.fix_cov, strict=True
                            )
                        ],
                        strict=True,
                    )
                ),
            ),
            "/joint_states": (
                "sensor_msgs/msg/JointState",
                list(zip(rec("joints", self.joint_ns), joints, strict=True)),
            ),
            "/left/image_rect": (
                "sensor_msgs/msg/Image",
                list(
                    zip(
                        rec("left", self.img_ns),
                        [make_image(ts, int(s), p) for s, p in zip(self.img_ns, self.left, strict=True)],
                        strict=True,
                    )
                ),
            ),
            "/right/image_rect/compressed": (
                "sensor_msgs/msg/CompressedImage",
                list(
                    zip(
                        rec("right", self.img_ns + self.right_lag_ns),
                        [
                            make_png(ts, int(s) + self.right_lag_ns, p)
                            for s, p in zip(self.img_ns, self.right, strict=True)
                        ],
                        strict=True,
                    )
                ),
            ),
            "/ground_truth/odom": (
                "nav_msgs/msg/Odometry",
                list(
                    zip(
                        rec("reference", self.odo_ns),
                        [
                            make_odometry(ts, int(s), p, c)
                            for s, p, c in zip(self.odo_ns, self.poses, self.odo_cov, strict=True)
                        ],
                        strict=True,
                    )
                ),
            ),
            "/rosout_like": ("std_msgs/msg/String", [(T0_NS, make_string(ts, "hello"))]),
        }


TOPICS = {
    "imu": "/imu/data",
    "gnss": "/fix",
    "joints": "/joint_states",
    "stereo": ("/left/image_rect", "/right/image_rect/compressed"),
    "reference": "/ground_truth/odom",
}


@pytest.fixture(scope="module")
def bags(tmp_path_factory):
    """One synthetic bag per format, and the numbers written into it."""
    root = tmp_path_factory.mktemp("bags")
    out = {}
    for fmt in FORMATS:
        syn = Synthetic()
        out[fmt] = (write_bag(bag_path(root / fmt, fmt), fmt, syn.topics(fmt)), syn)
    return out


def seconds(ns, origin):
    return (np.asarray(ns, dtype=np.int64) - np.int64(origin)).astype(np.float64) / 1e9


@pytest.mark.parametrize("fmt", FORMATS)
def test_every_stream_reads_back_exactly(bags, fmt):
    """Each sensor's numbers come back bit-for-bit (the 1e-12 the issue asks is met with 0), and the
    times are the header stamps in seconds since the earliest one."""
    path, syn = bags[fmt]
    log = solero.io.read_rosbag(path, TOPICS, joint_names=ROVER_JOINTS)
    assert set(log.streams) == {"imu", "gnss", "encoders", "joints", "stereo", "reference"}
    origin = int(min(syn.imu_ns[0], syn.fix_ns[0], syn.joint_ns[0], syn.img_ns[0], syn.odo_ns[0]))
    assert origin == T0_NS + 17
    assert log.meta["rosbag"]["time_origin_ns"] == origin

    def same(a, b):
        assert np.asarray(a).shape == np.asarray(b).shape
        assert np.max(np.abs(np.asarray(a, float) - np.asarray(b, float)), initial=0.0) <= 1e-12

    same(log.imu.t, seconds(syn.imu_ns, origin))
    same(log.imu.gyro, syn.gyro)
    same(log.imu.accel, syn.accel)
    same(log.imu.orientation, syn.orientation)
    same(log.gnss.t, seconds(syn.fix_ns, origin))
    same(log.gnss.latitude, syn.lat)
    same(log.gnss.longitude, syn.lon)
    same(log.gnss.altitude, syn.alt)
    same(log.gnss.cov, syn.fix_cov)
    assert log.gnss.status.tolist() == [2] * len(syn.lat) and log.gnss.cov_type.tolist() == [3] * len(syn.lat)
    same(log.encoders.t, seconds(syn.joint_ns, origin))
    same(log.encoders.wheel_angle, syn.wheel)
    same(log.joints.t, log.encoders.t)
    same(log.joints.bogie, syn.susp[:, 0:2])
    same(log.joints.fork, syn.susp[:, 2])
    same(log.joints.steering, syn.susp[:, 3:5])
    same(log.stereo.t, seconds(syn.img_ns, origin))
    assert log.stereo.left.dtype == np.uint8 and np.array_equal(log.stereo.left, syn.left)
    assert np.array_equal(log.stereo.right, syn.right)  # PNG is lossless
    same(log.stereo.right_offset, np.full(len(syn.img_ns), syn.right_lag_ns / 1e9))
    same(log.reference.t, seconds(syn.odo_ns, origin))
    same(log.reference.poses, syn.poses)
    same(log.reference.covariance, syn.odo_cov)
    same(log.reference.twist, np.tile([0.1, 0, 0, 0, 0, 0], (len(syn.odo_ns), 1)))
    # absolute time is recoverable to the nanosecond
    assert (np.rint(log.imu.t * 1e9).astype(np.int64) + origin).tolist() == syn.imu_ns.tolist()


@pytest.mark.parametrize("fmt", FORMATS)
def test_meta_records_source_topics_time_and_frames(bags, fmt):
    path, syn = bags[fmt]
    log = solero.io.read_rosbag(path, TOPICS, joint_names=ROVER_JOINTS)
    m = log.meta["rosbag"]
    assert m["format"] == fmt.split("-")[0]
    assert m["storage"] == {"ros1": "bag", "ros2-sqlite3": "sqlite3", "ros2-mcap": "mcap"}[fmt]
    assert m["path"] == str(path.resolve()) and str(path) in log.meta["source"]
    assert m["topics"]["stereo"] == list(TOPICS["stereo"]) and m["topics"]["imu"] == "/imu/data"
    assert m["msgtypes"]["/fix"] == "sensor_msgs/msg/NavSatFix"
    assert m["time"] == "header" and m["dropped"] == {}
    assert m["frames"]["imu"] == "imu_link" and m["frames"]["gnss"] == "gps" and m["frames"]["reference"] == "map"
    assert m["notes"]["reference"]["child_frame_id"] == "base_link"
    assert m["notes"]["imu"]["orientation"] == "kept"
    assert m["notes"]["stereo"]["unpaired"] == {"left": 0, "right": 0}
    assert log.meta["enu_origin"] == [syn.lat[0], syn.lon[0], syn.alt[0]]


@pytest.mark.parametrize("fmt", FORMATS)
def test_message_time_is_the_record_time(bags, fmt):
    """time='message' takes the bag's record times (here 0.1-0.9 ms after the stamps)."""
    path, syn = bags[fmt]
    log = solero.io.read_rosbag(path, {"imu": "/imu/data", "gnss": "/fix"}, time="message", time_origin=0)
    assert log.meta["rosbag"]["time"] == "message" and log.meta["rosbag"]["time_origin_ns"] == 0
    assert np.array_equal(log.imu.t, seconds(syn.record["imu"], 0))
    lag = log.imu.t - syn.imu_ns / 1e9
    assert 0.9e-4 < lag.min() and lag.max() < 1.0e-3


def test_the_log_saves_and_loads_unchanged(bags, tmp_path):
    """A log read from a bag (with its gnss stream and meta) survives save/load exactly."""
    log = solero.io.read_rosbag(bags["ros1"][0], TOPICS, joint_names=ROVER_JOINTS)
    log.save(tmp_path / "run.npz")
    assert SensorLog.load(tmp_path / "run.npz") == log


def test_topics_found_by_type_when_not_given(bags):
    """topics=None takes the only topic of each readable type (stereo is never guessed)."""
    log = solero.io.read_rosbag(bags["ros2-mcap"][0], joint_names=ROVER_JOINTS)
    assert set(log.streams) == {"imu", "gnss", "encoders", "joints", "reference"}
    assert log.meta["rosbag"]["topics"] == {
        "imu": "/imu/data",
        "gnss": "/fix",
        "joints": "/joint_states",
        "reference": "/ground_truth/odom",
    }


def test_a_file_inside_a_ros2_bag_stands_for_its_directory(bags):
    path = bags["ros2-sqlite3"][0]
    db3 = next(path.glob("*.db3"))
    a = solero.io.read_rosbag(db3, {"imu": "/imu/data"})
    b = solero.io.read_rosbag(path, {"imu": "/imu/data"})
    assert a == b and a.imu.n == 120


def test_progress_bar_on_request(bags, capsys):
    solero.io.read_rosbag(bags["ros1"][0], {"imu": "/imu/data"}, progress=True)
    assert "msg" in capsys.readouterr().err


# --------------------------------------------------------------------------------------- joints
def test_partial_joint_mapping_fills_only_the_fully_mapped_stream(bags):
    """Wheels mapped, suspension half mapped: encoders only, the rest reported in meta."""
    wheels = {k: v for k, v in ROVER_JOINTS.items() if k.startswith("wheel_")}
    log = solero.io.read_rosbag(
        bags["ros1"][0], {"joints": "/joint_states"}, joint_names={**wheels, "fork": "fork_joint"}
    )
    assert log.streams == ("encoders",)
    notes = log.meta["rosbag"]["notes"]["joints"]
    assert notes["streams"] == ["encoders"]
    assert notes["unmapped"]["joints"] == [
        "bogie_left (unmapped)",
        "bogie_right (unmapped)",
        "steering_front (unmapped)",
        "steering_rear (unmapped)",
    ]


def test_joints_in_separate_messages_on_one_topic(tmp_path):
    """A driver that publishes wheels and suspension in separate JointState messages fills both
    streams, each from its own messages (the others count as incomplete)."""
    ts = typestore("ros1")
    wheel_names = [ROVER_JOINTS[f"wheel_{w}"] for w in solero.WHEEL_NAMES]
    susp_names = [ROVER_JOINTS[k] for k in ("bogie_left", "bogie_right", "fork", "steering_front", "steering_rear")]
    msgs = []
    for k in range(10):
        ns = T0_NS + k * 10**8
        msgs.append((ns, make_joints(ts, ns, wheel_names, np.arange(6) + k)))
        msgs.append((ns + 1, make_joints(ts, ns, susp_names, np.arange(5) * 0.1 + k)))
    path = write_bag(tmp_path / "split.bag", "ros1", {"/joint_states": ("sensor_msgs/msg/JointState", msgs)})
    log = solero.io.read_rosbag(path, {"joints": "/joint_states"}, joint_names=ROVER_JOINTS)
    assert log.encoders.n == 10 and log.joints.n == 10 and log.meta["rosbag"]["dropped"] == {}
    assert np.array_equal(log.encoders.wheel_angle[3], np.arange(6) + 3.0)
    assert np.array_equal(log.joints.fork, np.arange(10) + 0.2)
    assert log.meta["rosbag"]["notes"]["joints"]["incomplete"] == {"encoders": 10, "joints": 10}


def test_unwrapped_wheel_angles(tmp_path):
    ts = typestore("ros1")
    names = [f"wheel_{w}" for w in solero.WHEEL_NAMES]
    true = np.linspace(0, 20, 60)
    wrapped = (true + np.pi) % (2 * np.pi) - np.pi
    msgs = [(T0_NS + k * 10**8, make_joints(ts, T0_NS + k * 10**8, names, [wrapped[k]] * 6)) for k in range(60)]
    path = write_bag(tmp_path / "wrap.bag", "ros1", {"/js": ("sensor_msgs/msg/JointState", msgs)})
    raw = solero.io.read_rosbag(path, {"joints": "/js"})  # no joint_names: the solero keys are the names
    assert raw.streams == ("encoders",) and np.max(raw.encoders.wheel_angle) < np.pi + 1e-12
    log = solero.io.read_rosbag(path, {"joints": "/js"}, unwrap_wheels=True)
    assert np.max(np.abs(log.encoders.wheel_angle[:, 0] - true)) < 1e-12


def test_unmapped_joints_are_refused_naming_the_joints(bags):
    bad = {**ROVER_JOINTS, "fork": "no_such_joint"}
    with pytest.raises(InputError, match=r"joint_names: the 'joints' stream's joints \['no_such_joint'\]") as e:
        solero.io.read_rosbag(bags["ros1"][0], {"joints": "/joint_states"}, joint_names=bad)
    assert "fork_joint" in str(e.value)  # the names the topic has are listed
    with pytest.raises(InputError, match=r"no solero joint stream could be filled.*pass joint_names"):
        solero.io.read_rosbag(bags["ros1"][0], {"joints": "/joint_states"})  # rover names, no mapping
    with pytest.raises(InputError, match="joint_names: expected keys from"):
        solero.io.read_rosbag(bags["ros1"][0], {"joints": "/joint_states"}, joint_names={"left_wheel": "x"})
    with pytest.raises(InputError, match="each joint named once"):
        solero.io.read_rosbag(
            bags["ros1"][0], {"joints": "/joint_states"}, joint_names={"fork": "a", "bogie_left": "a"}
        )
    with pytest.raises(InputError, match="no 'joints' topic is read"):
        solero.io.read_rosbag(bags["ros1"][0], {"imu": "/imu/data"}, joint_names=ROVER_JOINTS)


# ---------------------------------------------------------------------------------------- images
@pytest.mark.parametrize(
    ("encoding", "code", "channels"),
    [("rgb8", cv2.COLOR_RGB2GRAY, 3), ("bgra8", cv2.COLOR_BGRA2GRAY, 4), ("bayer_rggb8", cv2.COLOR_BayerRGGB2GRAY, 1)],
)
def test_colour_and_padded_images_become_grey(tmp_path, encoding, code, channels):
    """Colour and Bayer images become OpenCV's grey; rows padded beyond width (step) are unpadded."""
    ts = typestore("ros2-sqlite3")
    rng = np.random.default_rng(1)
    shape = (3, 16, 20) if channels == 1 else (3, 16, 20, channels)
    pix = rng.integers(0, 256, shape, dtype=np.uint8)
    ns = [T0_NS + k * 10**8 for k in range(3)]
    left = [(s, make_image(ts, s, p, encoding, pad=4)) for s, p in zip(ns, pix, strict=True)]
    right = [(s, make_image(ts, s, p, encoding)) for s, p in zip(ns, pix, strict=True)]
    path = write_bag(
        tmp_path / "img",
        "ros2-sqlite3",
        {"/l": ("sensor_msgs/msg/Image", left), "/r": ("sensor_msgs/msg/Image", right)},
    )
    log = solero.io.read_rosbag(path, {"stereo": ("/l", "/r")})
    want = np.stack([cv2.cvtColor(p, code) for p in pix])
    assert log.stereo.left.shape == (3, 16, 20)
    assert np.array_equal(log.stereo.left, want) and np.array_equal(log.stereo.right, want)


def test_stereo_pairs_by_stamp_within_the_tolerance(tmp_path):
    """Left 10 Hz; right lags 2 ms, one right image missing, one 30 ms off: 8 pairs of 10 at 5 ms,
    the unpaired counted; at 1 ms tolerance none pair and the read is refused."""
    ts = typestore("ros1")
    img = np.zeros((4, 6), np.uint8)
    ln = [T0_NS + k * 10**8 for k in range(10)]
    rn = [s + 2_000_000 for s in ln]
    rn[7] += 28_000_000
    del rn[4]
    path = write_bag(
        tmp_path / "pairs.bag",
        "ros1",
        {
            "/l": ("sensor_msgs/msg/Image", [(s, make_image(ts, s, img + k)) for k, s in enumerate(ln)]),
            "/r": ("sensor_msgs/msg/Image", [(s, make_image(ts, s, img)) for s in rn]),
        },
    )
    log = solero.io.read_rosbag(path, {"stereo": ("/l", "/r")})
    assert log.stereo.n == 8
    assert log.stereo.left[:, 0, 0].tolist() == [0, 1, 2, 3, 5, 6, 8, 9]
    assert np.allclose(log.stereo.right_offset, 2e-3, atol=1e-12)
    assert log.meta["rosbag"]["notes"]["stereo"]["unpaired"] == {"left": 2, "right": 1}
    with pytest.raises(InputError, match="no usable image pairs within 1000000 ns"):
        solero.io.read_rosbag(path, {"stereo": ("/l", "/r")}, pair_tolerance_s=1e-3)


def test_unsupported_and_broken_images_are_refused(tmp_path):
    ts = typestore("ros1")
    ns = T0_NS
    deep = make_image(ts, ns, np.zeros((4, 6), np.uint8))
    deep.encoding = "mono16"
    junk = make_png(ts, ns, np.zeros((4, 6), np.uint8))
    junk.data = np.arange(50, dtype=np.uint8)
    path = write_bag(
        tmp_path / "bad.bag",
        "ros1",
        {"/deep": ("sensor_msgs/msg/Image", [(ns, deep)]), "/junk": ("sensor_msgs/msg/CompressedImage", [(ns, junk)])},
    )
    with pytest.raises(FileFormatError, match=r"/deep: message 0: image encoding 'mono16' is not supported.*8 bits"):
        solero.io.read_rosbag(path, {"stereo": ("/deep", "/junk")})
    with pytest.raises(FileFormatError, match=r"/junk: message 0: compressed image .* could not be decoded"):
        solero.io.read_rosbag(path, {"stereo": ("/junk", "/deep")})


# ------------------------------------------------------------------------------------ time policy
def disordered_bag(tmp_path):
    """IMU stamps 0, 10, 20, 20 (repeat), 15 (back), 30 ms."""
    ts = typestore("ros1")
    ms = [0, 10, 20, 20, 15, 30]
    msgs = [(T0_NS + k * 10**7, make_imu(ts, T0_NS + m * 10**6, (k, 0, 0), (0, 0, 9.8))) for k, m in enumerate(ms)]
    return write_bag(tmp_path / "disorder.bag", "ros1", {"/imu": ("sensor_msgs/msg/Imu", msgs)})


def test_non_increasing_stamps_are_dropped_and_counted(tmp_path):
    log = solero.io.read_rosbag(disordered_bag(tmp_path), {"imu": "/imu"})
    assert log.imu.gyro[:, 0].tolist() == [0, 1, 2, 5]
    assert np.allclose(log.imu.t, [0, 0.01, 0.02, 0.03], atol=1e-15)
    assert log.meta["rosbag"]["dropped"] == {"imu": 2} and log.meta["rosbag"]["disorder"] == "drop"
    assert log.meta["rosbag"]["notes"]["imu"]["orientation"] == "absent" and "orientation" not in log.imu


def test_non_increasing_stamps_raise_on_request(tmp_path):
    path = disordered_bag(tmp_path)
    with pytest.raises(
        FileFormatError, match=r"/imu: message 3 of the 'imu' stream has time \d+ ns \(time='header'\), which repeats"
    ):
        solero.io.read_rosbag(path, {"imu": "/imu"}, disorder="error")
    # the record times are increasing: with time='message' the same bag reads whole
    assert solero.io.read_rosbag(path, {"imu": "/imu"}, time="message", disorder="error").imu.n == 6


def test_unstamped_messages_are_refused_with_header_time(tmp_path):
    """A header stamp of 0 (a driver that does not stamp) would put the origin at 1970: refused,
    pointing at time='message', which reads the same bag."""
    ts = typestore("ros1")
    msgs = [(T0_NS + k * 10**7, make_imu(ts, 0, (k, 0, 0), (0, 0, 9.8))) for k in range(5)]
    path = write_bag(tmp_path / "nostamp.bag", "ros1", {"/imu": ("sensor_msgs/msg/Imu", msgs)})
    with pytest.raises(FileFormatError, match=r"/imu: a message has header stamp 0 .* time='message'"):
        solero.io.read_rosbag(path, {"imu": "/imu"})
    log = solero.io.read_rosbag(path, {"imu": "/imu"}, time="message")
    assert log.imu.n == 5 and np.allclose(np.diff(log.imu.t), 0.01, atol=1e-15)


@pytest.mark.parametrize("fmt", FORMATS)
def test_a_window_reads_only_its_messages(bags, fmt):
    """window_s=(0.3, 0.6): the IMU samples recorded 0.3-0.6 s after the bag's first record, no others."""
    path, syn = bags[fmt]
    log = solero.io.read_rosbag(path, {"imu": "/imu/data"}, window_s=(0.3, 0.6), time="message", time_origin=0)
    first = min(T0_NS, *(int(r[0]) for r in syn.record.values()))  # the String on /rosout_like is first
    rec = syn.record["imu"]
    want = rec[(rec >= first + 300_000_000) & (rec < first + 600_000_000)]
    assert len(want) == 30 and np.array_equal(log.imu.t, seconds(want, 0))
    assert log.meta["rosbag"]["window_s"] == [0.3, 0.6]
    with pytest.raises(InputError, match="window_s: expected finite seconds 0 <= start < stop"):
        solero.io.read_rosbag(path, {"imu": "/imu/data"}, window_s=(0.6, 0.3))


def test_fixes_without_a_fix_are_dropped_and_counted(tmp_path):
    ts = typestore("ros2-mcap")
    cov = np.eye(3) * 1e-4
    msgs = [
        (T0_NS, make_fix(ts, T0_NS, 52.0, 4.0, 1.0, cov)),
        (T0_NS + 1, make_fix(ts, T0_NS + 1, float("nan"), float("nan"), float("nan"), cov, status=-1)),
        (T0_NS + 2, make_fix(ts, T0_NS + 2, 52.1, 4.0, 1.0, cov, status=-1)),
        (T0_NS + 3, make_fix(ts, T0_NS + 3, 52.0001, 4.0, 1.0, cov, status=0, cov_type=2)),
    ]
    path = write_bag(tmp_path / "fix", "ros2-mcap", {"/fix": ("sensor_msgs/msg/NavSatFix", msgs)})
    log = solero.io.read_rosbag(path, {"gnss": "/fix"})
    assert log.gnss.latitude.tolist() == [52.0, 52.0001] and log.gnss.status.tolist() == [2, 0]
    assert log.meta["rosbag"]["notes"]["gnss"]["no_fix"] == 2


# --------------------------------------------------------------------------------------- refusals
def test_missing_topic_and_wrong_type_name_what_was_expected(bags):
    path = bags["ros1"][0]
    with pytest.raises(InputError, match=r"topics\['imu'\]: the bag has no topic '/imu/raw'; it has .*'/imu/data'"):
        solero.io.read_rosbag(path, {"imu": "/imu/raw"})
    with pytest.raises(
        InputError, match=r"topics\['gnss'\]: /imu/data holds sensor_msgs/msg/Imu; expected sensor_msgs/msg/NavSatFix"
    ):
        solero.io.read_rosbag(path, {"gnss": "/imu/data"})
    with pytest.raises(InputError, match=r"topics\['stereo'\]\[1\]: /rosout_like holds std_msgs/msg/String"):
        solero.io.read_rosbag(path, {"stereo": ("/left/image_rect", "/rosout_like")})
    with pytest.raises(InputError, match=r"topics\['stereo'\]: expected two different topics"):
        solero.io.read_rosbag(path, {"stereo": "/left/image_rect"})
    with pytest.raises(InputError, match="topics: expected keys from"):
        solero.io.read_rosbag(path, {"lidar": "/points"})
    with pytest.raises(InputError, match="time: expected 'header'"):
        solero.io.read_rosbag(path, {"imu": "/imu/data"}, time="receive")
    with pytest.raises(InputError, match="disorder: expected 'drop' or 'error'"):
        solero.io.read_rosbag(path, {"imu": "/imu/data"}, disorder="sort")
    with pytest.raises(InputError, match="time_origin: expected 'first' or integer nanoseconds"):
        solero.io.read_rosbag(path, {"imu": "/imu/data"}, time_origin=-1)


def test_ambiguous_or_empty_auto_topics(tmp_path):
    ts = typestore("ros1")
    imu = [(T0_NS, make_imu(ts, T0_NS, (0, 0, 0), (0, 0, 9.8)))]
    two = write_bag(
        tmp_path / "two.bag", "ros1", {"/a": ("sensor_msgs/msg/Imu", imu), "/b": ("sensor_msgs/msg/Imu", imu)}
    )
    with pytest.raises(
        InputError, match=r"the bag has 2 sensor_msgs/msg/Imu topics \['/a', '/b'\]; say which one is 'imu'"
    ):
        solero.io.read_rosbag(two)
    none = write_bag(tmp_path / "none.bag", "ros1", {"/s": ("std_msgs/msg/String", [(T0_NS, make_string(ts, "x"))])})
    with pytest.raises(InputError, match="found no topic of a type solero reads"):
        solero.io.read_rosbag(none)


@pytest.mark.parametrize("fraction", [0.1, 0.5, 0.99])
@pytest.mark.parametrize("fmt", FORMATS)
def test_truncated_bags_are_refused_naming_the_file(bags, tmp_path, fmt, fraction):
    """A bag cut short anywhere (header, middle, index) is a FileFormatError naming it, never a
    library's own exception."""
    src = bags[fmt][0]
    if fmt == "ros1":
        cut = shutil.copy(src, tmp_path / "cut.bag")
        storage = cut
    else:
        cut = shutil.copytree(src, tmp_path / "cut")
        storage = next(p for p in cut.iterdir() if p.suffix in (".db3", ".mcap"))
    data = storage.read_bytes()
    storage.write_bytes(data[: int(len(data) * fraction)])
    with pytest.raises(FileFormatError, match=r"cut(\.bag)?: not a readable ROS bag: truncated, corrupt or foreign"):
        solero.io.read_rosbag(cut, TOPICS, joint_names=ROVER_JOINTS)


def test_foreign_files_are_refused_naming_the_file(tmp_path):
    foreign = tmp_path / "notes.bag"
    foreign.write_text("this is not a bag\n")
    with pytest.raises(FileFormatError, match=r"notes\.bag: not a readable ROS bag.*rosbag reindex"):
        solero.io.read_rosbag(foreign, {"imu": "/imu/data"})
    (tmp_path / "plain").mkdir()
    with pytest.raises(FileFormatError, match=r"plain: a directory without metadata\.yaml is not a ROS 2 bag"):
        solero.io.read_rosbag(tmp_path / "plain")
    npz = tmp_path / "log.npz"
    npz.write_bytes(b"PK")
    with pytest.raises(FileFormatError, match=r"log\.npz: expected a ROS 1 \.bag file or a ROS 2 bag directory"):
        solero.io.read_rosbag(npz)
    (tmp_path / "lone.mcap").write_bytes(b"\x89MCAP0\r\n")
    with pytest.raises(FileFormatError, match=r"lone\.mcap: a \.mcap file without the metadata\.yaml"):
        solero.io.read_rosbag(tmp_path / "lone.mcap")
    with pytest.raises(FileNotFoundError, match=r"missing\.bag: no such file"):
        solero.io.read_rosbag(tmp_path / "missing.bag")


# ---------------------------------------------------------------------------------- trajectories
def a_trajectory(n=40, seed=3, covariance=True):
    rng = np.random.default_rng(seed)
    t = 1_700_000_000 + np.arange(n) * 0.1 + rng.uniform(0, 1e-3, n)  # absolute seconds, not on a ns grid
    poses = np.column_stack([np.cumsum(rng.normal(size=(n, 3)), axis=0), unit_quats(rng, n)])
    return Trajectory(t, poses, spd(rng, n, 6, 0.05) if covariance else None, name="est")


@pytest.mark.parametrize("fmt", FORMATS)
def test_trajectory_to_bag_and_back(tmp_path, fmt):
    """Poses and covariances come back bit-for-bit; times within half a nanosecond (a bag's
    resolution), exactly when they lie on the nanosecond grid; without covariance none comes back."""
    traj = a_trajectory()
    version, _, storage = fmt.partition("-")
    path = bag_path(tmp_path / "traj", fmt)
    solero.io.write_rosbag(path, traj, version=version, storage=storage or "sqlite3")
    back = solero.io.read_trajectory_bag(path)
    assert back.name == "/solero/odometry"
    assert np.array_equal(back.poses, traj.poses) and np.array_equal(back.covariance, traj.covariance)
    assert np.max(np.abs(back.t - traj.t)) <= 0.5e-9 + 4e-7  # 4e-7: float64 spacing at 1.7e9 s
    grid = Trajectory(np.round(traj.t - 1_700_000_000, 9), traj.poses, name="grid")
    solero.io.write_rosbag(
        path, grid, version=version, storage=storage or "sqlite3", time_origin_ns=1_700_000_000 * 10**9
    )
    again = solero.io.read_trajectory_bag(path, "/solero/odometry", time_origin_ns=1_700_000_000 * 10**9)
    assert np.array_equal(again.t, grid.t) and again.covariance is None
    log = solero.io.read_rosbag(path, {"reference": "/solero/odometry"})
    assert log.meta["rosbag"]["frames"]["reference"] == "world"
    assert log.meta["rosbag"]["notes"]["reference"]["child_frame_id"] == "base_link"


def test_tum_and_bag_read_back_identically(tmp_path):
    """The same trajectory written as TUM and as a bag reads back as the same poses and times."""
    rng = np.random.default_rng(5)
    t = np.arange(30) * 0.008 + 12.5  # relative seconds, as fusion gives them
    traj = Trajectory(t, np.column_stack([rng.normal(size=(30, 3)), unit_quats(rng, 30)]), name="fused")
    traj.to_tum(tmp_path / "fused.tum")
    solero.io.write_rosbag(tmp_path / "fused.bag", traj)
    tum = Trajectory.from_tum(tmp_path / "fused.tum")
    bag = solero.io.read_trajectory_bag(tmp_path / "fused.bag")
    assert np.array_equal(tum.poses, bag.poses) and np.array_equal(tum.poses, traj.poses)
    assert np.max(np.abs(tum.t - bag.t)) <= 1e-15 * 100  # both give back t to float rounding
    assert np.array_equal(tum.t, traj.t)


def test_write_rosbag_is_atomic_and_replaces(tmp_path):
    traj = a_trajectory(10)
    path = tmp_path / "out.bag"
    solero.io.write_rosbag(path, traj)
    solero.io.write_rosbag(path, traj[:5])  # replaced
    assert len(solero.io.read_trajectory_bag(path)) == 5
    d = tmp_path / "ros2out"
    solero.io.write_rosbag(d, traj, version="ros2")
    solero.io.write_rosbag(d, traj[:3], version="ros2", storage="mcap")
    assert len(solero.io.read_trajectory_bag(d)) == 3 and not list(d.glob("*.db3"))
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out.bag", "ros2out"]  # no temporaries left


def test_write_rosbag_refusals(tmp_path):
    traj = a_trajectory(5)
    with pytest.raises(InputError, match=r"trajectory: expected a solero\.Trajectory"):
        solero.io.write_rosbag(tmp_path / "x.bag", traj.poses)
    with pytest.raises(InputError, match=r"a ROS 1 bag is a file ending in \.bag"):
        solero.io.write_rosbag(tmp_path / "x.tum", traj)
    with pytest.raises(InputError, match="a ROS 2 bag is a directory"):
        solero.io.write_rosbag(tmp_path / "x.bag", traj, version="ros2")
    (tmp_path / "dir.bag").mkdir()
    with pytest.raises(InputError, match=r"dir\.bag is an existing directory"):
        solero.io.write_rosbag(tmp_path / "dir.bag", traj)
    (tmp_path / "keep").mkdir()
    (tmp_path / "keep" / "precious.txt").write_text("x")
    with pytest.raises(InputError, match="keep is an existing directory that is not a ROS 2 bag"):
        solero.io.write_rosbag(tmp_path / "keep", traj, version="ros2")
    assert (tmp_path / "keep" / "precious.txt").read_text() == "x"
    rel = Trajectory(np.arange(5) * 0.1 - 1.0, traj.poses)
    with pytest.raises(InputError, match="ROS time cannot be negative"):
        solero.io.write_rosbag(tmp_path / "neg.bag", rel)
    close = Trajectory([0.0, 1e-10, 1.0], traj.poses[:3])
    with pytest.raises(InputError, match="round to the same nanosecond"):
        solero.io.write_rosbag(tmp_path / "close.bag", close)
    with pytest.raises(InputError, match="version: expected 'ros1' or 'ros2'"):
        solero.io.write_rosbag(tmp_path / "v.bag", traj, version="ros3")
    with pytest.raises(InputError, match="frame_id: expected a non-empty name"):
        solero.io.write_rosbag(tmp_path / "f.bag", traj, frame_id="")


def test_read_trajectory_bag_needs_one_pose_topic(bags, tmp_path):
    ts = typestore("ros1")
    imu = [(T0_NS, make_imu(ts, T0_NS, (0, 0, 0), (0, 0, 9.8)))]
    path = write_bag(tmp_path / "imu.bag", "ros1", {"/imu": ("sensor_msgs/msg/Imu", imu)})
    with pytest.raises(InputError, match=r"topic: expected the bag to have one pose topic .* it has \[\]"):
        solero.io.read_trajectory_bag(path)
    ref = solero.io.read_trajectory_bag(bags["ros1"][0])  # the synthetic bag's only pose topic
    assert ref.name == "/ground_truth/odom" and len(ref) == 25 and ref.covariance is not None
