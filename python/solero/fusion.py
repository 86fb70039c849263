"""Sensor fusion with an Extended Information Filter (the paper's Sect. 5), computed in the Rust core.

The filter's state (30 values, :data:`STATE`) is the paper's: position, velocity and attitude (Z-Y-X
Euler angles) of the IMU's point; body angular rates and world accelerations; gyro and accelerometer
biases; the z-gyro scale error; the odometry scale errors on body x and z; and a clone of the pose
at the previous camera image, so that a VME motion enters as the relative measurement it is. The
filter is kept in information form (``Y = P^-1``, ``y = Y x``): every update adds.

How the IMU enters (``gyro_input``, ``accel_input`` in :class:`FilterParams`):

- the gyros drive the attitude (``gyro_input=True``, the default): the rate state is
  ``gyro - b_g`` at every sample (z divided by ``1 + s_gz``), as a strapdown navigator integrates
  it. The paper's model, rates as Gauss-Markov states that the gyros measure (``gyro_input=False``),
  is kept: on real rovers it takes a sustained turn for gyro bias (Katwijk: the z bias ran to
  -0.058 rad/s and the heading 100 deg away; a perfect 0.1 rad/s turn ended 0.26 deg short).
- the accelerometers measure a Gauss-Markov acceleration (``accel_input=False``, the default, the
  paper's): ``R^T (a + g e_z) + b_a``. For a slow ground rover the acceleration is small and fast
  (``acceleration_sigma`` 0.005 m/s², ``acceleration_tau_s`` 0.3 s) and the speed a random walk
  (``velocity_noise`` 1.5e-3 m²/s³): the accelerometers' low frequencies are tilt and bias errors
  and vibration, not accelerations. Where they stand out of their noise (a start, a stop, an edge)
  the acceleration opens to ``manoeuvre_acceleration_sigma`` for ``manoeuvre_s``. With
  ``accel_input=True`` they drive the velocity instead.
- the velocity turns with the heading (``velocity_turns_with_heading``, the default): ``v' = a +
  (Oz e_z) x v`` with ``Oz`` the body's rotation about the vertical, as a ground vehicle's
  velocity turns with it. The paper's random-walk velocity (off) left a long turn without fixes to
  the non-holonomic updates, which drew the speed down: Katwijk's 30 s outages ended 1.56 m off,
  mostly short, against 1.02 m with it on. Only the vertical part: pitching over an edge does not
  carry the velocity as a turn does (the whole rotation made the simulator's sharp-edge runs worse).
- ``velocity_noise`` is the most a rover's speed may wander; the position fixes say how much it
  does: the noise is scaled by an exponential mean (over ``velocity_noise_adapt_s``, 10 s) of the
  fixes' NIS per degree of freedom, kept in ``[velocity_noise_min_scale, 1]`` (a steady stretch
  narrows it; it never widens past the parameter, so a fix jump stays visible to the monitor).
  Katwijk: without it the fixes' NIS on a steady 17 s stretch was 5-10x below its expectation.

Sensors (each an additive information contribution):

- IMU: readings in the IMU's frame, rotated into the body by the mounting (``imu_qw .. imu_qz``,
  ``body_from_imu``; :func:`params_for` reads ``log.meta["body_from_imu"]``), with the lever arm
  ``lever_arm_x/y/z`` (the IMU's position relative to O). White noise ``gyro_sigma``,
  ``accel_sigma`` per sample; with ``accel_noise_from_window`` the accelerometers' noise is the
  variance of the last ``still_window_s`` of readings where that is larger (a drive shakes harder
  than the rest where ``accel_sigma`` is measured).
- Inclinometer: roll and pitch, ``inclinometer_sigma``.
- 3D-Odometry: the body-frame velocity of O over one cycle, scaled by ``(1 + s_ox)``, ``(1 + s_oz)``
  on x and z, and the yaw rate. Variance ``odometry_sigma² + odometry_accel_gain · |a|`` and
  ``odometry_yaw_sigma² + odometry_yaw_gain · |w|``: it grows with the acceleration and the angular
  rate (the paper's choice, which avoids terrain classification).
- VME: ``body_prev_from_body_curr`` between two images (translation, rotation vector) with VME's
  covariance; a Mahalanobis gate (``gate_vme``, the 99.9% point of chi-square with 6 dof).
- Position fixes (``"position"`` with ``fixes=``, or ``"gnss"``: the log's ``gnss`` stream in
  local ENU through :func:`solero.io.gnss_fixes`), of the antenna at ``antenna_x/y/z`` (body
  frame, relative to O), and any other sensor through the generic update (``z``, ``h(x)``, ``H``,
  ``R``).
- A ground rover's motion constraints: while the still detector (a moving-window test of the
  gyros' and accelerometers' scatter against ``gyro_sigma`` and ``accel_sigma``, vetoed by
  odometry that moves) says still, zero-velocity (``zero_velocity_sigma``, gated at ``gate_zero_velocity``)
  and zero-rate (``zero_rate_sigma``) updates; while it drives without odometry, the non-holonomic
  constraint (no sideways or vertical motion of O, ``nonholonomic_sigma_y/z``). Where the detector's
  decision turns to still (``stop_opens_velocity``, with ``zero_velocity``), the velocity's variance
  is opened by the speed squared before the first zero-velocity update, if that update passes its
  gate unopened: a stop is news of the stop, not of a speed error grown since the last fix (Katwijk: without it a stop late in a 30 s outage moved the position
  back along the track by 2.9 m; the 10 s and 30 s outages end at 0.49 and 0.37 of constant
  velocity's error with it, 0.58 and 0.45 without). Their decisions
  are :attr:`FusionResult.still` and the diagnostics' ``zero_velocity``, ``zero_rate`` and
  ``nonholonomic`` rows.

A run's start (:func:`run`): from a still start the gyro biases (also as their Gauss-Markov means)
and roll and pitch come from the data (:func:`static_alignment`, ``static_init=True``); without an
initial pose the heading comes from the first course over ground of the fixes
(:func:`heading_from_course`); measurements before the start are skipped and counted. Two clocks
are aligned with :func:`clock_offset` and :meth:`solero.SensorLog.shift_clock`.

Consistency: the NIS of every sensor is tested in windows of ``monitor_window_s`` against its
chi-square ``monitor_probability`` interval (:attr:`FusionResult.monitor`,
:meth:`FusionResult.flagged`); :func:`consistency` does the same for the NEES against a truth. A
covariance the filter's own arithmetic breaks raises :class:`~solero.errors.NumericalError`.

Time policy: measurements must come in time order; one older than the filter's time is an
:class:`~solero.errors.InputError`, equal times share a prediction, a gap over 1e6 s is refused.
:func:`run` merges the streams of a log by time (stable; at equal times IMU, inclinometer,
odometry, position, VME, image).

Every parameter of :class:`FilterParams`, its unit and default: ``FilterParams().to_dict()`` and
the Rust core's ``fusion::params`` and ``fusion::still`` documentation; the defaults are a ground
rover's with a MEMS IMU (measured on the Katwijk rover). :func:`params_for` a simulator log takes
the simulated IMU's noise from its meta and :data:`SIMULATED_SOLERO`'s motion.

>>> import numpy as np
>>> from solero.fusion import RoverFilter, initial_state
>>> x0, P0 = initial_state()
>>> f = RoverFilter(0.0, x0, P0)
>>> report = f.update_imu(0.01, np.zeros(3), np.array([0.0, 0.0, 9.81]))
>>> report["gyro"] is None, bool(report["accel"]["accepted"])  # the gyros drove the prediction
(True, True)
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from . import _core
from . import odometry as _odometry
from ._validate import body_from_imu, float_array
from .errors import InputError
from .io.geodetic import gnss_fixes
from .log import SensorLog
from .trajectory import Trajectory
from .vision import StereoCamera, _matrix_from_pose

__all__ = [
    "DIAGNOSTIC_SENSORS",
    "SENSORS",
    "STATE",
    "FilterParams",
    "FusionResult",
    "InformationFilter",
    "RoverFilter",
    "clock_offset",
    "consistency",
    "heading_from_course",
    "imu_point_to_o",
    "initial_state",
    "odometry_measurements",
    "params_for",
    "run",
    "static_alignment",
    "vme_measurements",
]

InformationFilter = _core.InformationFilter
FilterParams = _core.FilterParams
RoverFilter = _core.RoverFilter

#: State blocks: name -> slice into the 30-vector.
STATE: dict[str, slice] = {name: slice(start, start + n) for name, start, n in _core.STATE_LAYOUT}
N_STATE = 30
SENSORS = ("imu", "inclinometer", "odometry", "vme", "position", "gnss")
#: The sensors of the diagnostics table: the IMU's two halves where they are measurements, the
#: other sensors, and the motion constraints (zero velocity, zero rate, non-holonomic).
DIAGNOSTIC_SENSORS = tuple(_core.SENSOR_NAMES)


#: The spread of a MEMS IMU's turn-on biases (rad/s, m/s²): the default start uncertainty of the
#: biases where no static alignment measures them.
TURN_ON_GYRO_BIAS_SIGMA = 0.01
TURN_ON_ACCEL_BIAS_SIGMA = 0.03


#: The simulated SOLERO (``log.meta["source"] == "solero.sim"``): the paper's rate state, which
#: blends the gyros with 3D-Odometry's yaw rate (as good as the simulated gyro's, whose turn-on bias
#: of up to 0.003 rad/s no still start measures: with the gyros as the input the heading drifted
#: 1 deg in 18 s on a straight run that odometry kept to 0.01 deg, and a 0.02 rad/s bias step
#: turned it 9 deg); its speed controller starts at 1.3 m/s² within a tenth of a second and its
#: wheels hit sharp edges, so the acceleration is nearly white and wide; the biases' spread as its
#: IMU's (the values the earlier sessions tuned on the simulator's sharp edges).
SIMULATED_SOLERO = {
    "gyro_input": False,
    "rate_tau_s": 0.5,
    "rate_sigma": 0.5,
    "acceleration_tau_s": 0.05,
    "acceleration_sigma": 5.0,
    "gyro_bias_sigma": 0.01,
    "accel_bias_sigma": 0.03,
    "velocity_noise": 1e-4,
}


#: The bias states' time-constant range that :func:`params_for` derives from a datasheet's walk, s:
#: the filter's limit (a constant bias), and a second (below it a "bias" is white noise).
MAX_BIAS_TAU_S = 1e12
MIN_BIAS_TAU_S = 1.0


def params_for(log: SensorLog | None = None, **overrides: float | bool | None) -> _core.FilterParams:
    """:class:`FilterParams` for a log, then ``overrides``:

    - the IMU's mounting from ``log.meta["body_from_imu"]`` (``x y z qw qx qy qz``: the IMU's position
      relative to O and its rotation, body frame) or, without a rotation, ``log.meta["imu_position"]``
      (the lever arm alone, which the simulator records);
    - the GNSS antenna's position relative to O from ``log.meta["gnss_antenna"]``;
    - the IMU's white noise per sample from its densities, ``log.meta["noise"]["imu"]``
      (``gyro_density`` rad/s/sqrt(Hz), ``accel_density`` m/s²/sqrt(Hz)) at
      ``log.meta["rates_hz"]["imu"]``, as the simulator records them (a datasheet's values);
    - from the biases' random walks there (``gyro_bias_walk`` rad/s/sqrt(s), ``accel_bias_walk``
      m/s²/sqrt(s), as the simulator records them) the bias states' time constants: a Gauss-Markov
      state of stationary sigma and time constant tau walks at sqrt(2 sigma² / tau), so
      ``tau = 2 sigma² / walk²`` with the bias sigma in effect (``gyro_bias_sigma`` of the
      overrides, else of :data:`SIMULATED_SOLERO` for a simulator log, else the default; a larger
      sigma gives a longer tau, the walk stays the datasheet's). A walk of 0 is a constant bias:
      the longest time constant, 1e12 s. ``overrides`` giving the time constant wins;
    - for a simulator log, :data:`SIMULATED_SOLERO`'s motion model.
    """
    kw: dict[str, float | bool | None] = {}
    meta = log.meta if log is not None else {}
    pose = body_from_imu(meta)
    if pose is not None:
        q = pose[3:]
        kw.update(lever_arm_x=pose[0], lever_arm_y=pose[1], lever_arm_z=pose[2])
        kw.update(imu_qw=q[0], imu_qx=q[1], imu_qy=q[2], imu_qz=q[3])
    elif "imu_position" in meta:
        arm = float_array(meta["imu_position"], "log.meta['imu_position']", (3,))
        kw.update(lever_arm_x=float(arm[0]), lever_arm_y=float(arm[1]), lever_arm_z=float(arm[2]))
    if "gnss_antenna" in meta:
        ant = float_array(meta["gnss_antenna"], "log.meta['gnss_antenna']", (3,))
        kw.update(antenna_x=float(ant[0]), antenna_y=float(ant[1]), antenna_z=float(ant[2]))
    noise = meta["noise"].get("imu", {}) if isinstance(meta.get("noise"), dict) else {}
    if not isinstance(noise, dict):
        raise InputError(f"log.meta['noise']['imu']: expected a dict of the IMU's noise, got {type(noise).__name__}")
    rate = meta.get("rates_hz", {}).get("imu") if isinstance(meta.get("rates_hz"), dict) else None
    if noise and rate:
        for key, name in (("gyro_density", "gyro_sigma"), ("accel_density", "accel_sigma")):
            if key in noise:
                kw[name] = float(noise[key]) * float(np.sqrt(float(rate)))
    kw = {k: float(v) for k, v in kw.items()}
    if meta.get("source") == "solero.sim":
        kw.update(SIMULATED_SOLERO)
    kw.update(overrides)
    params = FilterParams(**kw)  # checks every value, a sigma the overrides give among them
    d, walked = params.to_dict(), {}
    for sensor, unit in (("gyro", "rad/s/sqrt(s)"), ("accel", "m/s²/sqrt(s)")):
        if f"{sensor}_bias_walk" not in noise or f"{sensor}_bias_tau_s" in overrides:
            continue
        name = f"log.meta['noise']['imu']['{sensor}_bias_walk']"
        value = noise[f"{sensor}_bias_walk"]
        expected = f"a bias random walk >= 0 ({unit}; 0: a constant bias)"
        if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
            raise InputError(f"{name}: expected {expected}, got {type(value).__name__} {value!r}")
        walk, sigma = float(value), float(d[f"{sensor}_bias_sigma"])
        if not (np.isfinite(walk) and walk >= 0.0):
            raise InputError(f"{name}: expected {expected}, got {walk}")
        if sigma == 0.0:
            continue  # a bias held at its mean does not walk
        tau = MAX_BIAS_TAU_S if walk == 0.0 else min(2.0 * (sigma / walk) ** 2, MAX_BIAS_TAU_S)
        if tau < MIN_BIAS_TAU_S:
            raise InputError(
                f"{name}: expected {expected} that leaves the bias a time constant of at least {MIN_BIAS_TAU_S:g} s "
                f"at its sigma {sigma:g}, got {walk:g} (tau {tau:.3g} s: white noise, not a bias)"
            )
        walked[f"{sensor}_bias_tau_s"] = tau
    return _with(params, **walked) if walked else params


def _with(params: _core.FilterParams, **changes: float | bool | None) -> _core.FilterParams:
    """A copy of ``params`` with ``changes``."""
    d = params.to_dict()
    d.update(changes)
    return FilterParams(**d)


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
    velocity: object | None = None,
    gyro_bias: object | None = None,
    accel_bias: object | None = None,
    position_sigma: float = 1e-3,
    velocity_sigma: float = 0.05,
    attitude_sigma: float = 0.02,
    yaw_sigma: float = 1e-3,
    gyro_bias_sigma: float | None = None,
    accel_bias_sigma: float | None = None,
    params: _core.FilterParams | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """A mean and covariance to start the filter from: O at ``pose`` (``(7,)`` ``x y z qw qx qy qz``,
    default the origin; the state's position is the IMU's, through the lever arm of ``params``),
    moving at ``velocity`` (``(3,)`` m/s, world frame; default at rest), with gyro and accelerometer
    biases ``gyro_bias`` (rad/s) and ``accel_bias`` (m/s²) (``(3,)``, body frame; default the
    parameters' bias means), the other Gauss-Markov states at zero with their stationary variances.

    The standard deviations are those of the start: position (m), velocity (m/s), roll and pitch,
    yaw (rad), and the biases: the turn-on biases' spread (default 0.01 rad/s and 0.1 m/s², a MEMS
    IMU's; their Gauss-Markov sigmas are the slower drift after it). :func:`run` measures the gyro
    biases instead where the log starts still. The heading's defaults small
    because position tracking is relative to the start; give ``yaw_sigma`` larger when the start
    heading is unknown (:func:`run` takes it from a GNSS course when it has fixes).
    """
    sigmas = {
        "position_sigma": position_sigma,
        "velocity_sigma": velocity_sigma,
        "attitude_sigma": attitude_sigma,
        "yaw_sigma": yaw_sigma,
        "gyro_bias_sigma": gyro_bias_sigma,
        "accel_bias_sigma": accel_bias_sigma,
    }
    for name, v in sigmas.items():
        if v is not None and not (isinstance(v, (int, float, np.floating)) and np.isfinite(v) and v > 0):
            raise InputError(f"{name}: expected a finite standard deviation > 0, got {v!r}")
    params = params if params is not None else FilterParams()
    p = params.to_dict()
    x0 = np.zeros(N_STATE)
    if pose is not None:
        pq = float_array(pose, "pose", (7,))
        x0[STATE["att"]] = _core.euler_zyx_from_quat(pq[None, 3:])[0]
        x0[STATE["p"]] = pq[:3] + _rotations(x0[None, STATE["att"]])[0] @ _lever_arm(params)
    if velocity is not None:
        x0[STATE["v"]] = float_array(velocity, "velocity", (3,))
    x0[STATE["bg"]] = [p[f"gyro_bias_mean_{c}"] for c in "xyz"]
    x0[STATE["ba"]] = [p[f"accel_bias_mean_{c}"] for c in "xyz"]
    if gyro_bias is not None:
        x0[STATE["bg"]] = float_array(gyro_bias, "gyro_bias", (3,))
    if accel_bias is not None:
        x0[STATE["ba"]] = float_array(accel_bias, "accel_bias", (3,))
    x0[STATE["cp"]] = x0[STATE["p"]]
    x0[STATE["catt"]] = x0[STATE["att"]]
    var = np.zeros(N_STATE)
    var[STATE["p"]] = position_sigma**2
    var[STATE["v"]] = velocity_sigma**2
    var[STATE["att"]] = [attitude_sigma**2, attitude_sigma**2, yaw_sigma**2]
    var[STATE["w"]] = p["rate_sigma"] ** 2
    var[STATE["a"]] = p["acceleration_sigma"] ** 2
    var[STATE["bg"]] = (gyro_bias_sigma if gyro_bias_sigma is not None else TURN_ON_GYRO_BIAS_SIGMA) ** 2
    var[STATE["ba"]] = (accel_bias_sigma if accel_bias_sigma is not None else TURN_ON_ACCEL_BIAS_SIGMA) ** 2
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
        diagnostics: one row per update: ``t``, ``sensor`` (name, from :data:`DIAGNOSTIC_SENSORS`),
            ``nis``, ``accepted``, ``dim`` (the measurement's dimension, the NIS's degrees of freedom).
        vme_unmatched: VME motions dropped because their first image was not the filter's clone.
        odometry_frozen: times of the odometry measurements left out because the encoders were
            frozen while the rover was commanded to move (:func:`solero.odometry.frozen_encoders`):
            an encoder dropout, flagged.
        encoder_check: whether that check ran: ``"checked"``; ``"off"`` (no odometry fused, or
            ``skip_frozen_encoders=False``); or ``"not checked: ..."`` saying what was missing (the
            log's ``commands`` stream, without which a frozen encoder cannot be told from a
            commanded stop, or its ``encoders``).
        still: ``(K, 2)`` the still intervals (start, end; s) the detector found; zero-velocity and
            zero-rate updates were applied within them.
        skipped_before_t0: measurements before the start time, left out (``skip_before_t0``).
        monitor: the NIS monitor's windows, one row per sensor and window: ``sensor``, ``t0``,
            ``t1``, ``statistic`` (summed NIS), ``dof``, ``lower``, ``upper`` (the two-sided
            ``monitor_probability`` interval), ``flagged``.
        start: how the filter was started: ``t0``, ``alignment`` (the static alignment's dict, or
            None), ``heading`` (``"pose"``, ``"course"``, ``"given"`` or ``"unknown"``), ``yaw`` and
            ``yaw_sigma`` (rad).
    """

    trajectory: Trajectory
    states: np.ndarray
    std: np.ndarray
    pose_cov: np.ndarray
    diagnostics: dict[str, np.ndarray]
    vme_unmatched: int
    odometry_frozen: np.ndarray = field(default_factory=lambda: np.zeros(0))
    encoder_check: str = "off"
    still: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))
    skipped_before_t0: int = 0
    monitor: dict[str, np.ndarray] = field(default_factory=dict)
    start: dict = field(default_factory=dict)

    def sensor(self, name: str) -> dict[str, np.ndarray]:
        """The diagnostics rows of one sensor."""
        if name not in DIAGNOSTIC_SENSORS:
            raise InputError(f"name: expected one of {DIAGNOSTIC_SENSORS}, got {name!r}")
        keep = self.diagnostics["sensor"] == name
        return {k: v[keep] for k, v in self.diagnostics.items()}

    def flagged(self, sensor: str | None = None, side: str | None = None) -> list[tuple[str, float, float]]:
        """The monitor's flagged windows merged into intervals ``(sensor, start, end)``: where a
        sensor's summed NIS left its interval, consecutive windows as one; optionally of one
        ``sensor``, and of one ``side``: ``"high"`` (above the interval: the filter overconfident,
        or the sensor off) or ``"low"`` (below it: the filter pessimistic)."""
        if sensor is not None and sensor not in DIAGNOSTIC_SENSORS:
            raise InputError(f"sensor: expected one of {DIAGNOSTIC_SENSORS} or None, got {sensor!r}")
        if side not in (None, "high", "low"):
            raise InputError(f"side: expected 'high', 'low' or None, got {side!r}")
        table = self.monitor
        if side is not None and table:
            table = dict(table)
            table["flagged"] = (
                table["statistic"] > table["upper"] if side == "high" else table["statistic"] < table["lower"]
            )
        return _merge_flagged(table, sensor)


def _monitor_table(out: dict, prefix: str = "monitor_") -> dict[str, np.ndarray]:
    codes = np.asarray(out[prefix + "sensor"], dtype=int)
    names = np.array([*DIAGNOSTIC_SENSORS, ""])
    table = {
        "sensor": names[codes],
        "t0": out[prefix + "t0"],
        "t1": out[prefix + "t1"],
        "statistic": out[prefix + "statistic"],
        "dof": out[prefix + "dof"].astype(int),
        "lower": out[prefix + "lower"],
        "upper": out[prefix + "upper"],
    }
    table["flagged"] = (table["statistic"] < table["lower"]) | (table["statistic"] > table["upper"])
    return table


def _merge_flagged(table: dict[str, np.ndarray], sensor: str | None) -> list[tuple[str, float, float]]:
    out: list[tuple[str, float, float]] = []
    if not table:
        return out
    names = table["sensor"]
    for name in dict.fromkeys(names):
        if sensor is not None and name != sensor:
            continue
        rows = np.flatnonzero(names == name)
        current: list | None = None
        for r in rows:
            if table["flagged"][r]:
                if current is None:
                    current = [name, float(table["t0"][r]), float(table["t1"][r])]
                else:
                    current[2] = float(table["t1"][r])
            elif current is not None:
                out.append(tuple(current))
                current = None
        if current is not None:
            out.append(tuple(current))
    return out


def consistency(
    result: FusionResult, truth: Trajectory, *, window_s: float = 10.0, probability: float = 0.99
) -> dict[str, np.ndarray]:
    """The NEES of the fused position of O against ``truth`` in windows of ``window_s``, as the
    monitor tests the NIS: per output time ``e^T P^-1 e`` with ``P`` the position covariance of O
    (the IMU point's, carried through the lever arm), summed over each window and tested against
    the two-sided ``probability`` chi-square interval. Returns the same table as
    :attr:`FusionResult.monitor` (``sensor`` is ``"nees"``); ``flagged`` marks the windows outside.

    Raises:
        InputError: a ``truth`` that is not a Trajectory, or that does not cover the estimate.
    """
    if not isinstance(truth, Trajectory):
        raise InputError(f"truth: expected a solero.Trajectory, got {type(truth).__name__}")
    traj = result.trajectory
    keep = (traj.t >= truth.t[0]) & (traj.t <= truth.t[-1])
    if keep.sum() < 2:
        raise InputError(
            f"truth: expected it to cover the estimate's times [{traj.t[0]}, {traj.t[-1]}], it spans [{truth.t[0]}, {truth.t[-1]}]"
        )
    t = traj.t[keep]
    err = traj.positions[keep] - truth.interpolate(t).positions
    cov = result.pose_cov[keep]
    att = result.states[keep][:, STATE["att"]]
    arm = _lever_arm_from_result(result)
    jac = _rotate_jacobian(att, arm)  # d(R l)/d att: O = p - R l
    pc = cov[:, :3, :3] - jac @ cov[:, 3:, :3] - cov[:, :3, 3:] @ np.swapaxes(jac, 1, 2)
    pc = pc + jac @ cov[:, 3:, 3:] @ np.swapaxes(jac, 1, 2)
    nees = np.einsum("ni,ni->n", err, np.linalg.solve(pc, err[..., None])[..., 0])
    out = _core.consistency_windows(
        np.ascontiguousarray(t), np.ascontiguousarray(nees), np.full(len(t), 3.0), float(window_s), float(probability)
    )
    table = _monitor_table(out)
    table["sensor"] = np.full(len(table["t0"]), "nees")
    table["nees"] = nees
    return table


def _lever_arm_from_result(result: FusionResult) -> np.ndarray:
    return np.asarray(result.start.get("lever_arm", np.zeros(3)), dtype=float)


def _rotate_jacobian(att: np.ndarray, arm: np.ndarray, eps: float = 1e-6) -> np.ndarray:
    """``d (R(att) arm) / d att`` ``(N, 3, 3)`` by central differences."""
    jac = np.zeros((len(att), 3, 3))
    for k in range(3):
        d = np.zeros(3)
        d[k] = eps
        jac[:, :, k] = (_rotations(att + d) @ arm - _rotations(att - d) @ arm) / (2 * eps)
    return jac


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
    static_init: bool = True,
    heading: str | float | None = "auto",
    align_to_imu: bool = False,
    output_every: int = 1,
    skip_frozen_encoders: bool = True,
    skip_before_t0: bool = True,
    monitor_window_s: float = 10.0,
    monitor_probability: float = 0.99,
) -> FusionResult:
    """Fuses a log's sensors in one call into Rust.

    Args:
        log: a :class:`~solero.SensorLog` with ``imu`` (``gyro``, ``accel``) and ``inclinometer``
            (``roll``, ``pitch``) streams and what odometry needs (``encoders``, ``joints``), or a
            ``gnss`` stream for ``"gnss"``.
        sensors: which to fuse, from :data:`SENSORS` (``"gnss"``: the log's ``gnss`` stream through
            :func:`solero.io.gnss_fixes`, in local ENU at ``log.meta["enu_origin"]``; ``"position"``:
            the ``fixes`` given).
        params: the model (default :func:`params_for` the log, which sets the IMU's mounting).
        odometry: the odometry trajectory (default: 3D-Odometry of ``log``).
        odometry_every: odometry cycles per measurement (see :func:`odometry_measurements`).
        vme: VME motions as a dict of arrays: ``t0`` ``(M,)``, ``t1`` ``(M,)``, ``translation``
            ``(M, 3)`` and ``rotation`` ``(M, 3)`` (rotation vector) of ``body_prev_from_body_curr``,
            ``cov`` ``(M, 6, 6)`` (translation first), and ``images`` ``(K,)``: the times of the images
            without a motion (the first one, and where VME could not estimate).
        fixes: position fixes ``(t (K,), position (K, 3), cov (K, 3, 3))`` (world frame, m, m²).
        t0, x0, P0: the start (default: the first measurement's time, and :func:`initial_state`
            at ``log.meta["initial_pose"]``, with the static alignment and the heading below).
        static_init: from a stationary start (the still detector's prefix of the IMU stream, at
            least 1 s), take the gyro biases (also as the biases' Gauss-Markov means) and, without
            an initial pose, roll and pitch from the data (:func:`static_alignment`). Off: the
            parameters' bias means and a level start.
        heading: the start heading where no initial pose gives it: ``"auto"`` takes it from the
            first course over ground of the fixes (:func:`heading_from_course`; the rover drives
            forwards along its body x axis), else leaves it unknown (yaw 0, sigma pi); a number is
            the yaw (rad, world frame); None: yaw 0 with :func:`initial_state`'s small sigma.
        align_to_imu: apply every other sensor's measurement at the latest IMU time at or before it
            (at most one IMU period late), so that the filter predicts only from IMU sample to IMU
            sample. Off by default (measured on the simulated sharp edges: the goal error grows).
        (the log's ``commands`` stream, ``speed`` m/s and ``curvature`` 1/m, tells the still detector
        when the rover was told to move: it is not still then, whatever its IMU says.)
        skip_frozen_encoders: leave out the odometry measurements over encoder samples that
            :func:`solero.odometry.frozen_encoders` flags (needs the log's ``encoders`` and
            ``commands``; their times are in :attr:`FusionResult.odometry_frozen`, and
            :attr:`FusionResult.encoder_check` says whether the check could run).
        output_every: record the state after every ``output_every``-th distinct time (and the
            last); the diagnostics keep every update. The output is 768 bytes per record, so a
            10-minute 200 Hz log is about 90 MB at 1 and under 5 MB at 20 (10 Hz).
        skip_before_t0: leave out (and count, :attr:`FusionResult.skipped_before_t0`) measurements
            before ``t0`` instead of refusing them (a real log's sensors start at different times).
        monitor_window_s, monitor_probability: the NIS monitor's windows (s) and the two-sided
            probability of its chi-square intervals (:attr:`FusionResult.monitor`).

    Raises:
        InputError: an unknown sensor, a missing stream, bad shapes, non-finite values, or
            measurements before ``t0`` with ``skip_before_t0=False``.
        NumericalError: the filter diverged (its covariance stopped being positive definite).
    """
    if isinstance(output_every, bool) or not isinstance(output_every, (int, np.integer)) or output_every < 1:
        raise InputError(f"output_every: expected an integer >= 1, got {output_every!r}")
    sensors = tuple(sensors)
    for s in sensors:
        if s not in SENSORS:
            raise InputError(f"sensors: expected names from {SENSORS}, got {s!r}")
    for name, flag in (("static_init", static_init), ("skip_before_t0", skip_before_t0)):
        if not isinstance(flag, bool):
            raise InputError(f"{name}: expected True or False, got {flag!r}")
    if log is not None and not isinstance(log, SensorLog):
        raise InputError(f"log: expected a solero.SensorLog, got {type(log).__name__}")
    params = params if params is not None else params_for(log)

    def need(stream: str) -> None:
        if log is None or stream not in log:
            have = list(log.streams) if log is not None else []
            raise InputError(f"log: fusing {sensors} needs a {stream!r} stream; the log has {have}")

    # the log's arrays as they are (C-contiguous float64, read in place by the core): a long log's
    # IMU is not copied into one (N, 6) array first
    imu_t, gyro, accel = np.zeros(0), _empty(3), _empty(3)
    if "imu" in sensors:
        need("imu")
        imu_t, gyro, accel = log.imu.t, log.imu.gyro, log.imu.accel
    incl_t, incl = np.zeros(0), _empty(2)
    if "inclinometer" in sensors:
        need("inclinometer")
        incl_t, incl = log.inclinometer.t, np.column_stack([log.inclinometer.roll, log.inclinometer.pitch])
    odo_t, odo, frozen_t, encoder_check = np.zeros(0), _empty(4), np.zeros(0), "off"
    if "odometry" in sensors:
        if odometry is None:
            need("encoders")
            odometry = _odometry.run(log, "3d")
        odo_t, odo = odometry_measurements(odometry, odometry_every)
        if skip_frozen_encoders:
            missing = [s for s in ("encoders", "commands") if log is None or s not in log]
            if missing:
                encoder_check = f"not checked: the log has no {' or '.join(map(repr, missing))} stream"
            else:
                odo_t, odo, frozen_t = _without_frozen(log, odometry, odometry_every, odo_t, odo)
                encoder_check = "checked"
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
    if "position" in sensors and "gnss" in sensors:
        raise InputError(
            "sensors: 'position' (fixes=) and 'gnss' (the log's gnss stream) are both position fixes; choose one"
        )
    if "gnss" in sensors:
        need("gnss")
        fixes = gnss_fixes(log)
    if "position" in sensors or "gnss" in sensors:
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
    start: dict = {"t0": float(t0), "alignment": None, "heading": "given" if x0 is not None else None}
    start["lever_arm"] = _lever_arm(params)
    if x0 is None or P0 is None:
        params, x_default, p_default = _start(
            log, params, imu_t, gyro, accel, pos_t, pos, pos_cov, odometry, static_init, heading, float(t0), start
        )
        x0 = x_default if x0 is None else x0
        P0 = p_default if P0 is None else P0
    f = RoverFilter(float(t0), np.asarray(x0, dtype=float), np.asarray(P0, dtype=float), params)
    c = np.ascontiguousarray
    commands = {}
    if log is not None and "commands" in log:
        cmd = log.commands  # a standard stream: speed and curvature are there, finite
        speed, curvature = np.asarray(cmd.speed, dtype=float), np.asarray(cmd.curvature, dtype=float)
        commands = {"cmd_t": c(cmd.t, dtype=float), "cmd": c(np.column_stack([speed, speed * curvature]))}
    out = _core.fusion_run(
        f,
        c(imu_t, dtype=float),
        c(gyro, dtype=float),
        c(accel, dtype=float),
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
        bool(skip_before_t0),
        float(monitor_window_s),
        float(monitor_probability),
        **commands,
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
    return FusionResult(
        traj,
        x,
        np.sqrt(out["var"]),
        out["pose_cov"],
        diagnostics,
        int(out["vme_unmatched"]),
        frozen_t,
        encoder_check,
        out["still"],
        int(out["skipped_before_t0"]),
        _monitor_table(out),
        start,
    )


def static_alignment(
    t: np.ndarray,
    gyro: np.ndarray,
    accel: np.ndarray,
    params: _core.FilterParams | None = None,
    *,
    min_s: float = 1.0,
    max_s: float = 60.0,
) -> dict | None:
    """The still start of an IMU stream and what it tells: ``t_start``, ``t_end`` (s) and
    ``samples`` of the still prefix (windows of ``still_window_s`` whose mean rate and specific
    force agree with the prefix's, at the chi-square 99.9 % point, the noise measured in the data),
    ``gyro_bias`` (its gyro mean, rad/s: the turn-on bias), ``gyro_std``, ``accel_std`` (the noise
    per sample, a measurement of ``gyro_sigma`` and ``accel_sigma``), ``roll``, ``pitch`` (rad, from
    the mean specific force) and ``gravity`` (its norm, m/s²), all in the body frame (``params``'
    mounting rotation applied). None if the log does not start still for ``min_s``, or if its
    gyro mean exceeds 0.1 rad/s (a turn, not a bias).
    """
    params = params if params is not None else FilterParams()
    c = np.ascontiguousarray
    return _core.static_alignment(
        c(t, dtype=float), c(gyro, dtype=float), c(accel, dtype=float), params, float(min_s), float(max_s)
    )


def heading_from_course(
    imu_t: np.ndarray,
    gyro: np.ndarray,
    fixes: tuple[np.ndarray, np.ndarray, np.ndarray],
    alignment: dict | None = None,
    params: _core.FilterParams | None = None,
) -> tuple[float, float] | None:
    """The yaw at ``imu_t[0]`` from the first course over ground of the fixes (ENU, on the IMU's
    clock): the course of the first chord between consecutive fixes driven at >= 5 cm/s over >= 0.2
    m, minus the heading the gyros (bias from ``alignment``, or none) turned through by then.
    Returns ``(yaw, sigma)`` in rad, or None without such a chord."""
    params = params if params is not None else FilterParams()
    bias, roll, pitch = np.zeros(3), 0.0, 0.0
    if alignment is not None:
        bias, roll, pitch = np.asarray(alignment["gyro_bias"], dtype=float), alignment["roll"], alignment["pitch"]
    c = np.ascontiguousarray
    psi = _core.integrated_heading(
        c(imu_t, dtype=float), c(gyro, dtype=float), c(bias), float(roll), float(pitch), params
    )
    ft, fp = c(fixes[0], dtype=float), c(fixes[1], dtype=float)
    chords = _core.course_chords(ft, fp)
    sigma = float(np.sqrt(np.median(np.asarray(fixes[2])[:, 0, 0] + np.asarray(fixes[2])[:, 1, 1]) / 2))
    return _core.heading_from_course(c(imu_t, dtype=float), psi, chords, max(sigma, 1e-3), ft, fp)


def clock_offset(
    imu_t: np.ndarray,
    gyro: np.ndarray,
    fix_t: np.ndarray,
    fix_p: np.ndarray,
    *,
    accel: np.ndarray | None = None,
    search: tuple[float, float] = (-10.0, 10.0),
    step: float = 0.05,
    params: _core.FilterParams | None = None,
) -> tuple[float, float] | None:
    """The offset ``d`` (s) between two clocks, the fixes' time being the IMU's plus ``d``: where the
    gyro-integrated heading best follows the course over ground of the fixes (ENU positions)
    between consecutive fixes, searched over ``search`` by ``step`` and refined. Returns ``(d,
    rms)``, the RMS (rad) of course minus heading at ``d``, or None with fewer than 3 chords.
    Subtract ``d`` from the fixes' times to put them on the IMU's clock. With ``accel``, the gyro
    bias of a still start (:func:`static_alignment`) is removed first."""
    params = params if params is not None else FilterParams()
    c = np.ascontiguousarray
    t = c(imu_t, dtype=float)
    al = static_alignment(t, gyro, accel, params) if accel is not None else None
    bias = np.asarray(al["gyro_bias"]) if al else np.zeros(3)
    psi = _core.integrated_heading(t, c(gyro, dtype=float), c(bias), 0.0, 0.0, params)
    chords = _core.course_chords(c(fix_t, dtype=float), c(fix_p, dtype=float))
    return _core.clock_offset(t, psi, chords, float(search[0]), float(search[1]), float(step))


def _first_motion(log: SensorLog | None, odometry: Trajectory | None, params: _core.FilterParams) -> float:
    """The first time the log's commands or its odometry say the rover moves (inf if neither)."""
    d = params.to_dict()
    t = np.inf
    if log is not None and "commands" in log:
        moving = np.abs(np.asarray(log.commands.speed, dtype=float)) > d["still_odometry_speed"]
        if moving.any():
            t = min(t, float(log.commands.t[np.argmax(moving)]))
    if odometry is not None and len(odometry) > 1:
        moved = np.linalg.norm(odometry.positions - odometry.positions[0], axis=1) > 0.005
        if moved.any():
            t = min(t, float(odometry.t[np.argmax(moved)]))
    return t


def _start(
    log: SensorLog | None,
    params: _core.FilterParams,
    imu_t: np.ndarray,
    gyro: np.ndarray,
    accel: np.ndarray,
    pos_t: np.ndarray,
    pos: np.ndarray,
    pos_cov: np.ndarray,
    odometry: Trajectory | None,
    static_init: bool,
    heading: str | float | None,
    t0: float,
    start: dict,
) -> tuple[_core.FilterParams, np.ndarray, np.ndarray]:
    """The default start of :func:`run`: the initial pose (meta, odometry, or the first fix), the
    static alignment, the heading; returns the parameters (with the aligned bias means), x0 and P0."""
    if isinstance(heading, str) and heading != "auto":
        raise InputError(f"heading: expected 'auto', a yaw in rad or None, got {heading!r}")
    if heading is not None and not isinstance(heading, str) and not np.isfinite(heading):
        raise InputError(f"heading: expected a finite yaw in rad, got {heading!r}")
    pose = log.meta.get("initial_pose") if log is not None else None
    if pose is None and odometry is not None:
        pose = np.concatenate([odometry.positions[0], odometry.quaternions[0]])
    known_pose = pose is not None
    kw: dict = {}
    use = imu_t >= t0
    al = None
    # the still start ends where the rover is told to move or its odometry moves (the alignment's
    # test of the IMU's means cannot tell rest from driving at a constant speed)
    t_move = _first_motion(log, odometry, params)
    prefix = use & (imu_t < t_move)
    if static_init and prefix.sum() > 1:
        al = static_alignment(imu_t[prefix], gyro[prefix], accel[prefix], params)
    if al is not None:
        b = al["gyro_bias"]
        params = _with(params, gyro_bias_mean_x=b[0], gyro_bias_mean_y=b[1], gyro_bias_mean_z=b[2])
        p = params.to_dict()
        kw["gyro_bias"] = b
        # the mean over the prefix: its own noise, and a floor for the bias's drift since
        kw["gyro_bias_sigma"] = float(np.sqrt(p["gyro_sigma"] ** 2 / al["samples"] * 4 + 1e-10))
        start["alignment"] = al
    yaw, yaw_sigma, how = 0.0, None, "pose" if known_pose else None
    if not known_pose:
        position = np.zeros(3)
        if len(pos_t):
            k = int(np.argmin(np.abs(pos_t - t0)))
            position = pos[k]
            fix_sigma = float(np.sqrt(np.max(np.diag(pos_cov[k].reshape(3, 3)))))
            # at rest the fix is where the rover is; moving, it is up to a fix interval away
            kw["position_sigma"] = 2.0 * fix_sigma if al is not None else fix_sigma + 0.05
        roll = al["roll"] if al else 0.0
        pitch = al["pitch"] if al else 0.0
        if heading == "auto":
            found = None
            if len(pos_t) and len(imu_t):
                found = heading_from_course(imu_t[use], gyro[use], (pos_t, pos, pos_cov.reshape(-1, 3, 3)), al, params)
            if found is not None:
                yaw, yaw_sigma, how = float(found[0]), float(found[1]), "course"
            else:
                yaw, yaw_sigma, how = 0.0, float(np.pi), "unknown"
        elif heading is not None:
            yaw, how = float(heading), "given"
        else:
            how = "default"
        q = _core.quat_from_euler_zyx(np.array([[roll, pitch, yaw]]))[0]
        pose = np.concatenate([position, q])
        if al:
            kw["attitude_sigma"] = 0.01
    if yaw_sigma is not None:
        kw["yaw_sigma"] = yaw_sigma
    x0, P0 = initial_state(pose, params=params, **kw)
    start.update(heading=how, yaw=float(x0[STATE["att"]][2]), yaw_sigma=float(np.sqrt(P0[8, 8])))
    return params, x0, P0


def _without_frozen(
    log: SensorLog, odometry: Trajectory, every: int, odo_t: np.ndarray, odo: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The odometry measurements without those whose interval holds a frozen encoder sample, and
    the times of those left out."""
    frozen = _odometry.frozen_encoders(log)
    if not frozen.any():
        return odo_t, odo, np.zeros(0)
    ends = odometry.t[:: int(every)]
    hits = np.searchsorted(ends, log.encoders.t[frozen], side="left")  # interval (ends[k-1], ends[k]]
    bad = np.zeros(len(odo_t), bool)
    bad[np.clip(hits - 1, 0, len(odo_t) - 1)[(hits >= 1) & (hits <= len(odo_t))]] = True
    return odo_t[~bad], odo[~bad], odo_t[bad]
