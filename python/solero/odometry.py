"""3D-Odometry and the standard method (the paper's Sect. 3), computed in the Rust core.

**3D-Odometry** accounts for the rover's kinematics: from each bogie's two wheel encoders and its
angle sensor it computes how the bogie moved (norm and direction, and the wheel-ground contact
angles), and from the two bogies the displacement of the rover centre O in ``x, y, z`` and the
change of heading; roll and pitch come from the inclinometer.

The **standard method** integrates planar odometry (distance and heading from the bogie wheels'
encoders) in the plane whose orientation the inclinometer gives, and projects it into the world.

Both consume only sensor streams of a :class:`~solero.SensorLog` (``encoders``, ``joints``,
``inclinometer``), so a real rover's log works the same as the simulator's.

Both take the heading change from the left/right difference of the wheels' rolling over the track.
Wheels that scrub sideways in a turn (SOLERO's four fixed bogie wheels: their axles cannot all pass
through the turn's centre) roll a larger difference than the turn needs, and the heading
over-reports the turns (the simulated SOLERO: 5 % at 1 m radius, 8 % at 0.67 m on flat ground,
7-16 % over random ground). As for any odometry, the effective track is calibrated:
:func:`calibrate_track_scale` fits it to a drive on level ground against the rover's gyro (or a
truth), and ``run(..., track_scale=)`` uses it: ``cal = calibrate_track_scale(calibration_log)``,
then ``run(log, "3d", track_scale=cal.track_scale)``. The default, 1, is the paper's kinematics.
"""

from __future__ import annotations

import inspect
import math
from dataclasses import dataclass

import numpy as np

from . import _core
from ._validate import body_from_imu, float_array
from .errors import InputError
from .log import SensorLog
from .trajectory import Trajectory

__all__ = [
    "METHODS",
    "Odometry",
    "OdometryResult",
    "TrackCalibration",
    "calibrate_track_scale",
    "frozen_encoders",
    "run",
    "run_with_contacts",
]

METHODS = ("3d", "standard")
Odometry = _core.Odometry


@dataclass(frozen=True)
class OdometryResult:
    """An odometry run.

    Attributes:
        trajectory: poses of O at the encoder timestamps.
        contact_angle: ``(N, 6)`` estimated ground contact angle under each wheel (rad): the
            elevation of the ground tangent relative to the body x axis in the body x-z plane
            (positive: the ground rises ahead). 3D-Odometry only (zeros for the standard method).
        contact_updated: ``(N, 6)`` whether each angle was re-estimated at that cycle (the wheel
            moved measurably); otherwise the last value is held.
    """

    trajectory: Trajectory
    contact_angle: np.ndarray
    contact_updated: np.ndarray


def _geometry(log: SensorLog, geometry: _core.RoverGeometry | None) -> _core.RoverGeometry:
    if geometry is not None:
        if not isinstance(geometry, _core.RoverGeometry):
            raise InputError(f"geometry: expected a solero.RoverGeometry, got {type(geometry).__name__}")
        return geometry
    g = log.meta.get("geometry")
    if not isinstance(g, dict):
        raise InputError(
            "geometry: the log's meta has no 'geometry'; pass geometry=solero.sim.load_geometry() or your rover's"
        )
    try:
        return _core.RoverGeometry(**g)
    except TypeError as exc:
        raise InputError(f"geometry: the log's meta['geometry'] is not a RoverGeometry ({exc})") from None


def run_with_contacts(
    log: SensorLog,
    method: str = "3d",
    *,
    geometry: _core.RoverGeometry | None = None,
    initial_pose: object | None = None,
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
) -> OdometryResult:
    """Odometry over a whole log, in one call into Rust.

    Args:
        log: needs streams ``encoders`` (``wheel_angle``), ``joints`` (``bogie``, ``fork``, ``steering``) and
            ``inclinometer`` (``roll``, ``pitch``; interpolated to the encoder times if its rate
            differs).
        method: ``"3d"`` or ``"standard"``.
        geometry: the rover's geometry (default: ``log.meta["geometry"]``).
        initial_pose: ``(7,)`` pose of O at the first encoder sample (default:
            ``log.meta["initial_pose"]`` if present, else the origin with heading 0).
        min_link_rotation_rad: below this a bogie link is treated as not turning (regularisation).
        min_contact_motion_m: a contact angle is re-estimated only when its wheel moved this much.
        min_step_m: rolling distance over which one kinematic step is solved (0: every cycle).
        ground_change_rad2_per_m: variance growth of the ground direction under a wheel with travel.
        rolling_noise: standard deviation of a rolling distance, as a fraction of it.
        max_contact_angle_rad: kinematic solutions steeper than this are taken as slip.
        ground_memory_m: travel over which the ground direction under a wheel relaxes toward the
            body's (0: off); strong kinematic measurements at edges override it.
        link_rotation_noise_rad: standard deviation of a bogie link's measured rotation over one
            step (default: the simulator's 12-bit bogie sensors and inclinometer, both ends).
        heading_from_steering: the heading change from the steered front and rear wheels instead of
            the difference of the two bogies (3D-Odometry only; on the full-3D hills run it was
            worse: 14.4° against 0.0° from the bogies at the goal, the steered wheels slip sideways).
        bogie_slip_ratio: the slip check by redundancy (3D-Odometry only): where the bogies' forward
            motion over a step exceeds this many times that of the front and rear wheels (plus
            0.5 mm), the bogie wheels are taken as spinning (a driven wheel that slips over-counts;
            in a stall on a slope four bogie wheels spin while the front and rear wheels hold), and
            the step's motion is scaled to the front and rear wheels' and its heading change taken
            from the steered wheels. 0 turns it off.
        track_scale: the effective track over the geometric one (both methods): the heading change
            from the left/right difference is divided by it. Wheels that scrub sideways in a turn
            (SOLERO's four fixed bogie wheels) roll a larger difference than the turn needs, so the
            kinematics over-reports turns; :func:`calibrate_track_scale` fits the ratio to a
            calibration drive. 1: the geometry's track (the paper's kinematics). A heading taken from
            the steered wheels (``heading_from_steering``, or a step the slip check hands to them)
            is not scaled.

    Raises:
        InputError: an unknown method, missing streams, mismatched lengths, non-finite readings,
            non-increasing timestamps, or a bad geometry.
    """
    if method not in METHODS:
        raise InputError(f"method: expected '3d' or 'standard', got {method!r}")
    if not isinstance(log, SensorLog):
        raise InputError(f"log: expected a solero.SensorLog, got {type(log).__name__}")
    for stream in ("encoders", "joints", "inclinometer"):
        if stream not in log:
            raise InputError(f"log: odometry needs a {stream!r} stream; the log has {list(log.streams)}")
    enc, joints, incl = log.encoders, log.joints, log.inclinometer
    t = enc.t
    if len(joints.t) != len(t) or not np.array_equal(joints.t, t):
        raise InputError("log: the 'joints' stream must share the encoders' timestamps")
    if np.array_equal(incl.t, t):
        roll, pitch = incl.roll, incl.pitch
    else:
        if t[0] < incl.t[0] - 1e-9 or t[-1] > incl.t[-1] + 1e-9:
            raise InputError("log: the inclinometer does not cover the encoders' time span")
        roll, pitch = np.interp(t, incl.t, incl.roll), np.interp(t, incl.t, incl.pitch)
    if initial_pose is None:
        initial_pose = log.meta.get("initial_pose", [0, 0, 0, 1, 0, 0, 0])
    pose0 = float_array(initial_pose, "initial_pose", (7,))[None, :]
    out = _core.odometry_run(
        _geometry(log, geometry),
        method,
        np.ascontiguousarray(t),
        np.ascontiguousarray(enc.wheel_angle),
        np.ascontiguousarray(joints.bogie),
        np.ascontiguousarray(joints.fork),
        np.ascontiguousarray(joints.steering),
        np.ascontiguousarray(roll, dtype=float),
        np.ascontiguousarray(pitch, dtype=float),
        pose0,
        float(min_link_rotation_rad),
        float(min_contact_motion_m),
        float(min_step_m),
        float(ground_change_rad2_per_m),
        float(rolling_noise),
        float(max_contact_angle_rad),
        float(ground_memory_m),
        float(link_rotation_noise_rad),
        bool(heading_from_steering),
        float(bogie_slip_ratio),
        float(track_scale),
    )
    traj = Trajectory(t, out["poses"], name=f"odometry ({method})")
    return OdometryResult(traj, out["contact_angle"], out["contact_updated"])


def run(log: SensorLog, method: str = "3d", **kwargs: object) -> Trajectory:
    """The odometry's trajectory over a whole log (see :func:`run_with_contacts` for the arguments)."""
    return run_with_contacts(log, method, **kwargs).trajectory  # type: ignore[arg-type]


@dataclass(frozen=True)
class TrackCalibration:
    """The effective track fitted to a calibration drive (:func:`calibrate_track_scale`).

    Attributes:
        track_scale: the effective track over the geometric one, for ``run(..., track_scale=)``: the
            odometry's heading change per unit of the reference's (> 1: the kinematics over-reports
            turns).
        gyro_bias_rad_s: the z-gyro bias fitted with it, rad/s (0 against the truth).
        turned_rad: the reference's turning over the drive (the sum of its heading changes' sizes
            over the windows, the gyro's bias removed), rad.
        windows: how many windows the fit used.
        residual_rad: the RMS of the fit's residual heading changes per window, rad.
    """

    track_scale: float
    gyro_bias_rad_s: float
    turned_rad: float
    windows: int
    residual_rad: float


#: Least turning a calibration drive must contain (the odometry's and the reference's), rad (30°).
MIN_CALIBRATION_TURN_RAD = math.radians(30.0)
#: Fewest windows a calibration fits its one or two unknowns to.
MIN_CALIBRATION_WINDOWS = 10
#: Largest heading change within one window, rad: more, and the windows are too long to follow it.
MAX_WINDOW_TURN_RAD = math.pi / 2
#: Steepest ground a calibration drive may have, rad (RMS of the inclinometer's roll and pitch):
#: over slopes the gyro's z rate is not the heading's rate.
MAX_CALIBRATION_TILT_RAD = math.radians(5.0)


def _unwrapped_yaw(traj: Trajectory) -> np.ndarray:
    return np.unwrap(_core.euler_zyx_from_quat(np.ascontiguousarray(traj.quaternions))[:, 2])


def calibrate_track_scale(
    log: SensorLog,
    method: str = "3d",
    *,
    reference: str = "imu",
    window_s: float = 1.0,
    **settings: object,
) -> TrackCalibration:
    """Fits the effective track (``track_scale``) to a calibration drive on level ground, as
    odometry calibration does (Borenstein and Feng's UMBmark): the odometry's heading change over
    each window of ``window_s`` against the reference's, by least squares.

    - ``reference="imu"``: the body-frame z gyro (``log.imu.gyro`` turned by
      ``log.meta["body_from_imu"]`` where the log has it), integrated over each window; its bias is
      fitted with the scale, ``d_odometry = s (d_gyro - b dt)``, which the drive separates where it
      also goes straight or turns both ways (or stands still). The fit inherits the gyro's own
      scale error: a gyro reading ``(1 + e) w`` gives ``s / (1 + e)``.
    - ``reference="truth"``: the log's true heading (a simulator's log).

    A good drive: level ground (the gyro's z rate is the heading's rate only there; the
    inclinometer's roll and pitch are checked), turns both ways at the radii the rover will drive
    (the scrub grows as the radius shrinks), at least 30° of turning in all and at least 10
    windows. The heading taken from the steered wheels (``heading_from_steering``, and the steps
    that the slip check hands to them) is not scaled by the track, so it cannot be calibrated here.

    Args:
        log: a drive with the odometry's streams and ``imu`` (or ``truth``).
        method: the odometry, ``"3d"`` or ``"standard"``.
        reference: ``"imu"`` or ``"truth"``.
        window_s: the windows' length, s.
        settings: other settings of :func:`run_with_contacts` (not ``track_scale`` or
            ``heading_from_steering``).

    Raises:
        InputError: a missing stream, a bad argument or setting, a drive that is too short, turns too
            little, turns more than a quarter turn within a window, is not level, or whose turns
            cannot be told from the gyro's bias (one constant turn with no straight, still or
            opposite stretch).
    """
    if not isinstance(log, SensorLog):
        raise InputError(f"log: expected a solero.SensorLog, got {type(log).__name__}")
    if reference not in ("imu", "truth"):
        raise InputError(f"reference: expected 'imu' or 'truth', got {reference!r}")
    if not (
        isinstance(window_s, (int, float, np.integer, np.floating))
        and not isinstance(window_s, bool)
        and math.isfinite(float(window_s))
        and window_s > 0
    ):
        raise InputError(f"window_s: expected a duration > 0 s, got {window_s!r}")
    known = set(inspect.signature(run_with_contacts).parameters) - {"log", "method"}
    for key in settings:
        if key in ("track_scale", "heading_from_steering"):
            raise InputError(
                f"{key}: calibrate_track_scale fits track_scale to the bogies' (or the wheels') left/right "
                "difference; do not pass track_scale or heading_from_steering"
            )
        if key not in known:
            raise InputError(f"{key}: not a setting of solero.odometry.run (settings: {sorted(known)})")
    odo = run(log, method, **settings)  # type: ignore[arg-type]
    t0, t1 = float(odo.t[0]), float(odo.t[-1])
    if reference == "truth":
        if "truth" not in log:
            raise InputError(f"reference: 'truth' needs a 'truth' stream; the log has {list(log.streams)}")
        t0, t1 = max(t0, float(log.truth.t[0])), min(t1, float(log.truth.t[-1]))
    else:
        if "imu" not in log:
            raise InputError(f"reference: 'imu' needs an 'imu' stream; the log has {list(log.streams)}")
        imu = log.imu
        t0, t1 = max(t0, float(imu.t[0])), min(t1, float(imu.t[-1]))
    edges = np.arange(t0, t1 + 1e-9, float(window_s))
    if len(edges) - 1 < MIN_CALIBRATION_WINDOWS:
        raise InputError(
            f"window_s: {t1 - t0:.1f} s of common data makes {max(len(edges) - 1, 0)} windows of {float(window_s):g} s; "
            f"a calibration needs at least {MIN_CALIBRATION_WINDOWS}"
        )
    tilt = float(np.sqrt(np.mean(np.asarray(log.inclinometer.roll) ** 2 + np.asarray(log.inclinometer.pitch) ** 2)))
    if tilt > MAX_CALIBRATION_TILT_RAD:
        raise InputError(
            f"log: the drive is tilted {math.degrees(tilt):.1f}° RMS (roll and pitch); calibrate on level ground "
            f"(at most {math.degrees(MAX_CALIBRATION_TILT_RAD):.0f}°), where the gyro's z rate is the heading's"
        )
    # headings unwrapped at their own rates, then read at the window edges
    d_odo = np.diff(np.interp(edges, odo.t, _unwrapped_yaw(odo)))
    dt = np.diff(edges)
    if reference == "truth":
        d_ref = np.diff(np.interp(edges, log.truth.t, _unwrapped_yaw(log.truth)))
        design = d_ref[:, None]
    else:
        gyro = float_array(imu.gyro, "log.imu.gyro", (len(imu.t), 3))
        mounting = body_from_imu(log.meta)
        if mounting is not None:
            rot = _core.quat_to_rotation_matrix(np.ascontiguousarray(mounting[None, 3:]))[0]
            gyro = gyro @ rot.T  # each row R_body_from_imu w_imu
        # the z rate integrated (trapezoid) to each window edge
        wz = gyro[:, 2]
        cum = np.concatenate([[0.0], np.cumsum(0.5 * (wz[1:] + wz[:-1]) * np.diff(imu.t))])
        d_ref = np.diff(np.interp(edges, imu.t, cum))
        design = np.column_stack([d_ref, -dt])
    largest = float(np.max(np.abs(np.concatenate([d_odo, d_ref]))))
    if largest > MAX_WINDOW_TURN_RAD:
        raise InputError(
            f"window_s: a window of {float(window_s):g} s turns {math.degrees(largest):.0f}°; use windows that turn "
            f"less than {math.degrees(MAX_WINDOW_TURN_RAD):.0f}°"
        )

    def enough_turning(turned: float) -> None:
        if turned < MIN_CALIBRATION_TURN_RAD:
            raise InputError(
                f"log: the drive turns {math.degrees(turned):.0f}° in all; a calibration needs at least "
                f"{math.degrees(MIN_CALIBRATION_TURN_RAD):.0f}°"
            )

    enough_turning(float(np.sum(np.abs(d_odo))))  # the odometry's own turning, free of the gyro's bias
    if design.shape[1] == 2:
        # the scale and the bias are told apart only by windows whose turn is not proportional to
        # their length: a constant turn leaves the two columns parallel
        sv = np.linalg.svd(design / np.linalg.norm(design, axis=0), compute_uv=False)
        if sv[-1] < 0.2 * sv[0]:
            raise InputError(
                "log: the drive's turns cannot be told from the gyro's bias (mostly one constant turn); "
                "drive straight, stand still or turn both ways as well"
            )
    coef, *_ = np.linalg.lstsq(design, d_odo, rcond=None)
    scale = float(coef[0])
    if not (math.isfinite(scale) and scale > 0):
        raise InputError(
            f"log: the fitted track scale {scale:g} is not a ratio > 0 (does the odometry turn with the reference?)"
        )
    bias = float(coef[1] / scale) if design.shape[1] == 2 else 0.0
    turned = float(np.sum(np.abs(d_ref - bias * dt)))  # the reference's, its bias removed
    enough_turning(turned)
    residual = d_odo - design @ coef
    return TrackCalibration(scale, bias, turned, len(d_odo), float(np.sqrt(np.mean(residual**2))))


def frozen_encoders(log: SensorLog, *, min_cycles: int = 5, min_speed_m_s: float = 0.02) -> np.ndarray:
    """Where the encoders have stopped reporting: ``(N,)`` booleans, one per encoder sample, True
    where all six wheel angles have not changed for at least ``min_cycles`` consecutive samples
    while the rover was commanded to move faster than ``min_speed_m_s`` (the log's ``commands``
    stream, ``speed``, interpolated to the encoder times).

    Frozen counts while driving are a dropout (a stalled rover shows them too, with its wheels
    blocked; either way, the odometry's "stopped" is not to be trusted over the IMU there).

    Raises:
        InputError: no ``encoders`` or ``commands`` stream, or bad settings.
    """
    if not isinstance(log, SensorLog):
        raise InputError(f"log: expected a solero.SensorLog, got {type(log).__name__}")
    for stream in ("encoders", "commands"):
        if stream not in log:
            raise InputError(f"log: the encoder check needs a {stream!r} stream; the log has {list(log.streams)}")
    if isinstance(min_cycles, bool) or not isinstance(min_cycles, (int, np.integer)) or min_cycles < 1:
        raise InputError(f"min_cycles: expected an integer >= 1, got {min_cycles!r}")
    if not (isinstance(min_speed_m_s, (int, float)) and math.isfinite(min_speed_m_s) and min_speed_m_s >= 0):
        raise InputError(f"min_speed_m_s: expected a finite speed >= 0, got {min_speed_m_s!r}")
    enc = log.encoders
    still = np.zeros(len(enc.t), bool)
    w = enc.wheel_angle
    still[1:] = np.all(w[1:] == w[:-1], axis=1)
    frozen = np.zeros(len(still), bool)
    edges = np.diff(np.r_[0, still.astype(np.int8), 0])
    for start, end in zip(np.flatnonzero(edges == 1), np.flatnonzero(edges == -1), strict=True):
        if end - start >= min_cycles:
            frozen[start:end] = True
    speed = np.interp(enc.t, log.commands.t, np.abs(np.asarray(log.commands.speed, dtype=float)))
    return frozen & (speed > min_speed_m_s)
