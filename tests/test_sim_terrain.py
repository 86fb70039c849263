"""Terrain.random: the seeded random-heightfield family (slopes, hills, roughness, ridges, pits).

Pure numpy: no physics here, so every property is checked on many seeds.
"""

from __future__ import annotations

import numpy as np
import pytest

from solero import InputError
from solero.sim import Terrain
from solero.sim.terrain import DIP_TRAVEL_M

WHEEL_RADIUS = 0.058


def test_the_same_seed_gives_the_same_surface_and_another_seed_another():
    a, b, c = Terrain.random(7), Terrain.random(7), Terrain.random(8)
    assert np.array_equal(a.height.z, b.height.z)
    diff = float(np.abs(a.height.z - c.height.z).max())
    print(f"seeds 7 and 8 differ by up to {diff * 100:.1f} cm")
    assert diff > 0.02


@pytest.mark.parametrize("seed", range(20))
def test_every_surface_has_its_features_a_level_start_and_dips_within_travel(seed):
    t = Terrain.random(seed)
    d = t.description
    kinds = [f["kind"] for f in d["features"]]
    assert kinds.count("ramp") == 1 and kinds.count("ridge") == 2 and kinds.count("pit") == 3
    x0, x1, width = d["corridor"]
    for f in d["features"]:
        if f["kind"] in ("ridge", "pit"):
            cx, cy = f["centre"]
            assert x0 <= cx <= x1 and abs(cy) <= width / 2
        if f["kind"] == "pit":
            assert 0.5 * d["pit_depth"] <= f["depth"] <= d["pit_depth"] <= DIP_TRAVEL_M
            # the bowl's floor curves less than the wheel: a wheel reaches its bottom
            assert 4 * f["depth"] / f["radius"] ** 2 < 1 / WHEEL_RADIUS
    assert d["max_dip"] <= DIP_TRAVEL_M
    # level start: within 0.5 m of the origin the ground is flat at z = 0
    r = np.linspace(-0.35, 0.35, 15)
    xx, yy = np.meshgrid(r, r)
    z0 = t.height_at(xx, yy)
    assert float(np.abs(z0).max()) < 2e-3
    # the surface is rough where the rover drives: the corridor's relief is centimetres, not metres
    xs = np.linspace(x0, x1, 200)
    relief = float(np.ptp(t.height_at(xs, np.zeros_like(xs))))
    assert 0.03 < relief < 0.6, f"relief along the x axis {relief:.3f} m"


def test_each_part_can_be_left_out():
    flat = Terrain.random(3, roughness=0, hills=0, slope=0, ridges=0, pits=0)
    assert float(np.abs(flat.height.z).max()) == 0.0
    only_pits = Terrain.random(3, roughness=0, hills=0, slope=0, ridges=0, pits=2, pit_depth=0.05)
    assert float(only_pits.height.z.min()) == pytest.approx(-only_pits.description["max_dip"], abs=2e-3)
    assert float(only_pits.height.z.max()) == 0.0


def test_the_ramp_has_the_gradient_drawn():
    t = Terrain.random(5, roughness=0, hills=0, ridges=0, pits=0, slope=0.3)
    ramp = t.description["features"][0]
    assert 0.15 <= abs(ramp["gradient"]) <= 0.3
    z = t.height.z
    grad = np.hypot(*np.gradient(z, t.height.cell[1], t.height.cell[0]))
    assert float(np.percentile(grad[grad > 1e-6], 50)) == pytest.approx(abs(ramp["gradient"]), rel=0.02)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"seed": -1}, "seed"),
        ({"seed": True}, "seed"),
        ({"seed": 1.5}, "seed"),
        ({"seed": 0, "pits": -1}, "pits"),
        ({"seed": 0, "ridges": 2.0}, "ridges"),
        ({"seed": 0, "pit_depth": 0.1}, "pit_depth"),
        ({"seed": 0, "roughness": float("nan")}, "roughness"),
        ({"seed": 0, "slope": 0.8}, "slope"),
        ({"seed": 0, "corridor": (3.0, 1.0, 1.0)}, "corridor"),
        ({"seed": 0, "corridor": (1.0, 9.0, 1.0)}, "corridor"),
        ({"seed": 0, "size": 0}, "size"),
    ],
)
def test_bad_arguments_are_refused_by_name(kwargs, match):
    with pytest.raises(InputError, match=match):
        Terrain.random(**kwargs)
