"""Experiments of the paper's Sect. 2 (the research platform) on the simulated SOLERO rover.

- ``rover_contact``: the passive bogies and fork keep six wheels on the ground on rough terrain; the
  same chassis locked rigid does not.
- ``rover_climbing``: the highest box step the rover climbs (the paper: two wheel diameters).
"""

from __future__ import annotations

import itertools

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import mujoco
import numpy as np

from ..sim import Rover, Terrain, contact_report
from . import ClaimResult, Context, Experiment, ExperimentResult, register, require_sound, sound_run
from .parallel import parallel_map

WHEEL_DIAMETER = 0.116


def _contact_fraction(log) -> float:
    return float(np.mean(np.all(log.wheels.in_contact, axis=1)))


CONTACT_GOAL = 0.99  # issue #16: six wheels down in 99 % of the cycles where the dips are within the travel


MODES = ("passive", "locked")  # the chassis as built, and with its bogies and fork locked rigid


def contact_run(seed: int, mode: str, distance: float) -> dict:
    """One run of the contact experiment: ``distance`` m over ``Terrain.rocks(seed)`` with the chassis
    ``mode`` (:data:`MODES`); its row entries."""
    rover = Rover(Terrain.rocks(seed=seed, size=7.0), seed=seed)
    if mode == "locked":
        for j in ("bogie_left", "bogie_right", "fork_upper"):
            jid = mujoco.mj_name2id(rover.model, mujoco.mjtObj.mjOBJ_JOINT, j)
            rover.model.jnt_range[jid] = [-1e-4, 1e-4]
        rover.reset()
    log = rover.drive([(distance, 0.0)], speed=0.1)
    row = {mode: _contact_fraction(log), f"{mode}_outcome": log.meta["outcome"]}
    if mode == "passive":
        report = contact_report(log)
        row["within_travel"] = report.within_travel
        row["beyond_travel"] = [str(b) for b in report.beyond_travel]
        row["sound"] = sound_run(log)
    return row


def run_contact(ctx: Context) -> ExperimentResult:
    seeds = [ctx.seed + k for k in range(1 if ctx.quick else 3)]
    distance = 1.0 if ctx.quick else 2.5
    parts = iter(parallel_map(contact_run, [(s, mode, distance) for s in seeds for mode in MODES], ctx.workers))
    rows = []
    for s in seeds:
        row: dict = {"terrain_seed": s}
        for _ in MODES:
            row.update(next(parts))
        rows.append(row)
    passive = float(np.mean([r["passive"] for r in rows]))
    locked = float(np.mean([r["locked"] for r in rows]))
    fig, ax = plt.subplots(figsize=(5, 3.2))
    ax.bar(["passive bogies + fork", "locked rigid"], [100 * passive, 100 * locked], color=["tab:green", "tab:gray"])
    ax.set_ylabel("control cycles with all 6 wheels on the ground [%]")
    ax.set_ylim(0, 100)
    ax.set_title(f"Rocky ground, {distance:g} m at 0.1 m/s, {len(seeds)} terrain(s)")
    figure = ctx.save_figure(fig, "rover_contact", dpi=110)
    # Judged: the runs that completed on ground whose dips are all within the chassis' travel;
    # the others say where the ground is beyond it.
    judged = [r for r in rows if r["sound"] and r["passive_outcome"] == "reached" and not r["beyond_travel"]]
    others = [r for r in rows if r not in judged]
    text = ", ".join(f"seed {r['terrain_seed']} {r['passive']:.1%}" for r in judged)
    if others:
        text += "; beyond the travel: " + "; ".join(
            f"seed {r['terrain_seed']} ({r['passive_outcome']}) {r['passive']:.1%}, {r['within_travel']:.1%} elsewhere: "
            + "; ".join(r["beyond_travel"])
            for r in others
        )
    claim = ClaimResult(
        "S2.six_wheel_contact",
        f"all six wheels on the ground where the dips are within the chassis' travel: {text or 'no such run'} "
        f"(mean over all runs {passive:.1%}; locked rigid {locked:.1%})",
        all(r["passive"] >= CONTACT_GOAL for r in judged) if judged else None,
        f"Terrain.rocks(seed={seeds}, size 7 m), {distance:g} m at 0.1 m/s, default controller; a wheel is on the "
        "ground when it touches it (solero.sim.Rover: MuJoCo's contact, or within 0.1 mm) at each 50 Hz control "
        "cycle. Holds when every run on ground within the travel has six wheels down in >= 99 % of its cycles "
        "(solero.sim.contact_report: a wheel off the ground with the fork or a bogie on its stop is beyond the travel).",
    )
    return ExperimentResult({"runs": rows, "passive": passive, "locked": locked}, [claim], [figure])


def _climb(height: float, seed: int) -> tuple[bool, np.ndarray, str]:
    """One climb onto a plateau ``height`` m high: (climbed, the centre's positions, how it ended).
    Tipping over is a failure to climb; a rover that left its terrain is refused."""
    terrain = Terrain.steps([height], [0.5], lengths=2.0, friction=0.8)
    log = require_sound(
        Rover(terrain, seed=seed).drive([(1.3, 0.0)], speed=0.1, timeout=45.0),
        f"climbing a {height * 100:.1f} cm step",
        allow=("tipped_over",),
    )
    pos = log.truth.positions
    climbed = log.meta["outcome"] == "reached" and (pos[-1, 2] - pos[0, 2]) > 0.9 * height
    how = log.meta["outcome"]
    if not climbed:
        lo, _ = log.meta["joint_ranges"]["fork"]
        if log.meta["outcome"] == "stalled" and log.diagnostics.fork_true[-1] <= lo + 0.01:
            how = "stalled, the front wheel on the edge with the fork on its upper stop"
    return bool(climbed), pos, how


def monotone_climbing(climbed: list[bool]) -> bool:
    """Whether a ladder of climbs (in increasing height) is monotone: every height below a
    climbed one was climbed too."""
    return all(a or not b for a, b in itertools.pairwise(climbed))


def run_climbing(ctx: Context) -> ExperimentResult:
    factors = [1.0, 1.5, 2.0] if ctx.quick else [0.5, 0.75, 1.0, 1.25, 1.5, 1.75, 2.0]
    rows, profiles = [], {}
    climbs = parallel_map(_climb, [(f * WHEEL_DIAMETER, ctx.seed) for f in factors], ctx.workers)
    for f, (ok, pos, how) in zip(factors, climbs, strict=True):
        rows.append({"diameters": f, "height_m": f * WHEEL_DIAMETER, "climbed": ok, "outcome": how})
        profiles[f] = pos
    climbed = [r["climbed"] for r in rows]
    monotone = monotone_climbing(climbed)
    # the highest step below which every step tried was climbed
    best = 0.0
    for r in rows:
        if not r["climbed"]:
            break
        best = r["diameters"]
    fig, ax = plt.subplots(figsize=(6.5, 3.4))
    for f, pos in profiles.items():
        ax.plot(pos[:, 0], pos[:, 2] - pos[0, 2], label=f"{f:g} D = {f * WHEEL_DIAMETER * 100:.1f} cm")
    ax.set_xlabel("x of the rover centre [m]")
    ax.set_ylabel("height gained [m]")
    ax.set_title("Box steps at friction 0.8, all wheels driven (per-wheel PI speed control)")
    ax.legend(fontsize=8)
    figure = ctx.save_figure(fig, "rover_climbing", dpi=110)
    first_fail = next((r for r in rows if not r["climbed"]), None)
    claim = ClaimResult(
        "S2.climbing",
        f"highest step climbed, every lower one climbed too: {best:g} wheel diameters ({best * WHEEL_DIAMETER * 100:.1f} cm); "
        + ", ".join(f"{r['diameters']:g} D {'climbed' if r['climbed'] else r['outcome']}" for r in rows)
        + f"; monotone in height: {monotone}"
        + (f"; the limit at {first_fail['diameters']:g} D: {first_fail['outcome']}" if first_fail else ""),
        best >= 2.0 and monotone,
        "Terrain.steps at x = 0.5 m (a 2 m plateau), friction 0.8, 0.1 m/s, default controller (per-wheel PI speed "
        "control), torque cap 0.754 N·m per wheel, 45 s limit; climbed = reached x = 1.3 m with the centre risen by "
        "90 % of the step. A result that is not monotone in height measures something other than climbing.",
    )
    return ExperimentResult({"steps": rows, "highest_diameters": best, "monotone": monotone}, [claim], [figure])


register(
    Experiment("rover_contact", "Sect. 2", "Six-wheel ground contact on rough terrain", run_contact, {"speed_m_s": 0.1})
)
register(
    Experiment(
        "rover_climbing", "Sect. 2", "Climbing box steps of 0.5-2 wheel diameters", run_climbing, {"friction": 0.8}
    )
)
