"""The simulated SOLERO rover: MuJoCo physics, a controller in the loop, sensors at their own rates.

:class:`Rover` compiles ``models/solero.xml`` with a :class:`~solero.sim.Terrain`, places the rover
on it, and runs it: by waypoints (:meth:`Rover.drive`), by a command stream (:meth:`Rover.run`), or
one control cycle at a time (:meth:`Rover.step`). Everything it records comes back as a
:class:`~solero.SensorLog`: the sensor streams an estimator may use, the ground truth, and the
simulator-only streams (``wheels``: slip, normal force, contact points and normals; ``diagnostics``:
loop-closure errors; ``commands``: what the controller asked for).

Sensor readings are stamped with the time of the physics state they were computed from.
"""

from __future__ import annotations

import math
import numbers
from collections import deque
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from fractions import Fraction

import mujoco
import numpy as np

from .. import WHEEL_NAMES, __version__, _core
from .._validate import float_array
from ..control import ControlInput, Controller, ControlOutput
from ..errors import InputError, SoleroError
from ..log import SensorLog
from . import render as _render  # noqa: F401  (chooses EGL before mujoco is imported)
from .control import PurePursuit, WheelSpeedPI, controller_named
from .geometry import geometry_from_model
from .model import (
    BOGIE_JOINTS,
    CAMERAS,
    CARRIER_BOGIE,
    CARRIER_JOINTS,
    DRIVE_ACTUATORS,
    FORK_JOINT,
    FORK_LOOP,
    MODEL_PATH,
    STEER_ACTUATORS,
    WHEEL_BODIES,
    WHEEL_GEOMS,
    WHEEL_JOINTS,
)
from .render import StereoRenderer
from .sensors import ImuErrors, SensorNoise, quantise
from .terrain import Terrain

__all__ = ["OUTCOMES", "STALL_MOTION_M", "STALL_WINDOW_S", "TIP_LIMIT_RAD", "Rates", "Rover", "SimulationError"]


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Row-wise cross products of two ``(N, 3)`` arrays (``np.cross`` costs ten times more on six rows)."""
    ax, ay, az = a[:, 0], a[:, 1], a[:, 2]
    bx, by, bz = b[:, 0], b[:, 1], b[:, 2]
    return np.stack([ay * bz - az * by, az * bx - ax * bz, ax * by - ay * bx], axis=1)


# The IMU's small rotation algebra on plain floats: 3x3 matrices as row-major 9-tuples (numpy's
# per-call cost is most of the time of a 3x3 product).
def _mat_t_mat(a: Sequence[float], b: Sequence[float]) -> tuple[float, ...]:
    """``a.T @ b``."""
    return tuple(a[k] * b[j] + a[3 + k] * b[3 + j] + a[6 + k] * b[6 + j] for k in range(3) for j in range(3))


def _log_so3(r: Sequence[float]) -> tuple[float, float, float]:
    """The rotation vector of a rotation matrix (rad)."""
    c = min(max((r[0] + r[4] + r[8] - 1.0) / 2.0, -1.0), 1.0)
    th = math.acos(c)
    s = 0.5 if th < 1e-9 else th / (2.0 * math.sin(th))
    return s * (r[7] - r[5]), s * (r[2] - r[6]), s * (r[3] - r[1])


def _rotate_back(v: Sequence[float], y: Sequence[float]) -> tuple[float, float, float]:
    """``exp(v).T @ y``: ``y`` rotated by the rotation vector ``-v`` (Rodrigues)."""
    th = math.sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2])
    if th < 1e-9:
        a, b = 1.0, 0.0
    else:
        a, b = math.sin(th) / th, (1.0 - math.cos(th)) / (th * th)
    c = (v[1] * y[2] - v[2] * y[1], v[2] * y[0] - v[0] * y[2], v[0] * y[1] - v[1] * y[0])  # v x y
    cc = (v[1] * c[2] - v[2] * c[1], v[2] * c[0] - v[0] * c[2], v[0] * c[1] - v[1] * c[0])  # v x (v x y)
    return y[0] - a * c[0] + b * cc[0], y[1] - a * c[1] + b * cc[1], y[2] - a * c[2] + b * cc[2]


class SimulationError(SoleroError, RuntimeError):
    """The simulation cannot go on: the physics diverged or the controller returned garbage."""


#: How a run ended (``log.meta["outcome"]``). The last three are halts: the simulator stops the run
#: itself, whoever drives it (:meth:`Rover.drive`, :meth:`Rover.run` or a loop of :meth:`Rover.step`).
OUTCOMES: tuple[str, ...] = (
    "reached",  # the goal of the run was reached (completed)
    "ran",  # a command stream ran for its duration, or the caller's own loop ended (completed)
    "timeout",  # the time limit came first
    "missed_goal",  # the path follower passed the goal without reaching it
    "stalled",  # halt: driving was commanded but the rover did not move (STALL_WINDOW_S, STALL_MOTION_M)
    "left_terrain",  # halt: a wheel centre left the terrain's extent, or the rover fell below it
    "tipped_over",  # halt: roll or pitch beyond TIP_LIMIT_RAD
)
#: Roll or pitch (Z-Y-X, rad) past which the rover has tipped over: 1.4 rad (80°), the attitude
#: beyond which the predictive controller finds no static equilibrium either. Sideways it is far
#: past the rover's static stability (atan(0.182 / 0.153) = 50°: the bogie wheels' half track over
#: the centre of mass height, models/solero.xml); nose down it clears the 57° that a rover reaches,
#: and recovers from, coming down off a 17.4 cm block.
TIP_LIMIT_RAD = 1.4
#: A run stalls when, with a speed commanded throughout, neither O nor any wheel centre has moved
#: STALL_MOTION_M over the last STALL_WINDOW_S (net displacement: rocking in place is a stall; a
#: front wheel creeping up a step face is not).
STALL_WINDOW_S = 10.0
STALL_MOTION_M = 0.02
#: A wheel this close to the ground touches it, m (a tenth of a millimetre: MuJoCo's soft contacts
#: sink the wheels 0.1-0.4 mm into the ground under load).
TOUCH_M = 1e-4
#: How far below the terrain's lowest point O may be before the rover has fallen off it, m.
FALL_DEPTH_M = 0.3


@dataclass(frozen=True)
class Rates:
    """Sample rates, Hz. Each must be the physics rate divided by a whole number."""

    control_hz: float = 50.0
    imu_hz: float = 100.0
    inclinometer_hz: float = 50.0
    stereo_hz: float = 2.0


_TEXTURE_CACHE: dict[int, bytes] = {}


def _box_sum_of_blocks(c: np.ndarray, reps: int, k: int) -> np.ndarray:
    """``sum(np.roll(np.repeat(c, reps, axis=0), s, axis=0) for s in range(-k, k + 1))`` with the same
    additions in the same order (so the same bits), from the blocks: for ``2 k + 1 <= reps + 1`` each
    window spans at most two blocks, a run of ``m`` pixels of one and then ``2 k + 1 - m`` of the one
    before, so each sum is one of ``2 k + 1`` per pair of blocks. Shape ``(reps * len(c), ...)``."""
    w = 2 * k + 1
    before = np.roll(c, 1, axis=0)
    q = np.empty((w, *c.shape))  # q[m - 1]: c added m times, then `before` w - m times
    acc = c.copy()
    for m in range(w):
        q[m] = acc
        acc = acc + c
    for step in range(1, w):
        q[: w - step] += before
    n = len(c) * reps
    top = (np.arange(n) + k) % n  # each window's first pixel (np.roll by -k)
    return q[np.minimum(top % reps + 1, w) - 1, top // reps]


def _ground_texture(seed: int, n: int = 1024) -> bytes:
    """A soil-like grey texture with detail from 2 mm to 0.5 m (so stereo has something to match)."""
    if seed in _TEXTURE_CACHE:
        return _TEXTURE_CACHE[seed]
    rng = np.random.default_rng(10_000 + seed)
    img = np.zeros((n, n))
    for octave, amp in ((4, 0.35), (16, 0.25), (64, 0.2), (256, 0.12), (1024, 0.08)):
        coarse = rng.uniform(-1, 1, (octave, octave))
        reps = n // octave
        if reps > 1:
            # blocks of reps x reps pixels, smoothed a little: a separable box blur of 2k + 1
            # pixels that wraps around like the tiling, along y and then along x
            k = max(1, reps // 2)
            along_y = _box_sum_of_blocks(coarse, reps, k) / (2 * k + 1)  # (n, octave)
            layer = _box_sum_of_blocks(along_y.T, reps, k).T / (2 * k + 1)
        else:
            layer = coarse
        img += amp * layer
    pebbles = rng.uniform(0, 1, (n, n)) < 0.004
    img[pebbles] += 0.8
    img = (img - img.min()) / (img.max() - img.min())
    rgb = np.stack([0.45 + 0.5 * img, 0.38 + 0.45 * img, 0.30 + 0.40 * img], axis=-1)
    data = (np.clip(rgb, 0, 1) * 255).astype(np.uint8).tobytes()
    _TEXTURE_CACHE[seed] = data
    return data


def _build_model(terrain: Terrain, timestep: float | None) -> mujoco.MjModel:
    spec = mujoco.MjSpec.from_file(str(MODEL_PATH))
    if timestep is not None:
        spec.option.timestep = timestep
    tex = spec.add_texture(name="ground", type=mujoco.mjtTexture.mjTEXTURE_2D, width=1024, height=1024, nchannel=3)
    tex.data = _ground_texture(terrain.texture_seed)
    mat = spec.add_material(name="ground", texuniform=True, texrepeat=[0.5, 0.5])
    mat.textures[mujoco.mjtTextureRole.mjTEXROLE_RGB] = "ground"
    spec.worldbody.add_light(
        name="sun", pos=[0, 0, 6], dir=[0.3, 0.2, -1], type=mujoco.mjtLightType.mjLIGHT_DIRECTIONAL, castshadow=False
    )

    def ground_geom(name: str, friction: float, **kw: object) -> None:
        spec.worldbody.add_geom(
            name=name,
            contype=1,
            conaffinity=2,
            priority=1,
            condim=3,
            friction=[friction, 0.005, 0.0001],
            material="ground",
            **kw,
        )

    if terrain.height is None:
        ground_geom(
            "terrain", terrain.friction, type=mujoco.mjtGeom.mjGEOM_PLANE, size=[terrain.size, terrain.size, 0.1]
        )
    else:
        hf = terrain.height
        zmin, zrange = float(hf.z.min()), max(float(np.ptp(hf.z)), 1e-3)
        rows, cols = hf.z.shape
        h = spec.add_hfield(name="terrain", nrow=rows, ncol=cols, size=[hf.size_x / 2, hf.size_y / 2, zrange, 0.2])
        h.userdata = ((hf.z - zmin) / zrange).ravel().tolist()
        ground_geom(
            "terrain",
            terrain.friction,
            type=mujoco.mjtGeom.mjGEOM_HFIELD,
            hfieldname="terrain",
            pos=[hf.centre[0], hf.centre[1], zmin],
        )
    for i, b in enumerate(terrain.boxes):
        q = np.zeros(4)
        mujoco.mju_euler2Quat(q, [0.0, b.pitch, b.yaw], "xyz")
        ground_geom(
            f"obstacle_{i}",
            b.friction,
            type=mujoco.mjtGeom.mjGEOM_BOX,
            pos=list(b.centre),
            size=list(b.half_size),
            quat=q.tolist(),
        )
    for i, p in enumerate(terrain.patches):
        cx, cy = (p.x0 + p.x1) / 2, (p.y0 + p.y1) / 2
        ground_geom(
            f"patch_{i}", p.friction, type=mujoco.mjtGeom.mjGEOM_BOX,
            pos=[cx, cy, -0.0004], size=[(p.x1 - p.x0) / 2, (p.y1 - p.y0) / 2, 0.0005],
        )  # fmt: skip
    return spec.compile()


class Rover:
    """The SOLERO rover on a terrain, ready to drive.

    Args:
        terrain: the ground.
        controller: a name of :data:`~solero.sim.control.CONTROLLER_NAMES`: ``"speed"`` (per-wheel PI
            speed control, the default), ``"predictive"``, ``"predictive_paper"``,
            ``"predictive_oracle"`` or ``"reactive"`` (the paper's Sect. 4 controllers, from
            ``solero.traction``, built by :func:`~solero.sim.control.controller_named`), or any
            object implementing :class:`~solero.control.Controller`.
        stereo: render the stereo pair at ``rates.stereo_hz`` (headless, EGL on the CPU).
        seed: seed of every sensor error; the same seed gives the same log bit for bit.
        noise: the sensor error models (default :class:`~solero.sim.SensorNoise` ()).
        start: ``(x, y, yaw)`` of the rover centre O on the terrain, metres and radians.
        rates: sample rates (:class:`Rates`).
        timestep: physics step, s. Default: the model's (5 ms), or, when a sample rate needs it,
            the longest step under it that divides every sample period (a 250 Hz IMU: 4 ms).
        image_size: ``(width, height)`` of the stereo images, pixels.
        camera_tilt: tilt of the stereo head from its nominal 25° down, radians (positive: further down).
        stall_s: the run halts as ``"stalled"`` once nothing has moved :data:`STALL_MOTION_M` for this
            long with a speed commanded, s (None: never; for a run that studies a stall itself).

    Raises:
        InputError: an unknown controller, a start off the terrain, rates that do not divide the
            physics rate, or a bad image size.
        solero.sim.render.RenderError: ``stereo=True`` where EGL is unavailable.
    """

    def __init__(
        self,
        terrain: Terrain,
        controller: str | Controller = "speed",
        *,
        stereo: bool = False,
        seed: int = 0,
        noise: SensorNoise | None = None,
        start: tuple[float, float, float] = (0.0, 0.0, 0.0),
        rates: Rates | None = None,
        timestep: float | None = None,
        image_size: tuple[int, int] = (640, 480),
        camera_tilt: float = 0.0,
        stall_s: float | None = STALL_WINDOW_S,
    ) -> None:
        if not isinstance(terrain, Terrain):
            raise InputError(f"terrain: expected a solero.sim.Terrain, got {type(terrain).__name__}")
        if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
            raise InputError(f"seed: expected an integer >= 0, got {seed!r}")
        if timestep is not None and not (isinstance(timestep, (int, float)) and 1e-4 <= timestep <= 0.01):
            raise InputError(f"timestep: expected a physics step in [0.0001, 0.01] s, got {timestep!r}")
        self.terrain = terrain
        self.seed = int(seed)
        self.noise = noise if noise is not None else SensorNoise()
        if not isinstance(self.noise, SensorNoise):
            raise InputError(f"noise: expected a solero.sim.SensorNoise, got {type(self.noise).__name__}")
        self.rates = rates if rates is not None else Rates()
        self.start = tuple(float_array(start, "start", (3,)).tolist())
        if not terrain.contains(self.start[0], self.start[1], margin=0.5):
            raise InputError(f"start: {self.start[:2]} is not on the terrain with a 0.5 m margin")
        self.model = _build_model(terrain, timestep)
        self.data = mujoco.MjData(self.model)
        self.geometry = geometry_from_model(self.model)
        self.controller = self._make_controller(controller)
        self._step_given = timestep is not None
        if timestep is None:
            self.model.opt.timestep = self._step_for_rates(float(self.model.opt.timestep))
        self.dt = float(self.model.opt.timestep)
        self._steps = self._check_rates()
        self.stereo = bool(stereo)
        w, h = image_size
        if not (isinstance(w, int) and isinstance(h, int) and 16 <= w <= 1280 and 16 <= h <= 960):
            raise InputError(
                f"image_size: expected (width, height) in pixels within 16..1280 x 16..960, got {image_size!r}"
            )
        self.image_size = (w, h)
        self.camera_tilt = float(camera_tilt)
        if stall_s is not None and not (
            isinstance(stall_s, numbers.Real)
            and not isinstance(stall_s, bool)
            and math.isfinite(stall_s)
            and stall_s > 0
        ):
            raise InputError(f"stall_s: expected a duration > 0 s or None, got {stall_s!r}")
        self.stall_s = None if stall_s is None else float(stall_s)
        self._renderer = StereoRenderer(self.model, CAMERAS, w, h) if self.stereo else None
        self._ids()
        self._floor = float(terrain.height.z.min()) if terrain.height is not None else 0.0
        self.reset()

    # ------------------------------------------------------------------------------------ set-up
    def _make_controller(self, controller: str | Controller) -> Controller:
        c = controller_named(controller) if isinstance(controller, str) else controller
        if not isinstance(c, Controller):
            raise InputError(
                "controller: expected an object with rate_hz, reset(geometry) and __call__(ControlInput) -> ControlOutput"
            )
        return c

    def _sample_rates(self) -> dict[str, object]:
        return {
            "control": self.controller.rate_hz,
            "imu": self.rates.imu_hz,
            "inclinometer": self.rates.inclinometer_hz,
            "stereo": self.rates.stereo_hz,
        }

    def _step_for_rates(self, step: float) -> float:
        """``step`` if every sample period is a whole number of it, else the longest step under it
        that divides them all (the periods' greatest common divisor over a whole number), or
        ``step`` again when there is none of at least 0.1 ms (:meth:`_check_rates` then says why)."""
        periods = []
        for hz in self._sample_rates().values():
            if not (isinstance(hz, (int, float)) and math.isfinite(hz) and hz > 0):
                return step  # refused by _check_rates
            periods.append(1 / Fraction(hz).limit_denominator(10**6))
        common = periods[0]
        for p in periods[1:]:  # gcd(a/b, c/d) = gcd(a d, c b) / (b d)
            common = Fraction(
                math.gcd(common.numerator * p.denominator, p.numerator * common.denominator),
                common.denominator * p.denominator,
            )
        n = math.ceil(common / Fraction(step).limit_denominator(10**6))
        best = common / n
        return float(best) if best >= Fraction(1, 10**4) else step

    def _check_rates(self) -> dict[str, int]:
        physics_hz = 1.0 / self.dt
        out = {}
        for name, hz in self._sample_rates().items():
            if not (isinstance(hz, (int, float)) and not isinstance(hz, bool) and math.isfinite(hz) and hz > 0):
                raise InputError(f"rates.{name}: expected a rate > 0 Hz, got {hz!r}")
            n = physics_hz / hz
            if n < 1 - 1e-9 or abs(n - round(n)) > 1e-6:
                raise InputError(
                    f"rates.{name}: {hz} Hz is not the physics rate {physics_hz:g} Hz divided by a whole number"
                    + ("" if self._step_given else " (and no step of 0.1 ms or more divides every sample period)")
                )
            out[name] = round(n)
        if out["imu"] > out["control"] and out["imu"] % out["control"]:
            raise InputError("rates: the IMU rate must divide or be divided by the control rate")
        return out

    def _ids(self) -> None:
        m = self.model

        def ident(kind: mujoco.mjtObj, name: str) -> int:
            i = mujoco.mj_name2id(m, kind, name)
            if i < 0:
                raise InputError(f"model: no {kind.name} named {name!r}")
            return i

        def sensor(name: str) -> slice:
            i = ident(mujoco.mjtObj.mjOBJ_SENSOR, name)
            return slice(m.sensor_adr[i], m.sensor_adr[i] + m.sensor_dim[i])

        self._chassis = ident(mujoco.mjtObj.mjOBJ_BODY, "chassis")
        root = ident(mujoco.mjtObj.mjOBJ_JOINT, "root")
        self._root_q, self._root_v = m.jnt_qposadr[root], m.jnt_dofadr[root]
        self._wheel_geoms = np.array([ident(mujoco.mjtObj.mjOBJ_GEOM, g) for g in WHEEL_GEOMS])
        self._wheel_bodies = np.array([ident(mujoco.mjtObj.mjOBJ_BODY, b) for b in WHEEL_BODIES])
        self._wheel_dof = np.array([m.jnt_dofadr[ident(mujoco.mjtObj.mjOBJ_JOINT, j)] for j in WHEEL_JOINTS])
        self._drive = np.array([ident(mujoco.mjtObj.mjOBJ_ACTUATOR, a) for a in DRIVE_ACTUATORS])
        self._steer = np.array([ident(mujoco.mjtObj.mjOBJ_ACTUATOR, a) for a in STEER_ACTUATORS])
        self._tilt = ident(mujoco.mjtObj.mjOBJ_ACTUATOR, "camera_tilt")
        self._bogie_q = np.array([m.jnt_qposadr[ident(mujoco.mjtObj.mjOBJ_JOINT, j)] for j in BOGIE_JOINTS])
        self._carrier_q = np.array([m.jnt_qposadr[ident(mujoco.mjtObj.mjOBJ_JOINT, j)] for j in CARRIER_JOINTS])
        self._fork_eq = ident(mujoco.mjtObj.mjOBJ_EQUALITY, FORK_LOOP)
        fork_joint = ident(mujoco.mjtObj.mjOBJ_JOINT, FORK_JOINT)
        self._fork_q = m.jnt_qposadr[fork_joint]
        bogie_joint = ident(mujoco.mjtObj.mjOBJ_JOINT, BOGIE_JOINTS[0])
        #: the stops of the passive joints, rad (the suspension's travel)
        self.joint_ranges = {
            "fork": [float(v) for v in m.jnt_range[fork_joint]],
            "bogie": [float(v) for v in m.jnt_range[bogie_joint]],
        }
        self._s_enc = [sensor(f"enc_{w}") for w in WHEEL_NAMES]
        self._s_bogie = [sensor("angle_bogie_left"), sensor("angle_bogie_right")]
        self._s_fork = sensor("angle_fork")
        self._s_steer = [sensor("angle_steer_front"), sensor("angle_steer_rear")]
        self._s_gyro = sensor("imu_gyro")
        self._s_pos, self._s_quat = sensor("truth_pos"), sensor("truth_quat")
        # Flat indices into sensordata of the one-value sensors read every control cycle.
        self._enc_adr = np.array([sl.start for sl in self._s_enc])
        self._bogie_adr = np.array([sl.start for sl in self._s_bogie])
        self._fork_adr = self._s_fork.start
        self._steer_adr = np.array([sl.start for sl in self._s_steer])
        #: wheel index of each geom, -1 for geoms that are no wheel
        self._wheel_of_geom = np.full(m.ngeom, -1, dtype=np.int64)  # int64: the contact summary reads it as is
        self._wheel_of_geom[self._wheel_geoms] = np.arange(6)
        # mj_contactForce reads an elliptic cone's force straight from efc_force; with condim 3
        # everywhere the wheels' forces are three consecutive efc rows (see _contact_forces).
        self._elliptic = m.opt.cone == mujoco.mjtCone.mjCONE_ELLIPTIC
        self._wheel_root = m.body_rootid[self._wheel_bodies]
        self._ground_geoms = [g for g in range(m.ngeom) if m.geom_contype[g] == 1 and m.geom_bodyid[g] == 0]
        self._fromto = np.zeros(6)
        self._vel6 = np.zeros(6)
        self._f6 = np.zeros(6)
        self._imu_site = ident(mujoco.mjtObj.mjOBJ_SITE, "imu")
        self._centre_sites = np.array([ident(mujoco.mjtObj.mjOBJ_SITE, f"wheel_centre_{w}") for w in WHEEL_NAMES])
        self._bad = [
            int(mujoco.mjtWarning.mjWARN_BADQPOS),
            int(mujoco.mjtWarning.mjWARN_BADQVEL),
            int(mujoco.mjtWarning.mjWARN_BADQACC),
        ]

    def reset(self) -> None:
        """Put the rover at its start pose, let it settle for 1 s (brakes on), and clear the log."""
        m, d = self.model, self.data
        mujoco.mj_resetData(m, d)
        self._t0 = 0.0
        self._last_gyro = np.zeros(3)
        self._imu_prev: tuple[float, list[float], list[float]] | None = None
        x, y, yaw = self.start
        c, s = math.cos(yaw), math.sin(yaw)
        wp = self.geometry.wheel_positions
        wx, wy = x + c * wp[:, 0] - s * wp[:, 1], y + s * wp[:, 0] + c * wp[:, 1]
        ground = float(np.max(self.terrain.height_at(wx, wy)))
        z = ground - float(np.min(wp[:, 2])) + self.geometry.wheel_radius_m + 0.003
        d.qpos[self._root_q : self._root_q + 7] = [x, y, z, math.cos(yaw / 2), 0, 0, math.sin(yaw / 2)]
        d.ctrl[self._tilt] = self.camera_tilt
        mujoco.mj_forward(m, d)
        brake = WheelSpeedPI(rate_hz=self.controller.rate_hz)
        brake.reset(self.geometry)
        n = self._steps["control"]
        prev = d.sensordata[self._enc_adr]
        for _ in range(round(1.0 / (n * self.dt))):
            mujoco.mj_step(m, d, n)
            q = d.sensordata[self._enc_adr]
            u = ControlInput(
                0.0,
                n * self.dt,
                0.0,
                0.0,
                q,
                (q - prev) / (n * self.dt),
                np.zeros(2),
                0.0,
                np.zeros(2),
                0.0,
                0.0,
                np.zeros(3),
            )
            prev = q
            out = brake(u)
            d.ctrl[self._drive] = out.torque
            d.ctrl[self._steer] = out.steering
            self._check_physics()
        self._t0 = float(d.time)
        seeds = np.random.SeedSequence(self.seed).spawn(3)
        self._imu = ImuErrors(self.noise.imu, self.rates.imu_hz, np.random.default_rng(seeds[0]))
        self._rng_angles = np.random.default_rng(seeds[1])
        self._rng_incl = np.random.default_rng(seeds[2])
        self._incl_bias = self._rng_incl.normal(0, self.noise.inclinometer.bias, 2)
        self.controller.reset(self.geometry)
        self._rec: dict[str, dict[str, list]] = {}
        self._tick = 0
        self._last_enc: np.ndarray | None = None
        self._command = (0.0, 0.0)
        self._halt: tuple[str, str] | None = None
        self._motion: deque[tuple[float, np.ndarray]] = deque()
        self._calibration = self._renderer.calibration(d, self._chassis) if self._renderer else None

    # ---------------------------------------------------------------------------------- sensing
    def _now(self) -> float:
        # sensordata and contacts belong to the state at the start of the last step.
        return float(self.data.time - self.dt - self._t0)

    def _record(self, stream: str, t: float, **fields: object) -> None:
        rec = self._rec.setdefault(stream, {"t": []})
        rec["t"].append(t)
        for k, v in fields.items():
            rec.setdefault(k, []).append(v)

    def _check_physics(self) -> None:
        d = self.data
        # MuJoCo checks qpos, qvel and qacc itself (NaN or beyond 1e10) and, finding a bad one,
        # warns and resets the state to the model's reference pose: its warnings are the test. A
        # state that went bad in the last step is caught by the sums (NaN and inf propagate).
        if not (math.isfinite(d.qpos.sum()) and math.isfinite(d.qvel.sum())):
            raise SimulationError(f"the physics diverged at t = {d.time - self._t0:.3f} s (non-finite state)")
        bad = d.warning.number[self._bad]
        if bad.any():
            what = ("positions", "velocities", "accelerations")[int(np.flatnonzero(bad)[0])]
            raise SimulationError(f"the physics diverged at t = {d.time - self._t0:.3f} s (bad {what})")

    def wheel_contacts(self):
        """MuJoCo's contacts of the wheels with the ground in the current state, one tuple each:
        ``(wheel index, point (3,), normal (3,) from the ground to the wheel, force on the wheel (3,),
        normal force >= 0)``, world frame, metres and newtons (simulator truth)."""
        wheel, point, normal, force, fn = self._contact_arrays()
        for i in range(len(wheel)):
            yield int(wheel[i]), point[i], normal[i], force[i], float(fn[i])

    def _contact_arrays(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """The wheels' contacts with the ground as arrays over the K contacts: wheel index (K,),
        point (K, 3), unit normal from the ground to the wheel (K, 3), force on the wheel (K, 3)
        and its normal component clipped at 0 (K,); world frame, metres and newtons."""
        m, d = self.model, self.data
        con = d.contact
        geom = con.geom
        first = self._wheel_of_geom[geom[:, 0]]
        wheel = np.where(first >= 0, first, self._wheel_of_geom[geom[:, 1]])
        k = np.flatnonzero(wheel >= 0)
        wheel = wheel[k]
        frame = con.frame[k].reshape(-1, 3, 3)
        # terrain -> wheel: MuJoCo's normal points from geom1 to geom2
        sign = np.where(geom[k, 1] == self._wheel_geoms[wheel], 1.0, -1.0)
        adr = con.efc_address[k]
        if self._elliptic and np.all(con.dim[k] == 3):
            # what mj_contactForce returns for an elliptic cone: the efc forces, in the contact
            # frame (normal, then the two tangents); excluded contacts (no efc rows) carry none
            f = d.efc_force[np.maximum(adr, 0)[:, None] + np.arange(3)]
            f[adr < 0] = 0.0
        else:
            f = np.zeros((len(k), 3))
            for j, i in enumerate(k):
                mujoco.mj_contactForce(m, d, int(i), self._f6)
                f[j] = self._f6[:3]
        force = sign[:, None] * np.einsum("kij,ki->kj", frame, f)
        return wheel, con.pos[k], sign[:, None] * frame[:, 0], force, np.maximum(f[:, 0], 0.0)

    def _wheel_contacts(self) -> dict[str, np.ndarray]:
        """Per wheel: normal force (N, the sum over its contacts), whether it touches the ground,
        the contact point and the contact normal (terrain to wheel, world frame), slip, and the
        wheel's centre (world frame, m: the truth a contact-angle estimate from the wheels' motion
        is measured against).

        A wheel is *in contact* when it touches the ground: MuJoCo reports a contact between the
        two, or their distance is at most :data:`TOUCH_M`, whatever the force at that instant. A
        soft contact can carry no force for a step while the wheel still touches (measured on
        rocks: every wheel "lost" by the force alone was within 0.01 mm of the ground or into
        it). The point and the normal are the normal-force-weighted means over the wheel's
        contacts (the plain means when it carries no force); when only the distance says it
        touches, the point is the nearest point and the normal is zero (unknown)."""
        m, d = self.model, self.data
        wheel, pos, nrm, _, fn = self._contact_arrays()
        # per wheel: the force-weighted point and normal (plain means without force), the count,
        # and how far apart its normals are (rad): 0 on one surface, large where the wheel
        # touches two at once (the ground and a step's face), where no one contact angle
        # describes the ground under it
        force, point, normal, count, spread = _core.wheel_contact_summary(wheel, pos, nrm, fn)
        in_contact = count > 0
        # A wheel the collider reports no contact for may still touch: MuJoCo's heightfield
        # collider can miss a wheel that is into the ground by a tenth of a millimetre. Ask for
        # the distance (only then: it costs a fifth of a control cycle for six wheels). The point
        # is then the nearest point, the normal zero (the log says "touching, direction unknown").
        if not in_contact.all():
            for w in np.flatnonzero(~in_contact):
                gap = min(
                    mujoco.mj_geomDistance(m, d, int(self._wheel_geoms[w]), g, 2 * TOUCH_M, self._fromto)
                    for g in self._ground_geoms
                )
                if gap <= TOUCH_M:
                    in_contact[w] = True
                    point[w] = self._fromto[3:] if gap >= 0 else self._fromto[:3]
        # Slip: rim speed against the wheel centre's speed along the rolling direction. The wheel
        # bodies' velocities at their frames (mj_objectVelocity's, world orientation): MuJoCo's
        # cvel is about the subtree centre of mass of each body's root.
        body = self._wheel_bodies
        cvel = d.cvel[body]
        ang, lin = cvel[:, :3], cvel[:, 3:]
        r = d.xpos[body] - d.subtree_com[self._wheel_root]
        lin = lin - _cross(r, ang)
        axle = d.xmat[body][:, 1::3]  # the wheel's y axis (the axle) in the world
        fwd = _cross(axle, normal)  # axle x normal: forward
        norm = np.sqrt(np.einsum("ij,ij->i", fwd, fwd))
        v_t = np.einsum("ij,ij->i", lin, fwd) / np.where(norm > 0, norm, 1e-12)
        rim = np.einsum("ij,ij->i", ang, axle) * self.geometry.wheel_radius_m
        slip = np.where(in_contact, (rim - v_t) / np.maximum(np.maximum(np.abs(rim), np.abs(v_t)), 1e-3), 0.0)
        return {
            "slip": slip,
            "normal_force": force,
            "in_contact": in_contact,
            "contact_point": point,
            "contact_normal": normal,
            "contact_spread": spread,
            "centre": d.xpos[body].copy(),
        }

    def _loop_errors(self) -> tuple[float, float]:
        m, d = self.model, self.data
        q = d.qpos
        bogie = max(abs(q[self._carrier_q[i]] + q[self._bogie_q[CARRIER_BOGIE[i]]]) for i in range(4))
        e = self._fork_eq
        o1, o2 = m.eq_obj1id[e], m.eq_obj2id[e]
        if m.eq_objtype[e] == mujoco.mjtObj.mjOBJ_SITE:
            p1, p2 = d.site_xpos[o1], d.site_xpos[o2]
        else:  # body anchors, each in its own body frame
            p1 = d.xpos[o1] + d.xmat[o1].reshape(3, 3) @ m.eq_data[e][0:3]
            p2 = d.xpos[o2] + d.xmat[o2].reshape(3, 3) @ m.eq_data[e][3:6]
        return float(bogie), float(np.linalg.norm(p1 - p2))

    def _control_cycle(self) -> ControlInput:
        d, noise = self.data, self.noise
        t = self._now()
        dt_c = self._steps["control"] * self.dt
        sd = d.sensordata
        enc = quantise(sd[self._enc_adr], noise.encoder.resolution_rad)
        w = np.zeros(6) if self._last_enc is None else (enc - self._last_enc) / dt_c
        self._last_enc = enc
        a = noise.angles
        # bogie (2), fork, steering (2): one draw of five is the same numbers as three in turn
        raw = np.concatenate([sd[self._bogie_adr], sd[self._fork_adr : self._fork_adr + 1], sd[self._steer_adr]])
        angles = quantise(raw + self._rng_angles.normal(0, a.white, 5), a.resolution)
        bogie, fork, steer = angles[0:2], float(angles[2]), angles[3:5]
        pose = np.concatenate([sd[self._s_pos], sd[self._s_quat]])
        gyro = self._last_gyro
        v, k = self._command
        contacts = self._wheel_contacts()
        # True contact angles (body x-z plane, as 3D-Odometry estimates them): for oracle controllers.
        n_body = d.xmat[self._chassis].reshape(3, 3).T @ contacts["contact_normal"].T
        true_angle = np.where(contacts["in_contact"], np.arctan2(-n_body[0], n_body[2]), 0.0)
        u = ControlInput(
            t, dt_c, v, k, enc, w, bogie, fork, steer, float(self._incl[0]), float(self._incl[1]), gyro, true_angle
        )
        out = self.controller(u)
        torque, steering = self._check_output(out, t)
        d.ctrl[self._drive] = torque
        d.ctrl[self._steer] = steering
        self._record("encoders", t, wheel_angle=enc)
        self._record("joints", t, bogie=bogie, fork=fork, steering=steer)
        self._record("truth", t, poses=pose)
        self._record("commands", t, torque=torque, steering=steering, speed=v, curvature=k)
        self._record("wheels", t, **contacts)
        lb, lf = self._loop_errors()
        q = d.qpos
        self._record(
            "diagnostics",
            t,
            loop_bogie=lb,
            loop_fork=lf,
            rpy_true=_core.euler_zyx_from_quat(pose[None, 3:])[0],
            bogie_true=q[self._bogie_q],
            fork_true=float(q[self._fork_q]),
        )
        return u

    def _check_output(self, out: object, t: float) -> tuple[np.ndarray, np.ndarray]:
        if not isinstance(out, ControlOutput):
            raise SimulationError(f"controller: expected a ControlOutput at t = {t:.3f} s, got {type(out).__name__}")
        torque = np.asarray(out.torque, dtype=float)
        steering = np.asarray(out.steering, dtype=float)
        if torque.shape != (6,) or steering.shape != (2,):
            raise SimulationError(
                f"controller: expected torque (6,) and steering (2,) at t = {t:.3f} s, got {torque.shape} and {steering.shape}"
            )
        if not (np.all(np.isfinite(torque)) and np.all(np.isfinite(steering))):
            raise SimulationError(
                f"controller returned NaN or infinite commands at t = {t:.3f} s: torque {torque}, steering {steering}"
            )
        tau = self.geometry.max_wheel_torque_nm
        return np.clip(torque, -tau, tau), np.clip(steering, -1.0, 1.0)

    def _sample_imu(self) -> None:
        """An integrating IMU (the delta-angle and delta-velocity output of a MEMS IMU): the mean
        angular rate and specific force over the sample period, from the site's true rotation and
        velocity at the period's ends, stamped at the period's middle (where a mean belongs: stamped
        at its end, the gravity it contains would be projected with an attitude half a period late,
        centimetres per second of velocity when the rover pitches over an edge). Instantaneous
        samples would alias the contact impacts, and MuJoCo's accelerometer need not integrate to the
        velocity its implicit integrator produces."""
        m, d = self.model, self.data
        t = self._now()
        mujoco.mj_objectVelocity(m, d, mujoco.mjtObj.mjOBJ_SITE, self._imu_site, self._vel6, 0)
        rot = d.site_xmat[self._imu_site].tolist()
        vel = self._vel6[3:].tolist()
        prev, self._imu_prev = self._imu_prev, (t, rot, vel)
        if prev is None or t - prev[0] <= 0.0:
            # the first sample only starts the integration (its period would be irregular)
            self._last_gyro = d.sensordata[self._s_gyro].copy()
            return
        t0, rot0, vel0 = prev
        period = t - t0
        step = _log_so3(_mat_t_mat(rot0, rot))  # rot0.T @ rot = exp(step)
        g_true = np.array(step) / period
        # specific force in the frame of the period's middle: mid.T @ (dv / period - gravity),
        # mid = rot0 @ exp(step / 2)
        gx, gy, gz = m.opt.gravity
        f = ((vel[0] - vel0[0]) / period - gx, (vel[1] - vel0[1]) / period - gy, (vel[2] - vel0[2]) / period - gz)
        f0 = tuple(rot0[j] * f[0] + rot0[3 + j] * f[1] + rot0[6 + j] * f[2] for j in range(3))  # rot0.T @ f
        a_true = np.array(_rotate_back((0.5 * step[0], 0.5 * step[1], 0.5 * step[2]), f0))
        stamp = t - 0.5 * period  # a mean over the period belongs to its middle
        g, a = self._imu.apply(g_true, a_true)
        self._last_gyro = g
        self._record("imu", stamp, gyro=g, accel=a)

    def _sample_inclinometer(self) -> None:
        quat = self.data.sensordata[self._s_quat].copy()
        rp = _core.euler_zyx_from_quat(quat[None, :])[0][:2]
        n = self.noise.inclinometer
        self._incl = rp + self._incl_bias + self._rng_incl.normal(0, n.white, 2)
        self._record("inclinometer", self._now(), roll=float(self._incl[0]), pitch=float(self._incl[1]))

    def _sample_stereo(self) -> None:
        left, right = self._renderer.render(self.data)  # type: ignore[union-attr]
        self._record("stereo", self._now(), left=left, right=right)

    # ---------------------------------------------------------------------------------- driving
    def step(self, speed: float = 0.0, curvature: float = 0.0) -> ControlInput:
        """Advance one control period with the command (m/s along body x, 1/m); returns what the
        controller saw at the start of the period."""
        for name, v in (("speed", speed), ("curvature", curvature)):
            if not (isinstance(v, (int, float, np.floating)) and math.isfinite(v)):
                raise InputError(f"{name}: expected a finite number, got {v!r}")
        self._command = (float(speed), float(curvature))
        m, d = self.model, self.data
        n_c, s = self._steps["control"], self._steps
        base = math.gcd(*s.values())
        u: ControlInput | None = None
        for _ in range(n_c // base):
            mujoco.mj_step(m, d, base)
            self._check_physics()
            k = self._tick
            if k % s["imu"] == 0:
                self._sample_imu()
            if k % s["inclinometer"] == 0:
                self._sample_inclinometer()
            if k % n_c == 0:
                u = self._control_cycle()
            if self._renderer is not None and k % s["stereo"] == 0:
                self._sample_stereo()
            self._tick += base
        assert u is not None
        if self._halt is None:
            self._halt = self._watch()
        return u

    @property
    def halted(self) -> tuple[str, str] | None:
        """``(outcome, reason)`` once the run has halted (stalled, left its terrain or tipped over;
        see :data:`OUTCOMES`), else None. A halted run's log says so, whoever drove it."""
        return self._halt

    def _watch(self) -> tuple[str, str] | None:
        """The halts, checked after every control cycle."""
        d, t = self.data, self._now()
        centres = d.site_xpos[self._centre_sites]
        cx, cy, hx, hy = self.terrain.extent
        off = (np.abs(centres[:, 0] - cx) > hx) | (np.abs(centres[:, 1] - cy) > hy)
        if off.any():
            w = int(np.flatnonzero(off)[0])
            x, y = centres[w, :2]
            return "left_terrain", f"the {WHEEL_NAMES[w]} wheel left the terrain at ({x:.2f}, {y:.2f}) m, t = {t:.2f} s"
        o = d.xpos[self._chassis]
        if o[2] < self._floor - FALL_DEPTH_M:
            return "left_terrain", f"the rover fell below its terrain (z = {o[2]:.2f} m) at t = {t:.2f} s"
        roll, pitch = _core.euler_zyx_from_quat(d.xquat[self._chassis][None, :])[0][:2]
        if max(abs(roll), abs(pitch)) > TIP_LIMIT_RAD:
            return "tipped_over", (
                f"tipped over at t = {t:.2f} s: roll {math.degrees(roll):.0f}°, pitch {math.degrees(pitch):.0f}° "
                f"(limit {math.degrees(TIP_LIMIT_RAD):.0f}°)"
            )
        if abs(self._command[0]) < 1e-6 or self.stall_s is None:
            self._motion.clear()  # standing still on purpose is no stall
            return None
        points = np.vstack([o, centres])
        self._motion.append((t, points.copy()))
        window = self.stall_s
        while len(self._motion) > 1 and t - self._motion[1][0] >= window:
            self._motion.popleft()
        t0, p0 = self._motion[0]
        if t - t0 >= window:
            moved = float(np.max(np.linalg.norm(points - p0, axis=1)))
            if moved < STALL_MOTION_M:
                return "stalled", (
                    f"stalled at ({o[0]:.2f}, {o[1]:.2f}) m, t = {t:.2f} s: nothing moved {STALL_MOTION_M * 100:.0f} cm "
                    f"in {window:g} s (at most {moved * 1000:.0f} mm)"
                )
        return None

    def true_pose(self) -> tuple[float, float, float]:
        """The true (x, y, yaw) of O (for navigation only; estimators must not use it)."""
        d = self.data
        p = d.xpos[self._chassis]
        q = d.xquat[self._chassis]
        yaw = math.atan2(2 * (q[0] * q[3] + q[1] * q[2]), 1 - 2 * (q[2] ** 2 + q[3] ** 2))
        return float(p[0]), float(p[1]), yaw

    def drive(
        self,
        waypoints: object,
        speed: float = 0.1,
        *,
        timeout: float | None = None,
        progress: bool = False,
        run_out: float = 0.0,
        goal_tolerance: float = 0.1,
    ) -> SensorLog:
        """Drive through ``waypoints`` (``(K, 2)`` world x, y in metres) at ``speed`` (m/s) and return
        the log. The path follower (:class:`~solero.sim.PurePursuit`) takes the legs in turn.

        The run ends with ``log.meta["outcome"]`` (:data:`OUTCOMES`), ``meta["completed"]`` (True
        only for ``"reached"``), ``meta["reason"]`` in words and ``meta["goal_distance_m"]``:
        ``"reached"`` the last waypoint, ending within ``goal_tolerance`` (m) of it; ``"missed_goal"``
        (the follower ended farther away); ``"timeout"`` after ``timeout`` seconds (default: twice
        the path length over the speed, plus 20 s); or a halt: ``"stalled"``, ``"left_terrain"``,
        ``"tipped_over"`` (:attr:`halted`). A run that did not reach its goal is never completed.

        ``run_out`` (m): the path follower aims that far past the last waypoint, along the last leg,
        and the run ends as the rover passes the last waypoint (crosses the line through it square
        to the last leg), at cruise speed. Aimed at the last waypoint itself (``run_out=0``), pure
        pursuit homes onto it: once the goal is inside its look-ahead the curvature ``2 sin(a) / d``
        grows as the distance ``d`` shrinks, and a few centimetres of lateral offset become a turn
        at the curvature limit over the last 0.3 m.

        Raises:
            InputError: waypoints that are not finite ``(K, 2)``, or off the terrain; a negative run-out
                or a goal tolerance that is not a distance > 0.
            SimulationError: the physics diverged or the controller returned NaN.
        """
        wp = float_array(waypoints, "waypoints", (None, 2), min_rows=1)
        for i, (x, y) in enumerate(wp):
            if not self.terrain.contains(x, y, margin=0.4):
                raise InputError(f"waypoints[{i}] = ({x:g}, {y:g}) is off the terrain (keep 0.4 m from its edge)")
        if not (
            isinstance(run_out, numbers.Real)
            and not isinstance(run_out, bool)
            and math.isfinite(run_out)
            and run_out >= 0
        ):
            raise InputError(f"run_out: expected a distance >= 0 m, got {run_out!r}")
        if not (
            isinstance(goal_tolerance, numbers.Real)
            and not isinstance(goal_tolerance, bool)
            and math.isfinite(goal_tolerance)
            and goal_tolerance > 0
        ):
            raise InputError(f"goal_tolerance: expected a distance > 0 m, got {goal_tolerance!r}")
        x0, y0, _ = self.true_pose()
        goal, leg = wp[-1], None
        if run_out > 0:
            before = wp[-2] if len(wp) > 1 else np.array([x0, y0])
            length = float(np.linalg.norm(goal - before))
            if length < 1e-6:
                raise InputError("run_out: the last leg has no length (its two ends, waypoints or the start, coincide)")
            leg = (goal - before) / length
            follower = PurePursuit(np.vstack([wp, goal + run_out * leg]), speed)
        else:
            follower = PurePursuit(wp, speed, goal_tolerance=0.01)
        path = float(np.sum(np.linalg.norm(np.diff(np.vstack([[x0, y0], wp]), axis=0), axis=1)))
        limit = timeout if timeout is not None else 2 * path / speed + 20.0
        if not (isinstance(limit, (int, float)) and math.isfinite(limit) and limit > 0):
            raise InputError(f"timeout: expected a duration > 0 s, got {timeout!r}")
        period = self._steps["control"] * self.dt
        bar = None
        if progress:
            from tqdm import tqdm

            bar = tqdm(total=round(limit, 1), unit="s", desc="simulating")
        outcome = "timeout"
        while self._now() + period < limit and self._halt is None:
            x, y, yaw = self.true_pose()
            if leg is not None and follower.segment >= len(wp):
                # the goal reached (the follower aims at the run-out point): passing the line
                # through the goal square to the last leg ends the run
                offset = np.array([x, y]) - goal
                if float(offset @ leg) >= 0:
                    outcome = "reached"
                    break
            v, k, finished = follower.command(x, y, yaw)
            if finished:  # the goal (or, with a run-out, the point past it: the goal was missed)
                outcome = "reached" if leg is None else "missed_goal"
                break
            self.step(v, k)
            if bar is not None:
                bar.update(period)
        if bar is not None:
            bar.close()
        x, y, _ = self.true_pose()
        miss = math.hypot(x - goal[0], y - goal[1])
        if outcome == "reached" and miss > goal_tolerance:
            outcome = "missed_goal"
        reason = {
            "reached": f"reached the last waypoint ({miss * 100:.1f} cm from it)",
            "missed_goal": f"missed the last waypoint: ended {miss * 100:.1f} cm from it (tolerance {goal_tolerance * 100:g} cm)",
            "timeout": f"timeout after {limit:.1f} s, {miss * 100:.1f} cm from the last waypoint",
        }[outcome]
        log = self.log(completed=outcome == "reached", reason=reason, outcome=outcome)
        log.meta["goal_distance_m"] = miss
        return log

    def run(
        self, duration: float, command: Callable[[float], tuple[float, float]] | Sequence[float] = (0.1, 0.0)
    ) -> SensorLog:
        """Drive for ``duration`` seconds with a command stream: a ``(speed, curvature)`` pair, or a
        function of time returning one."""
        if not (isinstance(duration, (int, float)) and math.isfinite(duration) and duration > 0):
            raise InputError(f"duration: expected a duration > 0 s, got {duration!r}")
        fn = command if callable(command) else (lambda _t, c=tuple(command): c)  # type: ignore[misc]
        period = self._steps["control"] * self.dt
        while self._now() + period < duration - 1e-9:
            v, k = fn(max(self._now() + self.dt, 0.0))
            self.step(v, k)
            if self._halt is not None:
                break
        return self.log(completed=True, reason=f"ran for {duration:g} s", outcome="ran")

    def log(self, *, completed: bool = True, reason: str = "", outcome: str | None = None) -> SensorLog:
        """Everything recorded since the last :meth:`reset`, as a :class:`~solero.SensorLog`.

        ``meta["outcome"]`` (one of :data:`OUTCOMES`; default ``"ran"`` when ``completed``, else
        ``"timeout"``), ``meta["completed"]`` and ``meta["reason"]`` say how the run ended. Once the
        run has halted (:attr:`halted`: stalled, left its terrain, tipped over) the halt overrides
        what the caller says: the log is not completed and its reason is the halt's."""
        if outcome is None:
            outcome = "ran" if completed else "timeout"
        if outcome not in OUTCOMES:
            raise InputError(f"outcome: expected one of {OUTCOMES}, got {outcome!r}")
        if self._halt is not None:
            outcome, reason = self._halt
            completed = False
        streams = {}
        for name, rec in self._rec.items():
            streams[name] = {k: np.asarray(v) for k, v in rec.items()}
        if not streams:
            raise InputError("log: nothing recorded yet; drive or step first")
        meta = {
            "source": "solero.sim",
            "solero_version": __version__,
            "seed": self.seed,
            "geometry": self.geometry.to_dict(),
            "noise": self.noise.to_dict(),
            "terrain": self.terrain.description,
            "rates_hz": {
                "control": self.controller.rate_hz,
                "imu": self.rates.imu_hz,
                "inclinometer": self.rates.inclinometer_hz,
                "stereo": self.rates.stereo_hz if self.stereo else None,
            },
            "timestep": self.dt,
            "controller": type(self.controller).__name__,
            "start": list(self.start),
            "navigation": "pure pursuit on the true pose (an oracle standing for the rover's navigation)",
            "imu_errors": {k: v.tolist() for k, v in self._imu.state().items()},
            # where the IMU sits relative to O, body frame (both sites are on the chassis)
            "imu_position": (self.model.site("imu").pos - self.model.site("O").pos).tolist(),
            "joint_ranges": self.joint_ranges,
            "completed": bool(completed),
            "outcome": outcome,
            "reason": reason,
        }
        if "truth" in streams:
            # The pose at the first encoder sample: the surveyed start an estimator may be given.
            meta["initial_pose"] = streams["truth"]["poses"][0].tolist()
        if self._calibration is not None:
            meta["stereo_camera"] = self._calibration.to_dict()
        return SensorLog(streams, meta)

    def close(self) -> None:
        """Free the renderer's GL resources."""
        if self._renderer is not None:
            self._renderer.close()
