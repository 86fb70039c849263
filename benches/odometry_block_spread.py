"""3D-Odometry and the standard method over single blocks, with sensor-noise seeds and starts the
experiments do not use: does a change that helps S3.sharp_edges (three seeds per height) help on
other runs over the same ground? A check against tuning to three seeds, not a claim.

Each run: ``Terrain.steps([h], [0.6], lengths=0.5)``, ``Rover(terrain, seed=s)`` standing still for
0, 2 or 4 s (``s % 3``: another noise realisation and another settling) and then driving to
(1.8, 0) at 0.1 m/s. Per height it prints the mean over the runs that reached the goal of the x and
z profile RMS against the truth and of the error at the goal, for both methods.

    python3 benches/odometry_block_spread.py                      # 5-15 cm, seeds 10-17, about 40 s
    python3 benches/odometry_block_spread.py --seeds 20 30 --heights 0.116 0.13

Measured 2026-12-17 (seeds 10-17, 8 runs per height, all reached the goal; mean x RMS / z RMS /
goal error, mm, 3D-Odometry against the standard method): 5 cm 27.0 / 5.3 / 39.3 against
55.7 / 12.7 / 87.2, 8 cm 18.1 / 15.0 / 29.3 against 94.3 / 19.1 / 128.9, 11.6 cm 31.2 / 19.1 / 39.2
against 132.5 / 29.2 / 178.8, 13 cm 34.6 / 19.8 / 31.8 against 145.7 / 32.5 / 195.6, 15 cm
46.0 / 37.4 / 63.7 against 161.5 / 38.6 / 191.1: 3D-Odometry better in x and z at every height,
as S3.sharp_edges says on its own seeds. A rule that turned a bogie link about its wheel on the ground where the
other fell off an edge cut S3.sharp_edges' 13 cm z RMS from 34 to 13 mm on its three seeds, and
here raised the 11.6 and 13 cm goal errors to 89 and 64 mm: it was not adopted.
"""

from __future__ import annotations

import argparse

import numpy as np

from solero import evaluate as ev
from solero import odometry
from solero.experiments.odometry import RUN_OUT_M, _profile_rms
from solero.sim import Rover, Terrain

HEIGHTS = (0.05, 0.08, 0.116, 0.13, 0.15)
#: Seconds at rest before the drive, by ``seed % 3``.
REST_S = (0.0, 2.0, 4.0)


def block_run(height: float, seed: int) -> dict | None:
    """Both methods' x and z profile RMS and goal error (m) over one block, or None when the rover
    did not reach the goal."""
    rover = Rover(Terrain.steps([height], [0.6], lengths=0.5), seed=seed)
    for _ in range(round(REST_S[seed % 3] * rover.rates.control_hz)):
        rover.step(0.0, 0.0)
    log = rover.drive([(1.8, 0.0)], speed=0.1, timeout=80, run_out=RUN_OUT_M)
    if log.meta["outcome"] != "reached":
        return None
    row = {}
    for method in ("3d", "standard"):
        traj = odometry.run(log, method)
        rms = _profile_rms(traj, log.truth)  # S3.sharp_edges' measure
        _, e = ev.position_errors(traj, log.truth)
        row[method] = (rms["x"], rms["z"], np.linalg.norm(e[-1]))
    return row


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seeds", type=int, nargs=2, default=(10, 18), metavar=("FIRST", "END"), help="seeds FIRST..END-1")
    ap.add_argument("--heights", type=float, nargs="+", default=HEIGHTS, help="block heights, m")
    args = ap.parse_args()
    print(
        f"{'block':>8s} {'runs':>5s}  {'3D-Odometry x / z RMS, goal':>28s}  {'standard x / z RMS, goal':>26s}  (mm, means)"
    )
    for h in args.heights:
        rows = [r for s in range(*args.seeds) if (r := block_run(h, s)) is not None]
        if not rows:
            print(f"{h * 100:6.1f} cm  none reached the goal")
            continue
        m = {k: np.mean([r[k] for r in rows], axis=0) * 1e3 for k in ("3d", "standard")}
        print(
            f"{h * 100:6.1f} cm {len(rows):5d}  {m['3d'][0]:8.1f} / {m['3d'][1]:5.1f}, {m['3d'][2]:6.1f}"
            f"         {m['standard'][0]:8.1f} / {m['standard'][1]:5.1f}, {m['standard'][2]:6.1f}"
        )


if __name__ == "__main__":
    main()
