"""Fault scenarios (issue #9): a fault injected into a simulated log, each with its number.

The fusion must keep a bounded error, its diagnostics must show the fault, and bad streams must be
refused clearly. The runs are short: one 16 s drive over a 5 cm block without stereo, one 1.2 m
drive with stereo.
"""

from __future__ import annotations

import numpy as np
import pytest

from solero import InputError, SensorLog, fusion, odometry, vision

SENSORS = ("imu", "inclinometer", "odometry")


def _edit(log: SensorLog, stream: str, **fields: np.ndarray) -> SensorLog:
    """A copy of ``log`` with some fields (or ``t``) of one stream replaced."""
    streams = {}
    for name in log.streams:
        s = log[name]
        d = {"t": s.t, **{f: s[f] for f in s}}
        if name == stream:
            d.update(fields)
        streams[name] = d
    return SensorLog(streams, log.meta)


def _final_error(traj, truth) -> float:
    tr = traj[(traj.t >= truth.t[0]) & (traj.t <= truth.t[-1])]
    return float(np.linalg.norm(tr.positions[-1] - truth.interpolate(tr.t[-1:]).positions[0]))


@pytest.fixture(scope="module")
def block_log():
    from solero.sim import Rover, Terrain

    return Rover(Terrain.steps([0.05], [0.6], lengths=0.5), seed=1).drive([(1.5, 0.0)], speed=0.1, timeout=25)


def test_a_gyro_bias_step_is_tracked_and_flagged(block_log):
    """+0.02 rad/s on the z gyro from t = 6 s: the heading stays within a degree of the unfaulted
    run's (3D-Odometry's yaw rate holds it), the z-bias estimate takes at least half of the step
    within 6 s (its process is slow, tau 1000 s), and the gyro's innovations show the step."""
    gyro = block_log.imu.gyro.copy()
    step = block_log.imu.t >= 6.0
    gyro[step, 2] += 0.02
    faulty = _edit(block_log, "imu", gyro=gyro)
    clean = fusion.run(block_log, SENSORS)
    res = fusion.run(faulty, SENSORS)
    bz = res.states[:, fusion.STATE["bg"]][:, 2] - clean.states[:, fusion.STATE["bg"]][:, 2]
    late = res.trajectory.t > 12.0
    yaw = np.degrees(np.abs(res.states[-1, 8] - clean.states[-1, 8]))
    g = res.sensor("gyro")
    before = np.median(g["nis"][(g["t"] > 3.0) & (g["t"] < 6.0)])
    after = np.max(g["nis"][(g["t"] >= 6.0) & (g["t"] < 7.0)])
    print(
        f"\nz-gyro bias step 0.02 rad/s at 6 s: estimated step {np.median(bz[late]):.4f} rad/s after 12 s; "
        f"final heading {yaw:.2f}° from the unfaulted run; gyro NIS median {before:.3f} before, max {after:.2f} just after"
    )
    assert np.median(bz[late]) > 0.01
    assert yaw < 1.0
    assert after > 10 * before


def test_an_encoder_dropout_keeps_the_fused_error_bounded(block_log):
    """Encoders frozen for 2 s while the rover drives (t 3-5 s, on flat ground before the block):
    odometry loses about 0.2 m. The fusion's error stays bounded by the odometry's (it is not
    better: at constant speed the IMU sees no deceleration to contradict "stopped", and the model
    trusts the odometry's zero velocity), and the odometry's innovations rise during the dropout."""
    enc = block_log.encoders
    w = enc.wheel_angle.copy()
    drop = (enc.t >= 3.0) & (enc.t < 5.0)
    k0 = int(np.argmax(drop))
    w[drop] = w[k0]
    after = enc.t >= 5.0
    w[after] -= w[after][0] - w[k0]  # the counts resume from the frozen value: the travel is lost
    faulty = _edit(block_log, "encoders", wheel_angle=w)
    odo = odometry.run(faulty, "3d")
    res = fusion.run(faulty, SENSORS, odometry=odo)
    e_odo = _final_error(odo, block_log.truth)
    e_fus = _final_error(res.trajectory, block_log.truth)
    d = res.sensor("odometry")
    flagged = np.max(d["nis"][(d["t"] >= 3.0) & (d["t"] < 5.0)]) / np.median(d["nis"][d["t"] < 3.0])
    print(
        f"\nencoder dropout 2 s: final error odometry {e_odo * 1e3:.0f} mm, fused {e_fus * 1e3:.0f} mm; odometry NIS x{flagged:.0f}"
    )
    assert e_odo > 0.15
    assert e_fus < e_odo + 0.05
    assert flagged > 3


@pytest.fixture(scope="module")
def stereo_log():
    from solero.sim import Rover, Terrain

    rover = Rover(Terrain.rocks(seed=3, size=6.0), stereo=True, seed=0)
    try:
        return rover.drive([(1.2, 0.0)], speed=0.1, timeout=20)
    finally:
        rover.close()


def _fuse_with_vme(log):
    cam = vision.StereoCamera.from_calibration(log.meta["stereo_camera"])
    vr = vision.run(log)
    res = fusion.run(log, (*SENSORS, "vme"), vme=fusion.vme_measurements(vr.estimates, cam))
    return vr, res


def test_a_vme_blackout_is_flagged_and_bridged(stereo_log):
    """Black frames for 3 s: VME says it cannot estimate there (ok = False, a reason), the next
    motion spans the gap, and the fused final error stays within 1% of the path."""
    st = stereo_log.stereo
    left, right = st.left.copy(), st.right.copy()
    dark = (st.t >= 4.0) & (st.t < 7.0)
    left[dark] = 0
    right[dark] = 0
    faulty = _edit(stereo_log, "stereo", left=left, right=right)
    vr, res = _fuse_with_vme(faulty)
    failed = [e for e, d in zip(vr.estimates, dark, strict=True) if d]
    spans = [e.t1 - e.t0 for e in vr.estimates if e.ok]
    err = _final_error(res.trajectory, stereo_log.truth)
    pct = 100 * err / stereo_log.truth.path_length
    print(
        f"\nVME blackout 3 s: {len(failed)} frames without motion ({failed[0].reason!r}); longest motion "
        f"{max(spans):.1f} s; fused final error {err * 1e3:.1f} mm = {pct:.2f}% of {stereo_log.truth.path_length:.2f} m"
    )
    assert failed and all(not e.ok and e.reason for e in failed)
    assert max(spans) >= 3.0
    assert pct < 1.0


def test_a_dropped_stereo_frame_is_bridged_and_a_duplicated_one_refused(stereo_log):
    st = stereo_log.stereo
    keep = np.ones(len(st.t), bool)
    keep[len(st.t) // 2] = False
    dropped = _edit(stereo_log, "stereo", t=st.t[keep], left=st.left[keep], right=st.right[keep])
    vr, res = _fuse_with_vme(dropped)
    err = _final_error(res.trajectory, stereo_log.truth)
    print(
        f"\none stereo frame dropped: fused final error {err * 1e3:.1f} mm; VME motions {sum(e.ok for e in vr.estimates)}"
    )
    assert 100 * err / stereo_log.truth.path_length < 1.0
    dup = np.insert(np.arange(len(st.t)), 3, 3)
    with pytest.raises(InputError, match="strictly increasing"):
        _edit(stereo_log, "stereo", t=st.t[dup], left=st.left[dup], right=st.right[dup])
