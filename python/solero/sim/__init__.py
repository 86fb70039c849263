"""The SOLERO rover in MuJoCo: terrains, the rover model, sensors and the simulator.

Importing this module chooses EGL for offscreen rendering (``MUJOCO_GL=egl``) unless the environment
says otherwise, so that stereo images render headless on a machine without a GPU.

>>> from solero.sim import Terrain, Rover
>>> rover = Rover(Terrain.flat(friction=0.8), seed=0)
>>> log = rover.drive(waypoints=[(1.0, 0.0)], speed=0.1)
"""

from __future__ import annotations

from . import render  # noqa: F401  (before mujoco: selects EGL)
from .contact import BeyondTravel, ContactReport, contact_report
from .control import CONTROLLER_NAMES, PurePursuit, WheelSpeedPI, controller_named
from .geometry import fork_spring, geometry_from_model, load_geometry, part_masses
from .model import MODEL_PATH
from .rover import Rates, Rover, SimulationError
from .sensors import AngleSensorNoise, EncoderModel, ImuNoise, InclinometerNoise, SensorNoise
from .terrain import Patch, Terrain

__all__ = [
    "CONTROLLER_NAMES",
    "MODEL_PATH",
    "AngleSensorNoise",
    "BeyondTravel",
    "ContactReport",
    "EncoderModel",
    "ImuNoise",
    "InclinometerNoise",
    "Patch",
    "PurePursuit",
    "Rates",
    "Rover",
    "SensorNoise",
    "SimulationError",
    "Terrain",
    "WheelSpeedPI",
    "contact_report",
    "controller_named",
    "fork_spring",
    "geometry_from_model",
    "load_geometry",
    "part_masses",
]
