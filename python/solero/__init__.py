"""solero: 3D position tracking for articulated rovers in rough terrain.

An implementation, reproduction and extension of P. Lamon and R. Siegwart, "3D Position Tracking in
Challenging Terrain" (EPFL): 3D-Odometry, slip-minimising traction control, stereo visual motion
estimation and an Extended Information Filter, with a MuJoCo model of the SOLERO rover.

Frames and units: SI, radians; world x forward (initial heading), y left, z up; body frame x forward,
y left, z up at the rover centre O. Poses are rows ``x y z qw qx qy qz``.
"""

from __future__ import annotations

from . import _core, evaluate, odometry, traction, vision
from .errors import FileFormatError, InputError, NumericalError, SoleroError
from .log import SCHEMA_VERSION, SensorLog
from .trajectory import Trajectory

__version__: str = _core.__version__
RoverGeometry = _core.RoverGeometry

#: Wheel order of every array with a wheel axis (defined once, in the Rust core).
WHEEL_NAMES: tuple[str, ...] = tuple(_core.WHEEL_NAMES)

__all__ = [
    "SCHEMA_VERSION",
    "WHEEL_NAMES",
    "FileFormatError",
    "InputError",
    "NumericalError",
    "RoverGeometry",
    "SensorLog",
    "SoleroError",
    "Trajectory",
    "__version__",
    "evaluate",
    "odometry",
    "traction",
    "vision",
]
