"""Climbing box steps like a Shrimp (issue #16): both traction controllers climb 6-12 cm at μ 0.8,
the default controller at least 1.5 wheel diameters, and climbing is monotone in height.

Each run is the traction experiment's (:func:`solero.experiments.traction.drive_straight` over a
0.6 m block at x = 0.8 m, 2 m at 0.1 m/s): up the face, across the top and down the far side.
A run that stalls ends after 10 s without motion, so a failure costs little time.
"""

from __future__ import annotations

import numpy as np
import pytest

from solero.experiments.traction import drive_straight
from solero.sim import Rover, Terrain

WHEEL_DIAMETER = 0.116


def _climb(height_m: float, controller: str, friction: float = 0.8, seed: int = 0) -> tuple[bool, str]:
    terrain = Terrain.steps([height_m], [0.8], lengths=0.6, friction=friction)
    log = drive_straight(Rover(terrain, controller=controller, seed=seed), 2.0, 0.1)
    top = np.max(log.truth.positions[:, 2]) - log.truth.positions[0, 2]
    climbed = log.meta["outcome"] == "reached" and top > 0.9 * height_m
    return climbed, f"{log.meta['outcome']} ({log.meta['reason']}), centre rose {top * 100:.1f} cm"


@pytest.mark.parametrize("controller", ["predictive", "reactive"])
def test_both_traction_controllers_climb_6_to_12_cm_at_friction_0_8(controller):
    results = {h: _climb(h / 100, controller) for h in (6, 8, 10, 12)}
    for h, (_ok, text) in results.items():
        print(f"{controller} {h} cm: {text}")
    assert all(ok for ok, _ in results.values()), {h: t for h, (ok, t) in results.items() if not ok}


def test_the_default_controller_climbs_monotone_in_height_to_one_and_a_half_diameters():
    # A ladder of heights: every height up to 1.5 wheel diameters is climbed; the first one that
    # is not (the front wheel's travel: the fork's upper stop) ends the ladder, and no higher one
    # is climbed again.
    heights = [0.04, 0.06, 0.08, 0.10, 0.12, 0.14, 0.16, 1.5 * WHEEL_DIAMETER, 0.20, 2 * WHEEL_DIAMETER]
    climbed = []
    for h in heights:
        ok, text = _climb(h, "speed")
        print(f"speed {h * 100:.1f} cm: {text}")
        climbed.append(ok)
    highest = max((h for h, ok in zip(heights, climbed, strict=True) if ok), default=0.0)
    print(f"highest climbed {highest * 100:.1f} cm = {highest / WHEEL_DIAMETER:.2f} wheel diameters")
    assert all(climbed[: heights.index(1.5 * WHEEL_DIAMETER) + 1])
    first_fail = climbed.index(False) if False in climbed else len(climbed)
    assert not any(climbed[first_fail:]), "climbing is monotone in height"
