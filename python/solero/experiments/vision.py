"""Experiments of the paper's Sect. 5 on the stereo VME alone (before fusion).

- ``vision_vme``: the rover drives over rough ground (``Terrain.rocks``) with its stereo head at the
  simulator's rate; solero's VME and the OpenCV reference (ORB + PnP) run on the same frames, and
  3D-Odometry on the same run. Reported: drift of each (final position error in % of the distance),
  and the number of points tracked across three images over the run — the paper's zone C criterion
  (fewer than 30 makes VME unreliable). The full run adds a drive over an 11.6 cm block, where the
  rover tilts as it climbs, to show the count falling.
"""

from __future__ import annotations

import math

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from .. import evaluate as ev
from .. import odometry, vision
from ..reference import opencv_vme
from ..sim import Rover, Terrain
from . import ClaimResult, Context, Experiment, ExperimentResult, register, require_sound
from .parallel import log_from_parts, log_parts, parallel_map


def _drift(traj, truth) -> float:
    """Final position error, % of the true path length, over the span the estimate shares with the
    truth (:func:`solero.evaluate.common_span`)."""
    g = ev.goal_error(traj, truth, align="none")
    return 100 * math.hypot(g["x_m"], g["y_m"], g["z_m"]) / g["path_length"]


def _stereo_run(terrain, waypoints, seed: int) -> tuple[dict, dict]:
    """A run with the stereo head, as :func:`~solero.experiments.parallel.log_parts` (for a worker)."""
    rover = Rover(terrain, stereo=True, seed=seed)
    try:
        return log_parts(require_sound(rover.drive(waypoints, speed=0.1, timeout=90), f"VME run along {waypoints}"))
    finally:
        rover.close()


def _case(log) -> dict:
    res = vision.run(log)
    ref, _ = opencv_vme.run(log)
    truth = log.truth.interpolate(log.stereo.t)
    odo = odometry.run(log, "3d")
    return {
        "log": log,
        "vme": res,
        "truth": truth,
        "drift_pct": {
            "solero_vme": _drift(res.trajectory, log.truth),
            "opencv_reference": _drift(ref, log.truth),
            "odometry_3d": _drift(odo, log.truth),
        },
        "path_length_m": truth.path_length,
        "pairs": log.stereo.n,
        "n_tracked3": [e.n_tracked3 for e in res.estimates],
        "unreliable": [k for k, e in enumerate(res.estimates[2:], start=2) if not e.reliable],
        "failed": res.held,
    }


def _lost(case: dict) -> str:
    """Where VME had no motion (its tracks lost, the chain held the last motion), say so: the drift
    then measures the hold, not VME (Terrain.rocks(seed=6): the rover drops off a rock, pitching
    18-20 deg between images, and both VMEs lose their tracks)."""
    held = case["failed"]
    return f"; VME lost its tracks on {len(held)} pair(s) {held} (the chain held the last motion)" if held else ""


def run_vme(ctx: Context) -> ExperimentResult:
    runs = {
        "rocks": (Terrain.rocks(seed=ctx.seed + 3, size=8.0), [(1.0, 0.0)] if ctx.quick else [(1.5, 0.0), (3.0, 0.3)])
    }
    if not ctx.quick:
        runs["block 11.6 cm"] = (Terrain.steps([0.116], [0.6], lengths=0.5), [(1.8, 0.0)])
    logs = parallel_map(_stereo_run, [(t, w, ctx.seed) for t, w in runs.values()], ctx.workers)
    cases = {name: _case(log_from_parts(parts)) for name, parts in zip(runs, logs, strict=True)}
    fig, axes = plt.subplots(len(cases), 2, figsize=(10, 3.2 * len(cases)), squeeze=False)
    for row, (name, c) in zip(axes, cases.items(), strict=True):
        t = c["log"].stereo.t
        row[0].plot(t[2:], c["n_tracked3"][2:], "tab:blue", label="points tracked across 3 images")
        row[0].axhline(30, color="tab:red", ls="--", label="zone C threshold (30)")
        row[0].set_xlabel("t [s]")
        row[0].set_ylabel("points")
        row[0].set_ylim(bottom=0)
        row[0].set_title(f"{name}: three-image tracks", fontsize=9)
        row[0].legend(fontsize=7)
        pitch = np.degrees(c["truth"].euler()[:, 1])
        row[1].plot(t, pitch, "k")
        row[1].set_xlabel("t [s]")
        row[1].set_ylabel("true pitch [deg]")
        row[1].set_title(f"{name}: rover pitch", fontsize=9)
    figure = ctx.save_figure(fig, "vision_tracks", dpi=100)
    metrics = {name: {k: v for k, v in c.items() if k not in ("log", "vme", "truth")} for name, c in cases.items()}
    r = cases["rocks"]["drift_pct"]
    holds = r["solero_vme"] < r["odometry_3d"]
    claim = ClaimResult(
        "S5.vme_better",
        f"over {cases['rocks']['path_length_m']:.2f} m of rough ground: VME drift {r['solero_vme']:.3f} % "
        f"(OpenCV reference {r['opencv_reference']:.3f} %), 3D-Odometry {r['odometry_3d']:.2f} %; "
        f"VME at {cases['rocks']['log'].meta['rates_hz']['stereo']:g} Hz vs odometry at 50 Hz" + _lost(cases["rocks"]),
        holds,
        f"Terrain.rocks(seed={ctx.seed + 3}), 0.1 m/s, default sensor noise; drift = final position error / distance.",
    )
    notes = "; ".join(
        f"{n}: min three-image tracks {min(c['n_tracked3'][2:])}, unreliable estimates {len(c['unreliable'])}"
        for n, c in cases.items()
    )
    return ExperimentResult(metrics, [claim], [figure], notes=notes)


register(
    Experiment(
        "vision_vme",
        "Sect. 5",
        "Stereo VME on rough ground against the OpenCV reference and 3D-Odometry; zone C track counts",
        run_vme,
        {"speed_m_s": 0.1, "stereo_hz": 2.0},
    )
)
