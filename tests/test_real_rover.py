"""The filter on real rovers' IMUs (issue #15): the ESA Katwijk HDPR rover's IMU with its RTK fixes,
EuRoC's still start, and the noise-free turns that showed a turn taken for gyro bias.

Katwijk runs as a new user would run it: the recording as a ROS 1 bag (``tests/katwijk_bag.py``, the
data read in place) -> ``solero.io.read_rosbag`` -> the IMU's axes and the clocks' offset worked out
from the data -> ``solero.fusion.run(log, ("imu", "gnss"))`` with the IMU noise measured at rest and
every other parameter at its default.
"""

from __future__ import annotations

import numpy as np
import pytest
from katwijk_bag import FIX_TOPIC, IMU_TOPIC, write_katwijk_bag

import solero.io
from solero import InputError, _core
from solero import fusion as F
from solero.errors import NumericalError

# --- noise-free synthetic turns --------------------------------------------------------------


def test_a_perfect_gyro_turn_is_a_turn_not_a_bias():
    """A perfect IMU turning at 0.1 rad/s for 10 s (the issue's case: FilterParams(gyro_sigma=0.01,
    accel_sigma=0.1)): yaw within 0.1 deg of 1 rad, the z-gyro bias within 1e-4 rad/s of zero (the
    paper's rate state, reverting to zero within 0.5 s, ended at 0.9955 rad with 4.4e-4 rad/s)."""
    params = F.FilterParams(gyro_sigma=0.01, accel_sigma=0.1)
    f = F.RoverFilter(0.0, *F.initial_state(params=params), params)
    for k in range(1, 1001):
        f.update_imu(k * 0.01, np.array([0.0, 0.0, 0.1]), np.array([0.0, 0.0, 9.81]))
    err = np.degrees(f.x[F.STATE["att"]][2] - 1.0)
    bias = f.x[F.STATE["bg"]]
    print(f"\n10 s turn: yaw error {err:.2e} deg, gyro bias {bias}")
    assert abs(err) < 0.1
    assert np.all(np.abs(bias) < 1e-4)
    # the paper's model, kept selectable, shows the fault the issue measured
    paper = F.FilterParams(gyro_sigma=0.01, accel_sigma=0.1, gyro_input=False)
    f = F.RoverFilter(0.0, *F.initial_state(params=paper), paper)
    for k in range(1, 1001):
        f.update_imu(k * 0.01, np.array([0.0, 0.0, 0.1]), np.array([0.0, 0.0, 9.81]))
    assert abs(np.degrees(f.x[8] - 1.0)) > 0.1 and f.x[17] > 1e-4


def test_a_circle_with_position_fixes_keeps_its_heading():
    """0.2 m/s on a circle at 0.05 rad/s, a perfect IMU and exact 1 Hz position fixes for 60 s: the
    yaw within 0.5 deg of the truth throughout, the bias within 1e-4 rad/s (the paper's model lagged
    by 4 deg with a bias growing to 1.1e-3 rad/s)."""
    v, w = 0.2, 0.05
    params = F.FilterParams(gyro_sigma=0.01, accel_sigma=0.1)
    f = F.RoverFilter(0.0, *F.initial_state(velocity=[v, 0.0, 0.0], params=params), params)
    worst = 0.0
    for k in range(1, 6001):
        t = k * 0.01
        f.update_imu(t, np.array([0.0, 0.0, w]), np.array([0.0, v * w, 9.81]))
        psi = w * t
        worst = max(worst, abs(np.degrees(np.angle(np.exp(1j * (f.x[8] - psi))))))
        if k % 100 == 0:
            p = np.array([v / w * np.sin(psi), v / w * (1 - np.cos(psi)), 0.0])
            f.update_position(t, p, np.eye(3) * 1e-4)
    print(f"\ncircle: worst yaw error {worst:.2e} deg, gyro bias {f.x[F.STATE['bg']]}")
    assert worst < 0.5
    assert np.all(np.abs(f.x[F.STATE["bg"]]) < 1e-4)


def _circle_outage(params, v=0.18, w=0.05, fixes_until=20.0, outage=30.0, seed=0):
    """A rover on a circle (``v`` m/s, ``w`` rad/s) with an IMU with white noise, 1 Hz fixes (1 cm)
    until ``fixes_until`` and none for ``outage`` s: the speed and the horizontal error at its end."""
    rng = np.random.default_rng(seed)
    f = F.RoverFilter(0.0, *F.initial_state(velocity=[v, 0.0, 0.0], params=params), params)
    for k in range(1, round((fixes_until + outage) * 100) + 1):
        t = k * 0.01
        gyro = np.array([0.0, 0.0, w]) + rng.normal(0.0, 1e-3, 3)
        accel = np.array([0.0, v * w, 9.81]) + rng.normal(0.0, 0.02, 3)
        f.update_imu(t, gyro, accel)
        psi = w * t
        p = np.array([v / w * np.sin(psi), v / w * (1 - np.cos(psi)), 0.0])
        if k % 100 == 0 and t <= fixes_until:
            f.update_position(t, p + rng.normal(0.0, 0.01, 3), np.eye(3) * 1e-4)
    speed = float(np.linalg.norm(f.x[F.STATE["v"]][:2]))
    return speed, float(np.hypot(*(f.x[F.STATE["p"]][:2] - p[:2])))


def test_a_turn_without_fixes_keeps_its_speed():
    """A 30 s outage in a steady turn (0.18 m/s at 0.05 rad/s, Katwijk's): the velocity turns with
    the heading (``velocity_turns_with_heading``, the default), so the speed holds within 10 % and
    the position within 0.6 m (noise seeds 0-5: 0.165-0.180 m/s, 0.07-0.42 m). With the paper's
    random-walk velocity only the non-holonomic updates turn it, and they draw the speed down to
    0.07 m/s (2.1-2.3 m off): the cause of Katwijk's short outage ends."""
    base = F.FilterParams(gyro_sigma=1e-3, accel_sigma=0.02).to_dict()
    speed, err = _circle_outage(F.FilterParams(**base))
    off_speed, off_err = _circle_outage(F.FilterParams(**{**base, "velocity_turns_with_heading": False}))
    print(f"\n30 s outage in a turn: speed {speed:.4f} m/s, error {err:.3f} m; "
          f"with the random-walk velocity {off_speed:.4f} m/s, {off_err:.3f} m")  # fmt: skip
    assert abs(speed - 0.18) < 0.1 * 0.18
    assert err < 0.6
    assert off_speed < 0.6 * 0.18 and off_err > 3 * err


def _stop_in_outage(params, v=0.18, fixes_until=20.0, stop_at=48.0, end=52.0, seed=0):
    """A rover driving straight at ``v`` m/s (its IMU shaken by the drive: gyro 5e-3 rad/s and
    accelerometer 0.1 m/s² per sample, against 1e-3 and 0.02 at rest), 1 Hz fixes until
    ``fixes_until``, stopping within 1 s at ``stop_at`` and standing until ``end``: the error of the
    position at ``end`` (m) and whether the still detector saw the stop."""
    rng = np.random.default_rng(seed)
    f = F.RoverFilter(0.0, *F.initial_state(velocity=[v, 0.0, 0.0], params=params), params)
    still = False
    for k in range(1, round(end * 100) + 1):
        t = k * 0.01
        decel = v if stop_at <= t < stop_at + 1.0 else 0.0
        moving = t < stop_at + 1.0
        gyro = rng.normal(0.0, 5e-3 if moving else 1e-3, 3)
        accel = np.array([-decel, 0.0, 9.81]) + rng.normal(0.0, 0.1 if moving else 0.02, 3)
        still |= bool(f.update_imu(t, gyro, accel)["still"])
        braking = min(max(t - stop_at, 0.0), 1.0)  # s into the 1 s stop
        x = v * min(t, stop_at) + v * braking - 0.5 * v * braking**2
        if k % 100 == 0 and t <= fixes_until:
            f.update_position(t, np.array([x, 0.0, 0.0]) + rng.normal(0.0, 0.01, 3), np.eye(3) * 1e-4)
    return float(np.hypot(f.x[F.STATE["p"]][0] - x, f.x[F.STATE["p"]][1])), still


def test_a_stop_in_an_outage_does_not_move_the_track_back():
    """A stop 28 s into a 32 s outage: the first zero-velocity update finds the speed gone. With the
    velocity opened at the stop by the speed squared (``stop_opens_velocity``, the default) that is
    news of the stop: over noise seeds 0-4 the error after the stop stays within 0.35 m of the error
    just before it (measured: -0.2 to +0.27 m). Without it the update explained the lost speed as
    an error grown since the last fix and moved the position back along the track by about the speed
    times half the outage: the error grew by 0.5-2.5 m in three of the five (Katwijk, a stop in the
    50-80 s outage: 2.9 m; the 10 s and 30 s outages 0.58 and 0.45 of constant velocity's error
    without it, 0.49 and 0.37 with it). The speed's random walk matches the drive's (1e-4 m²/s³)."""
    base = F.FilterParams(gyro_sigma=1e-3, accel_sigma=0.02, velocity_noise=1e-4).to_dict()
    rows = []
    for seed in range(5):
        before, _ = _stop_in_outage(F.FilterParams(**base), end=47.9, seed=seed)
        after, still = _stop_in_outage(F.FilterParams(**base), seed=seed)
        off, _ = _stop_in_outage(F.FilterParams(**{**base, "stop_opens_velocity": False}), seed=seed)
        rows.append((before, after, off, still))
    r = np.array(rows)
    print(
        f"\nstop in an outage, error before / after / after without opening the velocity (m): {np.round(r[:, :3], 2).tolist()}"
    )
    assert np.all(r[:, 3])
    assert np.all(np.abs(r[:, 1] - r[:, 0]) < 0.35)
    assert np.sum(r[:, 2] - r[:, 0] > 0.5) >= 2


def test_a_smooth_drive_taken_for_rest_is_not_stopped_where_the_fixes_know_the_speed():
    """The IMU alone cannot tell a smooth drive from rest: 5 s without vibration at 0.18 m/s, with
    1 Hz fixes. The detector says still, but the zero-velocity updates fail their gate against the
    speed the fixes know, and the speed holds. The stop's opening of the velocity
    (``stop_opens_velocity``) is tried first on a copy: opened, the update would pass any gate (an
    independent review measured the speed falling to 0.005-0.03 m/s and the position 0.31 m behind)."""
    v = 0.18
    params = F.FilterParams(gyro_sigma=1e-3, accel_sigma=0.02, velocity_noise=1e-4)
    f = F.RoverFilter(0.0, *F.initial_state(velocity=[v, 0.0, 0.0], params=params), params)
    rng = np.random.default_rng(0)
    accepted = rejected = 0
    speeds, errors = [], []
    for k in range(1, 4001):
        t = k * 0.01
        shaken = not 25.0 <= t < 30.0
        gyro = rng.normal(0.0, 5e-3 if shaken else 1e-3, 3)
        accel = np.array([0.0, 0.0, 9.81]) + rng.normal(0.0, 0.1 if shaken else 0.02, 3)
        zv = f.update_imu(t, gyro, accel)["constraints"].get("zero_velocity")
        if zv is not None:
            accepted += bool(zv["accepted"])
            rejected += not zv["accepted"]
        if k % 100 == 0:
            f.update_position(t, np.array([v * t, 0.0, 0.0]) + rng.normal(0.0, 0.01, 3), np.eye(3) * 1e-4)
        if 25.5 <= t < 32.0:
            speeds.append(float(f.x[F.STATE["v"]][0]))
            errors.append(abs(float(f.x[F.STATE["p"]][0]) - v * t))
    print(f"\nsmooth drive: zero-velocity updates {accepted} accepted, {rejected} rejected; speed "
          f"{min(speeds):.3f}-{max(speeds):.3f} m/s, error up to {max(errors):.3f} m")  # fmt: skip
    assert rejected > 0 and accepted == 0
    assert 0.15 < min(speeds) and max(speeds) < 0.21
    assert max(errors) < 0.05


# --- EuRoC V1_01: the automatic static alignment on a still start ------------------------------

#: EuRoC's IMU has x up; the filter's Euler angles want z up (as in test_fusion_rover.py).
EUROC_BODY_FROM_IMU = np.array([[0.0, 0.0, -1.0], [0.0, 1.0, 0.0], [1.0, 0.0, 0.0]])


def test_euroc_still_start_gives_the_datasets_gyro_biases(shared_data):
    """The MAV stands on the ground for its first seconds: the static alignment finds that still
    prefix by itself and its gyro mean agrees with vicon2gt's recomputed biases (the dataset's own
    estimate, from the whole flight) to within 2e-3 rad/s per axis (the biases' own spread over the
    prefix is 1e-3). The detector judges stillness against the IMU's noise at rest, measured over the
    4.5 s the ground truth shows it on the ground (propellers spinning up: 0.01-0.1 rad/s)."""
    d = shared_data / "euroc_v1_01_easy"
    if not (d / "groundtruth" / "V1_01_easy.csv").is_file():
        pytest.skip(f"{d} has no groundtruth/V1_01_easy.csv")
    imu = np.loadtxt(d / "mav0" / "imu0" / "data.csv", delimiter=",", comments="#")
    gt = np.loadtxt(d / "groundtruth" / "V1_01_easy.csv", delimiter=",", comments="#")
    t = (imu[:, 0] - imu[0, 0]) * 1e-9
    gyro, accel = imu[:, 1:4] @ EUROC_BODY_FROM_IMU.T, imu[:, 4:7] @ EUROC_BODY_FROM_IMU.T
    head = t < 4.5
    params = F.FilterParams(
        gyro_sigma=float(np.sqrt(np.mean(gyro[head].var(axis=0)))),
        accel_sigma=float(np.sqrt(np.mean(accel[head].var(axis=0)))),
    )
    al = F.static_alignment(t, gyro, accel, params)
    assert al is not None, "EuRoC V1_01 starts at rest"
    t_gt = (gt[:, 0] - imu[0, 0]) * 1e-9
    in_prefix = (t_gt >= al["t_start"]) & (t_gt <= al["t_end"])
    bg_gt = (gt[in_prefix, 11:14] @ EUROC_BODY_FROM_IMU.T).mean(axis=0)
    diff = np.asarray(al["gyro_bias"]) - bg_gt
    print(
        f"\nEuRoC still prefix {al['t_start']:.2f}-{al['t_end']:.2f} s ({al['samples']} samples): gyro bias "
        f"{np.round(al['gyro_bias'], 4)} against vicon2gt's {np.round(bg_gt, 4)} rad/s, difference {np.round(diff, 5)}; "
        f"roll {np.degrees(al['roll']):.2f}, pitch {np.degrees(al['pitch']):.2f} deg"
    )
    assert al["t_end"] - al["t_start"] > 0.5
    assert np.all(np.abs(diff) < 2e-3)


# --- Katwijk: IMU + RTK fixes, the real planetary-analogue rover -------------------------------


@pytest.fixture(scope="module")
def katwijk(shared_data, tmp_path_factory):
    """The recording through a bag, its axes and its clocks worked out from the data."""
    folder = shared_data / "katwijk_hdpr"
    if not folder.is_dir():
        pytest.skip(f"{folder} is absent: the Katwijk recording is needed for the real-rover tests")
    bag = write_katwijk_bag(folder, tmp_path_factory.mktemp("katwijk") / "katwijk.bag")
    log = solero.io.read_rosbag(bag, {"imu": IMU_TOPIC, "gnss": FIX_TOPIC})
    imu = log.imu
    # the noise at rest: the rover stands still for its first 19 s (the fixes do not move)
    rest = imu.t < imu.t[0] + 10.0
    sigma_g = float(np.sqrt(np.mean(imu.gyro[rest].var(axis=0))))
    sigma_a = float(np.sqrt(np.mean(imu.accel[rest].var(axis=0))))
    # the axes: z is up (the specific force at rest reads +9.8 on z); the yaw rate's sign follows
    # the course over ground (below, the clock fit's RMS); and x points backwards: when the rover
    # first starts to drive, its forward acceleration shows as a drop of the x specific force
    start = imu.t[np.argmax(np.abs(imu.gyro[:, 2] - imu.gyro[rest, 2].mean()) > 0.01)]
    drive = (imu.t > start - 0.5) & (imu.t < start + 1.5)
    before = (imu.t > start - 5.0) & (imu.t < start - 1.0)
    fx_change = float(imu.accel[drive, 0].mean() - imu.accel[before, 0].mean())
    t_fix, p_fix, _ = solero.io.gnss_fixes(log)
    offset, rms = F.clock_offset(imu.t, imu.gyro, t_fix, p_fix, accel=imu.accel)
    body_from_imu = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0]  # 180 deg about z: x forwards, y left
    log = solero.SensorLog(
        {name: log[name] for name in log.streams},
        {**log.meta, "body_from_imu": body_from_imu},
    ).shift_clock("gnss", -offset)
    return {
        "log": log,
        "params": F.params_for(log, gyro_sigma=sigma_g, accel_sigma=sigma_a),
        "sigma": (sigma_g, sigma_a),
        "fx_change": fx_change,
        "offset": (offset, rms),
    }


def _course_errors(traj, t_fix, p_fix, use):
    """Yaw minus the course over ground of each chord between consecutive fixes driven faster than
    5 cm/s (the mean yaw over the chord against the chord's direction), deg."""
    yaw = _core.euler_zyx_from_quat(traj.quaternions)[:, 2]
    out = []
    for k in range(len(t_fix) - 1):
        if not (use[k] and use[k + 1]):
            continue
        d = p_fix[k + 1, :2] - p_fix[k, :2]
        if np.hypot(*d) / (t_fix[k + 1] - t_fix[k]) < 0.05:
            continue
        m = (traj.t >= t_fix[k]) & (traj.t <= t_fix[k + 1])
        mean = np.angle(np.mean(np.exp(1j * yaw[m])))
        out.append(np.degrees(np.angle(np.exp(1j * (np.arctan2(d[1], d[0]) - mean)))))
    return np.asarray(out)


def test_katwijk_axes_and_clocks_come_from_the_data(katwijk):
    """What a user works out before fusing (SOURCE.txt warns the labels are wrong): the IMU's x
    specific force drops by 0.1-0.2 m/s² as the rover starts forwards (x points backwards), and the
    gyro-integrated heading follows the GNSS course best with the fixes' clock 2.8-2.9 s ahead."""
    offset, rms = katwijk["offset"]
    print(f"\nKatwijk: x specific force at the start {katwijk['fx_change']:+.3f} m/s²; clock offset {offset:.3f} s "
          f"(heading against the course {np.degrees(rms):.2f} deg RMS)")  # fmt: skip
    assert katwijk["fx_change"] < -0.05
    assert 2.7 < offset < 3.0 and np.degrees(rms) < 4.0


def test_katwijk_heading_and_gyro_bias_hold_with_rtk_fixes(katwijk):
    """The issue's Must, on the default run (IMU + RTK fixes, the IMU noise at rest, every other
    parameter at its default): the z-gyro bias estimate within 5e-3 rad/s (it ran to -0.058), the
    yaw within 3 deg RMS of the GNSS course while the rover moves faster than 5 cm/s (it was 100 deg
    from the gyro-integrated heading). The course's own noise, measured as the scatter of the
    difference between consecutive chords' course-minus-yaw, is reported beside it."""
    log = katwijk["log"]
    res = F.run(log, ("imu", "gnss"), params=katwijk["params"])
    t_fix, p_fix, _ = solero.io.gnss_fixes(log)
    err = _course_errors(res.trajectory, t_fix, p_fix, np.ones(len(t_fix), bool))
    floor = float(np.std(np.diff(err)) / np.sqrt(2))
    bz = res.states[:, F.STATE["bg"]][:, 2]
    print(
        f"\nKatwijk default run: start heading from the course ({res.start['heading']}, sigma "
        f"{np.degrees(res.start['yaw_sigma']):.2f} deg); yaw - course {np.sqrt(np.mean(err**2)):.2f} deg RMS over "
        f"{len(err)} chords (mean {err.mean():+.2f}; the course's own noise {floor:.2f} deg); z-gyro bias "
        f"{bz.min():.2e} .. {bz.max():.2e} rad/s; still intervals {np.round(res.still, 1).tolist()}"
    )
    assert res.start["heading"] == "course" and res.start["alignment"] is not None
    assert np.all(np.abs(bz) <= 5e-3)
    assert np.sqrt(np.mean(err**2)) < 3.0
    # the still start is found and the gyro bias taken from it
    assert res.still[0, 0] < 1.0 and res.still[0, 1] > 15.0


def _outages(katwijk, length, every):
    """Fixes withheld for ``length`` s in windows every ``every`` s, at every phase in 5 s steps
    (so that each stretch of the drive is inside some window): per window, the horizontal error at
    the first fix after it (the filter's estimate just before that fix), the error of extrapolating
    the last two fixes before the window at constant velocity, and whether the error is inside the
    filter's 3-sigma ellipse."""
    log, params = katwijk["log"], katwijk["params"]
    t_fix, p_fix, c_fix = solero.io.gnss_fixes(log)
    rows = []
    for s0 in np.arange(25.0, 25.0 + every, 5.0):
        use = np.ones(len(t_fix), bool)
        windows = []
        a = float(s0)
        while a + length + 6.0 < t_fix[-1]:
            use[(t_fix > a) & (t_fix < a + length)] = False
            windows.append((a, a + length))
            a += every
        res = F.run(log, ("imu", "position"), params=params, fixes=(t_fix[use], p_fix[use], c_fix[use]))
        tr = res.trajectory
        for a, b in windows:
            j = int(np.flatnonzero(t_fix >= b)[0])
            i = int(np.flatnonzero(tr.t < t_fix[j])[-1])
            e = tr.positions[i, :2] - p_fix[j, :2]
            inside = float(e @ np.linalg.solve(res.pose_cov[i, :2, :2], e)) <= 9.0
            k2 = int(np.flatnonzero(t_fix <= a)[-1])
            v = (p_fix[k2] - p_fix[k2 - 1]) / (t_fix[k2] - t_fix[k2 - 1])
            cv = p_fix[k2] + v * (t_fix[j] - t_fix[k2])
            rows.append((np.hypot(*e), np.hypot(*(cv - p_fix[j])[:2]), inside))
    return np.array(rows)


@pytest.mark.parametrize("length, every", [(10.0, 25.0), (30.0, 50.0)])
def test_katwijk_imu_bridges_fix_outages_better_than_extrapolation(katwijk, length, every):
    """Fixes withheld for 10 s and 30 s (48-52 windows each, fixes resuming after each): the mean
    horizontal error at the outages' ends below constant-velocity extrapolation's (the issue measured
    37.7 against 2.2 m for 30 s), and inside the filter's 3-sigma ellipse in at least 90 % of them."""
    rows = _outages(katwijk, length, every)
    fused, cv, inside = rows[:, 0], rows[:, 1], rows[:, 2]
    print(
        f"\nKatwijk {length:.0f} s outages x{len(rows)}: fused {fused.mean():.2f} m (median {np.median(fused):.2f}) "
        f"against constant velocity {cv.mean():.2f} m (median {np.median(cv):.2f}); ratio {fused.mean() / cv.mean():.2f}; "
        f"inside 3 sigma {inside.mean():.0%}"
    )
    assert len(rows) >= 4 * (every / 5.0)
    assert fused.mean() < cv.mean()
    assert inside.mean() >= 0.9
    if length == 30.0:
        # the Goal, met since the velocity turns with the heading and a stop opens it
        # (0.37; it was 0.69): at most half the extrapolation's error
        assert fused.mean() <= 0.5 * cv.mean()


def test_katwijk_default_run_never_diverges_silently(katwijk):
    """No silent divergence: on the default run no stretch of overconfidence (an NIS above its 99 %
    interval) lasts longer than 10 s (one window); the monitor does flag the few where the filter
    is overconfident (the starts from rest, where the speed's prior lags)."""
    res = F.run(katwijk["log"], ("imu", "gnss"), params=katwijk["params"])
    high, low = res.flagged(side="high"), res.flagged(side="low")
    fmt = lambda iv: [(s, round(a, 1), round(b - a, 1)) for s, a, b in iv]  # noqa: E731
    print(f"\nKatwijk monitor: overconfident {fmt(high)}; pessimistic {fmt(low)}")
    assert all(b - a <= 10.0 for _, a, b in high)


def test_katwijk_default_run_is_flagged_nowhere_for_long(katwijk):
    """Issue #15's Must: no flagged stretch longer than 10 s on either side. A pessimistic one of
    17 s (157-174 s, the fixes' NIS 5-10x below its expectation on a steady stretch) went when the
    speed's wander was learnt from the fixes (``velocity_noise_adapt_s``); with it off it is back."""
    res = F.run(katwijk["log"], ("imu", "gnss"), params=katwijk["params"])
    assert all(b - a <= 10.0 for _, a, b in res.flagged())
    fixed = F.FilterParams(**{**katwijk["params"].to_dict(), "velocity_noise_adapt_s": 0.0})
    off = F.run(katwijk["log"], ("imu", "gnss"), params=fixed)
    assert any(b - a > 10.0 for _, a, b in off.flagged(side="low"))


# --- the monitor, the start, the errors ------------------------------------------------------


def _still_then_drive(seconds_still=3.0, seconds_driving=20.0, seed=0):
    """A synthetic log: a rover at rest (gyro bias, a tilt), then starting forwards (0.2 m/s² for
    1 s) to drive straight at 0.2 m/s with vibration, with 1 Hz position fixes; its IMU at 100 Hz."""
    rng = np.random.default_rng(seed)
    dt = 0.01
    t = np.arange(0.0, seconds_still + seconds_driving, dt) + dt
    bias = np.array([2e-3, -1e-3, 1.5e-3])
    roll, pitch = 0.01, -0.02
    g_body = 9.81 * np.array([-np.sin(pitch), np.cos(pitch) * np.sin(roll), np.cos(pitch) * np.cos(roll)])
    s = t - seconds_still
    accel_x = np.where((s > 0) & (s <= 1.0), 0.2, 0.0)
    speed = np.clip(s, 0.0, 1.0) * 0.2
    x = np.where(s > 1.0, 0.1 + 0.2 * (s - 1.0), 0.1 * np.clip(s, 0.0, 1.0) ** 2)
    moving = s > 0
    gyro = bias + rng.normal(0, 2e-3, (len(t), 3)) + moving[:, None] * rng.normal(0, 5e-3, (len(t), 3))
    accel = g_body + np.column_stack([accel_x, 0 * t, 0 * t])
    accel = accel + rng.normal(0, 0.05, (len(t), 3)) + moving[:, None] * rng.normal(0, 0.2, (len(t), 3))
    assert np.all(speed >= 0)
    t_fix = np.arange(1.0, t[-1], 1.0)
    p_fix = np.column_stack([np.interp(t_fix, t, x), np.zeros((len(t_fix), 2))]) + rng.normal(0, 0.01, (len(t_fix), 3))
    log = solero.SensorLog({"imu": {"t": t, "gyro": gyro, "accel": accel}})
    return log, (t_fix, p_fix, np.tile(np.eye(3) * 1e-4, (len(t_fix), 1, 1))), bias


def test_a_still_start_gives_biases_tilt_and_heading_automatically():
    """From a stationary start the gyro biases (also as the Gauss-Markov means) and roll and pitch
    come from the data (the prefix ends where the start's acceleration moves the mean specific
    force), the heading from the first course over ground; static_init=False leaves the biases at
    their means (zero)."""
    log, fixes, bias = _still_then_drive()
    params = F.FilterParams(gyro_sigma=2e-3, accel_sigma=0.05)
    res = F.run(log, ("imu", "position"), params=params, fixes=fixes)
    al = res.start["alignment"]
    print(f"\nstill start: prefix to {al['t_end']:.2f} s, bias {np.round(al['gyro_bias'], 5)}; heading {res.start}")
    assert 2.5 < al["t_end"] <= 3.1
    assert np.all(np.abs(np.asarray(al["gyro_bias"]) - bias) < 5e-4)
    assert abs(al["roll"] - 0.01) < 3e-3 and abs(al["pitch"] + 0.02) < 3e-3
    # the first 1 s chord is 0.2 m long with 1 cm fixes: a course to 4 deg, as its sigma says
    assert res.start["heading"] == "course" and abs(res.start["yaw"]) < 3 * res.start["yaw_sigma"]
    assert res.still[0, 0] < 0.5 and 2.5 < res.still[0, 1] < 3.3, "the detector's still phase"
    off = F.run(log, ("imu", "position"), params=params, fixes=fixes, static_init=False)
    assert off.start["alignment"] is None and np.all(off.states[0, F.STATE["bg"]] == 0.0)


def test_measurements_before_the_start_are_skipped_and_counted():
    log, (t_fix, p_fix, c_fix), _ = _still_then_drive()
    early = (np.concatenate([[-1.0], t_fix]), np.vstack([p_fix[:1], p_fix]), np.vstack([c_fix[:1], c_fix]))
    params = F.FilterParams(gyro_sigma=2e-3, accel_sigma=0.05)
    # the filter started at the first IMU sample (the case: a fix from before it)
    t0 = float(log.imu.t[0])
    res = F.run(log, ("imu", "position"), params=params, fixes=early, t0=t0)
    assert res.skipped_before_t0 == 1
    with pytest.raises(InputError, match="before the filter's time"):
        F.run(log, ("imu", "position"), params=params, fixes=early, t0=t0, skip_before_t0=False)
    # by default the run starts at the earliest measurement and skips none
    assert F.run(log, ("imu", "position"), params=params, fixes=early).skipped_before_t0 == 0


def test_the_monitor_flags_a_fix_offset_and_nothing_else():
    """Fixes 0.3 m off for 10 s (a multipath jump): the position monitor flags that stretch (its NIS
    leaves the 99 % interval), and no other stretch of the run."""
    log, (t_fix, p_fix, c_fix), _ = _still_then_drive(seconds_driving=40.0)
    bad = p_fix.copy()
    jump = (t_fix > 20.0) & (t_fix < 30.0)
    bad[jump, 1] += 0.3
    params = F.FilterParams(gyro_sigma=2e-3, accel_sigma=0.05)
    clean = F.run(log, ("imu", "position"), params=params, fixes=(t_fix, p_fix, c_fix))
    res = F.run(log, ("imu", "position"), params=params, fixes=(t_fix, bad, c_fix))
    flagged = res.flagged("position")
    print(f"\nmonitor: clean run {clean.flagged('position')}; with the jump {flagged}")
    assert clean.flagged("position") == []
    assert flagged and all(a < 30.0 and b > 20.0 for _, a, b in flagged)
    table = res.monitor
    assert set(table) >= {"sensor", "t0", "t1", "statistic", "dof", "lower", "upper", "flagged"}


def test_initial_state_takes_velocity_and_biases():
    x0, P0 = F.initial_state(
        velocity=[0.1, 0.2, 0.0], gyro_bias=[1e-3, 0, 0], accel_bias=[0, 0.05, 0], gyro_bias_sigma=1e-4
    )
    assert np.allclose(x0[F.STATE["v"]], [0.1, 0.2, 0.0])
    assert x0[F.STATE["bg"]][0] == 1e-3 and x0[F.STATE["ba"]][1] == 0.05
    assert np.allclose(np.diag(P0)[F.STATE["bg"]], 1e-8)
    with pytest.raises(InputError, match="velocity"):
        F.initial_state(velocity=[0.0, 0.0])
    with pytest.raises(InputError, match="gyro_bias_sigma"):
        F.initial_state(gyro_bias_sigma=-1.0)


def test_the_imu_mounting_rotates_the_readings():
    """An IMU mounted upside down about x (body_from_imu 180 deg about x) reads gravity as -9.81 on
    its z: with the mounting in the parameters the filter sees a level rover at rest."""
    p = F.FilterParams(imu_qw=0.0, imu_qx=1.0, gyro_sigma=1e-3, accel_sigma=0.01)
    f = F.RoverFilter(0.0, *F.initial_state(params=p), p)
    for k in range(1, 201):
        f.update_imu(k * 0.01, np.zeros(3), np.array([0.0, 0.0, -9.81]))
    assert np.all(np.abs(f.x[F.STATE["att"]][:2]) < 1e-3)
    with pytest.raises(InputError, match="unit quaternion"):
        F.FilterParams(imu_qw=0.5)
    log = solero.SensorLog(
        {"imu": {"t": [0.0, 0.01], "gyro": np.zeros((2, 3)), "accel": np.zeros((2, 3))}},
        {"body_from_imu": [0.1, 0, 0.2, 0, 0, 0, 1]},
    )
    d = F.params_for(log).to_dict()
    assert (d["lever_arm_x"], d["lever_arm_z"], d["imu_qz"]) == (0.1, 0.2, 1.0)


def test_a_diverging_filter_raises_its_own_error():
    """A covariance the filter's own arithmetic breaks (a start so uncertain that the prediction
    overflows) is a NumericalError (a RuntimeError), not a complaint about the input."""
    x0, _ = F.initial_state()
    f = F.RoverFilter(0.0, x0, np.eye(30) * 1e300)
    with pytest.raises(NumericalError, match="diverged"):
        for k in range(1, 100):
            f.update_imu(k * 1.0, np.zeros(3), np.array([0.0, 0.0, 9.81]))
    assert issubclass(NumericalError, RuntimeError) and not issubclass(NumericalError, ValueError)
