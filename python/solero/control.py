"""The controller interface: what a controller sees each cycle, what it returns, and the PI law
the controllers share.

A controller is any object with a ``rate_hz`` attribute, a ``reset(geometry)`` method and a call
``controller(u: ControlInput) -> ControlOutput``. It sees sensor readings only (encoders, joint
angles, inclinometer, gyro) and the motion command; it returns wheel torques (N·m, clipped by the
motors' limit) and the two steering angles (rad). The simulator (:class:`solero.sim.Rover`) drives
one; the paper's predictive and reactive controllers (:mod:`solero.traction`) and the simulator's
default speed control (:class:`solero.sim.control.WheelSpeedPI`) are ones. This module depends on
neither, so that a controller runs on a real rover without the simulator.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np

from . import _core

__all__ = ["ControlInput", "ControlOutput", "Controller", "pi_torque"]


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
    """The interface every controller implements (see the module's documentation)."""

    rate_hz: float

    def reset(self, geometry: _core.RoverGeometry) -> None: ...

    def __call__(self, u: ControlInput) -> ControlOutput: ...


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
