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


def _position_nees(res, truth) -> tuple[np.ndarray, np.ndarray]:
    """Times and position NEES (3 dof) of a fusion run against the truth."""
    tr = res.trajectory
    keep = (tr.t >= truth.t[0]) & (tr.t <= truth.t[-1])
    e = tr.positions[keep] - truth.interpolate(tr.t[keep]).positions
    cov = res.pose_cov[keep][:, :3, :3]
    return tr.t[keep], np.einsum("ni,ni->n", e, np.linalg.solve(cov, e[..., None])[..., 0])


#: The upper 95% bound of a 3-dof NEES. On the simulator the filter is conservative (its NEES lies
#: below the lower bound most of the time: ``fusion_consistency``), so after a fault the check is that
#: it stays under this bound; the two-sided recovery is shown on the model's own Monte Carlo below.
NEES3_HI = 9.348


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
    within 6 s (its process is slow, tau 1000 s), and the gyro's innovations show the step (the
    simulated SOLERO keeps the paper's rate state, which the gyros measure: fusion.SIMULATED_SOLERO)."""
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
    t, nees = _position_nees(res, block_log.truth)
    print(f"position NEES after the step: max {nees[t >= 6.0].max():.2f} (upper bound {NEES3_HI})")
    assert np.all(nees[t >= 6.0] <= NEES3_HI)


def test_an_encoder_dropout_is_flagged_and_bridged_by_the_imu(block_log):
    """Encoders frozen for 2 s while the rover drives (t 3-5 s, on flat ground before the block):
    odometry loses about 0.16 m. At constant speed the IMU sees no deceleration to contradict the
    odometry's "stopped", so a filter that takes it follows it (its innovations rise only 2-4x, far
    below a gate). Frozen counts while the rover is commanded to move are flagged instead
    (``solero.odometry.frozen_encoders``), and the fusion leaves those measurements out: the IMU
    carries the velocity through the gap."""
    enc = block_log.encoders
    w = enc.wheel_angle.copy()
    drop = (enc.t >= 3.0) & (enc.t < 5.0)
    k0 = int(np.argmax(drop))
    w[drop] = w[k0]
    after = enc.t >= 5.0
    w[after] -= w[after][0] - w[k0]  # the counts resume from the frozen value: the travel is lost
    faulty = _edit(block_log, "encoders", wheel_angle=w)
    odo = odometry.run(faulty, "3d")
    taken = fusion.run(faulty, SENSORS, odometry=odo, skip_frozen_encoders=False)
    res = fusion.run(faulty, SENSORS, odometry=odo)
    e_odo = _final_error(odo, block_log.truth)
    e_taken = _final_error(taken.trajectory, block_log.truth)
    e_fus = _final_error(res.trajectory, block_log.truth)
    d = taken.sensor("odometry")
    nis_rise = np.max(d["nis"][(d["t"] >= 3.0) & (d["t"] < 5.0)]) / np.median(d["nis"][d["t"] < 3.0])
    flagged = res.odometry_frozen
    print(
        f"\nencoder dropout 2 s: final error odometry {e_odo * 1e3:.0f} mm; fused taking the frozen odometry "
        f"{e_taken * 1e3:.0f} mm (odometry NIS x{nis_rise:.0f}); flagged {len(flagged)} odometry measurements "
        f"({flagged.min():.2f}-{flagged.max():.2f} s) and fused without them {e_fus * 1e3:.0f} mm"
    )
    assert e_odo > 0.15
    assert e_taken < e_odo + 0.05 and nis_rise > 2
    assert len(flagged) >= 18 and flagged.min() >= 3.0 and flagged.max() <= 5.1, "the dropout is flagged, only it"
    assert len(fusion.run(block_log, SENSORS).odometry_frozen) == 0, "nothing flagged without the fault"
    assert e_fus < 0.5 * e_odo, "the IMU bridges the gap"
    t, nees = _position_nees(res, block_log.truth)
    print(f"position NEES after the dropout: max {nees[t >= 5.0].max():.2f} (upper bound {NEES3_HI})")
    assert np.all(nees[t >= 5.0] <= NEES3_HI)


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


def test_nees_returns_inside_its_bounds_after_each_fault():
    """On data drawn from the filter's own model (10 runs of 40 s), three faults, each followed by
    a quiet time: wheels slipping (odometry 1 m/s too fast for 1 s at 10 s), an encoder dropout (no
    odometry for 2 s at 20 s), and a shock (one IMU sample 1 rad/s and 5 m/s² off at 30 s), with
    the 99.9% gates on odometry and the IMU. The gates flag the slip and the shock; the run-averaged
    NEES (p, v, att: 9 dof) is back inside its two-sided 95% bounds 3-8 s after each fault."""
    from scipy.stats import chi2

    from solero.reference.filterpy_ekf import simulate_model

    gates = {"gate_odometry": chi2.ppf(0.999, 4), "gate_accel": chi2.ppf(0.999, 3), "gate_gyro": chi2.ppf(0.999, 3)}
    # the model's own data: no still phases or wheels, so the motion constraints and window noise off
    params = fusion.FilterParams(
        rate_sigma=0.2, acceleration_sigma=0.2, gyro_bias_sigma=0.005, accel_bias_sigma=0.05, **gates,
        zero_velocity=False, nonholonomic=False, accel_noise_from_window=False,
    )  # fmt: skip
    runs, slip, shock = 10, (10.0, 11.0), 30.0
    series, rejected_slip, rejected_shock = [], 0, 0
    for k in range(runs):
        x0, P0, rows = simulate_model(params, 100 + k, 40.0)
        f = fusion.RoverFilter(0.0, x0, P0, params)
        nees, times = [], []
        for r in rows:
            t = r["t"]
            gyro, accel = r["imu"]
            if abs(t - shock) < 0.005:
                gyro, accel = gyro + [0.0, 0.0, 1.0], accel + [5.0, 0.0, 0.0]
            rep = f.update_imu(t, gyro, accel)
            if abs(t - shock) < 0.005:
                # the gyros drive the prediction (no gate); the accelerometers' gate sees the shock
                rejected_shock += sum(not r["accepted"] for r in (rep["gyro"], rep["accel"]) if r is not None)
            if "incl" in r:
                f.update_inclinometer(t, *r["incl"])
            if "odo" in r and not 20.0 <= t < 22.0:
                v, yaw_rate = r["odo"]
                if slip[0] <= t < slip[1]:
                    v = v + [1.0, 0.0, 0.0]
                d = f.update_odometry(t, v, yaw_rate)
                rejected_slip += slip[0] <= t < slip[1] and not d["accepted"]
            if abs(t * 10 - round(t * 10)) < 1e-6:
                e = f.x[:9] - r["x"][:9]
                e[8] = (e[8] + np.pi) % (2 * np.pi) - np.pi
                nees.append(float(e @ np.linalg.solve(f.P[:9, :9], e)))
                times.append(t)
        series.append(nees)
    avg, times = np.mean(series, axis=0), np.asarray(times)
    lo, hi = chi2.ppf(0.025, runs * 9) / runs, chi2.ppf(0.975, runs * 9) / runs

    def inside(a: float, b: float) -> float:
        m = (times >= a) & (times < b)
        return float(np.mean((avg[m] >= lo) & (avg[m] <= hi)))

    windows = {
        "before": (0, 10),
        "after the slip": (14, 19),
        "after the dropout": (25, 30),
        "after the shock": (33, 38),
    }
    fractions = {name: inside(*w) for name, w in windows.items()}
    during = float(avg[(times >= 20) & (times < 25)].max())
    print(
        f"\nNEES bounds {lo:.2f}-{hi:.2f}; inside: "
        + ", ".join(f"{n} {100 * v:.0f}%" for n, v in fractions.items())
        + f"; peak in and after the dropout {during:.1f}; gated: {rejected_slip}/{runs * 10} slipping odometry, "
        f"{rejected_shock}/{2 * runs} shocked IMU updates"
    )
    assert rejected_slip >= 0.8 * runs * 10, "the gate flags the slipping odometry"
    assert rejected_shock == runs, "the accelerometers' gate flags the shocked IMU sample (the gyros are the input)"
    assert all(v >= 0.9 for v in fractions.values()), fractions


def test_frozen_encoders_needs_a_long_freeze_while_driving(block_log):
    """A freeze shorter than ``min_cycles`` samples, or one while the rover is commanded to stand
    still, is not a dropout; bad arguments are refused by name."""
    enc, cmd = block_log.encoders, block_log.commands
    w = enc.wheel_angle.copy()
    w[101:104] = w[100]  # 3 unchanged samples (then the counts jump back to the true ones)
    short = _edit(block_log, "encoders", wheel_angle=w)
    assert not odometry.frozen_encoders(short).any()
    assert odometry.frozen_encoders(short, min_cycles=3).sum() == 3
    w = enc.wheel_angle.copy()
    w[100:130] = w[100]
    speed = np.asarray(cmd.speed, dtype=float).copy()
    speed[:] = 0.0
    parked = _edit(_edit(block_log, "encoders", wheel_angle=w), "commands", speed=speed)
    assert not odometry.frozen_encoders(parked).any(), "standing still as commanded"
    with pytest.raises(InputError, match="min_cycles"):
        odometry.frozen_encoders(block_log, min_cycles=0)
    with pytest.raises(InputError, match="min_speed_m_s"):
        odometry.frozen_encoders(block_log, min_speed_m_s=float("nan"))
    no_commands = SensorLog(
        {n: {"t": block_log[n].t, **{f: block_log[n][f] for f in block_log[n]}} for n in ("encoders",)}, {}
    )
    with pytest.raises(InputError, match="commands"):
        odometry.frozen_encoders(no_commands)


def test_the_fusion_says_when_it_could_not_check_for_frozen_encoders(block_log):
    """Without a ``commands`` stream (a real rover's log) a frozen encoder cannot be told from a
    commanded stop: the result says the check did not run, instead of skipping it unseen."""
    assert fusion.run(block_log, SENSORS).encoder_check == "checked"
    assert fusion.run(block_log, SENSORS, skip_frozen_encoders=False).encoder_check == "off"
    assert fusion.run(block_log, ("imu", "inclinometer")).encoder_check == "off"
    without = SensorLog(
        {n: {"t": block_log[n].t, **{f: block_log[n][f] for f in block_log[n]}} for n in block_log.streams
         if n != "commands"},
        block_log.meta,
    )  # fmt: skip
    res = fusion.run(without, SENSORS)
    assert res.encoder_check == "not checked: the log has no 'commands' stream"
    assert len(res.odometry_frozen) == 0
    odo = odometry.run(block_log, "3d")
    assert fusion.run(None, ("odometry",), odometry=odo).encoder_check.startswith(
        "not checked: the log has no 'encoders'"
    )


def test_all_wheels_slipping_is_unseen_without_vme_and_flagged_and_corrected_with_it():
    """A slippery 14° ramp (μ 0.25) where the rover stalls with all six wheels spinning: odometry
    and odometry + IMU overestimate the distance by metres and their innovations stay as they were;
    with VME the fused error stays at millimetres, and the odometry's innovations show the slip
    (its NIS rises many times over against the VME-corrected state)."""
    from solero.experiments import fusion as ef

    log = ef._stereo_log(ef._slippery_ramp(friction=0.25), [(1.8, 0.0)], 0, timeout=30.0, stall_s=None)
    r = ef._three_ways(log)
    truth = log.truth
    slipping = np.all(np.abs(log.wheels.slip) > 0.1, axis=1)
    start = float(log.wheels.t[slipping].min())
    e_odo = _final_error(r["odometry"], truth)
    e_imu = _final_error(r["odometry_imu"].trajectory, truth)
    e_vme = _final_error(r["all"].trajectory, truth)

    def rise(res) -> float:
        d = res.sensor("odometry")
        return float(np.median(d["nis"][d["t"] > start + 1.0]) / np.median(d["nis"][d["t"] < start - 1.0]))

    rise_imu, rise_vme = rise(r["odometry_imu"]), rise(r["all"])
    print(
        f"\nall wheels slipping from {start:.1f} s ({100 * slipping.mean():.0f}% of the run): final error odometry "
        f"{e_odo * 1e3:.0f} mm, + IMU {e_imu * 1e3:.0f} mm (odometry NIS x{rise_imu:.1f}), + VME {e_vme * 1e3:.1f} mm "
        f"(odometry NIS x{rise_vme:.0f})"
    )
    assert slipping.mean() > 0.2
    assert e_odo > 1.0 and e_imu > 0.5 * e_odo, "odometry + IMU cannot see it"
    assert rise_imu < 2.0
    # VME corrects it: from metres to millimetres. During the stall the fused error is a random walk of
    # the 2 Hz VME steps (measured: 1-14 mm over the run), so its final value depends on the stall's
    # length: 3.8 / 8.7 mm (seeds 0 / 1) at the old 2 ms physics step (path 0.99 m), 13.3-13.8 mm at 5 ms
    # (path 0.86 m, a longer stall). The bound is 1 % of odometry's error and 2.5 % of the path.
    assert e_vme < 0.01 * e_odo and e_vme < 0.025 * truth.path_length, "VME corrects it"
    assert rise_vme > 5.0, "with VME the odometry's innovations flag the slip"
