"""The ``solero`` command line."""

from __future__ import annotations

import argparse
import math
import sys
from collections.abc import Sequence
from pathlib import Path

from . import __version__, fusion, odometry
from ._validate import output_dir
from .compare import DEFAULT_IGNORE, compare_reports
from .errors import InputError, SoleroError
from .experiments import PAPER_CLAIMS, registry
from .io import read_rosbag, write_rosbag
from .log import SensorLog
from .report import reproduce
from .trajectory import Trajectory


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
    c = sub.add_parser(
        "compare",
        help="compare two reports' metrics.json field by field (exit status 1 when any differ)",
        description=(
            "Compare the metrics.json of two `solero reproduce` reports field by field: numbers within "
            "|a - b| <= atol + rtol * max(|a|, |b|), NaN equal to NaN only, strings, booleans and nulls equal, "
            "no field on one side only. The provenance and the wall times are left out: "
            + ", ".join(DEFAULT_IGNORE)
            + ". Prints every differing field; exit status 0 when none differ, 1 when some do."
        ),
    )
    c.add_argument("a", metavar="A", help="a report folder or its metrics.json")
    c.add_argument("b", metavar="B", help="the other")
    c.add_argument("--tol", type=float, default=1e-9, help="relative and absolute tolerance (default: %(default)s)")
    c.add_argument("--rtol", type=float, help="relative tolerance (default: --tol)")
    c.add_argument("--atol", type=float, help="absolute tolerance (default: --tol)")
    c.add_argument("--ignore", nargs="+", default=[], metavar="PATTERN", help="more paths to leave out (* matches any)")
    c.add_argument("--no-default-ignore", action="store_true", help="compare the provenance and wall times too")
    w = sub.add_parser("sweep", help="the Sect. 4 grid: terrain x friction x controller x seed (resumable)")
    w.add_argument("--out", default="solero-sweep", metavar="DIR", help="results folder (default: %(default)s)")
    w.add_argument("--terrains", nargs="+", default=["hills", "rocks"], help="hills, rocks, stepNN (NN cm)")
    w.add_argument("--frictions", nargs="+", type=float, default=[1.0, 0.8, 0.6, 0.4, 0.3])
    w.add_argument("--controllers", nargs="+", default=["predictive", "reactive"])
    w.add_argument("--seeds", nargs="+", type=int, default=[0])
    w.add_argument("--distance", type=float, default=3.5, help="metres per run (default: %(default)s)")
    w.add_argument("--workers", type=int, default=2, help="local processes (default: %(default)s)")
    w.add_argument("--scheduler", metavar="ADDRESS", help="run on this Dask scheduler (tcp://host:port)")
    f = sub.add_parser(
        "fuse",
        help="fuse a log's sensors (a SensorLog .npz or a ROS 1/2 bag) into a trajectory file",
        description=(
            "Read a SensorLog (.npz) or a ROS bag (a ROS 1 .bag, or a ROS 2 bag directory with .db3 or .mcap "
            "storage), fuse the chosen sensors with the Extended Information Filter, and write the trajectory "
            "as TUM (t x y z qx qy qz qw) or as nav_msgs/Odometry in a bag. With gnss the world frame is local "
            "east-north-up at the first fix. Times from a bag are written on the bag's clock (seconds since "
            "the epoch) unless --relative-time."
        ),
    )
    f.add_argument("input", metavar="LOG_OR_BAG", help="a SensorLog .npz, a ROS 1 .bag, or a ROS 2 bag directory")
    f.add_argument(
        "--sensors",
        default="imu,gnss",
        help=f"comma-separated, from {', '.join(FUSE_SENSORS)} (default: %(default)s)",
    )
    f.add_argument("--out", required=True, metavar="FILE", help="the trajectory: .tum/.txt (TUM) or .bag (ROS 1)")
    f.add_argument(
        "--out-format",
        choices=["auto", "tum", "ros1", "ros2", "ros2-mcap"],
        default="auto",
        help="auto: ROS 1 for .bag, else TUM; ros2/ros2-mcap write a ROS 2 bag directory (default: %(default)s)",
    )
    f.add_argument(
        "--topics",
        metavar="KEY=TOPIC,...",
        help="bags: stream keys to topics, e.g. imu=/imu/data,gnss=/fix,joints=/joint_states "
        "(default: the only topic of each message type)",
    )
    f.add_argument(
        "--joint-names",
        metavar="KEY=NAME,...",
        help="bags: solero joint keys to the rover's joint names (wheel_front=..., bogie_left=..., fork=...)",
    )
    f.add_argument(
        "--time",
        choices=["header", "message"],
        default="header",
        help="bags: the messages' header stamps or the bag's record times (default: %(default)s)",
    )
    f.add_argument(
        "--disorder",
        choices=["drop", "error"],
        default="drop",
        help="bags: drop (and count) or refuse messages whose time does not increase (default: %(default)s)",
    )
    f.add_argument("--relative-time", action="store_true", help="write times relative to the log's first sample")
    f.add_argument(
        "--track-scale",
        type=float,
        default=1.0,
        metavar="RATIO",
        help="odometry: the effective track over the geometric one, from solero.odometry.calibrate_track_scale "
        "(default: %(default)s, the geometry's)",
    )
    f.add_argument("--no-progress", action="store_true", help="no progress bar")
    return p


#: Sensor names of ``solero fuse`` (``gnss``: the log's ``gnss`` stream as position fixes).
FUSE_SENSORS = ("imu", "inclinometer", "odometry", "gnss")


def fusion_arguments(log: object, sensors: Sequence[str], *, track_scale: float = 1.0) -> tuple[tuple[str, ...], dict]:
    """``solero fuse``'s sensor names as :func:`solero.fusion.run`'s ``sensors`` and keyword arguments.

    The one place that knows how a command-line sensor reaches the filter: every name is one of
    :data:`solero.fusion.SENSORS` (``gnss`` reads the log's ``gnss`` stream through
    :func:`solero.io.gnss_fixes`); ``odometry`` is 3D-Odometry over the log, with the effective
    track ``track_scale`` where it is not 1 (``odometry=``; at 1 the filter runs it itself).
    """
    if track_scale == 1.0 or "odometry" not in sensors:
        return tuple(sensors), {}
    # odometry.run checks the log and names what it lacks
    return tuple(sensors), {"odometry": odometry.run(log, "3d", track_scale=track_scale)}  # type: ignore[arg-type]


def _pairs(text: str | None, option: str) -> dict[str, str]:
    """``a=b,c=d`` as a dict; a pair's value may hold ``:`` (``stereo=/left:/right``)."""
    if text is None:
        return {}
    out: dict[str, str] = {}
    for item in text.split(","):
        key, sep, value = item.partition("=")
        if not sep or not key.strip() or not value.strip():
            raise InputError(f"{option}: expected KEY=VALUE pairs separated by commas, got {item!r}")
        if key.strip() in out:
            raise InputError(f"{option}: {key.strip()!r} given twice")
        out[key.strip()] = value.strip()
    return out


def _fuse(args: argparse.Namespace) -> int:
    sensors = tuple(s.strip() for s in args.sensors.split(",") if s.strip())
    if not sensors or any(s not in FUSE_SENSORS for s in sensors) or len(set(sensors)) != len(sensors):
        raise InputError(f"--sensors: expected distinct names from {', '.join(FUSE_SENSORS)}, got {args.sensors!r}")
    if not (math.isfinite(args.track_scale) and args.track_scale > 0):
        raise InputError(f"--track-scale: expected a ratio > 0, got {args.track_scale!r}")
    if args.track_scale != 1.0 and "odometry" not in sensors:
        raise InputError("--track-scale: applies to the odometry; add odometry to --sensors")
    out = Path(args.out)
    fmt = args.out_format
    if fmt == "auto":
        fmt = "ros1" if out.suffix == ".bag" else "tum"
    if fmt == "tum" and out.suffix == ".bag":
        raise InputError(f"--out: {out} ends in .bag but --out-format is tum")
    if out.is_dir() and not (fmt.startswith("ros2") and (out / "metadata.yaml").is_file()):
        raise InputError(f"--out: {out} is an existing directory; expected a file name (e.g. {out / 'fused.tum'})")
    source = Path(args.input)
    topics = _pairs(args.topics, "--topics")
    if "stereo" in topics:
        left, sep, right = topics["stereo"].partition(":")
        if not sep:
            raise InputError(f"--topics: stereo expects LEFT:RIGHT topics, got {topics['stereo']!r}")
        topics["stereo"] = (left, right)  # type: ignore[assignment]
    joint_names = _pairs(args.joint_names, "--joint-names")
    if source.suffix == ".npz":
        if topics or joint_names:
            raise InputError("--topics and --joint-names apply to bags; a .npz SensorLog has its streams already")
        log = SensorLog.load(source)
    else:
        log = read_rosbag(
            source,
            topics or None,
            time=args.time,
            joint_names=joint_names or None,
            disorder=args.disorder,
            progress=not args.no_progress,
        )
    fusion_sensors, kwargs = fusion_arguments(log, sensors, track_scale=args.track_scale)
    result = fusion.run(log, sensors=fusion_sensors, **kwargs)
    traj = result.trajectory
    origin_ns = 0 if args.relative_time else int(log.meta.get("rosbag", {}).get("time_origin_ns", 0))
    if fmt == "tum":
        shifted = traj if origin_ns == 0 else Trajectory(traj.t + origin_ns / 1e9, traj.poses, name=traj.name)
        shifted.to_tum(out)
    else:
        # REP 105: "map" is the world-fixed (here ENU) frame GNSS ties to, "odom" the drifting one.
        frame = "map" if "gnss" in sensors else "odom"
        write_rosbag(
            out,
            traj,
            version="ros1" if fmt == "ros1" else "ros2",
            storage="mcap" if fmt == "ros2-mcap" else "sqlite3",
            frame_id=frame,
            time_origin_ns=origin_ns,
        )
    dropped = log.meta.get("rosbag", {}).get("dropped", {})
    if dropped:
        print(f"note: dropped messages whose time did not increase: {dropped}")
    if result.encoder_check.startswith("not checked"):
        print(f"note: frozen encoders {result.encoder_check}")
    print(f"fused {len(traj)} poses over {traj.duration:.1f} s ({'+'.join(sensors)}) -> {out}")
    return 0


def _compare(args: argparse.Namespace) -> int:
    ignore = [*([] if args.no_default_ignore else DEFAULT_IGNORE), *args.ignore]
    r = compare_reports(
        args.a,
        args.b,
        rtol=args.tol if args.rtol is None else args.rtol,
        atol=args.tol if args.atol is None else args.atol,
        ignore=ignore,
    )
    for d in r.differences:
        print(d)
    print(
        f"{r.compared} values compared, {len(r.differences)} field(s) differ"
        f" ({len(r.ignored)} left out: provenance and wall times{' and --ignore' if args.ignore else ''})"
    )
    return 0 if r.equal else 1


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``solero``; returns the exit status."""
    args = _parser().parse_args(argv)
    try:
        if args.command in ("reproduce", "sweep"):
            output_dir(args.out, "--out", create=False)  # before any work: an existing file is not a folder
        if args.command == "reproduce":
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
            # not at the top: the sweep loads MuJoCo and matplotlib (3 s), which `solero fuse` and
            # `solero --version` do without (the one function-local import, tests/test_layout.py)
            from .sweep import grid, run_sweep

            cells = grid(args.terrains, args.frictions, args.controllers, args.seeds, args.distance)

            def report(done: int, total: int, cell: object) -> None:
                print(f"[{done}/{total}] {cell.key}", flush=True)  # type: ignore[attr-defined]

            r = run_sweep(cells, args.out, workers=args.workers, scheduler=args.scheduler, progress=report)
            print(f"{len(r['ran'])} cell(s) run, {len(r['skipped'])} already done; table: {r['table']}")
            return 0
        if args.command == "fuse":
            return _fuse(args)
        if args.command == "compare":
            return _compare(args)
        if args.command == "experiments":
            exps = registry()
            print(f"{len(exps)} registered experiment(s):")
            for name, e in exps.items():
                print(f"  {name:28s} {e.section:18s} {e.title}")
            print("Paper claims:")
            for c in PAPER_CLAIMS:
                mark = "registered" if c.experiment in exps else "not yet"
                print(f"  {c.id:26s} {c.section:18s} -> {c.experiment} ({mark})")
            return 0
    except (SoleroError, OSError) as exc:  # bad input, a missing input, an unwritable output: one line
        print(f"solero: error: {exc}", file=sys.stderr)
        return 2
    return 2


if __name__ == "__main__":
    raise SystemExit(main())
