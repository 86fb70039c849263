"""Type stubs of ``solero._core``, the Rust extension (kept by hand; a test checks it matches).

Every function validates its arrays: float64 (int64 for index pairs) of the stated shape, finite.
Any other input raises :class:`solero.errors.InputError` (a ``ValueError``) naming the argument.
Poses are ``(N, 7)`` rows ``x y z qw qx qy qz``; quaternions ``(w, x, y, z)``.

Threads: the classes with state (``Odometry``, ``InformationFilter``, ``RoverFilter``,
``StereoVME``, ``TorqueOptimizer``) may be shared between threads. Calls on one object serialise
(each runs whole on the state the previous call left, in the order the threads reach it; long ones
release the GIL meanwhile); ``RoverGeometry`` and ``FilterParams`` are immutable. Should a call
ever fail inside solero with a panic, the object refuses further use with a ``RuntimeError``.
"""

import numpy as np
import numpy.typing as npt

F64 = npt.NDArray[np.float64]
I64 = npt.NDArray[np.int64]

__version__: str
WHEEL_NAMES: list[str]

def quat_to_rotation_matrix(q_wxyz: F64) -> F64:
    """Rotation matrices ``(N, 3, 3)`` of quaternions ``(N, 4)`` ``(w, x, y, z)`` (normalised first).

    Raises:
        InputError: wrong shape or dtype, NaN/infinity, or a zero quaternion.
    """

def rotation_matrix_to_quat(matrix: F64) -> F64:
    """Unit quaternions ``(N, 4)`` ``(w, x, y, z)`` of rotation matrices ``(N, 3, 3)``.

    Raises:
        InputError: a matrix that is not a rotation within 1e-4 (|R^T R - I|), or det <= 0.
    """

def euler_zyx_from_quat(q_wxyz: F64) -> F64:
    """Roll, pitch, yaw ``(N, 3)`` (Z-Y-X, radians) of quaternions ``(N, 4)``; pitch in [-pi/2, pi/2].

    Raises:
        InputError: wrong shape or dtype, NaN/infinity, or a zero quaternion.
    """

def quat_from_euler_zyx(rpy: F64) -> F64:
    """Quaternions ``(N, 4)`` of roll, pitch, yaw ``(N, 3)``: ``R = Rz(yaw) Ry(pitch) Rx(roll)``."""

def associate(t_a: F64, t_b: F64, max_dt: float, offset: float = 0.0) -> I64:
    """Index pairs ``(M, 2)`` matching ``t_a`` to ``t_b + offset`` by nearest time within ``max_dt`` (s),
    searching from the shorter stream (evo's association).

    Raises:
        InputError: non-increasing or non-finite timestamps, a negative ``max_dt``, or no match.
    """

def umeyama(x: F64, y: F64, with_scale: bool = False) -> tuple[F64, F64, float]:
    """Least-squares similarity ``y = s R x + t`` of points ``(N, 3)``: ``(R (3, 3), t (3,), s)``.

    Raises:
        InputError: mismatched lengths, fewer than 2 points, or collinear points.
    """

def align_poses(est: F64, reference: F64, align: str, n_align: int | None = None) -> tuple[F64, F64, F64, float]:
    """The estimate ``(N, 7)`` aligned to the paired reference ``(N, 7)`` with ``align`` in
    ``"none" | "origin" | "se3" | "sim3" | "scale"``: ``(aligned (N, 7), R (3, 3), t (3,), s)``.

    Raises:
        InputError: unknown mode, mismatched lengths, a bad ``n_align``, or a degenerate fit.
    """

def ape(est: F64, reference: F64, relation: str = "translation") -> F64:
    """Absolute pose errors ``(N,)`` of ``E_i = Q_i^-1 P_i``; ``relation`` in ``"translation"`` (m),
    ``"rotation_rad"``, ``"rotation_deg"``, ``"rotation_part"``, ``"full"``.

    Raises:
        InputError: unknown relation, mismatched or empty inputs.
    """

def relative_pairs(
    poses_: F64, delta: float, unit: str = "frames", rel_tol: float = 0.1, all_pairs: bool = False
) -> I64:
    """RPE pose pairs ``(M, 2)`` on ``poses_`` ``(N, 7)``, ``delta`` apart in ``unit`` (``"frames"`` or
    ``"m"``), as evo chooses them.

    Raises:
        InputError: a non-positive or fractional-frame delta, or a delta that selects no pair.
    """

def rpe(est: F64, reference: F64, pairs: I64, relation: str = "translation") -> F64:
    """Relative pose errors ``(M,)`` of ``E_ij = (Q_i^-1 Q_j)^-1 (P_i^-1 P_j)`` over ``pairs`` ``(M, 2)``.

    Raises:
        InputError: unknown relation, mismatched inputs, or out-of-range pair indices.
    """

def segment_drift(est: F64, reference: F64, lengths: F64, step: int = 10) -> dict[str, F64]:
    """KITTI-devkit segment drift: ``(S,)`` arrays ``first``, ``last``, ``length`` (m),
    ``translation_per_m`` and ``rotation_per_m`` (rad/m).

    Raises:
        InputError: bad lengths or step, or a reference path shorter than every length.
    """

def interpolate_poses(times: F64, poses_: F64, query: F64) -> F64:
    """Poses ``(M, 7)`` at ``query`` times within ``[times[0], times[-1]]``: linear positions, slerp.

    Raises:
        InputError: mismatched inputs, non-increasing times, or a query outside the span.
    """

def goal_error(t_est: F64, est: F64, t_ref: F64, reference: F64, align: str = "origin") -> dict[str, object]:
    """The paper's error at the goal: ``path_length`` (m), ``heading_change`` (rad), ``position_error``
    ``(3,)`` (m, estimate minus truth, world frame) and ``yaw_error`` (rad, wrapped).

    Raises:
        InputError: fewer than 2 estimated poses, times outside the reference span, or an alignment
            other than ``"origin"``/``"none"``.
    """

class RoverGeometry:
    """The chassis geometry of a SOLERO-type rover: body frame (x forward, y left, z up, origin at the
    rover centre O between the bogie pivots), nominal pose, SI units. ``solero.sim.load_geometry()``
    measures it from the MuJoCo model; ``RoverGeometry(**geometry.to_dict())`` rebuilds one.

    Raises:
        InputError: a non-positive length, mass or torque, a non-finite point, or a layout the
            algorithms do not assume (front wheel ahead, rear wheel behind, left wheels at y > 0, ...).
    """

    def __init__(
        self,
        *,
        wheel_radius_m: float,
        wheel_positions: list[list[float]] | F64,
        bogie_pivots: list[list[float]] | F64,
        bogie_half_length_m: float,
        fork_upper_pivot: list[float],
        fork_lower_pivot: list[float],
        fork_upper_pin: list[float],
        fork_lower_pin: list[float],
        fork_steering_axis: list[float],
        rear_steering_axis: list[float],
        mass_kg: float,
        centre_of_mass: list[float],
        max_wheel_torque_nm: float,
    ) -> None: ...
    @property
    def wheel_radius_m(self) -> float:
        """Wheel radius, m."""
    @property
    def wheel_positions(self) -> F64:
        """Wheel centres ``(6, 3)``, m, in ``WHEEL_NAMES`` order."""
    @property
    def bogie_pivots(self) -> F64:
        """Bogie pivots ``(2, 3)`` [left, right], m."""
    @property
    def bogie_half_length_m(self) -> float:
        """Pivot to each wheel carrier along x, m."""
    @property
    def mass_kg(self) -> float:
        """Total mass, kg."""
    @property
    def max_wheel_torque_nm(self) -> float:
        """Largest motor torque at a wheel, N·m."""
    @property
    def wheelbase_m(self) -> float:
        """Front to rear wheel along x, m."""
    @property
    def track_m(self) -> float:
        """Left to right bogie wheels along y, m."""
    def to_dict(self) -> dict[str, object]:
        """Every field as floats and lists (JSON-serialisable)."""

def wheel_setpoints(geometry: RoverGeometry, speed: float, curvature: float) -> tuple[F64, float, float]:
    """Wheel speeds ``(6,)`` (rad/s) and steering angles (front, rear) (rad) rolling every wheel about
    one centre of rotation, for O moving at ``speed`` (m/s) on a path of ``curvature`` (1/m, + left).

    Raises:
        InputError: a non-finite speed or curvature.
    """

def wheel_contact_summary(
    wheel: np.ndarray, point: F64, normal: F64, normal_force: F64
) -> tuple[F64, F64, F64, np.ndarray, F64]:
    """The wheels' contacts summed per wheel (the simulator's truth): ``wheel`` ``(K,)`` int64 wheel
    indices, ``point`` and ``normal`` ``(K, 3)`` (world frame, the normal from the ground to the
    wheel), ``normal_force`` ``(K,)`` N. Returns ``force (6,)`` (N), ``point (6, 3)`` (force-weighted
    mean, the plain mean without force), ``normal (6, 3)`` (unit, zero without a contact),
    ``count (6,)`` and ``spread (6,)`` (the widest angle between two of a wheel's normals, rad).

    Raises:
        InputError: arrays of different lengths, a wheel index outside 0-5, or a non-finite value.
    """

def odometry_run(
    geometry: RoverGeometry,
    method: str,
    t: F64,
    wheel_angle: F64,
    bogie: F64,
    fork: F64,
    steering: F64,
    roll: F64,
    pitch: F64,
    initial_pose: F64 | None = None,
    min_link_rotation_rad: float = 2e-4,
    min_contact_motion_m: float = 2e-4,
    min_step_m: float = 8e-3,
    ground_change_rad2_per_m: float = 3.0,
    rolling_noise: float = 0.03,
    max_contact_angle_rad: float = 0.9,
    ground_memory_m: float = 0.0,
    link_rotation_noise_rad: float = 1.7e-3,
    heading_from_steering: bool = False,
    bogie_slip_ratio: float = 1.3,
    track_scale: float = 1.0,
) -> dict[str, npt.NDArray[np.float64] | npt.NDArray[np.bool_]]:
    """3D-Odometry (``method="3d"``) or the standard method over ``N`` cycles: ``t (N,)`` s,
    ``wheel_angle (N, 6)``, ``bogie (N, 2)``, ``fork (N,)``, ``steering (N, 2)``, ``roll (N,)``, ``pitch (N,)`` rad;
    ``initial_pose (1, 7)``; a kinematic step is committed every ``min_step_m`` of rolling. Returns ``poses (N, 7)``, ``contact_angle (N, 6)`` (rad),
    ``contact_updated (N, 6)``, ``displacement (N, 3)`` (m, world) and ``yaw_change (N,)`` (rad).

    Raises:
        InputError: an unknown method, mismatched lengths, NaN, non-increasing times, bad settings.
    """

def odometry_default_settings() -> dict[str, float | bool | str]:
    """The Rust defaults of every odometry setting by keyword (``method`` is ``"3d"``): what the
    keyword defaults of ``odometry_run``, ``Odometry`` and ``solero.odometry`` repeat."""

def fork_front_wheel(geometry: RoverGeometry, q: float) -> F64:
    """The front wheel centre ``(3,)`` in the body frame (m) at fork angle ``q`` (rad).

    Raises:
        InputError: a non-finite angle, or one at which the four-bar cannot close.
    """

class Odometry:
    """3D-Odometry or the standard method fed one cycle at a time (see ``odometry_run``).
    Thread-safe: calls from several threads serialise.

    Raises:
        InputError: an unknown method, a bad geometry or settings.
    """

    def __init__(
        self,
        geometry: RoverGeometry,
        method: str = "3d",
        initial_pose: F64 | None = None,
        min_link_rotation_rad: float = 2e-4,
        min_contact_motion_m: float = 2e-4,
        min_step_m: float = 8e-3,
        ground_change_rad2_per_m: float = 3.0,
        rolling_noise: float = 0.03,
        max_contact_angle_rad: float = 0.9,
        ground_memory_m: float = 0.0,
        link_rotation_noise_rad: float = 1.7e-3,
        heading_from_steering: bool = False,
        bogie_slip_ratio: float = 1.3,
        track_scale: float = 1.0,
    ) -> None: ...
    def update(
        self,
        t: float,
        wheel_angle: list[float],
        bogie: list[float],
        fork: float,
        steering: list[float],
        roll: float,
        pitch: float,
    ) -> dict[str, object]:
        """Takes one cycle (s, rad); returns ``pose (7,)``, ``displacement (3,)``, ``yaw_change``,
        ``contact_angle (6,)`` and ``contact_updated`` (6 bools).

        Raises:
            InputError: NaN readings or a timestamp not after the previous one.
        """
    @property
    def pose(self) -> F64:
        """The current pose ``(7,)``."""
    @property
    def contact_angles(self) -> F64:
        """The current contact angles ``(6,)``, rad."""

class InformationFilter:
    """The Extended Information Filter (information matrix ``Y = P^-1``, vector ``y = Y x``).
    Thread-safe: calls from several threads serialise.

    Raises:
        InputError: a covariance that is not symmetric positive definite, or mismatched shapes.
    """

    def __init__(self, x0: F64, p0: F64) -> None: ...
    @property
    def x(self) -> F64:
        """The mean ``(n,)``."""
    @property
    def P(self) -> F64:
        """The covariance ``(n, n)``."""
    @property
    def Y(self) -> F64:
        """The information matrix ``(n, n)``."""
    @property
    def y(self) -> F64:
        """The information vector ``(n,)``."""
    def predict(self, x_pred: F64, F: F64, Q: F64) -> None:
        """Prediction to ``x_pred`` ``(n,)`` with Jacobian ``F`` and process noise ``Q`` ``(n, n)``.

        Raises:
            InputError: wrong shapes, NaN, or a predicted covariance that is not positive definite.
        """
    def update(self, z: F64, hx: F64, H: F64, R: F64, gate: float | None = None) -> dict[str, object]:
        """Generic update: ``z`` ``(m,)``, the model at the current mean ``hx`` ``(m,)``, its Jacobian
        ``H`` ``(m, n)``, noise ``R`` ``(m, m)``; a NIS above ``gate`` rejects the measurement.
        Returns ``innovation`` ``(m,)``, ``nis`` and ``accepted``.

        Raises:
            InputError: wrong shapes, NaN, a noise or innovation covariance not positive definite.
        """

STATE_LAYOUT: list[tuple[str, int, int]]

#: The sensors' names in the order of the diagnostics' sensor codes.
SENSOR_NAMES: list[str]

class FilterParams:
    """The rover filter's process model, sensor noise, motion constraints and gates (see
    :mod:`solero.fusion`; every default and unit: ``FilterParams().to_dict()`` and the Rust core's
    ``fusion::params`` and ``fusion::still``).

    Keywords: ``gyro_input``, ``accel_input``, ``accel_noise_from_window``, ``velocity_turns_with_heading``
    (bools: how the IMU enters, and whether the velocity turns with the heading); ``rate_tau_s``, ``rate_sigma``, ``acceleration_tau_s``, ``acceleration_sigma``,
    ``gyro_bias_tau_s``, ``gyro_bias_sigma``, ``accel_bias_tau_s``, ``accel_bias_sigma``,
    ``gyro_scale_tau_s``, ``gyro_scale_sigma``, ``odometry_scale_tau_s``, ``odometry_scale_sigma``
    (Gauss-Markov processes, s and the state's unit); ``position_noise``, ``velocity_noise``,
    ``attitude_noise`` (white densities), ``gravity``, ``gyro_sigma``, ``accel_sigma`` (per sample),
    ``inclinometer_sigma``, ``odometry_sigma``, ``odometry_accel_gain``, ``odometry_rate_gain``,
    ``odometry_yaw_sigma``, ``odometry_yaw_gain``; ``lever_arm_x/y/z`` (the IMU's position relative to
    O, body frame, m), ``imu_qw``, ``imu_qx``, ``imu_qy``, ``imu_qz`` (``body_from_imu``, a unit
    quaternion), ``antenna_x/y/z`` (the point position fixes measure, m), ``gyro_bias_mean_x/y/z``,
    ``accel_bias_mean_x/y/z`` (what the biases revert to); the motion constraints ``zero_velocity``,
    ``stop_opens_velocity``, ``nonholonomic``, ``nonholonomic_with_odometry`` (bools), ``zero_velocity_sigma``,
    ``zero_rate_sigma``, ``nonholonomic_sigma_y``, ``nonholonomic_sigma_z``, ``constraint_period_s``,
    ``still_window_s``, ``still_gyro_ratio``, ``still_accel_ratio``, ``still_shift_ratio``,
    ``still_odometry_speed``, ``still_odometry_rate``, ``manoeuvre_s``,
    ``manoeuvre_acceleration_sigma``, ``manoeuvre_velocity_noise``, ``manoeuvre_window_s``,
    ``manoeuvre_probability``, ``velocity_noise_adapt_s``, ``velocity_noise_min_scale`` (the speed's
    wander learnt from the position fixes); the gates ``gate_gyro``, ``gate_accel``, ``gate_inclinometer``,
    ``gate_odometry``, ``gate_vme``, ``gate_position``, ``gate_zero_velocity``,
    ``gate_nonholonomic`` (NIS thresholds or None).

    Raises:
        InputError: an unknown keyword, a value of the wrong type or out of its range, or a mounting
            quaternion that is not of unit norm.
    """

    def __init__(self, **kwargs: float | bool | None) -> None: ...
    def to_dict(self) -> dict[str, float | bool | None]:
        """Every parameter by name."""

class RoverFilter:
    """The rover's EIF over the paper's 30-value state (see :mod:`solero.fusion`), online.

    Every update predicts to its time first; a time before the filter's is an ``InputError``, a
    covariance the filter's own arithmetic breaks a ``NumericalError``. Updates return
    ``innovation``, ``nis`` and ``accepted``. Thread-safe: calls from several threads serialise
    (``fusion_run`` starts from a copy of the filter taken at its start).
    """

    def __init__(self, t0: float, x0: F64, P0: F64, params: FilterParams | None = None) -> None: ...
    @property
    def t(self) -> float:
        """The filter's time, s."""
    @property
    def x(self) -> F64:
        """The mean ``(30,)``."""
    @property
    def P(self) -> F64:
        """The covariance ``(30, 30)``."""
    @property
    def Y(self) -> F64:
        """The information matrix ``(30, 30)``."""
    @property
    def y(self) -> F64:
        """The information vector ``(30,)``."""
    @property
    def velocity_scale(self) -> float:
        """The scale on ``velocity_noise`` learnt from the position fixes' NIS, in
        ``[velocity_noise_min_scale, 1]``."""
    @property
    def clone_time(self) -> float | None:
        """The time of the image whose pose the clone holds (None before the first image)."""
    def predict_to(self, t: float) -> None:
        """Predicts to ``t`` (no-op at the filter's time)."""
    def update_imu(self, t: float, gyro: F64, accel: F64) -> dict[str, object]:
        """IMU sample: ``gyro`` ``(3,)`` rad/s, ``accel`` ``(3,)`` m/s² in the IMU's frame (rotated into
        the body by the mounting). Returns ``gyro`` and ``accel`` (their update reports, or None where
        that half drives the prediction), ``still`` (the still detector's decision) and
        ``constraints`` ({name: report} of the zero-velocity, zero-rate and non-holonomic updates
        applied)."""
    def still_intervals(self) -> F64:
        """The still intervals ``(K, 2)`` (start, end; s) the detector has found so far."""
    def update_inclinometer(self, t: float, roll: float, pitch: float) -> dict[str, object]:
        """Inclinometer roll and pitch, rad."""
    def update_odometry(self, t: float, velocity: F64, yaw_rate: float) -> dict[str, object]:
        """3D-Odometry over one cycle: body-frame velocity of O ``(3,)`` m/s and yaw rate rad/s."""
    def mark_image(self, t: float) -> None:
        """A camera image at ``t``: the next VME motion starts from the pose at ``t``."""
    def update_vme(self, t0: float, t1: float, translation: F64, rotation: F64, cov: F64) -> dict[str, object]:
        """VME motion ``body_prev_from_body_curr`` from image ``t0`` to ``t1`` (translation ``(3,)``,
        rotation vector ``(3,)``, covariance ``(6, 6)``, translation first); gated by ``gate_vme``.

        Raises:
            InputError: ``t0`` is not the time of the filter's clone (``mark_image(t0)`` first).
        """
    def update_position(self, t: float, position: F64, cov: F64) -> dict[str, object]:
        """A position fix ``(3,)`` (world, m) with covariance ``(3, 3)``."""
    def update(self, t: float, z: F64, hx: F64, H: F64, R: F64, gate: float | None = None) -> dict[str, object]:
        """Generic update at the filter's time ``t`` (``predict_to(t)`` first, and evaluate ``hx``
        ``(m,)`` and ``H`` ``(m, 30)`` at the predicted mean); noise ``R`` ``(m, m)``."""

def fusion_run(
    filter: RoverFilter,
    imu_t: F64,
    gyro: F64,
    accel: F64,
    incl_t: F64,
    incl: F64,
    odo_t: F64,
    odo: F64,
    image_t: F64,
    vme_t0: F64,
    vme_t1: F64,
    vme: F64,
    vme_cov: F64,
    pos_t: F64,
    pos: F64,
    pos_cov: F64,
    output_every: int = 1,
    skip_before_t0: bool = True,
    monitor_window_s: float = 10.0,
    monitor_probability: float = 0.99,
    cmd_t: F64 | None = None,
    cmd: F64 | None = None,
) -> dict[str, object]:
    """Batch fusion from ``filter``'s state over every sensor's arrays (empty where absent), merged
    by time in Rust, recording every ``output_every``-th distinct time; motion commands ``cmd``
    ``(K, 2)`` (speed m/s, yaw rate rad/s) at ``cmd_t`` veto the still detector. Returns the states,
    the diagnostics (``diag_*``), ``still`` ``(K, 2)``, ``skipped_before_t0`` and the NIS monitor's
    windows (``monitor_*``); see :func:`solero.fusion.run`. It runs on a copy of ``filter``
    taken at the start, with the GIL released: ``filter`` itself is unchanged and free for other
    threads meanwhile.

    Raises:
        InputError: bad shapes, non-finite values, measurements before the filter's time with
            ``skip_before_t0=False``.
        NumericalError: the filter diverged.
    """

def consistency_windows(t: F64, statistic: F64, dof: F64, window_s: float, probability: float = 0.99) -> dict[str, F64]:
    """Chi-square windows over any statistic (a NEES): the monitor's ``monitor_*`` columns."""

def static_alignment(
    t: F64,
    gyro: F64,
    accel: F64,
    params: FilterParams,
    min_s: float = 1.0,
    max_s: float = 60.0,
    max_bias: float = 0.1,
    probability: float = 0.999,
) -> dict[str, object] | None:
    """The still prefix of an IMU stream (IMU frame in, body frame out) and its gyro bias, noise, roll
    and pitch; see :func:`solero.fusion.static_alignment`."""

def integrated_heading(t: F64, gyro: F64, bias: F64, roll: float, pitch: float, params: FilterParams) -> F64:
    """The heading integrated from the gyros at constant roll and pitch, 0 at ``t[0]`` (rad)."""

def course_chords(fix_t: F64, fix_p: F64, min_speed: float = 0.05, min_length: float = 0.2) -> F64:
    """Chords between consecutive fixes driven: rows ``(t_a, t_b, course)`` (course from east, rad)."""

def heading_from_course(
    t: F64, psi: F64, chords: F64, fix_sigma: float, fix_t: F64, fix_p: F64
) -> tuple[float, float] | None:
    """The yaw at ``t[0]`` and its sigma from the first chord's course (rad)."""

def clock_offset(
    t: F64, psi: F64, chords: F64, lo: float = -10.0, hi: float = 10.0, step: float = 0.05
) -> tuple[float, float] | None:
    """The offset ``d`` (fixes' time = IMU time + d, s) aligning heading and course, and the RMS."""

# ---------------------------------------------------------------- stereo visual motion estimation
# (Sect. 5, VME; see solero.vision for the Python API and the conventions)

#: The default settings of the stereo VME (the single source of the defaults).
VME_DEFAULT_PARAMS: dict[str, object]

def estimate_motion(
    obs_a: F64,
    obs_b: F64,
    fx: float,
    fy: float,
    cx: float,
    cy: float,
    baseline_m: float,
    width: int,
    height: int,
    params: dict[str, object] | None = None,
) -> dict[str, object]:
    """The motion ``a_from_b`` from ``(N, 3)`` rows ``[u_left, u_right, v]`` of the same points at a
    and b. Returns the estimate's fields (``ok``, ``reliable``, ``reason``, ``rotation (3, 3)``,
    ``translation (3,)``, ``covariance (6, 6)``, counts, ``rms_px``, ``variance_factor``) plus
    ``inliers (N,)`` and ``n_valid``.

    Raises:
        InputError: arrays that are not finite float64 ``(N, 3)``, mismatched rows, bad camera or
            settings.
    """

def stereo_match(
    left: npt.NDArray[np.uint8],
    right: npt.NDArray[np.uint8],
    fx: float,
    fy: float,
    cx: float,
    cy: float,
    baseline_m: float,
    params: dict[str, object] | None = None,
) -> dict[str, object]:
    """Interest points of the left image and their stereo matches: ``pixels (N, 2)``, ``obs (N, 3)``,
    ``points (N, 3)`` (left camera frame, m), ``covariances (N, 3, 3)`` (m²) and ``n_features``.

    Raises:
        InputError: images that are not C-contiguous uint8 ``(H, W)`` of the same shape, bad settings.
    """

class StereoVME:
    """The online stereo VME over rectified pairs (``cam_prev_from_cam_curr`` motions).
    Thread-safe: calls from several threads serialise (each pair against the pair processed
    before it, so the times must still increase in the order the calls run).

    Raises:
        InputError: a bad camera or settings, or ``threads`` other than 1 or 2.
    """

    def __init__(
        self,
        fx: float,
        fy: float,
        cx: float,
        cy: float,
        baseline_m: float,
        width: int,
        height: int,
        params: dict[str, object] | None = None,
        threads: int = 1,
    ) -> None: ...
    @property
    def threads(self) -> int:
        """The threads each pair's stages use (1 or 2; the estimates do not depend on it)."""
    def process(self, t: float, left: npt.NDArray[np.uint8], right: npt.NDArray[np.uint8]) -> dict[str, object]:
        """One pair at time ``t`` (s), read in place with the GIL released; returns the estimate's
        fields as a dict.

        Raises:
            InputError: images that are not C-contiguous uint8 ``(H, W)`` of the camera's size, or a
                time not after the previous pair's.
        """
    def reset(self) -> None:
        """Forgets the previous frame."""

# ---------------------------------------------------------------------------- traction (Sect. 4)

class TorqueOptimizer:
    """The slip-minimising torque optimiser of the paper's Sect. 4 (Eq. 1-2): among the torques that
    keep static equilibrium (``M U = R``), ``N_i >= 0`` and ``|tau_i| <= max_wheel_torque_nm``,
    those minimising ``max_i |T_i| / N_i``, by a Dinkelbach-type iteration of LPs (solero's dense simplex, clarabel the fallback),
    warm-started between calls, with a second LP that picks the least total traction among the
    optimal sets (``refine``). Use ``solero.traction.TorqueOptimizer`` for the dataclass API.
    Thread-safe: calls from several threads serialise (a solve warm-starts from the one before).

    Raises:
        InputError: an unknown variant, bad masses (negative, non-finite, parts heavier than the
            whole) or settings.
    """

    def __init__(
        self,
        geometry: RoverGeometry,
        *,
        total_kg: float | None = None,
        centre_of_mass: list[float] | None = None,
        carrier_kg: float = 0.0,
        fork_kg: float = 0.0,
        variant: str = "paper",
        max_lp_solves: int = 30,
        tolerance: float = 1e-8,
        normal_cap: float = 5.0,
        warm_start: bool = True,
        refine: bool = True,
    ) -> None: ...
    def model(
        self,
        *,
        bogie: list[float],
        fork: float,
        steering: list[float],
        roll: float,
        pitch: float,
        contact_angle: list[float],
        in_contact: list[bool] | None = None,
        fork_spring_torque_nm: float = 0.0,
    ) -> dict[str, object]:
        """``M (15, n)``, ``R (15,)``, per wheel ``wheel_centre``, ``contact_point``, ``tangent``,
        ``normal``, ``axle`` ``(6, 3)`` (body frame, m) and ``weight_n`` at a state (rad, N·m).

        Raises:
            InputError: wrong lengths, NaN, angles out of range.
        """
    def solve(
        self,
        *,
        bogie: list[float],
        fork: float,
        steering: list[float],
        roll: float,
        pitch: float,
        contact_angle: list[float],
        in_contact: list[bool] | None = None,
        fork_spring_torque_nm: float = 0.0,
    ) -> dict[str, object]:
        """The optimum at a state: ``torques``, ``traction``, ``normal``, ``lateral`` ``(6,)``,
        ``unknowns`` ``(n,)``, ``ratio``, ``ok``, ``flag`` (``"optimal"``, ``"lifted_wheel"``,
        ``"infeasible"``, ``"solver_failed"``), ``reason``, ``lp_solves``, ``solve_time_s``. A
        fallback has zero torques and an infinite ratio, never NaN.

        Raises:
            InputError: wrong lengths, NaN, angles out of range.
        """
    def reset(self) -> None:
        """Forgets the warm start."""
    @property
    def variant(self) -> str:
        """``"paper"`` (20 unknowns) or ``"full3d"`` (24)."""
