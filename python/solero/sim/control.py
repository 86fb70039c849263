"""The controller interface of the simulator, a wheel-speed PI controller, and path following.

A controller is any object with a ``rate_hz`` attribute, a ``reset(geometry)`` method and a call
``controller(u: ControlInput) -> ControlOutput``. It sees sensor readings only (encoders, joint
angles, inclinometer, gyro) and the motion command; it returns wheel torques (N·m, clipped by the
simulator to the motors' limit) and the two steering angles (rad). The predictive and reactive
controllers of the paper's Sect. 4 plug in here (``solero.traction``).

Path following (:class:`PurePursuit`) uses the true pose: it stands for the rover's navigation, which
is not what the paper studies, so every estimator sees the same run. Estimators never see the truth.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np

from .. import _core
from .._validate import float_array
from ..errors import InputError

__all__ = ["ControlInput", "ControlOutput", "Controller", "PurePursuit", "WheelSpeedPI"]


@dataclass(frozen=True)
class ControlInput:
    """What a controller sees at one control cycle (body frame, SI units).

    Attributes:
        t: time, s.
        dt: control period, s.
        speed: commanded speed of the rover centre O along body x, m/s.
        curvature: commanded path curvature, 1/m (positive turns left).
        wheel_angle: ``(6,)`` encoder readings, rad.
        wheel_speed: ``(6,)`` wheel speeds from encoder differences, rad/s.
        bogie: ``(2,)`` bogie angles [left, right], rad.
        fork: fork angle, rad.
        steering: ``(2,)`` steering angles [front, rear], rad.
        roll, pitch: inclinometer, rad.
        gyro: ``(3,)`` angular rate, rad/s.
        contact_angle: ``(6,)`` the simulator's true contact angles (rad, 3D-Odometry's convention),
            or None. Ground truth, for oracle variants of the controllers only (``solero.traction``).
    """

    t: float
    dt: float
    speed: float
    curvature: float
    wheel_angle: np.ndarray
    wheel_speed: np.ndarray
    bogie: np.ndarray
    fork: float
    steering: np.ndarray
    roll: float
    pitch: float
    gyro: np.ndarray
    contact_angle: np.ndarray | None = None


@dataclass(frozen=True)
class ControlOutput:
    """Wheel torques ``(6,)`` (N·m) and steering angles ``(2,)`` [front, rear] (rad)."""

    torque: np.ndarray
    steering: np.ndarray


@runtime_checkable
class Controller(Protocol):
    """The interface every controller of the simulator implements."""

    rate_hz: float

    def reset(self, geometry: _core.RoverGeometry) -> None: ...

    def __call__(self, u: ControlInput) -> ControlOutput: ...


class WheelSpeedPI:
    """Per-wheel PI speed control to the set points of one centre of rotation.

    ``torque_i = kp * e_i + ki * integral(e_i)``, ``e_i = w_ref_i - w_i`` (rad/s), with the integral
    frozen while the torque saturates (anti-windup). Not the paper's predictive controller: the
    plain speed control that the simulator uses by default and the reactive baseline builds on.

    Args:
        kp: proportional gain, N·m·s/rad.
        ki: integral gain, N·m/rad.
        rate_hz: control rate, Hz.
    """

    def __init__(self, kp: float = 0.08, ki: float = 1.0, rate_hz: float = 50.0) -> None:
        for name, v in (("kp", kp), ("ki", ki), ("rate_hz", rate_hz)):
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v >= 0):
                raise InputError(f"{name}: expected a finite number >= 0, got {v!r}")
        if rate_hz <= 0:
            raise InputError(f"rate_hz: expected a rate > 0 Hz, got {rate_hz!r}")
        self.kp, self.ki, self.rate_hz = float(kp), float(ki), float(rate_hz)
        self._integral = np.zeros(6)
        self._geometry: _core.RoverGeometry | None = None

    def reset(self, geometry: _core.RoverGeometry) -> None:
        self._geometry = geometry
        self._integral = np.zeros(6)

    def __call__(self, u: ControlInput) -> ControlOutput:
        if self._geometry is None:
            raise InputError("controller: call reset(geometry) before the first cycle")
        w_ref, s_front, s_rear = _core.wheel_setpoints(self._geometry, u.speed, u.curvature)
        torque, self._integral = pi_torque(
            w_ref - u.wheel_speed, self._integral, u.dt, self.kp, self.ki, self._geometry.max_wheel_torque_nm
        )
        return ControlOutput(torque, np.array([s_front, s_rear]))


def pi_torque(
    err: np.ndarray, integral: np.ndarray, dt: float, kp: float, ki: float, tau_max: float
) -> tuple[np.ndarray, np.ndarray]:
    """One cycle of the per-wheel PI law: the torques ``kp e + ki integral(e)``, clipped to
    ``±tau_max``, and the new integral (frozen on a wheel whose torque saturates in the direction
    of its error: anti-windup)."""
    trial = integral + err * dt
    torque = kp * err + ki * trial
    saturated = np.abs(torque) > tau_max
    integral = np.where(saturated & (np.sign(err) == np.sign(torque)), integral, trial)
    return np.clip(kp * err + ki * integral, -tau_max, tau_max), integral


class PurePursuit:
    """Follows a polyline of waypoints (world x, y) with pure-pursuit steering.

    The path runs from where the rover is at the first :meth:`command` through the waypoints, and
    on past the last one along its segment's direction. The rover steers toward the point one
    ``lookahead`` ahead of its own projection on the path, so the look-ahead point slides along
    the segments (corners are rounded at a radius set by the look-ahead) and never collapses onto
    the goal: aiming at the goal itself, the curvature ``2 sin(a) / d`` grows as the distance
    ``d`` shrinks, and a few centimetres of lateral offset turned into a 0.5 m-radius hook at the
    curvature limit over the last 0.3 m. The run ends when the rover's projection passes the
    goal, or within ``goal_tolerance`` of it.

    Args:
        waypoints: ``(K, 2)`` world positions, metres; the path starts at the rover's start.
        speed: cruise speed of O, m/s (the paper: under 0.2 m/s in rough terrain).
        lookahead: pursuit distance, metres.
        max_curvature: largest commanded curvature, 1/m.
        goal_tolerance: distance to the last waypoint that ends the run, metres.
    """

    def __init__(
        self,
        waypoints: object,
        speed: float,
        *,
        lookahead: float = 0.35,
        max_curvature: float = 2.0,
        goal_tolerance: float = 0.03,
    ) -> None:
        wp = float_array(waypoints, "waypoints", (None, 2), min_rows=1)
        if not (isinstance(speed, (int, float)) and math.isfinite(speed) and 0 < speed <= 0.5):
            raise InputError(f"speed: expected a speed in (0, 0.5] m/s, got {speed!r}")
        for name, value in (
            ("lookahead", lookahead),
            ("max_curvature", max_curvature),
            ("goal_tolerance", goal_tolerance),
        ):
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise InputError(f"{name}: expected a number > 0, got {value!r}")
        self.waypoints = wp
        self.speed = float(speed)
        self.lookahead = float(lookahead)
        self.max_curvature = float(max_curvature)
        self.goal_tolerance = float(goal_tolerance)
        self._path: np.ndarray | None = None  # (M, 2) vertices, the run-out last
        self._arc = np.zeros(0)  # arc length at each vertex
        self._goal_arc = 0.0
        self._segment = 0
        self._progress = 0.0

    def _build(self, x: float, y: float) -> None:
        pts = [np.array([x, y])]
        for p in self.waypoints:
            if math.hypot(*(p - pts[-1])) > 1e-9:
                pts.append(np.asarray(p, dtype=float))
        if len(pts) == 1:  # the goal is where the rover stands
            pts.append(pts[0] + np.array([1e-9, 0.0]))
        direction = (pts[-1] - pts[-2]) / math.hypot(*(pts[-1] - pts[-2]))
        pts.append(pts[-1] + 2 * self.lookahead * direction)  # the run-out past the goal
        self._path = np.array(pts)
        self._arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(self._path, axis=0), axis=1))])
        self._goal_arc = float(self._arc[-2])

    def _project(self, x: float, y: float) -> float:
        """Arc length of the rover's projection on the path: the closest point on the segments from
        the current one to those starting within a look-ahead of it (never backwards)."""
        path, arc = self._path, self._arc
        best, best_d = self._progress, math.inf
        for k in range(self._segment, len(path) - 1):
            if arc[k] > self._progress + self.lookahead:
                break
            a, b = path[k], path[k + 1]
            seg = b - a
            length2 = float(seg @ seg)
            u = 0.0 if length2 == 0 else float(np.clip(((x - a[0]) * seg[0] + (y - a[1]) * seg[1]) / length2, 0, 1))
            px, py = a + u * seg
            d = math.hypot(x - px, y - py)
            if d < best_d:
                best_d, best, self._segment = d, arc[k] + u * math.sqrt(length2), k
        self._progress = max(self._progress, best)
        return self._progress

    def _point_at(self, s: float) -> np.ndarray:
        k = int(np.clip(np.searchsorted(self._arc, s, side="right") - 1, 0, len(self._arc) - 2))
        a, b = self._path[k], self._path[k + 1]
        length = self._arc[k + 1] - self._arc[k]
        u = 1.0 if length == 0 else min((s - self._arc[k]) / length, 1.0)
        return a + u * (b - a)

    def command(self, x: float, y: float, yaw: float) -> tuple[float, float, bool]:
        """``(speed, curvature, done)`` for the rover at world ``(x, y)`` heading ``yaw``."""
        if self._path is None:
            self._build(x, y)
        goal = self.waypoints[-1]
        dist_goal = math.hypot(goal[0] - x, goal[1] - y)
        s = self._project(x, y)
        if dist_goal < self.goal_tolerance or s >= self._goal_arc:
            return 0.0, 0.0, True
        target = self._point_at(s + self.lookahead)
        dx, dy = target[0] - x, target[1] - y
        alpha = math.atan2(dy, dx) - yaw
        ld = max(math.hypot(dx, dy), 1e-6)
        curvature = float(np.clip(2 * math.sin(alpha) / ld, -self.max_curvature, self.max_curvature))
        speed = self.speed * min(1.0, (self._goal_arc - s) / 0.1 + 0.3)
        return speed, curvature, False
