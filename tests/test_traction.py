"""Wheel-slip minimisation (paper Sect. 4): the quasi-static model, the optimiser, the controllers.

- M and R have the paper's shape and MuJoCo's static contact forces and torques satisfy M U = R.
- The optimiser's optimum equals an independent solution of the same problem (scipy's linprog
  inside a bisection on the ratio) within 1e-6 on random feasible states.
- Lifted wheels, infeasible states: flagged results with a reason, never NaN torques.
- Bad input: InputError naming the argument.
- Both controllers drive the simulated rover.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import linprog

import solero
from solero import traction as tr
from solero.errors import InputError
from solero.sim import Rover, Terrain, fork_spring, load_geometry, part_masses


@pytest.fixture(scope="module")
def geometry():
    return load_geometry()


@pytest.fixture(scope="module")
def masses():
    return part_masses()


def random_state(rng: np.random.Generator) -> tr.TractionState:
    return tr.TractionState(
        bogie=rng.uniform(-0.25, 0.25, 2),
        fork=float(rng.uniform(-0.3, 0.3)),
        steering=rng.uniform(-0.3, 0.3, 2),
        roll=float(rng.uniform(-0.2, 0.2)),
        pitch=float(rng.uniform(-0.3, 0.3)),
        contact_angle=rng.uniform(-0.4, 0.4, 6),
        fork_spring_torque_nm=fork_spring()(0.0) * float(rng.uniform(0.6, 1.4)),
    )


def scipy_optimum(M: np.ndarray, R: np.ndarray, tau_max: float, n_cap: float, variant: str) -> float:
    """Independent solution of min max |T|/N: bisection on rho with a HiGHS feasibility LP."""
    n = M.shape[1]
    tang = [(i, i) for i in range(6)]  # (column, wheel)
    if variant == "paper":
        tang += [(12, 0), (13, 5)]
    else:
        tang += [(12 + i, i) for i in range(6)]
    bounds = [(None, None)] * n
    for i in range(6):
        bounds[6 + i] = (0.0, n_cap)
        bounds[n - 6 + i] = (-tau_max, tau_max)

    def feasible(rho: float) -> bool:
        rows = []
        for c, w in tang:
            for s in (1.0, -1.0):
                a = np.zeros(n)
                a[c], a[6 + w] = s, -rho
                rows.append(a)
        res = linprog(np.zeros(n), A_ub=np.array(rows), b_ub=np.zeros(len(rows)), A_eq=M, b_eq=R, bounds=bounds,
                      method="highs")  # fmt: skip
        return res.status == 0

    lo, hi = 0.0, 4.0
    assert feasible(hi), "the reference bisection needs a feasible upper bound"
    for _ in range(45):
        mid = 0.5 * (lo + hi)
        lo, hi = (lo, mid) if feasible(mid) else (mid, hi)
    return hi


# --------------------------------------------------------------------------------------- model
def test_model_has_the_papers_shape_and_reproduces_the_weight(geometry, masses):
    M, R = tr.quasi_static_model(geometry, tr.TractionState.level(), masses=masses)
    assert M.shape == (15, 20) and R.shape == (15,)
    W = geometry.mass_kg * 9.81
    assert R[8] == pytest.approx(W, rel=1e-12)  # vertical force balance carries the weight
    M3, _ = tr.quasi_static_model(geometry, tr.TractionState.level(), masses=masses, variant="full3d")
    assert M3.shape == (15, 24)
    assert np.linalg.matrix_rank(M) == 15  # 15 independent equations, 5-dimensional null space


@pytest.fixture(scope="module")
def static_results():
    from solero.experiments import traction as et

    terrains = et.static_terrains()
    out = {}
    for name in ("climb 12°", "side slope 10°", "rocks"):
        for variant in ("paper", "full3d"):
            out[(name, variant)] = et.static_check(Rover(terrains[name]), hold_s=1.0, variant=variant)
    return out


def test_mujoco_static_forces_satisfy_the_model(static_results):
    """MuJoCo's contact forces and motor torques in static poses: M U ≈ R."""
    for (name, variant), r in static_results.items():
        # Wheel rows (tau = r T) and the joints' rows hold everywhere, for both variants.
        assert r["wheel"] < 0.005, (name, variant, r["wheel"])
        assert r["joints"] < 0.02, (name, variant, r["joints"])
        if variant == "full3d":
            # Forces balance to 0.1 % of the weight; moments to 3 % of weight x wheelbase (the
            # cylinder's contact points sit off the wheel's mid-plane, where the model puts them).
            assert r["force"] < 1e-3, (name, r["force"])
            assert r["moment"] < 0.03, (name, r["moment"])
    # The paper's variant has no lateral force at the bogie wheels: exact in the plane (climbing),
    # but a side slope's lateral load on the bogies shows in its residual.
    assert static_results[("climb 12°", "paper")]["force"] < 2e-3
    assert static_results[("side slope 10°", "paper")]["force"] > 0.02


# ----------------------------------------------------------------------------------- optimiser
def test_optimum_matches_an_independent_scipy_bisection(geometry, masses):
    rng = np.random.default_rng(7)
    W = geometry.mass_kg * 9.81
    checked = 0
    for variant in ("paper", "full3d"):
        opt = tr.TorqueOptimizer(geometry, masses, variant=variant)
        for _ in range(12):
            state = random_state(rng)
            res = opt.solve(state)
            if not res.ok:
                continue
            M, R = opt.model(state)
            ref = scipy_optimum(M, R, geometry.max_wheel_torque_nm, 5.0 * W, variant)
            assert res.ratio == pytest.approx(ref, abs=1e-6), (variant, state)
            # And the solution is one: equilibrium, bounds, the ratio it claims.
            assert np.max(np.abs(M @ res.unknowns - R)) < 1e-6 * W
            assert np.all(res.normal >= -1e-9)
            assert np.all(np.abs(res.traction) <= res.ratio * res.normal + 1e-7)
            assert np.all(np.abs(res.torques) <= geometry.max_wheel_torque_nm + 1e-9)
            checked += 1
    assert checked >= 16, f"only {checked} random states were feasible"


def test_warm_start_gives_the_same_optimum_with_fewer_lps(geometry, masses):
    rng = np.random.default_rng(3)
    base = random_state(rng)
    warm = tr.TorqueOptimizer(geometry, masses)
    cold = tr.TorqueOptimizer(geometry, masses, warm_start=False)
    lps_warm = lps_cold = 0
    for k in range(20):
        s = tr.TractionState(
            base.bogie, base.fork, base.steering, base.roll, base.pitch + 0.002 * k, base.contact_angle,
            fork_spring_torque_nm=base.fork_spring_torque_nm,
        )  # fmt: skip
        a, b = warm.solve(s), cold.solve(s)
        assert a.ok and b.ok
        assert a.ratio == pytest.approx(b.ratio, abs=1e-7)
        lps_warm += a.lp_solves
        lps_cold += b.lp_solves
    assert lps_warm < lps_cold


def test_flat_ground_needs_no_traction(geometry, masses):
    level = tr.TractionState.level(fork_spring_torque_nm=fork_spring()(0.0))
    res = tr.optimise_torques(geometry, level, masses=masses)
    assert res.ok and res.ratio < 1e-6
    assert np.allclose(res.torques, 0.0, atol=1e-6)
    assert res.normal.sum() == pytest.approx(geometry.mass_kg * 9.81, rel=1e-6)


def test_lifted_wheel_infeasible_and_no_contact_are_flagged_never_nan(geometry, masses):
    spring = fork_spring()(0.0)
    lifted = tr.TractionState.level(
        pitch=-0.1, in_contact=np.array([False, True, True, True, True, True]), fork_spring_torque_nm=spring
    )
    res = tr.optimise_torques(geometry, lifted, masses=masses)
    assert not res.ok and res.flag == "lifted_wheel" and "front" in res.reason, res
    assert res.torques[0] == 0.0 and res.normal[0] == 0.0 and np.all(np.isfinite(res.torques))
    assert res.ratio < 0.5
    steep = tr.optimise_torques(
        geometry, tr.TractionState.level(pitch=-1.3, fork_spring_torque_nm=spring), masses=masses
    )
    assert steep.flag == "infeasible" and steep.reason
    assert np.all(steep.torques == 0.0) and math.isinf(steep.ratio) and not np.any(np.isnan(steep.normal))
    none = tr.optimise_torques(geometry, tr.TractionState.level(in_contact=np.zeros(6, bool)), masses=masses)
    assert none.flag == "infeasible" and "no wheel" in none.reason


# ----------------------------------------------------------------------------------- bad input
@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"pitch": float("nan")}, "pitch"),
        ({"bogie": [0.0, 0.0, 0.0]}, "bogie"),
        ({"contact_angle": np.zeros(5)}, "contact_angle"),
        ({"contact_angle": [0, 0, 0, 0, 0, float("inf")]}, "contact_angle"),
        ({"in_contact": np.ones(6)}, "in_contact"),
        ({"fork": "up"}, "fork"),
    ],
)
def test_bad_states_raise_input_error(kwargs, match):
    with pytest.raises(InputError, match=match):
        tr.TractionState.level(**kwargs)


def test_bad_masses_and_settings_raise_input_error(geometry, masses):
    with pytest.raises(InputError, match="total_kg"):
        tr.PartMasses(-1.0, (0, 0, 0))
    with pytest.raises(InputError, match="carrier_kg"):
        tr.PartMasses(7.0, (0, 0, 0), carrier_kg=float("nan"))
    with pytest.raises(InputError, match="masses"):
        tr.PartMasses(2.0, (0, 0, 0), carrier_kg=0.5, fork_kg=0.5)
    with pytest.raises(InputError, match="variant"):
        tr.TorqueOptimizer(geometry, masses, variant="planar")
    with pytest.raises(InputError, match="tolerance"):
        tr.TorqueOptimizer(geometry, masses, tolerance=-1.0)
    with pytest.raises(InputError, match="geometry"):
        tr.TorqueOptimizer("rover", masses)
    with pytest.raises(InputError, match="masses"):
        tr.TorqueOptimizer(geometry, {"total_kg": 7.0})
    with pytest.raises(InputError, match="contact_angle"):
        tr.optimise_torques(geometry, tr.TractionState.level(contact_angle=np.full(6, 1.7)), masses=masses)
    with pytest.raises(InputError, match="state"):
        tr.TorqueOptimizer(geometry, masses).solve({"pitch": 0.0})
    with pytest.raises(InputError, match="kp"):
        tr.PredictiveController(kp=-1.0)
    with pytest.raises(InputError, match="name"):
        tr.make_controller("adaptive")
    with pytest.raises(InputError, match="fork"):
        fork_spring()(float("nan"))
    with pytest.raises(InputError, match="angle: expected strictly increasing"):
        tr.ForkSpring([0.1, 0.0], [1.0, 1.0])
    with pytest.raises(InputError, match="angle: expected at least two"):
        tr.ForkSpring([0.1], [1.0])
    with pytest.raises(InputError, match="torque"):
        tr.ForkSpring([0.0, 0.1], [1.0, float("inf")])
    with pytest.raises(InputError, match="masses"):
        tr.PredictiveController(masses="7 kg")
    with pytest.raises(InputError, match="fork_spring"):
        tr.PredictiveController(fork_spring=lambda q: 0.0)


def test_fork_spring_pushes_the_front_wheel_down(geometry):
    # Preloaded (MODELLING: the front wheel carries ~15 % of the weight at rest): positive torque,
    # falling as the front wheel drops (the spring extends).
    spring = fork_spring()
    taus = [spring(q) for q in (-0.4, 0.0, 0.3)]
    assert all(t > 0 for t in taus) and taus[0] > taus[1] > taus[2]
    assert spring(-10.0) == spring.torque[0] and spring(10.0) == spring.torque[-1]  # held at the ends


def test_the_simulators_part_masses_are_its_geometrys(geometry):
    m = part_masses()
    assert m.total_kg == geometry.mass_kg
    assert m.centre_of_mass == tuple(geometry.to_dict()["centre_of_mass"])
    assert 0 < m.carrier_kg and 0 < m.fork_kg
    assert part_masses() is m and fork_spring() is fork_spring()  # read once per model


def test_a_predictive_controller_without_the_rovers_parts_says_what_it_needs(geometry):
    # traction reads no model: the masses and the spring come from the caller (or the simulator)
    with pytest.raises(InputError, match="masses= and fork_spring="):
        tr.PredictiveController().reset(geometry)
    c = tr.PredictiveController(masses=part_masses(), fork_spring=fork_spring())
    c.reset(geometry)
    assert c.masses is part_masses()


# ---------------------------------------------------------------------------------- controllers
@pytest.mark.parametrize("name", ["predictive", "reactive"])
def test_controllers_drive_the_rover(name):
    rover = Rover(Terrain.hills(seed=2, amplitude=0.03, friction=0.8), controller=name)
    assert (
        type(rover.controller).__name__
        == {"predictive": "PredictiveController", "reactive": "ReactiveController"}[name]
    )
    log = rover.drive([(0.6, 0.0)], speed=0.1, timeout=20)
    assert log.meta["completed"], log.meta["reason"]
    assert log.truth.positions[-1, 0] > 0.55
    assert np.all(np.isfinite(log.commands.torque))
    if name == "predictive":
        c = rover.controller
        assert c.flags.get("optimal", 0) > 0.9 * sum(c.flags.values()), c.flags


def test_a_state_beyond_the_model_gives_the_speed_loops_torques_not_an_error(geometry):
    """A fork read past pi/2 (a wheel jammed under an edge forced it 4 deg past its stop in a
    simulated climb) or a rover tipping over is outside the quasi-static model: the controller
    says so in its flag and returns finite torques, it does not end the run with an InputError."""
    from solero.control import ControlInput

    c = tr.PredictiveController(masses=part_masses(), fork_spring=fork_spring())
    c.reset(geometry)
    z = np.zeros(6)
    for k, (fork, pitch) in enumerate([(0.0, 0.0), (-1.577, 0.0), (0.0, 1.45), (0.0, 0.0)]):
        u = ControlInput(0.02 * (k + 1), 0.02, 0.1, 0.0, z, z, np.zeros(2), fork, np.zeros(2), 0.0, pitch, np.zeros(3))
        out = c(u)
        assert np.all(np.isfinite(out.torque))
        beyond = abs(fork) >= tr.MODEL_FORK_RAD or abs(pitch) >= tr.MODEL_ATTITUDE_RAD
        assert (c.last.flag == "infeasible" and "beyond the model" in c.last.reason) == beyond, c.last


def test_controller_names_and_variants():
    assert tr.make_controller("predictive").variant == "full3d"
    assert tr.make_controller("predictive_paper").variant == "paper"
    assert tr.make_controller("predictive_oracle").contacts == "oracle"
    assert isinstance(tr.make_controller("reactive"), tr.ReactiveController)
    c = tr.PredictiveController(contacts="oracle")
    assert c.contacts == "oracle"
    with pytest.raises(InputError, match="contacts"):
        tr.PredictiveController(contacts="lidar")


def test_the_simulator_builds_the_named_controllers_with_its_rovers_parts():
    from solero.sim import CONTROLLER_NAMES, controller_named

    assert CONTROLLER_NAMES == ("speed", *tr.CONTROLLER_NAMES)
    for name in tr.CONTROLLER_NAMES:
        c = controller_named(name)
        if name.startswith("predictive"):
            assert c.masses is part_masses() and c.fork_spring is fork_spring()
    assert controller_named("predictive_paper").variant == "paper"
    with pytest.raises(InputError, match="controller"):
        controller_named("fuzzy")


def test_traction_is_exported():
    assert solero.traction is tr


# ------------------------------------------------------------------------------- the experiment
def test_slip_over_distance_weighs_each_stretch_alike_not_each_second():
    """The Fig. 7 mean: 1 m at 1 % slip, then 10 s stalled at |s| = 1 in one place, counts that
    place as one 1 cm bin (mean ~2 %), where a time mean would give ~84 %."""
    from solero.experiments.traction import slip_over_distance

    moving = np.linspace(0.0, 0.999, 100)  # 1 m in 100 samples at 1 %
    stalled = np.full(500, 1.0)  # then 500 samples at x = 1 m, wheels spinning
    progress = np.concatenate([moving, stalled])
    slip = np.concatenate([np.full((100, 6), 0.01), np.full((500, 6), 1.0)])
    slip[:10, 2] = np.nan  # a wheel off the ground: not counted where it is off
    binned = slip_over_distance(progress, slip)
    assert binned.shape == (101, 6)
    assert np.isnan(binned[0, 2]) and not np.isnan(binned[0, 1])
    # 100 bins at 1 % (10 of wheel 2's off the ground), one at 100 %, six wheels
    assert math.isclose(np.nanmean(binned), (590 * 0.01 + 6 * 1.0) / 596, rel_tol=1e-9)
    assert np.nanmean(slip) > 0.8


def test_drive_straight_ends_past_the_distance_on_the_line_at_cruise_speed():
    """No homing onto a goal point: the command stays at cruise speed and nearly straight."""
    from solero.experiments.traction import drive_straight

    rover = Rover(Terrain.hills(seed=2, amplitude=0.03, friction=0.8), controller="reactive")
    log = drive_straight(rover, 0.6, 0.1)
    assert log.meta["completed"], log.meta["reason"]
    assert 0.6 <= log.truth.positions[-1, 0] < 0.61
    assert np.all(log.commands.speed == 0.1)
    assert np.max(np.abs(log.commands.curvature)) < 0.5
