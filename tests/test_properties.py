"""Property-based robustness of the public API: whatever arrays, shapes and values it is given, a
call either returns finite output or raises InputError/TypeError with a message; it never panics,
crashes or returns NaN silently."""

from __future__ import annotations

import functools

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from solero import FileFormatError, InputError, SensorLog, Trajectory, _core
from solero import evaluate as ev
from solero.errors import NumericalError

SETTINGS = settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])

floats = st.floats(allow_nan=True, allow_infinity=True, width=64)
arrays = hnp.arrays(
    dtype=st.sampled_from([np.float64, np.float32, np.int64, np.bool_]),
    shape=hnp.array_shapes(min_dims=0, max_dims=3, min_side=0, max_side=9),
    elements=None,
)


def finite_or_refused(call):
    """Run ``call``; it must return finite numbers or raise a clear InputError/TypeError (or say
    that the filter's arithmetic broke down, NumericalError)."""
    try:
        out = call()
    except (InputError, TypeError, NumericalError) as exc:
        assert str(exc), "errors carry a message"
        return None
    values = out.values() if isinstance(out, dict) else (out if isinstance(out, tuple) else (out,))
    for v in values:
        if isinstance(v, np.ndarray) and v.dtype.kind == "f":
            assert np.all(np.isfinite(v)), "no NaN comes out silently"
        elif isinstance(v, float):
            assert np.isfinite(v)
    return out


@SETTINGS
@given(arrays)
def test_rotation_conversions_never_panic(a):
    for f in (
        _core.quat_to_rotation_matrix,
        _core.euler_zyx_from_quat,
        _core.quat_from_euler_zyx,
        _core.rotation_matrix_to_quat,
    ):
        finite_or_refused(lambda f=f: f(a))


@SETTINGS
@given(arrays, arrays)
def test_evaluation_kernels_never_panic(a, b):
    finite_or_refused(lambda: _core.ape(a, b))
    finite_or_refused(lambda: _core.umeyama(a, b))
    finite_or_refused(lambda: _core.associate(a, b, 0.01))
    finite_or_refused(lambda: _core.interpolate_poses(a, b, a))


@st.composite
def trajectories(draw, n_min=2, n_max=40):
    n = draw(st.integers(n_min, n_max))
    steps = draw(hnp.arrays(np.float64, n, elements=st.floats(1e-3, 1.0)))
    t = np.cumsum(steps)
    pos = draw(hnp.arrays(np.float64, (n, 3), elements=st.floats(-100, 100)))
    q = draw(hnp.arrays(np.float64, (n, 4), elements=st.floats(-1, 1)))
    q[np.linalg.norm(q, axis=1) < 1e-3] = [1, 0, 0, 0]
    return Trajectory(t, np.hstack([pos, q]))


@SETTINGS
@given(trajectories(), trajectories())
def test_metrics_on_any_valid_trajectories(a, b):
    finite_or_refused(lambda: ev.ate(a, b, max_dt=1e9).summary())
    finite_or_refused(lambda: ev.rpe(a, b, max_dt=1e9).summary())
    shifted = Trajectory(a.t, a.poses)
    g = finite_or_refused(lambda: {k: v for k, v in ev.goal_error(shifted, a).items() if isinstance(v, float)})
    if g is not None:
        assert g["path_length"] > 0


@SETTINGS
@given(st.lists(floats, max_size=12), hnp.arrays(np.float64, hnp.array_shapes(max_dims=2, max_side=8), elements=floats))
def test_trajectory_construction_validates(t, poses):
    try:
        tr = Trajectory(t, poses)
    except InputError as exc:
        assert str(exc)
        return
    assert np.all(np.isfinite(tr.poses)) and np.all(np.diff(tr.t) > 0)
    assert np.allclose(np.linalg.norm(tr.quaternions, axis=1), 1.0)


@SETTINGS
@given(st.binary(max_size=4096))
def test_loading_garbage_raises_a_clear_error(tmp_path_factory, data):
    path = tmp_path_factory.mktemp("garbage") / "log.npz"
    path.write_bytes(data)
    with pytest.raises(FileFormatError, match=r"log\.npz"):
        SensorLog.load(path)


@SETTINGS
@given(hnp.arrays(np.float64, st.integers(0, 6), elements=floats), st.integers(1, 5))
def test_sensor_streams_validate(t, k):
    try:
        log = SensorLog({"gps": {"t": t, "fix": np.zeros((len(t), k))}})
    except InputError as exc:
        assert str(exc)
        return
    assert np.all(np.isfinite(log.gps.t)) and np.all(np.diff(log.gps.t) > 0)


# --- the estimators of Sects. 4-5: any input gives finite output or a clear refusal ---------------

small_floats = st.floats(min_value=-1e3, max_value=1e3, allow_nan=False, width=64)


@SETTINGS
@given(arrays, arrays, floats)
def test_the_rover_filter_never_panics(a, b, t):
    from solero import fusion

    x0, P0 = fusion.initial_state()
    f = fusion.RoverFilter(0.0, x0, P0)
    finite_or_refused(lambda: f.update_imu(t, a, b))
    finite_or_refused(lambda: f.update_inclinometer(t, t, t))
    finite_or_refused(lambda: f.update_odometry(t, a, t))
    finite_or_refused(lambda: f.update_position(t, a, b))
    finite_or_refused(lambda: f.update_vme(0.0, t, a, a, b))
    finite_or_refused(lambda: f.update(f.t, a, a, b, b))
    assert np.all(np.isfinite(f.x)), "a refused measurement leaves the state finite"
    finite_or_refused(lambda: fusion.FilterParams(rate_tau_s=t))


@SETTINGS
@given(
    st.lists(st.tuples(small_floats, small_floats, small_floats), min_size=0, max_size=40),
    st.integers(min_value=0, max_value=40),
)
def test_the_batch_filter_takes_any_event_order(rows, k):
    """Timestamps in any order, duplicates included: the batch run sorts them (stable) and either
    fuses them or refuses with a message; never a panic or a NaN."""
    from solero import fusion

    t = np.array([r[0] for r in rows], dtype=float)
    gyro = np.array([[r[1] * 1e-3, 0.0, r[2] * 1e-3] for r in rows], dtype=float).reshape(-1, 3)
    accel = np.tile([0.0, 0.0, 9.81], (len(rows), 1))
    x0, P0 = fusion.initial_state()
    f = fusion.RoverFilter(-1e3 - 1.0, x0, P0)
    e = np.zeros(0)
    images = t[: k % (len(t) + 1)]
    empty = (e, e, np.zeros((0, 6)), np.zeros((0, 36)), e, np.zeros((0, 3)), np.zeros((0, 9)))
    out = finite_or_refused(
        lambda: _core.fusion_run(f, t, gyro, accel, e, np.zeros((0, 2)), e, np.zeros((0, 4)), images, *empty)
    )
    if out is not None:
        assert np.all(np.isfinite(out["x"]))


@SETTINGS
@given(arrays, arrays)
def test_motion_estimation_never_panics(a, b):
    from solero import vision

    cam = vision.StereoCamera(fx=500.0, fy=500.0, cx=320.0, cy=240.0, baseline_m=0.1, width=640, height=480)
    try:
        est = vision.estimate_motion(a, b, cam)
    except (InputError, TypeError) as exc:
        assert str(exc)
        return
    if est.ok:
        assert np.all(np.isfinite(est.translation)) and np.all(np.isfinite(est.covariance))
    else:
        assert est.reason, "an estimate without a motion says why"


@SETTINGS
@given(
    st.lists(
        st.one_of(st.floats(min_value=-3.0, max_value=3.0, width=64), st.sampled_from([np.nan, np.inf, -np.inf])),
        min_size=14,
        max_size=14,
    ),
    st.lists(st.booleans(), min_size=6, max_size=6),
)
def test_the_torque_optimiser_never_panics(v, contact):
    from solero import traction
    from solero.sim import load_geometry, part_masses

    geometry = load_geometry()
    try:
        state = traction.TractionState(
            bogie=v[0:2],
            fork=v[2],
            steering=v[3:5],
            roll=v[5],
            pitch=v[6],
            contact_angle=v[7:13],
            in_contact=np.array(contact),
            fork_spring_torque_nm=v[13],
        )
    except (InputError, TypeError) as exc:
        assert str(exc)
        return
    try:
        res = traction.optimise_torques(geometry, state, masses=part_masses())
    except (InputError, TypeError) as exc:
        assert str(exc)
        return
    assert np.all(np.isfinite(res.torques)), "a fallback has zero torques, never NaN"
    if not res.ok:
        assert res.reason


@SETTINGS
@given(
    arrays,
    st.integers(min_value=0, max_value=12),
    st.sampled_from(["3d", "standard", "bogus"]),
    hnp.arrays(np.float64, st.integers(0, 12), elements=floats),
)
def test_odometry_never_panics(a, n, method, t):
    """The batch odometry on any readings: random shapes, NaN and infinities, timestamps in any
    order; the Sect. 3 estimator's output is finite or the input is refused by name."""
    g = _rover_geometry()
    rng = np.random.default_rng(n)
    wheels = rng.normal(0.0, 1.0, (n, 6)).cumsum(axis=0)
    rows2, col = rng.normal(0.0, 0.1, (n, 2)), rng.normal(0.0, 0.1, n)
    finite_or_refused(lambda: _core.odometry_run(g, method, t, wheels, rows2, col, rows2, col, col))
    finite_or_refused(lambda: _core.odometry_run(g, method, np.arange(n) * 0.02, a, rows2, col, rows2, col, col))
    finite_or_refused(lambda: _core.odometry_run(g, method, np.arange(n) * 0.02, wheels, a, col, rows2, a, col))


@functools.lru_cache(maxsize=1)
def _rover_geometry():
    from solero.sim import load_geometry

    return load_geometry()


@SETTINGS
@given(hnp.arrays(np.float64, st.tuples(st.integers(2, 30), st.just(6)), elements=floats), floats)
def test_frozen_encoders_never_panics(wheel_angle, speed):
    from solero import odometry

    n = len(wheel_angle)
    try:
        log = SensorLog(
            {
                "encoders": {"t": np.arange(1, n + 1) * 0.02, "wheel_angle": wheel_angle},
                "commands": {"t": np.arange(1, n + 1) * 0.02, "speed": np.full(n, speed), "curvature": np.zeros(n)},
            }
        )
    except InputError as exc:
        assert str(exc)
        return
    out = odometry.frozen_encoders(log)
    assert out.dtype == bool and out.shape == (n,)
