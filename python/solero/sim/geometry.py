"""The rover's geometry, part masses and fork spring, read from the MuJoCo model by code (never
typed twice).

:func:`load_geometry` compiles ``models/solero.xml`` (or a given model), puts every joint at zero
(the nominal pose) and measures, in the body frame of the chassis (origin at the rover centre O),
the points the estimators and controllers need. The result is a :class:`solero.RoverGeometry`, the
object the Rust core accepts. :func:`part_masses` and :func:`fork_spring` give the torque
optimiser's other inputs (:class:`solero.traction.PartMasses`, :class:`solero.traction.ForkSpring`).
This module is the only reader of the model outside the simulator itself: the estimators and
controllers take what it measures as arguments.
"""

from __future__ import annotations

from functools import lru_cache
from pathlib import Path

import mujoco
import numpy as np

from .. import _core
from ..errors import InputError
from ..traction import ForkSpring, PartMasses
from .model import BOGIE_JOINTS, CARRIER_JOINTS, DRIVE_ACTUATORS, MODEL_PATH, WHEEL_BODIES, WHEEL_GEOMS

__all__ = ["fork_spring", "geometry_from_model", "load_geometry", "part_masses"]


def load_geometry(path: str | Path | None = None) -> _core.RoverGeometry:
    """The geometry of the rover in ``path`` (default: solero's own model).

    Raises:
        InputError: a model without the bodies, joints, sites or actuators solero relies on.
    """
    p = Path(path) if path is not None else MODEL_PATH
    return geometry_from_model(mujoco.MjModel.from_xml_path(str(p)))


def _id(model: mujoco.MjModel, kind: mujoco.mjtObj, name: str) -> int:
    i = mujoco.mj_name2id(model, kind, name)
    if i < 0:
        raise InputError(f"model: expected a {kind.name.removeprefix('mjOBJ_').lower()} named {name!r}")
    return i


def geometry_from_model(model: mujoco.MjModel) -> _core.RoverGeometry:
    """The geometry of a compiled rover model, measured at the nominal pose (all joints zero)."""
    data = mujoco.MjData(model)
    mujoco.mj_kinematics(model, data)
    mujoco.mj_comPos(model, data)
    chassis = _id(model, mujoco.mjtObj.mjOBJ_BODY, "chassis")
    origin = data.xpos[chassis].copy()
    rot = data.xmat[chassis].reshape(3, 3).copy()

    def body_point(world: np.ndarray) -> list[float]:
        return (rot.T @ (np.asarray(world) - origin)).tolist()

    def anchor(name: str) -> np.ndarray:
        return data.xanchor[_id(model, mujoco.mjtObj.mjOBJ_JOINT, name)].copy()

    def site(name: str) -> np.ndarray:
        return data.site_xpos[_id(model, mujoco.mjtObj.mjOBJ_SITE, name)].copy()

    wheels = [body_point(data.xpos[_id(model, mujoco.mjtObj.mjOBJ_BODY, b)]) for b in WHEEL_BODIES]
    radii = {float(model.geom_size[_id(model, mujoco.mjtObj.mjOBJ_GEOM, g)][0]) for g in WHEEL_GEOMS}
    if len(radii) != 1:
        raise InputError(f"model: expected six wheels of one radius, got radii {sorted(radii)} m")
    pivots = [anchor(j) for j in BOGIE_JOINTS]
    carriers = [anchor(j) for j in CARRIER_JOINTS]
    half = float(np.mean([abs((rot.T @ (c - pivots[0 if i < 2 else 1]))[0]) for i, c in enumerate(carriers)]))
    upper, lower, coupler = anchor("fork_upper"), anchor("fork_lower"), anchor("fork_coupler")
    limits = []
    for a in DRIVE_ACTUATORS:
        i = _id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, a)
        limits.append(float(model.actuator_ctrlrange[i][1] * model.actuator_gear[i][0]))
    if len(set(limits)) != 1:
        raise InputError(f"model: expected one torque limit for all wheel motors, got {limits}")
    return _core.RoverGeometry(
        wheel_radius_m=radii.pop(),
        wheel_positions=wheels,
        bogie_pivots=[body_point(p) for p in pivots],
        bogie_half_length_m=half,
        fork_upper_pivot=body_point(upper),
        fork_lower_pivot=body_point(lower),
        fork_upper_pin=body_point(coupler),
        fork_lower_pin=body_point(site("fork_lower_pin")),
        fork_steering_axis=body_point(anchor("steer_front")),
        rear_steering_axis=body_point(anchor("steer_rear")),
        mass_kg=float(model.body_subtreemass[chassis]),
        centre_of_mass=body_point(data.subtree_com[chassis]),
        max_wheel_torque_nm=limits[0],
    )


def part_masses(path: str | Path | None = None) -> PartMasses:
    """The part masses of the rover in ``path`` (default: solero's own model): the whole rover and
    its centre of mass at the nominal pose (as :func:`load_geometry`), a bogie wheel unit (carrier
    and wheel), and what moves with the fork's coupler (coupler, steering yoke, front wheel)."""
    return _parts(str(Path(path) if path is not None else MODEL_PATH))[0]


def fork_spring(path: str | Path | None = None) -> ForkSpring:
    """The fork spring of the rover in ``path`` (default: solero's own model) as a table of its
    generalised force on the fork angle over the fork's travel (121 angles), with the weight of
    the fork's links and the part of the coupler's weight that the part masses' lumped fork mass
    misses (at the level pose). Positive: the front wheel is pushed down."""
    return _parts(str(Path(path) if path is not None else MODEL_PATH))[1]


@lru_cache(maxsize=4)
def _parts(path: str) -> tuple[PartMasses, ForkSpring]:
    """Masses and the fork spring's table from a MuJoCo model (cached per path: the table closes the
    four-bar at 121 angles)."""
    model = mujoco.MjModel.from_xml_path(path)
    geometry = geometry_from_model(model)

    def body_mass(name: str) -> float:
        return float(model.body_mass[_id(model, mujoco.mjtObj.mjOBJ_BODY, name)])

    masses = PartMasses(
        total_kg=geometry.mass_kg,
        centre_of_mass=tuple(geometry.to_dict()["centre_of_mass"]),
        carrier_kg=body_mass("carrier_front_left") + body_mass("wheel_front_left"),
        fork_kg=body_mass("fork") + body_mass("steer_front") + body_mass("wheel_front"),
    )
    q, tau = _spring_table(model)
    return masses, ForkSpring(q, tau)


def _spring_table(model: mujoco.MjModel) -> tuple[np.ndarray, np.ndarray]:
    """``tau(q) = -dV/dq`` over the fork's travel, the four-bar closed by Newton's method on the
    loop constraint at every angle: ``V`` is the spring's ``k (l - l0)^2 / 2`` plus the weight of
    every fork part at the level pose, less the weight that the model lumps at the front wheel
    centre (``PartMasses.fork_kg``, which the model adds back with the attitude)."""
    data = mujoco.MjData(model)

    def ident(kind: mujoco.mjtObj, name: str) -> int:
        return _id(model, kind, name)

    def jid(name: str) -> int:
        return int(model.jnt_qposadr[ident(mujoco.mjtObj.mjOBJ_JOINT, name)])

    qu, ql, qc = jid("fork_upper"), jid("fork_lower"), jid("fork_coupler")
    s1 = ident(mujoco.mjtObj.mjOBJ_SITE, "fork_lower_pin")
    s2 = ident(mujoco.mjtObj.mjOBJ_SITE, "fork_pin_lower")
    t = ident(mujoco.mjtObj.mjOBJ_TENDON, "fork_spring")
    k, l0 = float(model.tendon_stiffness[t]), float(model.tendon_lengthspring[t][0])
    lo, hi = model.jnt_range[ident(mujoco.mjtObj.mjOBJ_JOINT, "fork_upper")]
    parts = [
        ident(mujoco.mjtObj.mjOBJ_BODY, b) for b in ("fork_upper", "fork_lower", "fork", "steer_front", "wheel_front")
    ]
    lumped = sum(float(model.body_mass[b]) for b in parts[2:])
    wheel = parts[-1]
    g = 9.81

    def residual(x: np.ndarray) -> np.ndarray:
        data.qpos[ql], data.qpos[qc] = x
        mujoco.mj_kinematics(model, data)
        d = data.site_xpos[s1] - data.site_xpos[s2]
        return np.array([d[0], d[2]])

    def energy(q: float, x: np.ndarray) -> tuple[float, np.ndarray]:
        data.qpos[qu] = q
        for _ in range(30):
            r = residual(x)
            if np.max(np.abs(r)) < 1e-12:
                break
            jac = np.empty((2, 2))
            for c in range(2):
                e = np.zeros(2)
                e[c] = 1e-7
                jac[:, c] = (residual(x + e) - r) / 1e-7
            x = x - np.linalg.solve(jac, r)
        residual(x)
        mujoco.mj_tendon(model, data)
        spring = 0.5 * k * (float(data.ten_length[t]) - l0) ** 2
        weight = g * sum(float(model.body_mass[b]) * float(data.xipos[b][2]) for b in parts)
        return spring + weight - g * lumped * float(data.xpos[wheel][2]), x

    grid = np.linspace(lo + 1e-3, hi - 1e-3, 121)
    v = np.empty_like(grid)
    start = int(np.argmin(np.abs(grid)))
    for order in (range(start, len(grid)), range(start, -1, -1)):
        x = np.zeros(2)
        for i in order:
            v[i], x = energy(float(grid[i]), x)
    return grid, -np.gradient(v, grid)
