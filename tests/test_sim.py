"""The simulated SOLERO rover: the passive chassis at work, sensors, reproducibility, bad input.

The runs are short (a few seconds of simulated time each) so the suite stays fast; each test prints
the number it measures.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

import solero
from solero import InputError
from solero.control import ControlOutput
from solero.sim import Patch, Rates, Rover, SensorNoise, SimulationError, Terrain, load_geometry
from solero.sim.control import WheelSpeedPI

WHEEL_DIAMETER = 0.116


@pytest.fixture(scope="module")
def rough_log():
    """1.5 m over rough ground: rocks, hills and per-cell noise."""
    rover = Rover(Terrain.rocks(seed=3, size=6.0), seed=0)
    return rover.drive([(1.5, 0.0)], speed=0.1)


def test_geometry_is_read_from_the_model_file():
    g = load_geometry()
    assert g.wheel_radius_m == pytest.approx(WHEEL_DIAMETER / 2)
    assert g.wheelbase_m == pytest.approx(0.523, abs=1e-9)
    assert g.track_m == pytest.approx(0.364, abs=1e-9)
    assert 5.0 < g.mass_kg < 12.0
    d = g.to_dict()
    assert solero._core.RoverGeometry(**d) == g


def test_six_wheels_stay_in_contact_on_rough_ground(rough_log):
    w = rough_log.wheels
    frac = float(np.mean(np.all(w.in_contact, axis=1)))
    print(f"all six wheels in contact {frac:.1%} of {len(w.t)} control cycles on rocks")
    assert rough_log.meta["completed"], rough_log.meta["reason"]
    assert frac >= 0.95, f"six-wheel contact {frac:.1%} < 95%"
    relief = np.ptp(rough_log.truth.positions[:, 2])
    assert relief > 0.02, f"the ground was rough: the centre moved {relief * 100:.1f} cm vertically"


def test_a_rigid_chassis_would_lose_contact(rough_log):
    """The comparison the passive structure is for: the same ground, bogies and fork locked."""
    rover = Rover(Terrain.rocks(seed=3, size=6.0), seed=0)
    m = rover.model
    for j in ("bogie_left", "bogie_right", "fork_upper"):
        jid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, j)
        m.jnt_range[jid] = [-1e-4, 1e-4]
    rover.reset()
    rigid = rover.drive([(1.5, 0.0)], speed=0.1)
    frac_rigid = float(np.mean(np.all(rigid.wheels.in_contact, axis=1)))
    frac = float(np.mean(np.all(rough_log.wheels.in_contact, axis=1)))
    print(f"six-wheel contact: passive {frac:.1%}, locked {frac_rigid:.1%}")
    assert frac_rigid < frac - 0.2


def test_flat_ground_slip_floor_and_loop_errors():
    rover = Rover(Terrain.flat(0.8), seed=0)
    log = rover.drive([(1.0, 0.0)], speed=0.1)
    moving = log.truth.t > 2.0
    slip = np.abs(log.wheels.slip[moving])
    floor = float(np.mean(slip))
    print(f"flat-ground slip floor (MuJoCo soft contact): mean |s| = {floor:.3%}, max {slip.max():.3%}")
    assert floor < 0.01
    lb, lf = log.diagnostics.loop_bogie.max(), log.diagnostics.loop_fork.max()
    print(f"loop errors driving on flat ground: bogie parallelograms {lb:.2e} rad, fork four-bar {lf * 1e3:.3f} mm")
    assert lb < 2e-3 and lf < 1e-3
    # Weight is carried by all six wheels; the fork spring is preloaded.
    n = log.wheels.normal_force[moving].mean(axis=0)
    weight = rover.geometry.mass_kg * 9.81
    print(
        "normal forces (N):", dict(zip(solero.WHEEL_NAMES, n.round(2).tolist(), strict=True)), f"weight {weight:.1f} N"
    )
    assert abs(n.sum() - weight) < 0.03 * weight
    assert n[0] > 0.12 * weight, f"front wheel carries {n[0] / weight:.1%} of the weight"


def test_terrain_friction_is_the_one_in_force():
    """MuJoCo takes the larger of two friction values unless priority decides: read it back."""
    for mu in (0.3, 1.2):
        rover = Rover(Terrain.flat(mu, patches=(Patch(0.6, 2.0, -1, 1, 0.15),)), seed=0)
        rover.run(0.5, (0.0, 0.0))
        d = rover.data
        frictions = {round(float(d.contact[i].friction[0]), 6) for i in range(d.ncon)}
        assert frictions == {mu}, f"contacts at friction {frictions}, terrain {mu}"
    rover.drive([(1.0, 0.0)], speed=0.1)
    d = rover.data
    on_patch = {round(float(d.contact[i].friction[0]), 6) for i in range(d.ncon)}
    assert 0.15 in on_patch


def test_climbs_a_step_one_wheel_diameter_high():
    terrain = Terrain.steps([WHEEL_DIAMETER], [0.5], lengths=2.0, friction=0.8)
    rover = Rover(terrain, seed=0)
    log = rover.drive([(1.3, 0.0)], speed=0.1, timeout=40.0)
    z = log.truth.positions[:, 2]
    lb, lf = log.diagnostics.loop_bogie.max(), log.diagnostics.loop_fork.max()
    print(
        f"step {WHEEL_DIAMETER * 100:.1f} cm: completed={log.meta['completed']} in {log.truth.t[-1]:.1f} s, "
        f"centre rose {(z[-1] - z[0]) * 100:.1f} cm; loop errors under load {lb:.2e} rad, {lf * 1e3:.3f} mm"
    )
    assert log.meta["completed"], log.meta["reason"]
    assert z[-1] - z[0] == pytest.approx(WHEEL_DIAMETER, abs=0.01), "the whole rover is on top"
    assert lb < 5e-3 and lf < 2e-3, "the closed loops stay closed under climbing loads"


def test_same_seed_same_log_other_seed_other_noise():
    def run(seed):
        return Rover(Terrain.flat(0.8), seed=seed).run(1.0)

    a, b, c = run(5), run(5), run(6)
    assert a == b, "bit-for-bit reproducible"
    assert not np.array_equal(a.imu.gyro, c.imu.gyro)
    assert not np.array_equal(a.inclinometer.roll, c.inclinometer.roll)
    # The physics does not depend on the sensor seed.
    assert np.array_equal(a.truth.poses, c.truth.poses)


def test_sensors_at_their_rates_with_their_noise():
    rover = Rover(Terrain.flat(0.8), seed=1, rates=Rates(imu_hz=250.0, inclinometer_hz=25.0))
    log = rover.run(2.0)
    assert log.imu.rate_hz == pytest.approx(250.0, rel=1e-6)
    assert log.inclinometer.rate_hz == pytest.approx(25.0, rel=1e-6)
    assert log.encoders.rate_hz == pytest.approx(50.0, rel=1e-6)
    # Standing still-ish: the accelerometer reads gravity (specific force up), the gyro its bias.
    assert np.linalg.norm(log.imu.accel.mean(axis=0)) == pytest.approx(9.81, rel=0.02)
    res = 2 * math.pi / SensorNoise().encoder.counts_per_rev
    steps = log.encoders.wheel_angle / res
    assert np.allclose(steps, np.round(steps), atol=1e-6), "encoders are quantised"
    exact = Rover(
        Terrain.flat(0.8), seed=1, noise=SensorNoise.exact(), rates=Rates(imu_hz=250.0, inclinometer_hz=25.0)
    ).run(2.0)
    assert np.array_equal(exact.inclinometer.t, exact.diagnostics.t[::2])
    assert np.allclose(exact.inclinometer.roll, exact.diagnostics.rpy_true[::2, 0], atol=1e-12), (
        "exact sensors read the truth"
    )
    err = log.imu.gyro - exact.imu.gyro
    assert 1e-4 < np.std(err) < 0.05


def test_the_physics_step_is_the_models_unless_a_sample_rate_needs_a_shorter_one():
    # 5 ms (models/solero.xml) divides the default rates' periods: 20 ms control, 10 ms IMU, 0.5 s stereo
    assert Rover(Terrain.flat(), seed=0).dt == pytest.approx(0.005, abs=1e-15)
    # a 250 Hz or a 125 Hz IMU: the longest step under 5 ms with a whole number of steps per sample
    assert Rover(Terrain.flat(), seed=0, rates=Rates(imu_hz=250.0)).dt == pytest.approx(0.004, abs=1e-15)
    assert Rover(Terrain.flat(), seed=0, rates=Rates(imu_hz=125.0)).dt == pytest.approx(0.004, abs=1e-15)
    assert Rover(Terrain.flat(), seed=0, rates=Rates(imu_hz=300.0)).dt == pytest.approx(1 / 300, abs=1e-15)
    # a step the caller gives is the step: rates it does not divide are refused
    assert Rover(Terrain.flat(), seed=0, timestep=0.002).dt == pytest.approx(0.002, abs=1e-15)
    with pytest.raises(InputError, match=r"250.0 Hz is not the physics rate 200 Hz divided by a whole number$"):
        Rover(Terrain.flat(), seed=0, rates=Rates(imu_hz=250.0), timestep=0.005)


def test_wheel_contact_forces_are_mujocos():
    """The simulator reads the wheels' contact forces from efc_force in one go (elliptic cones, condim
    3); mj_contactForce, contact by contact, gives the same on rough ground."""
    rover = Rover(Terrain.rocks(seed=3, size=6.0), seed=0)
    rover.run(2.0)
    m, d = rover.model, rover.data
    wheels = set(rover._wheel_geoms.tolist())
    expected = []
    f6 = np.zeros(6)
    for i in range(d.ncon):
        c = d.contact[i]
        if c.geom1 in wheels or c.geom2 in wheels:
            mujoco.mj_contactForce(m, d, i, f6)
            sign = 1.0 if c.geom2 in wheels else -1.0
            expected.append(sign * c.frame.reshape(3, 3).T @ f6[:3])
    got = [force for _, _, _, force, _ in rover.wheel_contacts()]
    print(f"{len(got)} wheel contacts, total normal force {sum(f for *_, f in rover.wheel_contacts()):.1f} N")
    assert len(got) == len(expected) >= 6
    assert np.allclose(got, expected, rtol=0, atol=1e-12)


def test_heightfield_matches_the_terrain_description():
    """The compiled heightfield (rows along y) is the array the user gave: ray casts agree."""
    z = np.zeros((41, 81))
    z[30:, :] = 0.1  # a plateau at high y
    z[:, 60:] += 0.05  # and a ridge at high x
    terrain = Terrain.heightfield(z, (8.0, 4.0), 0.8)
    rover = Rover(terrain, seed=0)
    m, d = rover.model, rover.data
    geomgroup = np.zeros(6, np.uint8)
    geomgroup[0] = 1
    gid = np.zeros(1, np.int32)
    for x, y in [(-3.0, 1.8), (3.5, -1.8), (0.0, 0.0), (3.5, 1.8)]:
        dist = mujoco.mj_ray(m, d, np.array([x, y, 2.0]), np.array([0, 0, -1.0]), None, 1, rover._chassis, gid)
        assert 2.0 - dist == pytest.approx(float(terrain.height_at(x, y)), abs=2e-3), (x, y)


@pytest.mark.parametrize(
    ("make", "match"),
    [
        (lambda: Terrain.flat(-0.1), "friction"),
        (lambda: Terrain.flat(float("nan")), "friction"),
        (lambda: Terrain.heightfield(np.full((10, 10), np.nan), 2.0), "finite"),
        (lambda: Terrain.heightfield(np.zeros(10), 2.0), "2-D"),
        (lambda: Terrain.heightfield(np.zeros((10, 10)), -1.0), "size"),
        (lambda: Terrain.steps([0.1, 0.2], [1.0]), "shape"),
        (lambda: Terrain.steps([-0.1], [1.0]), "heights"),
        (lambda: Terrain.steps([0.1, 0.1], [1.0, 1.2]), "overlapping"),
        (lambda: Terrain.steps([0.1], [1.0], edge="round"), "edge"),
        (lambda: Patch(1, 0, 0, 1, 0.5), "x1 > x0"),
        (lambda: Rover(Terrain.flat(), seed=-1), "seed"),
        (lambda: Rover(Terrain.flat(), start=(50.0, 0.0, 0.0)), "start"),
        (lambda: Rover(Terrain.flat(), controller="fuzzy"), "controller"),
        (lambda: Rover(Terrain.flat(), rates=Rates(imu_hz=333.0)), "whole number"),
        (lambda: Rover("flat"), "Terrain"),
    ],
)
def test_bad_input_is_refused_before_the_run(make, match):
    with pytest.raises(InputError, match=match):
        make()


def test_bad_waypoints_and_commands():
    rover = Rover(Terrain.flat(0.8, size=3.0), seed=0)
    with pytest.raises(InputError, match="off the terrain"):
        rover.drive([(10.0, 0.0)])
    with pytest.raises(InputError, match="finite"):
        rover.drive([(1.0, float("nan"))])
    with pytest.raises(InputError, match="speed"):
        rover.drive([(1.0, 0.0)], speed=-1)
    with pytest.raises(InputError, match="finite"):
        rover.step(float("inf"), 0.0)
    with pytest.raises(InputError, match="run_out"):
        rover.drive([(1.0, 0.0)], run_out=-0.5)
    with pytest.raises(InputError, match="run_out"):
        rover.drive([(1.0, 0.0), (1.0, 0.0)], run_out=0.7)


def test_a_run_out_past_the_goal_ends_the_run_without_the_homing_turn():
    # Aimed at the goal itself, pure pursuit turns at its curvature limit once a small lateral offset
    # meets a goal inside its look-ahead; aimed 0.7 m past it, the run ends on passing the goal with
    # the steering straight and at cruise speed.
    waypoints = [(0.5, 0.0), (1.0, 0.1)]
    curvature = {}
    for run_out in (0.0, 0.7):
        log = Rover(Terrain.flat(0.8, size=4.0), seed=0).drive(waypoints, speed=0.1, run_out=run_out)
        assert log.meta["completed"], log.meta["reason"]
        last = log.commands.t > log.commands.t[-1] - 2.0
        curvature[run_out] = float(np.max(np.abs(log.commands.curvature[last])))
        end = log.truth.positions[-1, :2]
        leg = np.array([0.5, 0.1]) / np.hypot(0.5, 0.1)
        print(f"run-out {run_out}: end {end.round(3)}, largest curvature over the last 2 s {curvature[run_out]:.2f} /m")
        assert float((end - [1.0, 0.1]) @ leg) > -0.05
    assert curvature[0.7] < 0.5 * curvature[0.0]


class NaNController(WheelSpeedPI):
    def __call__(self, u):
        out = super().__call__(u)
        if u.t > 0.2:
            return ControlOutput(np.full(6, np.nan), out.steering)
        return out


def test_a_controller_returning_nan_stops_the_run_with_a_clear_error():
    rover = Rover(Terrain.flat(0.8), controller=NaNController(), seed=0)
    with pytest.raises(SimulationError, match="NaN"):
        rover.run(1.0)


def test_log_round_trip_of_a_simulated_run(tmp_path):
    log = Rover(Terrain.flat(0.8), seed=2).run(0.5)
    log.save(tmp_path / "run.npz")
    assert solero.SensorLog.load(tmp_path / "run.npz") == log
    assert log.meta["geometry"]["wheel_radius_m"] == pytest.approx(0.058)
