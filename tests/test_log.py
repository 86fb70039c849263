"""SensorLog: stream rules, exact save/load round trip, atomic writes, and clear errors on bad files."""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import time
import zipfile

import numpy as np
import pytest

import solero
from solero import FileFormatError, InputError, SensorLog
from solero.log import STANDARD_STREAMS


def make_log(n=50, frames=3, h=24, w=32, seed=0):
    rng = np.random.default_rng(seed)
    t = np.arange(n) * 0.01
    ts = np.arange(frames) * 0.33
    poses = np.tile([0.0, 0, 0, 1, 0, 0, 0], (n, 1))
    poses[:, 0] = np.linspace(0, 0.5, n)
    return SensorLog(
        {
            "encoders": {"t": t, "wheel_angle": np.cumsum(rng.uniform(0, 0.01, (n, 6)), axis=0)},
            "joints": {
                "t": t,
                "bogie": rng.normal(size=(n, 2)),
                "fork": rng.normal(size=n),
                "steering": np.zeros((n, 2)),
            },
            "imu": {
                "t": t + 0.001,
                "gyro": rng.normal(size=(n, 3)),
                "accel": rng.normal(size=(n, 3)) + np.array([0, 0, 9.81]),
            },
            "inclinometer": {"t": t, "roll": rng.normal(size=n) * 0.01, "pitch": rng.normal(size=n) * 0.01},
            "stereo": {
                "t": ts,
                "left": rng.integers(0, 256, (frames, h, w), dtype=np.uint8),
                "right": rng.integers(0, 256, (frames, h, w), dtype=np.uint8),
            },
            "truth": {"t": t, "poses": poses},
            "wheels": {
                "t": t,
                "slip": rng.normal(size=(n, 6)) * 0.01,
                "normal_force": rng.uniform(5, 15, (n, 6)),
                "in_contact": np.ones((n, 6), dtype=bool),
            },
        },
        meta={"seed": seed, "source": "test", "camera": {"fx": 300.0, "baseline_m": 0.1}},
    )


def test_standard_streams_are_documented():
    for name in STANDARD_STREAMS:
        assert f"``{name}``" in solero.log.__doc__


@pytest.mark.parametrize("compress", [False, True])
def test_round_trip_is_exact(tmp_path, compress):
    log = make_log()
    path = tmp_path / "run.npz"
    log.save(path, compress=compress)
    back = SensorLog.load(path)
    assert back == log
    assert back.stereo.left.dtype == np.uint8 and back.wheels.in_contact.dtype == bool
    assert back.meta["camera"]["fx"] == 300.0
    assert isinstance(back.truth, solero.Trajectory) and len(back.truth) == 50
    assert not list(tmp_path.glob(".*.tmp")), "no temporary file is left behind"


def test_a_log_pickles_and_copies():
    """A log goes to worker processes (Dask, multiprocessing) and through copy.deepcopy: unpickling a
    stream once recursed without end in its field lookup."""
    import copy
    import pickle

    log = make_log()
    for back in (pickle.loads(pickle.dumps(log)), copy.deepcopy(log)):
        assert back == log
        assert back.imu.gyro.shape == (50, 3) and not back.imu.gyro.flags.writeable


def test_access_and_repr():
    log = make_log()
    assert log.imu.gyro.shape == (50, 3) and log["imu"]["t"] is log.imu.t
    assert "imu" in log and "gps" not in log
    assert log.imu.rate_hz == pytest.approx(100.0)
    with pytest.raises(AttributeError, match="no stream 'gps'"):
        log.gps  # noqa: B018
    with pytest.raises(KeyError, match="no stream"):
        log["gps"]
    with pytest.raises(AttributeError, match="no field"):
        log.imu.magnetometer  # noqa: B018
    assert "7 streams" in repr(log)
    with pytest.raises(ValueError):
        log.imu.gyro[0, 0] = 1.0  # read-only


def test_user_streams_are_accepted():
    log = SensorLog({"gps": {"t": [0.0, 1.0], "fix": np.zeros((2, 3))}})
    assert log.gps.fix.shape == (2, 3)


@pytest.mark.parametrize(
    ("streams", "match"),
    [
        ({}, "non-empty"),
        ({"imu": {"gyro": np.zeros((2, 3)), "accel": np.zeros((2, 3))}}, "timestamps 't'"),
        ({"imu": {"t": [0.0, 1.0], "gyro": np.zeros((2, 3))}}, "missing required field"),
        (
            {"imu": {"t": [0.0, 1.0], "gyro": np.zeros((2, 4)), "accel": np.zeros((2, 3))}},
            r"imu.gyro: expected shape \(N, 3\)",
        ),
        ({"imu": {"t": [0.0, 1.0], "gyro": np.zeros((3, 3)), "accel": np.zeros((2, 3))}}, "first axis of length 2"),
        ({"imu": {"t": [0.0, 0.0], "gyro": np.zeros((2, 3)), "accel": np.zeros((2, 3))}}, "strictly increasing"),
        ({"imu": {"t": [0.0, 1.0], "gyro": np.full((2, 3), np.nan), "accel": np.zeros((2, 3))}}, "finite"),
        ({"stereo": {"t": [0.0], "left": np.zeros((1, 4, 4)), "right": np.zeros((1, 4, 4), np.uint8)}}, "uint8"),
        ({"bad name": {"t": [0.0], "x": [1.0]}}, "identifier"),
        ({"gps": {"t": [0.0]}}, "at least one field"),
        ({"gps": {"t": [0.0], "fix": np.array(["a"])}}, "numeric"),
        # commands is a standard stream (issue #17): the still detector and the frozen-encoder check read it
        (
            {"commands": {"t": [0.0, 1.0], "speed": [0.1, 0.1]}},
            r"commands: missing required field\(s\) \['curvature'\]",
        ),
        (
            {"commands": {"t": [0.0, 1.0], "speed": [0.1, np.nan], "curvature": [0.0, 0.0]}},
            "commands.speed: expected finite",
        ),
        (
            {"commands": {"t": [0.0], "speed": [[0.1, 0.0]], "curvature": [0.0]}},
            r"commands.speed: expected shape \(N\)",
        ),
    ],
)
def test_bad_streams_name_the_field(streams, match):
    with pytest.raises(InputError, match=match):
        SensorLog(streams)


def test_meta_must_be_json():
    with pytest.raises(InputError, match="meta"):
        SensorLog({"gps": {"t": [0.0], "x": [1.0]}}, meta={"a": object()})
    with pytest.raises(InputError, match="meta"):
        SensorLog({"gps": {"t": [0.0], "x": [1.0]}}, meta={"a": float("nan")})


def test_truncated_file_is_refused(tmp_path):
    path = tmp_path / "run.npz"
    make_log().save(path)
    data = path.read_bytes()
    for cut in (10, len(data) // 2, len(data) - 10):
        bad = tmp_path / f"cut{cut}.npz"
        bad.write_bytes(data[:cut])
        with pytest.raises(FileFormatError, match=rf"cut{cut}\.npz"):
            SensorLog.load(bad)


def test_corrupted_member_is_refused(tmp_path):
    path = tmp_path / "run.npz"
    make_log().save(path)
    data = bytearray(path.read_bytes())
    # Flip bytes in the middle of the stereo images: the zip CRC catches it.
    i = data.find(b"stereo/left")
    data[i + 400 : i + 410] = bytes(10)
    bad = tmp_path / "flipped.npz"
    bad.write_bytes(bytes(data))
    with pytest.raises(FileFormatError, match=r"flipped\.npz"):
        SensorLog.load(bad)


def test_foreign_and_newer_files_are_refused(tmp_path):
    foreign = tmp_path / "foreign.npz"
    np.savez(foreign, a=np.zeros(3))
    with pytest.raises(FileFormatError, match="not a solero SensorLog"):
        SensorLog.load(foreign)
    text = tmp_path / "notes.npz"
    text.write_text("hello")
    with pytest.raises(FileFormatError, match=r"notes\.npz"):
        SensorLog.load(text)
    newer = tmp_path / "newer.npz"
    header = {"format": "solero.SensorLog", "schema_version": solero.SCHEMA_VERSION + 1, "streams": {}, "meta": {}}
    np.savez(newer, __header__=np.frombuffer(json.dumps(header).encode(), dtype=np.uint8))
    with pytest.raises(FileFormatError, match="newer"):
        SensorLog.load(newer)
    with pytest.raises(FileNotFoundError):
        SensorLog.load(tmp_path / "missing.npz")


def test_inconsistent_file_is_refused(tmp_path):
    """A file whose arrays break the stream rules (written by hand) is refused on load."""
    path = tmp_path / "hand.npz"
    header = {"format": "solero.SensorLog", "schema_version": 1, "streams": {"imu": ["gyro", "accel"]}, "meta": {}}
    np.savez(
        path,
        __header__=np.frombuffer(json.dumps(header).encode(), dtype=np.uint8),
        **{"imu/t": np.array([1.0, 0.0]), "imu/gyro": np.zeros((2, 3)), "imu/accel": np.zeros((2, 3))},
    )
    with pytest.raises(FileFormatError, match="strictly increasing"):
        SensorLog.load(path)
    with zipfile.ZipFile(path) as z:
        assert "imu/t.npy" in z.namelist()


WRITER = """
import sys, numpy as np, solero
n = 400
log = solero.SensorLog({"stereo": {"t": np.arange(n) * 0.1,
                                   "left": np.ones((n, 480, 640), np.uint8),
                                   "right": np.ones((n, 480, 640), np.uint8)}})
print("ready", flush=True)
while True:
    log.save(sys.argv[1])
"""


def test_killed_writer_leaves_the_previous_file_intact(tmp_path):
    path = tmp_path / "run.npz"
    original = make_log()
    original.save(path)
    with subprocess.Popen([sys.executable, "-c", WRITER, str(path)], stdout=subprocess.PIPE, text=True) as proc:
        try:
            assert proc.stdout.readline().strip() == "ready"
            deadline = time.monotonic() + 60
            while not list(tmp_path.glob(".run.npz.*.tmp")):
                assert time.monotonic() < deadline, "the writer never started a temporary file"
                time.sleep(0.005)
            time.sleep(0.05)  # well inside a 245 MB write
        finally:
            proc.send_signal(signal.SIGKILL)
            proc.wait(timeout=30)
    assert proc.returncode == -signal.SIGKILL, "the writer was killed, not finished"
    assert list(tmp_path.glob(".run.npz.*.tmp")), "it died mid-write"
    assert SensorLog.load(path) == original
