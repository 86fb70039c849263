"""Six-wheel ground contact (the paper's Sect. 2 claim, issue #16): on rocky ground whose dips the
chassis' travel covers, all six wheels stay on the ground in at least 99 % of the control cycles;
where a dip is deeper than the travel, the report says where and which stop.
"""

from __future__ import annotations

import numpy as np
import pytest

from solero import InputError
from solero.sim import Rover, Terrain, contact_report


def _trough(depth_m: float) -> Terrain:
    """Flat ground with a smooth trough (a raised cosine, 0.6 m wide) across the path at x = 1 m."""
    x = np.linspace(-1.0, 3.0, 401)
    y = np.linspace(-1.5, 1.5, 301)
    xx, _ = np.meshgrid(x, y)
    z = np.where(np.abs(xx - 1.0) < 0.3, -depth_m * 0.5 * (1 + np.cos(np.pi * (xx - 1.0) / 0.3)), 0.0)
    return Terrain.heightfield(z, (4.0, 3.0), centre=(1.0, 0.0))


@pytest.mark.parametrize("seed", [1, 2])
def test_six_wheels_stay_on_rocky_ground_whose_dips_are_within_the_chassis_travel(seed):
    # the rover_contact experiment's terrains and path (its full settings)
    log = Rover(Terrain.rocks(seed=seed, size=7.0), seed=seed).drive([(2.5, 0.0)], speed=0.1)
    r = contact_report(log)
    print(f"rocks seed {seed}: {r.summary()}")
    assert log.meta["outcome"] == "reached", log.meta["reason"]
    assert not r.beyond_travel, "this ground's dips are within the chassis' travel"
    assert r.six_wheels >= 0.99
    relief = np.ptp(log.truth.positions[:, 2])
    assert relief > 0.03, f"the ground was rough: the centre moved {relief * 100:.1f} cm vertically"


def test_rocky_ground_with_a_dip_beyond_the_travel_says_where():
    # The experiment's first terrain: the front wheel meets a dip deeper than its 5.4 cm drop at
    # x = 1.9 m (the fork on its lower stop for 3.4 s). After it, on a 15° descent, the bogie
    # wheels' braking pitches the body forward and the rear wheel rides 0.5-2 mm high at times.
    log = Rover(Terrain.rocks(seed=0, size=7.0), seed=0).drive([(2.5, 0.0)], speed=0.1)
    r = contact_report(log)
    print(f"rocks seed 0: {r.summary()}")
    assert log.meta["outcome"] == "reached", log.meta["reason"]
    assert [b.stop for b in r.beyond_travel] == ["fork lower"]
    assert 1.8 < r.beyond_travel[0].x < 2.0 and "front" in r.beyond_travel[0].wheels
    assert r.six_wheels < 0.9 < 0.98 < r.within_travel


def test_a_dip_within_the_travel_keeps_six_wheels_down_and_one_beyond_it_is_reported():
    shallow = contact_report(Rover(_trough(0.04), seed=0).drive([(2.2, 0.0)], speed=0.1))
    print(f"4 cm trough: {shallow.summary()}")
    assert shallow.six_wheels >= 0.99 and not shallow.beyond_travel
    deep_log = Rover(_trough(0.09), seed=0).drive([(2.2, 0.0)], speed=0.1)
    deep = contact_report(deep_log)
    print(f"9 cm trough: {deep.summary()}")
    assert deep_log.meta["outcome"] == "reached"
    assert deep.six_wheels < 0.95, "the front wheel cannot follow a 9 cm dip: the fork drops it 5.4 cm"
    assert deep.within_travel >= 0.99
    first = deep.beyond_travel[0]
    assert first.stop == "fork lower" and "front" in first.wheels
    # the front wheel (0.27 m ahead of O) was over the trough
    assert 0.7 - 0.3 < first.x + 0.27 < 1.3 + 0.1


def test_the_report_refuses_what_is_not_a_simulator_log():
    log = Rover(Terrain.flat(), seed=0).run(0.2)
    with pytest.raises(InputError, match="stop_margin_rad"):
        contact_report(log, stop_margin_rad=-1.0)
    with pytest.raises(InputError, match="SensorLog"):
        contact_report(log.wheels)
    del log.meta["joint_ranges"]
    with pytest.raises(InputError, match="joint_ranges"):
        contact_report(log)


def _summary_numpy(wheel, point, normal, fn):
    """The per-wheel sums as the simulator computed them in numpy before the Rust kernel."""
    force = np.array([fn[wheel == w].sum() for w in range(6)])
    out_p, out_n, spread = np.zeros((6, 3)), np.zeros((6, 3)), np.zeros(6)
    for w in range(6):
        m = wheel == w
        if not m.any():
            continue
        wt = fn[m] if force[w] > 1e-6 else np.ones(m.sum())
        out_p[w] = (wt[:, None] * point[m]).sum(0) / wt.sum()
        n = (wt[:, None] * normal[m]).sum(0)
        out_n[w] = n / np.linalg.norm(n)
        if m.sum() > 1:
            spread[w] = np.arccos(np.clip((normal[m] @ normal[m].T).min(), -1, 1))
    return force, out_p, out_n, spread


def test_the_contact_summary_kernel_agrees_with_numpy_and_names_bad_input():
    """``_core.wheel_contact_summary`` (the simulator's per-cycle contact sums, in Rust since issue
    #18) gives the numpy sums to rounding on random contacts, unloaded ones included."""
    from solero import _core

    rng = np.random.default_rng(3)
    for _ in range(50):
        k = int(rng.integers(0, 20))
        wheel = rng.integers(0, 6, k).astype(np.int64)
        point = rng.normal(size=(k, 3))
        normal = rng.normal(size=(k, 3))
        normal /= np.linalg.norm(normal, axis=1, keepdims=True)
        fn = np.where(rng.random(k) < 0.3, 0.0, rng.uniform(0, 50, k))
        force, p, n, count, spread = _core.wheel_contact_summary(wheel, point, normal, fn)
        ref = _summary_numpy(wheel, point, normal, fn)
        assert np.array_equal(count, np.bincount(wheel, minlength=6))
        for a, b in zip((force, p, n, spread), ref, strict=True):
            np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-7)
    with pytest.raises(InputError, match="wheel"):
        _core.wheel_contact_summary(np.array([6]), np.zeros((1, 3)), np.array([[0.0, 0, 1]]), np.ones(1))
    with pytest.raises(InputError, match="wheel"):
        _core.wheel_contact_summary(np.array([0.0]), np.zeros((1, 3)), np.array([[0.0, 0, 1]]), np.ones(1))
    with pytest.raises(InputError, match="normal_force"):
        _core.wheel_contact_summary(np.array([0]), np.zeros((1, 3)), np.array([[0.0, 0, 1]]), np.ones(2))
