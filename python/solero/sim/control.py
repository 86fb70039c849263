"""The simulator's controllers: the default wheel-speed PI control, the controllers by name, and
path following.

The controller interface (:class:`~solero.control.ControlInput`,
:class:`~solero.control.ControlOutput`, :class:`~solero.control.Controller`) lives in
:mod:`solero.control`, which the simulator and :mod:`solero.traction` both use. The simulator
builds a controller named in ``Rover(terrain, controller=...)`` with :func:`controller_named`,
which gives the paper's controllers the simulated rover's part masses and fork spring
(:func:`solero.sim.part_masses`, :func:`solero.sim.fork_spring`): the traction module never reads
the MuJoCo model.

Path following (:class:`PurePursuit`) uses the true pose: it stands for the rover's navigation, which
is not what the paper studies, so every estimator sees the same run. Estimators never see the truth.
"""

from __future__ import annotations

import math

import numpy as np

from .. import _core, traction
from .._validate import float_array
from ..control import ControlInput, Controller, ControlOutput, pi_torque
from ..errors import InputError
from .geometry import fork_spring, part_masses

__all__ = ["CONTROLLER_NAMES", "PurePursuit", "WheelSpeedPI", "controller_named"]

#: The controllers ``Rover(terrain, controller=NAME)`` builds: the default speed control and the
#: four of :func:`solero.traction.make_controller`.
CONTROLLER_NAMES: tuple[str, ...] = ("speed", *traction.CONTROLLER_NAMES)


def controller_named(name: str) -> Controller:
    """The controller called ``name`` (:data:`CONTROLLER_NAMES`) with its default settings, for
    the simulated SOLERO (the predictive ones with the model's part masses and fork spring).

    Raises:
        InputError: an unknown name.
    """
    if name == "speed":
        return WheelSpeedPI()
    if name in traction.CONTROLLER_NAMES:
        if name.startswith("predictive"):
            return traction.make_controller(name, masses=part_masses(), fork_spring=fork_spring())
        return traction.make_controller(name)
    raise InputError(
        f"controller: expected one of {', '.join(map(repr, CONTROLLER_NAMES))} or a controller object, got {name!r}"
    )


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


class PurePursuit:
    """Follows a polyline of waypoints (world x, y) with pure-pursuit steering.

    The follower aims at one waypoint at a time, the end of the leg it is on. A waypoint is
    *reached* when it comes within the look-ahead, or when the rover has passed it (crossed the
    line through it square to its leg); the follower then aims at the next one and never turns
    back to a reached waypoint. So no leg is skipped (a waypoint counts only once the rover is
    near it or beyond it) and no waypoint is circled (one that the turning circle cannot reach is
    passed, and left behind).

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
        self.waypoints = wp
        self.speed = float(speed)
        self.lookahead = float(lookahead)
        self.max_curvature = float(max_curvature)
        self.goal_tolerance = float(goal_tolerance)
        self._next = 0  # the waypoint aimed at: the end of the current leg
        self._start: np.ndarray | None = None  # where the first leg begins (the first pose seen)
        self._closest = math.inf

    @property
    def segment(self) -> int:
        """Index of the waypoint aimed at (the end of the leg being followed)."""
        return self._next

    def _passed(self, k: int, x: float, y: float) -> bool:
        """Whether the rover at (x, y) is beyond waypoint ``k``, along its leg."""
        wp = self.waypoints
        before = wp[k - 1] if k > 0 else self._start
        leg = wp[k] - before
        return float(leg @ leg) > 1e-12 and float((np.array([x, y]) - wp[k]) @ leg) > 0.0

    def command(self, x: float, y: float, yaw: float) -> tuple[float, float, bool]:
        """``(speed, curvature, done)`` for the rover at world ``(x, y)`` heading ``yaw``."""
        wp = self.waypoints
        if self._start is None:
            self._start = np.array([x, y], dtype=float)
        goal = wp[-1]
        dist_goal = math.hypot(goal[0] - x, goal[1] - y)
        last = len(wp) - 1
        # Reach the waypoints before the goal: within the look-ahead, or passed along their leg.
        while self._next < last and (
            math.hypot(wp[self._next][0] - x, wp[self._next][1] - y) < self.lookahead or self._passed(self._next, x, y)
        ):
            self._next += 1
        # Past the goal along the last segment's direction also ends the run.
        if last >= 1:
            d = wp[last] - wp[last - 1]
            passed = np.dot([x - goal[0], y - goal[1]], d) > 0 and self._next >= last and dist_goal < 0.3
        else:
            passed = False
        # Close to the goal and no longer getting closer (it lies inside the turning circle) ends it too.
        receding = dist_goal < 4 * self.goal_tolerance + 0.05 and dist_goal > self._closest + 1e-4
        self._closest = min(self._closest, dist_goal)
        if dist_goal < self.goal_tolerance or passed or receding:
            return 0.0, 0.0, True
        target = wp[self._next]
        dx, dy = target[0] - x, target[1] - y
        alpha = math.atan2(dy, dx) - yaw
        ld = max(math.hypot(dx, dy), 1e-6)
        if math.cos(alpha) < 0:
            # the target is behind (a sharp corner): the tightest turn towards it. Pure pursuit's
            # 2 sin(a) / d shrinks as a nears 180° and would swing the rover round a wide circle.
            curvature = math.copysign(self.max_curvature, math.sin(alpha))
        else:
            curvature = float(np.clip(2 * math.sin(alpha) / ld, -self.max_curvature, self.max_curvature))
        speed = self.speed * min(1.0, dist_goal / 0.1 + 0.3)
        return speed, curvature, False
