"""Every claim's premise (issue #16): the runs a verdict rests on completed and stayed on their
terrain and on their wheels, climbing is monotone in height, comparisons are valid, so that a broken
run cannot make a claim hold.

Each claim of ``PAPER_CLAIMS`` has a test here (:data:`PREMISES` maps them, and a test checks the map
is complete). The experiments run at their quick settings, or, where an experiment is another
section's (the fusion experiments), the runs their verdicts rest on are checked directly.
"""

from __future__ import annotations

import numpy as np
import pytest

from solero.experiments import (
    PAPER_CLAIMS,
    ClaimResult,
    Context,
    UnsoundRunError,
    require_sound,
    sound_run,
)
from solero.sim import Rover, Terrain

#: The test that guards each claim's premise.
PREMISES = {
    "S2.six_wheel_contact": "test_six_wheel_contact_is_judged_on_sound_runs_within_the_travel",
    "S2.climbing": "test_climbing_is_judged_on_a_monotone_ladder",
    "S3.sharp_edges": "test_odometry_claims_rest_on_completed_sound_runs",
    "S3.full_3d": "test_odometry_claims_rest_on_completed_sound_runs",
    "S4.predictive_less_slip": "test_slip_comparisons_count_only_valid_pairs_of_sound_runs",
    "S4.low_friction": "test_slip_comparisons_count_only_valid_pairs_of_sound_runs",
    "S4.climbing": "test_traction_climbing_is_judged_on_monotone_ladders",
    "S4.online": "test_the_timing_claim_rests_on_a_completed_drive",
    "S5.imu_odometry": "test_the_fusion_claims_runs_complete_on_their_terrain",
    "S5.all_wheel_slip": "test_the_fusion_claims_runs_complete_on_their_terrain",
    "S5.vme_better": "test_the_vme_claims_run_completes_on_its_terrain",
    "S5.vme_rejection": "test_the_fusion_claims_runs_complete_on_their_terrain",
    "S5.consistency": "test_the_fusion_claims_runs_complete_on_their_terrain",
    "S5.final_error": "test_the_fusion_claims_runs_complete_on_their_terrain",
}


def test_every_claim_has_a_premise_test():
    ids = [c.id for c in PAPER_CLAIMS]
    assert sorted(PREMISES) == sorted(ids)
    for name in set(PREMISES.values()):
        assert callable(globals().get(name)), name


def _tipped(log):
    """The same log as if the run had ended on its side."""
    log.meta["outcome"] = "tipped_over"
    log.meta["completed"] = False
    log.meta["reason"] = "tipped over at t = 1.00 s: roll 85°, pitch 0° (limit 80°)"
    return log


def test_an_unsound_run_is_refused_by_name():
    log = Rover(Terrain.flat(), seed=0).run(0.2)
    assert sound_run(log) and require_sound(log, "a run") is log
    _tipped(log)
    assert not sound_run(log) and sound_run(log, allow=("tipped_over",))
    with pytest.raises(UnsoundRunError, match="tipped_over"):
        require_sound(log, "a run")
    log.meta["outcome"] = "left_terrain"
    with pytest.raises(UnsoundRunError, match="left_terrain"):
        require_sound(log, "a run")
    log.meta.pop("outcome")  # a real rover's log: taken as it is
    assert sound_run(log)


# ------------------------------------------------------------------------------------- Sect. 2
def test_six_wheel_contact_is_judged_on_sound_runs_within_the_travel(tmp_path):
    from solero.experiments.rover import run_contact

    result = run_contact(Context(tmp_path, quick=True))
    claim = result.claims[0]
    print(claim.measured)
    for r in result.metrics["runs"]:
        assert r["sound"] and r["passive_outcome"] == "reached", r
    judged = [r for r in result.metrics["runs"] if not r["beyond_travel"]]
    assert (claim.holds is None) == (not judged)
    if judged:
        assert claim.holds == all(r["passive"] >= 0.99 for r in judged)


def test_climbing_is_judged_on_a_monotone_ladder(tmp_path):
    from solero.experiments.rover import monotone_climbing, run_climbing

    assert monotone_climbing([True, True, False, False])
    assert not monotone_climbing([False, True, True])  # the 0.5-diameter stall of issue #16
    result = run_climbing(Context(tmp_path, quick=True))
    claim = result.claims[0]
    print(claim.measured)
    steps = result.metrics["steps"]
    assert result.metrics["monotone"] == monotone_climbing([s["climbed"] for s in steps])
    assert result.metrics["monotone"], "the quick ladder (1, 1.5, 2 diameters) is monotone"
    assert all(s["climbed"] for s in steps if s["diameters"] <= 1.5)
    # the highest step reported is one below which every step was climbed
    best = result.metrics["highest_diameters"]
    assert all(s["climbed"] for s in steps if s["diameters"] <= best)
    assert claim.holds is (best >= 2.0 and result.metrics["monotone"])


# ------------------------------------------------------------------------------------- Sect. 3
def test_odometry_claims_rest_on_completed_sound_runs(tmp_path, monkeypatch):
    from solero.experiments import odometry as eo

    sharp = eo.run_sharp_edges(Context(tmp_path, quick=True))
    assert all(r["completed"] for r in sharp.metrics["heights"])
    full = eo.run_full_3d(Context(tmp_path, quick=True))
    assert full.metrics["completed"]
    # A run that ended on its side is refused, not measured on.
    drive = Rover.drive
    monkeypatch.setattr(Rover, "drive", lambda self, *a, **k: _tipped(drive(self, *a, **k)))
    with pytest.raises(UnsoundRunError, match="tipped_over"):
        eo.run_full_3d(Context(tmp_path, quick=True))


# ------------------------------------------------------------------------------------- Sect. 4
def _cell(controller: str, friction: float, slip: float, final_x: float, sound: bool = True) -> dict:
    return {
        "terrain": "hills",
        "friction": friction,
        "controller": controller,
        "seed": 0,
        "completed": sound,
        "outcome": "reached" if sound else "tipped_over",
        "sound": sound,
        "final_x": final_x,
        "final_y": 0.0,
        "mean_slip": slip,
        "mean_slip_time": slip,
        "peak_slip": slip,
        "energy_j": 1.0,
    }


def test_slip_comparisons_count_only_valid_pairs_of_sound_runs():
    from solero.experiments.traction import slip_claims

    good = [_cell("predictive", 0.8, 0.01, 3.5), _cell("reactive", 0.8, 0.02, 3.52)]
    claims, pairs = slip_claims(good)
    assert pairs[0]["valid"] and claims[0].holds
    # the paper's validity rule: final positions more than 0.1 m apart compare nothing
    apart = [_cell("predictive", 0.8, 0.01, 3.5), _cell("reactive", 0.8, 0.02, 3.3)]
    claims, pairs = slip_claims(apart)
    assert not pairs[0]["valid"] and claims[0].holds is None
    # a run that tipped over cannot make the claim hold, even with the better slip
    tipped = [_cell("predictive", 0.8, 0.001, 3.5, sound=False), _cell("reactive", 0.8, 0.02, 3.5)]
    claims, pairs = slip_claims(tipped)
    assert not pairs[0]["valid"] and not pairs[0]["sound"] and claims[0].holds is None
    assert "tipped over" in claims[0].measured
    # low friction: judged only with three frictions or more
    three = [_cell(c, f, s, 3.5) for f, ps, rs in ((0.8, 0.01, 0.02), (0.5, 0.01, 0.03), (0.3, 0.01, 0.05))
             for c, s in (("predictive", ps), ("reactive", rs))]  # fmt: skip
    assert slip_claims(three)[0][1].holds
    assert slip_claims(three[:4])[0][1].holds is None


def test_slip_cells_of_a_quick_run_are_sound_and_paired():
    from solero.experiments.traction import _pairs, drive_cell

    cells = [drive_cell("hills", 0.8, c, 0, 1.2) for c in ("predictive", "reactive")]
    for c in cells:
        assert c["sound"] and c["outcome"] == "reached", c["outcome"]
    (pair,) = _pairs(cells)
    print(f"final gap {pair['final_gap_m']:.3f} m, valid {pair['valid']}")
    assert pair["sound"] and pair["valid"] == (pair["final_gap_m"] < 0.1)


def test_traction_climbing_is_judged_on_monotone_ladders(tmp_path):
    from solero.experiments.traction import run_climbing

    result = run_climbing(Context(tmp_path, quick=True))
    claim = result.claims[0]
    print(claim.measured)
    summary = result.metrics["summary"]
    for ladders in summary.values():
        for c in ("predictive", "reactive"):
            assert ladders[c]["monotone"], (c, ladders)
            assert ladders[c]["highest_cm"] == 12, "both controllers climb the quick 8 and 12 cm blocks at μ 0.8"
    # equal climbing is no improvement: the claim does not hold on equal ladders
    assert claim.holds is False


def test_with_true_contact_angles_predictive_control_climbs_the_low_blocks_at_mu_0_6():
    """The diagnostic beside S4.climbing: at μ 0.6 the predictive controller fed the simulator's true
    contact angles climbs the 6 and 10 cm blocks (measured 6-10 cm, as the reactive controller), so
    the physics and the optimiser allow it; fed 3D-Odometry's, it stalls at the first face (the next
    test)."""
    from solero.experiments.traction import drive_cell

    for h in (6, 10):
        cell = drive_cell(f"step{h}", 0.6, "predictive_oracle", 0, 2.0)
        assert cell["outcome"] == "reached" and cell["final_x"] > 1.5, (h, cell["outcome"], cell["final_x"])


@pytest.mark.xfail(
    strict=True,
    reason="issue #16 (contact angles): at μ 0.6 the predictive controller with 3D-Odometry's contact angles stalls "
    "on the 6 cm block (at x 0.65 m; 8-20 cm time out at 0.55 m, the front wheel at the face) where it climbs with "
    "the true ones: a wheel pressed on a face does not move, so the "
    "kinematics cannot see the face's angle, and the spinning wheels' kinematics give the others wrong ones",
)
def test_predictive_control_climbs_the_6_cm_block_at_mu_0_6_with_odometrys_contact_angles():
    from solero.experiments.traction import drive_cell

    cell = drive_cell("step6", 0.6, "predictive", 0, 2.0)
    assert cell["outcome"] == "reached" and cell["final_x"] > 1.5, (cell["outcome"], cell["final_x"])


def test_the_timing_claim_rests_on_a_completed_drive(tmp_path):
    from solero.experiments.traction import run_timing

    result = run_timing(Context(tmp_path, quick=True))
    assert result.metrics["completed"] and result.metrics["cycles"] > 100
    assert result.claims[0].holds is not None


# ------------------------------------------------------------------------------------- Sect. 5
def test_the_vme_claims_run_completes_on_its_terrain():
    # vision_vme's quick run without its stereo images (rendering does not change the physics)
    log = Rover(Terrain.rocks(seed=3, size=8.0), seed=0).drive([(1.0, 0.0)], speed=0.1, timeout=90)
    assert sound_run(log) and log.meta["outcome"] == "reached", log.meta["reason"]


def test_the_fusion_claims_runs_complete_on_their_terrain():
    # The runs the fusion experiments measure on (solero.experiments.fusion, its log builders),
    # without stereo: the sharp edge of S5.imu_odometry / vme_rejection / final_error / consistency,
    # the full-3D hills, and the slippery ramp of S5.all_wheel_slip, where the rover is meant to stall
    # with its wheels spinning (a stall is its premise, and still a sound run).
    from solero.experiments.fusion import _edge_log, _hills_log, _slippery_ramp

    edge = _edge_log(0.116, 0)
    assert sound_run(edge) and edge.meta["outcome"] == "reached", edge.meta["reason"]
    hills = _hills_log(0)
    assert sound_run(hills) and hills.meta["outcome"] == "reached", hills.meta["reason"]
    ramp = Rover(_slippery_ramp(friction=0.25), seed=0).drive([(1.8, 0.0)], speed=0.1, timeout=30.0)
    slip = np.abs(ramp.wheels.slip)
    all_slip = float(np.mean(np.all(slip > 0.1, axis=1)))
    print(f"ramp: {ramp.meta['reason']}; all six wheels slipping {all_slip:.0%} of the run")
    assert sound_run(ramp) and ramp.meta["outcome"] in ("stalled", "timeout")
    assert all_slip > 0.2


def test_a_claim_verdict_is_a_plain_bool_or_none():
    assert ClaimResult("S4.online", "x", np.bool_(True)).holds is True
    assert ClaimResult("S4.online", "x", None).holds is None
