"""The ``solero`` command line."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

from . import __version__
from .errors import SoleroError


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="solero",
        description="3D position tracking in challenging terrain: reproduce Lamon & Siegwart's results.",
    )
    p.add_argument("--version", action="version", version=f"solero {__version__}")
    sub = p.add_subparsers(dest="command", required=True, metavar="COMMAND")
    r = sub.add_parser("reproduce", help="run the paper's experiments and write a report")
    r.add_argument("--quick", action="store_true", help="reduced lengths: a fast end-to-end check")
    r.add_argument("--out", default="solero-report", metavar="DIR", help="report folder (default: %(default)s)")
    r.add_argument("--only", nargs="+", metavar="NAME", help="run only these experiments")
    r.add_argument("--seed", type=int, default=0, help="base seed (default: %(default)s)")
    r.add_argument("--no-progress", action="store_true", help="no progress bar")
    sub.add_parser("experiments", help="list the registered experiments and the paper's claims")
    w = sub.add_parser("sweep", help="the Sect. 4 grid: terrain x friction x controller x seed (resumable)")
    w.add_argument("--out", default="solero-sweep", metavar="DIR", help="results folder (default: %(default)s)")
    w.add_argument("--terrains", nargs="+", default=["hills", "rocks"], help="hills, rocks, stepNN (NN cm)")
    w.add_argument("--frictions", nargs="+", type=float, default=[1.0, 0.8, 0.6, 0.4, 0.3])
    w.add_argument("--controllers", nargs="+", default=["predictive", "reactive"])
    w.add_argument("--seeds", nargs="+", type=int, default=[0])
    w.add_argument("--distance", type=float, default=3.5, help="metres per run (default: %(default)s)")
    w.add_argument("--workers", type=int, default=2, help="local processes (default: %(default)s)")
    w.add_argument("--scheduler", metavar="ADDRESS", help="run on this Dask scheduler (tcp://host:port)")
    return p


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``solero``; returns the exit status."""
    args = _parser().parse_args(argv)
    try:
        if args.command == "reproduce":
            from .report import reproduce

            m = reproduce(args.out, quick=args.quick, only=args.only, seed=args.seed, progress=not args.no_progress)
            failed = [n for n, e in m["experiments"].items() if e["status"] != "ok"]
            claims = m["claims"]
            held = sum(c["holds"] is True for c in claims)
            not_held = sum(c["holds"] is False for c in claims)
            print(
                f"{len(m['experiments'])} experiment(s) run, {len(failed)} failed; "
                f"{len(claims)} paper claims: {held} hold, {not_held} do not hold, "
                f"{len(claims) - held - not_held} not judged or not measured yet."
            )
            print(f"Report: {args.out}/index.html (also report.md, metrics.json)")
            return 1 if failed else 0
        if args.command == "sweep":
            from .sweep import grid, run_sweep

            cells = grid(args.terrains, args.frictions, args.controllers, args.seeds, args.distance)

            def report(done: int, total: int, cell: object) -> None:
                print(f"[{done}/{total}] {cell.key}", flush=True)  # type: ignore[attr-defined]

            r = run_sweep(cells, args.out, workers=args.workers, scheduler=args.scheduler, progress=report)
            print(f"{len(r['ran'])} cell(s) run, {len(r['skipped'])} already done; table: {r['table']}")
            return 0
        if args.command == "experiments":
            from .experiments import PAPER_CLAIMS, registry

            exps = registry()
            print(f"{len(exps)} registered experiment(s):")
            for name, e in exps.items():
                print(f"  {name:28s} {e.section:18s} {e.title}")
            print("Paper claims:")
            for c in PAPER_CLAIMS:
                mark = "registered" if c.experiment in exps else "not yet"
                print(f"  {c.id:26s} {c.section:18s} -> {c.experiment} ({mark})")
            return 0
    except SoleroError as exc:
        print(f"solero: error: {exc}", file=sys.stderr)
        return 2
    return 2


if __name__ == "__main__":
    raise SystemExit(main())
