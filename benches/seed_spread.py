"""The seed-to-seed spread of the reproduce figures that the speed work moved (issue #18, "nothing
lost"): the VME drift on rough ground (``vision_vme``, S5.vme_better) and the climbing ladder's
mean slip (``traction_climbing``, S4.climbing), over base seeds 0..N-1.

A figure moved by a change is within its spread when the new value lies inside the range the seeds
give; the script prints the range per figure. It runs ``solero reproduce --only ... --seed k`` for
each seed (about 40 s a seed on 2 cores) and reads each report's ``metrics.json``.

    python3 benches/seed_spread.py                 # seeds 0-4
    python3 benches/seed_spread.py --seeds 8 --out /tmp/spread
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

EXPERIMENTS = ("vision_vme", "traction_climbing")


def run_seed(seed: int, out: Path) -> dict:
    folder = out / f"seed_{seed}"
    cmd = ["solero", "reproduce", "--only", *EXPERIMENTS, "--seed", str(seed), "--out", str(folder), "--no-progress"]
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL)
    return json.loads((folder / "metrics.json").read_text())["experiments"]


def figures(exps: dict) -> dict[str, float]:
    """The figures of one seed: VME drift (rocks), and per step and friction each controller's mean
    slip (%) with whether it climbed."""
    out: dict[str, float] = {}
    rocks = exps["vision_vme"]["metrics"]["rocks"]
    out["VME drift on rocks, %"] = rocks["drift_pct"]["solero_vme"]
    out["VME pairs held (tracks lost)"] = float(len(rocks["failed"]))
    for s in exps["traction_climbing"]["metrics"]["steps"]:
        for c in ("predictive", "reactive"):
            key = f"{c} {s['height_cm']} cm mu {s['friction']}: mean slip %"
            out[key] = 100 * s[c]["mean_slip"]
            out[f"{c} {s['height_cm']} cm mu {s['friction']}: climbed"] = float(s[c]["climbed"])
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=5)
    ap.add_argument("--out", type=Path, default=None, help="keep the reports here (default: a temporary folder)")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        out = args.out or Path(tmp)
        per_seed = []
        for k in range(args.seeds):
            print(f"seed {k} ...", file=sys.stderr, flush=True)
            per_seed.append(figures(run_seed(k, out)))
    print(f"| figure | {' | '.join(f'seed {k}' for k in range(args.seeds))} | range |")
    print(f"|---|{'---|' * args.seeds}---|")
    for key in per_seed[0]:
        v = np.array([f.get(key, np.nan) for f in per_seed])
        cells = " | ".join(f"{x:.3f}" if "drift" in key else f"{x:.2f}" for x in v)
        print(f"| {key} | {cells} | {np.nanmin(v):.3g}-{np.nanmax(v):.3g} |")


if __name__ == "__main__":
    main()
