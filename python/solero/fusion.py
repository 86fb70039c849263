"""Sensor fusion with an Extended Information Filter (the paper's Sect. 5), computed in the Rust core.

The filter's state (30 values, :data:`STATE`) is the paper's: position, velocity and attitude (Z-Y-X
Euler angles) of the rover centre O; body angular rates and world accelerations; gyro and
accelerometer biases; the z-gyro scale error; the odometry scale errors on body x and z; and a clone
of the pose at the previous camera image, so that a VME motion enters as the relative measurement it
is. Rates, accelerations, biases and scale errors are first-order Gauss-Markov processes (time
constant ``*_tau_s``, stationary standard deviation ``*_sigma`` in :class:`FilterParams`).

Sensors (each an additive information contribution):

- IMU: gyros ``w + b_g`` (z with its scale error ``(1 + s_gz) w_z``), accelerometers
  ``R^T (a + g e_z) + b_a``; white noise ``gyro_sigma``, ``accel_sigma`` per sample. Two updates, so
  that the accelerometers' gate (``gate_accel``: off by default; 16.27 is the 99.9% point of
  chi-square with 3 degrees of freedom) can drop outliers without losing the gyros.
- Inclinometer: roll and pitch, ``inclinometer_sigma``.
- 3D-Odometry: the body-frame velocity of O over one cycle, scaled by ``(1 + s_ox)``, ``(1 + s_oz)`` on
  x and z, and the yaw rate. Variance ``odometry_sigma² + odometry_accel_gain · |a|`` and
  ``odometry_yaw_sigma² + odometry_yaw_gain · |w|``: it grows with the acceleration and the angular
  rate the rover undergoes (the paper's choice, which avoids terrain classification).
- VME: ``body_prev_from_body_curr`` between two images (translation, rotation vector) with VME's
  covariance; a Mahalanobis gate (``gate_vme``, default the 99.9% point of chi-square with 6 degrees
  of freedom) rejects what is inconsistent with the other sensors.
- Position fixes, and any other sensor through the generic update (``z``, ``h(x)``, ``H``, ``R``).

Time policy: measurements must come in time order; one older than the filter's time is an
:class:`~solero.errors.InputError`, equal times share a prediction. :func:`run` merges the streams of
a log by time (stable; at equal times IMU, inclinometer, odometry, position, VME, image).

Defaults of :class:`FilterParams` (SI units), set for the simulated rover (``benches``/notes give
the runs): rates tau 0.5 s sigma 0.5 rad/s; accelerations 0.05 s, 5 m/s² (nearly white and wide:
the impacts of sharp edges are decelerations of several m/s² for tens of milliseconds, which a
narrower process would refuse); gyro biases 1000 s, 0.01 rad/s; accelerometer biases 1000 s,
0.03 m/s²; gyro scale 1000 s, 0.02; odometry scale 5 s, 0.05; white noise densities position
1e-6 m²/s, velocity 1e-4 m²/s³, attitude 1e-6 rad²/s; gyro 5e-3 rad/s, accelerometer 2e-2 m/s²
(per sample: the simulator's IMU at 100 Hz), inclinometer 2e-3 rad; odometry 5e-2 m/s + 0.1
(m/s)² per m/s², yaw 1.5e-2 rad/s + 5e-2 (rad/s)² per rad/s (3D-Odometry's errors against the
simulator's truth at 10 Hz: centimetres per second, systematic where a wheel climbs), plus
``odometry_rate_gain`` (m/s)² per rad/s of angular rate (an extension; 0, off); gravity
9.81; gates: VME 22.458 (chi-square, 6 dof, 99.9%), none elsewhere. The biases revert to
``gyro_bias_mean_x/y/z`` and ``accel_bias_mean_x/y/z`` (zero by default; set them to the turn-on
biases, for example the gyro mean at rest, when those are large: a Gauss-Markov bias about zero
pulls a real 0.077 rad/s bias towards zero at 8e-5 rad/s per second with tau 1000 s).

>>> import numpy as np
>>> from solero.fusion import RoverFilter, initial_state
>>> x0, P0 = initial_state()
>>> f = RoverFilter(0.0, x0, P0)
>>> gyro, accel = f.update_imu(0.01, np.zeros(3), np.array([0.0, 0.0, 9.81]))
>>> bool(accel["accepted"])
True
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from . import _core
from ._validate import float_array
from .errors import InputError
from .log import SensorLog
from .trajectory import Trajectory

__all__ = [
    "SENSORS",
    "STATE",
    "FilterParams",
    "FusionResult",
    "InformationFilter",
    "RoverFilter",
    "imu_point_to_o",
    "initial_state",
    "model_monte_carlo",
    "odometry_measurements",
    "params_for",
    "run",
    "vme_measurements",
]

InformationFilter = _core.InformationFilter
FilterParams = _core.FilterParams
RoverFilter = _core.RoverFilter

#: State blocks: name -> slice into the 30-vector.
STATE: dict[str, slice] = {name: slice(start, start + n) for name, start, n in _core.STATE_LAYOUT}
N_STATE = 30
SENSORS = ("imu", "inclinometer", "odometry", "vme", "position")
#: The sensors of the diagnostics table (the IMU is two updates, gyros and accelerometers).
DIAGNOSTIC_SENSORS = ("gyro", "accel", "inclinometer", "odometry", "vme", "position")


def params_for(log: SensorLog | None = None, **overrides: float | None) -> _core.FilterParams:
    """:class:`FilterParams` for a log: the lever arm from ``log.meta["imu_position"]`` (the IMU's
    position relative to O in the body frame, which the simulator records), then ``overrides``."""
    kw: dict[str, float | None] = {}
    if log is not None and "imu_position" in log.meta:
        arm = float_array(log.meta["imu_position"], "log.meta['imu_position']", (3,))
        kw.update(lever_arm_x=float(arm[0]), lever_arm_y=float(arm[1]), lever_arm_z=float(arm[2]))
    kw.update(overrides)
    return FilterParams(**kw)


def _lever_arm(params: _core.FilterParams) -> np.ndarray:
    d = params.to_dict()
    return np.array([d["lever_arm_x"], d["lever_arm_y"], d["lever_arm_z"]], dtype=float)


def _rotations(att: np.ndarray) -> np.ndarray:
    return _core.quat_to_rotation_matrix(_core.quat_from_euler_zyx(np.ascontiguousarray(att, dtype=float)))


def imu_point_to_o(states: np.ndarray, params: _core.FilterParams) -> np.ndarray:
    """Poses ``(N, 7)`` of O from filter states ``(N, 30)`` (which track the IMU's point)."""
    states = float_array(states, "states", (None, N_STATE))
    q = _core.quat_from_euler_zyx(np.ascontiguousarray(states[:, STATE["att"]]))
    p = states[:, STATE["p"]] - _core.quat_to_rotation_matrix(q) @ _lever_arm(params)
    return np.column_stack([p, q])


def initial_state(
    pose: object | None = None,
    *,
    position_sigma: float = 1e-3,
    velocity_sigma: float = 0.05,
    attitude_sigma: float = 0.02,
    yaw_sigma: float = 1e-3,
    params: _core.FilterParams | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """A mean and covariance to start the filter from: O at ``pose`` (``(7,)`` ``x y z qw qx qy qz``,
    default the origin; the state's position is the IMU's, through the lever arm of ``params``), at
    rest, the Gauss-Markov states at zero with their stationary variances.

    The heading's uncertainty defaults small because position tracking is relative to the start;
    give ``yaw_sigma`` larger when the start heading is unknown.
    """
    sigmas = {
        "position_sigma": position_sigma,
        "velocity_sigma": velocity_sigma,
        "attitude_sigma": attitude_sigma,
        "yaw_sigma": yaw_sigma,
    }
    for name, v in sigmas.items():
        if not (np.isfinite(v) and v > 0):
            raise InputError(f"{name}: expected a finite standard deviation > 0, got {v}")
    params = params if params is not None else FilterParams()
    p = params.to_dict()
    x0 = np.zeros(N_STATE)
    if pose is not None:
        pq = float_array(pose, "pose", (7,))
        x0[STATE["att"]] = _core.euler_zyx_from_quat(pq[None, 3:])[0]
        x0[STATE["p"]] = pq[:3] + _rotations(x0[None, STATE["att"]])[0] @ _lever_arm(params)
    x0[STATE["cp"]] = x0[STATE["p"]]
    x0[STATE["catt"]] = x0[STATE["att"]]
    var = np.zeros(N_STATE)
    var[STATE["p"]] = position_sigma**2
    var[STATE["v"]] = velocity_sigma**2
    var[STATE["att"]] = [attitude_sigma**2, attitude_sigma**2, yaw_sigma**2]
    var[STATE["w"]] = p["rate_sigma"] ** 2
    var[STATE["a"]] = p["acceleration_sigma"] ** 2
    var[STATE["bg"]] = p["gyro_bias_sigma"] ** 2
    var[STATE["ba"]] = p["accel_bias_sigma"] ** 2
    var[STATE["sgz"]] = p["gyro_scale_sigma"] ** 2
    var[STATE["sox"]] = var[STATE["soz"]] = p["odometry_scale_sigma"] ** 2
    var[STATE["cp"]] = var[STATE["p"]] + 1.0
    var[STATE["catt"]] = var[STATE["att"]] + 1.0
    return x0, np.diag(var)


def odometry_measurements(trajectory: Trajectory, every: int = 1) -> tuple[np.ndarray, np.ndarray]:
    """Odometry measurements from an odometry trajectory: times and rows ``[v_x, v_y, v_z, yaw_rate]``
    ``(M, 4)``, the body-frame velocity of O over each interval of ``every`` cycles and the heading's
    rate.

    An increment is the mean velocity over its interval, which is the velocity at the interval's
    middle to second order: the measurement is timestamped there (at its end it would lag by half
    an interval, which at the stop-and-go of a sharp edge turns into centimetres), and expressed in
    the body frame interpolated there.

    3D-Odometry solves its kinematics over short rolling distances, so single-cycle increments are
    bursty; over a few cycles (``every=5``: 10 Hz from 50 Hz encoders) their errors are far smaller
    and closer to white, which is what the filter's noise model assumes.
    """
    if not isinstance(trajectory, Trajectory):
        raise InputError(f"trajectory: expected a solero.Trajectory, got {type(trajectory).__name__}")
    if isinstance(every, bool) or not isinstance(every, (int, np.integer)) or every < 1:
        raise InputError(f"every: expected an integer >= 1, got {every!r}")
    full = trajectory
    trajectory = trajectory[:: int(every)]
    if len(trajectory) < 2:
        raise InputError("trajectory: odometry measurements need at least 2 poses")
    t, p = trajectory.t, trajectory.positions
    mid = 0.5 * (t[:-1] + t[1:])
    rot = full.interpolate(mid).rotation_matrices()
    dt = np.diff(t)
    v_body = np.einsum("nji,nj->ni", rot, np.diff(p, axis=0)) / dt[:, None]
    yaw = _core.euler_zyx_from_quat(trajectory.quaternions)[:, 2]
    dyaw = (np.diff(yaw) + np.pi) % (2 * np.pi) - np.pi
    return mid, np.column_stack([v_body, dyaw / dt])


@dataclass(frozen=True)
class FusionResult:
    """A batch fusion run.

    Attributes:
        trajectory: the estimated pose of O after the last measurement of every distinct time.
        states: ``(N, 30)`` means (:data:`STATE` indexes the blocks; position and velocity are the
            IMU's point).
        std: ``(N, 30)`` standard deviations.
        pose_cov: ``(N, 6, 6)`` covariance of (position, roll-pitch-yaw).
        diagnostics: one row per update: ``t``, ``sensor`` (name), ``nis``, ``accepted``, ``dim``
            (the measurement's dimension, the NIS's degrees of freedom).
        vme_unmatched: VME motions dropped because their first image was not the filter's clone.
        odometry_frozen: times of the odometry measurements left out because the encoders were
            frozen while the rover was commanded to move (:func:`solero.odometry.frozen_encoders`):
            an encoder dropout, flagged.
    """

    trajectory: Trajectory
    states: np.ndarray
    std: np.ndarray
    pose_cov: np.ndarray
    diagnostics: dict[str, np.ndarray]
    vme_unmatched: int
    odometry_frozen: np.ndarray = field(default_factory=lambda: np.zeros(0))

    def sensor(self, name: str) -> dict[str, np.ndarray]:
        """The diagnostics rows of one sensor."""
        if name not in DIAGNOSTIC_SENSORS:
            raise InputError(f"name: expected one of {DIAGNOSTIC_SENSORS}, got {name!r}")
        keep = self.diagnostics["sensor"] == name
        return {k: v[keep] for k, v in self.diagnostics.items()}


def vme_measurements(estimates: Sequence, camera: object) -> dict[str, np.ndarray]:
    """VME's motions as :func:`run` takes them: each estimate's ``cam_prev_from_cam_curr`` carried
    to the body (``body_prev_from_body_curr = B M B^-1``, ``B = camera.body_from_left``) with its
    covariance transformed to first order, and the images the filter must clone without a motion
    (the first, and wherever VME restarted its reference).

    Args:
        estimates: :class:`solero.vision.MotionEstimate` objects in time order (e.g.
            ``solero.vision.run(log).estimates``); those with ``ok = False`` carry no motion.
        camera: a :class:`solero.vision.StereoCamera` with ``body_from_left``.
    """
    from .vision import StereoCamera, _matrix_from_pose

    if not isinstance(camera, StereoCamera) or camera.body_from_left is None:
        raise InputError("camera: expected a solero.vision.StereoCamera with body_from_left")
    b = _matrix_from_pose(camera.body_from_left, "camera.body_from_left")
    rb, pb = b[:3, :3], b[:3, 3]
    b_inv = np.linalg.inv(b)
    t0, t1, tr, rv, cov = [], [], [], [], []
    for e in estimates:
        if not getattr(e, "ok", False):
            continue
        m = b @ e.matrix @ b_inv
        rot = m[:3, :3]
        r = _core.rotation_matrix_to_quat(np.ascontiguousarray(rot[None]))[0]
        angle = 2 * np.arctan2(np.linalg.norm(r[1:]), r[0])
        axis = r[1:] / np.linalg.norm(r[1:]) if np.linalg.norm(r[1:]) > 1e-15 else np.zeros(3)
        arm = rot @ pb
        skew = np.array([[0, -arm[2], arm[1]], [arm[2], 0, -arm[0]], [-arm[1], arm[0], 0]])
        jac = np.zeros((6, 6))
        jac[:3, :3] = rb
        jac[:3, 3:] = skew @ rb
        jac[3:, 3:] = rb
        t0.append(e.t0)
        t1.append(e.t1)
        tr.append(m[:3, 3])
        rv.append(angle * axis)
        cov.append(jac @ e.covariance @ jac.T)
    ends = set(t1)
    images = sorted({t for t in t0 if t not in ends})
    return {
        "t0": np.array(t0, dtype=float),
        "t1": np.array(t1, dtype=float),
        "translation": np.array(tr, dtype=float).reshape(-1, 3),
        "rotation": np.array(rv, dtype=float).reshape(-1, 3),
        "cov": np.array(cov, dtype=float).reshape(-1, 6, 6),
        "images": np.array(images, dtype=float),
    }


def _snap(times: np.ndarray, imu_t: np.ndarray) -> np.ndarray:
    """Each time moved back to the latest IMU time at or before it, if within one IMU period."""
    if len(times) == 0:
        return times
    period = float(np.median(np.diff(imu_t)))
    k = np.searchsorted(imu_t, times + 1e-12, side="right") - 1
    ok = k >= 0
    snapped = times.copy()
    prev = imu_t[np.clip(k, 0, None)]
    use = ok & (times - prev <= period * 1.001)
    snapped[use] = prev[use]
    return snapped


def _empty(cols: int) -> np.ndarray:
    return np.zeros((0, cols))


def run(
    log: SensorLog | None = None,
    sensors: Sequence[str] = ("imu", "inclinometer", "odometry"),
    *,
    params: _core.FilterParams | None = None,
    odometry: Trajectory | None = None,
    odometry_every: int = 5,
    vme: dict | None = None,
    fixes: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None,
    t0: float | None = None,
    x0: np.ndarray | None = None,
    P0: np.ndarray | None = None,
    align_to_imu: bool = False,
    output_every: int = 1,
    skip_frozen_encoders: bool = True,
) -> FusionResult:
    """Fuses a log's sensors in one call into Rust.

    Args:
        log: a :class:`~solero.SensorLog` with ``imu`` (``gyro``, ``accel``) and ``inclinometer``
            (``roll``, ``pitch``) streams and what odometry needs (``encoders``, ``joints``).
        sensors: which to fuse, from :data:`SENSORS`.
        params: the model (default :func:`params_for` the log, which sets the IMU's lever arm).
        odometry: the odometry trajectory (default: 3D-Odometry of ``log``).
        odometry_every: odometry cycles per measurement (see :func:`odometry_measurements`).
        vme: VME motions as a dict of arrays: ``t0`` ``(M,)``, ``t1`` ``(M,)``, ``translation``
            ``(M, 3)`` and ``rotation`` ``(M, 3)`` (rotation vector) of ``body_prev_from_body_curr``,
            ``cov`` ``(M, 6, 6)`` (translation first), and ``images`` ``(K,)``: the times of the images
            without a motion (the first one, and where VME could not estimate).
        fixes: position fixes ``(t (K,), position (K, 3), cov (K, 3, 3))``.
        t0, x0, P0: the start (default: the first measurement's time, and :func:`initial_state` at
            ``log.meta["initial_pose"]``).
        align_to_imu: apply every other sensor's measurement at the latest IMU time at or before it
            (at most one IMU period late), so that the filter predicts only from IMU sample to IMU
            sample. Between two samples the accelerations and rates are Gauss-Markov states that no
            measurement pins; a prediction to an intermediate time would let them wander and leak
            velocity uncertainty at every such step (with the large acceleration sigma that the
            impacts of sharp edges need, centimetres per second). Off by default: on the simulated
            sharp edges it lets the IMU's integration errors weigh more and the goal error grows
            (measured, see the fusion notes).
        skip_frozen_encoders: leave out the odometry measurements over encoder samples that
            :func:`solero.odometry.frozen_encoders` flags (needs the log's ``encoders`` and
            ``commands``; their times are in :attr:`FusionResult.odometry_frozen`): frozen counts
            while driving say "stopped", which the IMU at constant speed cannot contradict.
        output_every: record the state after every ``output_every``-th distinct time (and the
            last); the diagnostics keep every update. The output is 768 bytes per record, so a
            10-minute 200 Hz log is about 90 MB at 1 and under 5 MB at 20 (10 Hz).

    Raises:
        InputError: an unknown sensor, a missing stream, bad shapes, non-finite values, or
            measurements before ``t0``.
    """
    if isinstance(output_every, bool) or not isinstance(output_every, (int, np.integer)) or output_every < 1:
        raise InputError(f"output_every: expected an integer >= 1, got {output_every!r}")
    sensors = tuple(sensors)
    for s in sensors:
        if s not in SENSORS:
            raise InputError(f"sensors: expected names from {SENSORS}, got {s!r}")
    if log is not None and not isinstance(log, SensorLog):
        raise InputError(f"log: expected a solero.SensorLog, got {type(log).__name__}")
    params = params if params is not None else params_for(log)

    def need(stream: str) -> None:
        if log is None or stream not in log:
            have = list(log.streams) if log is not None else []
            raise InputError(f"log: fusing {sensors} needs a {stream!r} stream; the log has {have}")

    imu_t, imu = np.zeros(0), _empty(6)
    if "imu" in sensors:
        need("imu")
        imu_t, imu = log.imu.t, np.column_stack([log.imu.gyro, log.imu.accel])
    incl_t, incl = np.zeros(0), _empty(2)
    if "inclinometer" in sensors:
        need("inclinometer")
        incl_t, incl = log.inclinometer.t, np.column_stack([log.inclinometer.roll, log.inclinometer.pitch])
    odo_t, odo, frozen_t = np.zeros(0), _empty(4), np.zeros(0)
    if "odometry" in sensors:
        if odometry is None:
            need("encoders")
            from . import odometry as _odometry

            odometry = _odometry.run(log, "3d")
        odo_t, odo = odometry_measurements(odometry, odometry_every)
        if skip_frozen_encoders and log is not None and "encoders" in log and "commands" in log:
            odo_t, odo, frozen_t = _without_frozen(log, odometry, odometry_every, odo_t, odo)
    image_t, vme_t0, vme_t1, vme_z, vme_cov = np.zeros(0), np.zeros(0), np.zeros(0), _empty(6), _empty(36)
    if "vme" in sensors:
        if vme is None:
            raise InputError("vme: fusing 'vme' needs the VME motions (see solero.vision)")
        try:
            vme_t0 = float_array(vme["t0"], "vme['t0']", (None,))
            m = len(vme_t0)
            vme_t1 = float_array(vme["t1"], "vme['t1']", (m,))
            vme_z = np.column_stack(
                [
                    float_array(vme["translation"], "vme['translation']", (m, 3)),
                    float_array(vme["rotation"], "vme['rotation']", (m, 3)),
                ]
            )
            vme_cov = float_array(vme["cov"], "vme['cov']", (m, 6, 6)).reshape(m, 36)
            image_t = float_array(vme.get("images", np.zeros(0)), "vme['images']", (None,))
        except KeyError as exc:
            raise InputError(f"vme: missing key {exc}; expected t0, t1, translation, rotation, cov") from None
    pos_t, pos, pos_cov = np.zeros(0), _empty(3), _empty(9)
    if "position" in sensors:
        if fixes is None:
            raise InputError("fixes: fusing 'position' needs fixes=(t, position, cov)")
        pos_t = float_array(fixes[0], "fixes[0]", (None,))
        pos = float_array(fixes[1], "fixes[1]", (len(pos_t), 3))
        pos_cov = float_array(fixes[2], "fixes[2]", (len(pos_t), 3, 3)).reshape(-1, 9)
    if align_to_imu and len(imu_t) > 1:
        incl_t, odo_t, image_t, vme_t0, vme_t1, pos_t = (
            _snap(a, imu_t) for a in (incl_t, odo_t, image_t, vme_t0, vme_t1, pos_t)
        )
    starts = [a[0] for a in (imu_t, incl_t, odo_t, image_t, vme_t0, pos_t) if len(a)]
    if not starts:
        raise InputError(f"sensors: nothing to fuse from {sensors}")
    if t0 is None:
        t0 = float(min(starts))
        if odometry is not None:
            t0 = min(t0, float(odometry.t[0]))
    if x0 is None or P0 is None:
        pose = log.meta.get("initial_pose") if log is not None else None
        if pose is None and odometry is not None:
            pose = np.concatenate([odometry.positions[0], odometry.quaternions[0]])
        x_default, p_default = initial_state(pose, params=params)
        x0 = x_default if x0 is None else x0
        P0 = p_default if P0 is None else P0
    f = RoverFilter(float(t0), np.asarray(x0, dtype=float), np.asarray(P0, dtype=float), params)
    c = np.ascontiguousarray
    out = _core.fusion_run(
        f,
        c(imu_t, dtype=float),
        c(imu, dtype=float),
        c(incl_t, dtype=float),
        c(incl, dtype=float),
        c(odo_t, dtype=float),
        c(odo, dtype=float),
        c(image_t, dtype=float),
        c(vme_t0, dtype=float),
        c(vme_t1, dtype=float),
        c(vme_z, dtype=float),
        c(vme_cov, dtype=float),
        c(pos_t, dtype=float),
        c(pos, dtype=float),
        c(pos_cov, dtype=float),
        int(output_every),
    )
    x = out["x"]
    traj = Trajectory(out["t"], imu_point_to_o(x, params), name="fusion (" + "+".join(sensors) + ")")
    names = np.array(DIAGNOSTIC_SENSORS)
    diagnostics = {
        "t": out["diag_t"],
        "sensor": names[out["diag_sensor"]],
        "nis": out["diag_nis"],
        "accepted": out["diag_accepted"],
        "dim": out["diag_dim"],
    }
    return FusionResult(traj, x, np.sqrt(out["var"]), out["pose_cov"], diagnostics, int(out["vme_unmatched"]), frozen_t)


def _without_frozen(
    log: SensorLog, odometry: Trajectory, every: int, odo_t: np.ndarray, odo: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The odometry measurements without those whose interval holds a frozen encoder sample, and
    the times of those left out."""
    from .odometry import frozen_encoders

    frozen = frozen_encoders(log)
    if not frozen.any():
        return odo_t, odo, np.zeros(0)
    ends = odometry.t[:: int(every)]
    hits = np.searchsorted(ends, log.encoders.t[frozen], side="left")  # interval (ends[k-1], ends[k]]
    bad = np.zeros(len(odo_t), bool)
    bad[np.clip(hits - 1, 0, len(odo_t) - 1)[(hits >= 1) & (hits <= len(odo_t))]] = True
    return odo_t[~bad], odo[~bad], odo_t[bad]


def model_monte_carlo(params: _core.FilterParams, runs: int = 20, duration: float = 30.0, seed: int = 0) -> dict:
    """The filter's consistency on data drawn from its own model (``runs`` runs of ``duration`` s,
    IMU 100 Hz, inclinometer 50 Hz, odometry 10 Hz; :func:`solero.reference.filterpy_ekf.simulate_model`):
    the NEES of position, velocity and attitude (9 dof) every 0.1 s, averaged over the runs, against
    the two-sided 95% chi-square bounds of that average.

    Returns:
        ``t``, ``nees`` (run-averaged), ``lo``, ``hi``, ``inside`` (fraction of times within the
        bounds), ``runs``.
    """
    from scipy.stats import chi2

    from .reference.filterpy_ekf import simulate_model

    if not (isinstance(runs, int) and runs >= 1):
        raise InputError(f"runs: expected an integer >= 1, got {runs!r}")
    series, times = [], []
    for k in range(runs):
        x0, P0, rows = simulate_model(params, seed + k, duration)
        f = RoverFilter(0.0, x0, P0, params)
        nees, ts = [], []
        for r in rows:
            f.update_imu(r["t"], *r["imu"])
            if "incl" in r:
                f.update_inclinometer(r["t"], *r["incl"])
            if "odo" in r:
                f.update_odometry(r["t"], *r["odo"])
                e = f.x[:9] - r["x"][:9]
                e[8] = (e[8] + np.pi) % (2 * np.pi) - np.pi
                nees.append(float(e @ np.linalg.solve(f.P[:9, :9], e)))
                ts.append(r["t"])
        series.append(nees)
        times = ts
    avg = np.mean(series, axis=0)
    lo, hi = chi2.ppf(0.025, runs * 9) / runs, chi2.ppf(0.975, runs * 9) / runs
    return {
        "t": np.asarray(times),
        "nees": avg,
        "lo": float(lo),
        "hi": float(hi),
        "inside": float(np.mean((avg >= lo) & (avg <= hi))),
        "runs": runs,
    }
