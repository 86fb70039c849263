"""The medians of the last `cargo bench -p solero-core` run as a markdown table.

Reads criterion's estimates (``target/criterion/<group>/<bench>/new/estimates.json``); the median
is criterion's estimate of the median time per iteration, with its 95 % bootstrap interval. Rows
come in the order the benchmarks ran.

Run: python3 benches/criterion_medians.py [--target-dir target]
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path


def fmt(ns: float) -> str:
    if ns < 1e3:
        return f"{ns:.0f} ns"
    if ns < 1e6:
        return f"{ns / 1e3:.1f} µs"
    if ns < 1e9:
        return f"{ns / 1e6:.2f} ms"
    return f"{ns / 1e9:.2f} s"


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--target-dir", type=Path, default=Path(__file__).resolve().parent.parent / "target")
    args = ap.parse_args()
    root = args.target_dir / "criterion"
    rows = []
    for est in root.glob("*/*/new/estimates.json"):
        meta = json.loads((est.parent / "benchmark.json").read_text())
        median = json.loads(est.read_text())["median"]
        ci = median["confidence_interval"]
        rows.append(
            (est.stat().st_mtime, meta["full_id"], median["point_estimate"], ci["lower_bound"], ci["upper_bound"])
        )
    if not rows:
        print(f"no criterion results under {root}: run `cargo bench -p solero-core` first")
        return 1
    print("| benchmark | median | 95 % interval |")
    print("|---|---|---|")
    for _, name, med, lo, hi in sorted(rows):
        print(f"| `{name}` | {fmt(med)} | {fmt(lo)} - {fmt(hi)} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
