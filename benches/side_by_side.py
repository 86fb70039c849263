"""solero against its references, side by side in one process on the same inputs.

1. The EIF (``solero.fusion.RoverFilter``) against the filterpy EKF of the same model
   (``solero.reference.filterpy_ekf.ReferenceEKF``): one cycle (predict + IMU + odometry update)
   on the readings of ``bench_fusion.py``, and how far the two states end apart.
2. The stereo VME (``solero.vision.StereoVME``) against the OpenCV reference
   (``solero.reference.opencv_vme``) on the rendered pairs of ``bench_vision.py``: time per pair,
   drift of the chained motions and median per-motion error.
3. The torque optimiser (``solero.traction.TorqueOptimizer``, warm-started) against the scipy
   HiGHS bisection of ``tests/test_traction.py`` on the states of ``bench_traction.py``, for the
   paper's model (15x20) and the full 3D one (15x24).
4. The VME's motion stage alone (``bench_motion.py``): ``solero.vision.estimate_motion`` against
   triangulation + ``cv2.solvePnPRansac`` + ``cv2.solvePnPRefineLM`` on the same rows: the real
   KITTI 00 pair's stereo points moved by KITTI 00 ground-truth steps, with pixel noise and false
   matches (needs ``../shared/data``; the row says so where it is absent).
5. The simulator's real-time factor (``bench_sim.py``) with and without stereo rendering.
6. Memory (measured first, before the other steps leave freed heap behind): a 10-minute 200 Hz
   log (``bench_fusion.long_log``) through ``solero.fusion.run`` with ``output_every=20``; the
   peak resident memory during the call (the kernel's high-water mark, reset before it), the peak
   of Python's traced allocations, and the resident memory after each of three identical runs
   (it should not grow).

Prints a markdown table and writes it (``--out``, default ``benches/results/side_by_side.md``) and a
JSON file of the same numbers beside it (``.json``), each atomically. Ratios are solero / reference
(below 1: solero is faster). Benchmarks measure; nothing here asserts.

Run: python3 benches/side_by_side.py [--repeat 3] [--quick] [--only vme,eif] [--out PATH.md]

``--only`` runs a comma-separated subset of the steps (memory, eif, vme, motion, torque, simulator; also
``traction`` for torque and ``sim`` for simulator), e.g. ``--only vme`` for the VME row alone; the
table then has only those rows.
"""

from __future__ import annotations

import argparse
import ctypes
import datetime
import gc
import importlib.metadata
import json
import os
import platform
import statistics
import sys
import time
import tracemalloc
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

import bench_fusion  # noqa: E402 (the benches directory is not a package)
import bench_motion  # noqa: E402
import bench_sim  # noqa: E402
import bench_traction  # noqa: E402
import bench_vision  # noqa: E402

import solero  # noqa: E402
from solero import fusion, vision  # noqa: E402
from solero._provenance import build_provenance, describe  # noqa: E402
from solero.reference import opencv_vme  # noqa: E402
from solero.reference.filterpy_ekf import ReferenceEKF  # noqa: E402
from solero.sim import Terrain, load_geometry  # noqa: E402

SIZES = {
    # cycles of the filters, waypoints of the rendered run, optimiser cycles (solero, scipy),
    # simulated seconds without rendering, minutes of the memory log
    "full": {
        "fusion_cycles": 2000,
        "vme_waypoints": bench_vision.WAYPOINTS,
        "motion_steps": 500,
        "traction_cycles": 500,
        "scipy_cycles": 40,
        "sim_seconds": 10.0,
        "memory_minutes": 10.0,
    },
    "quick": {
        "fusion_cycles": 300,
        "vme_waypoints": ((0.6, 0.0),),
        "motion_steps": 100,
        "traction_cycles": 100,
        "scipy_cycles": 10,
        "sim_seconds": 2.0,
        "memory_minutes": 1.0,
    },
}

OUTPUT_EVERY = 20


def machine() -> dict:
    """The machine and the software the numbers were measured with."""
    cpu = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo") as f:
            cpu = next(line.split(":", 1)[1].strip() for line in f if line.startswith("model name"))
    except (OSError, StopIteration):
        pass
    versions = {"python": platform.python_version()}
    for dist in ("numpy", "scipy", "filterpy", "opencv-python-headless", "opencv-python", "mujoco"):
        try:
            versions[dist] = importlib.metadata.version(dist)
        except importlib.metadata.PackageNotFoundError:
            pass
    src = Path(solero.__file__).resolve().parent
    # The commit solero was built from (its checkout or its build record), never that of whatever
    # repository happens to enclose an installed copy.
    source = build_provenance()
    return {
        "date": datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d %H:%M UTC"),
        "cpu": cpu,
        "cores": os.cpu_count(),
        "arch": platform.machine(),
        "os": platform.platform(),
        "versions": versions,
        "solero": {
            "version": solero.__version__,
            "source": str(src),
            "commit": describe(source),
            "commit_from": source["from"],
        },
        "load_average_start": list(os.getloadavg()),
    }


def memory_mb() -> dict[str, float]:
    """Resident memory now (``VmRSS``) and its high-water mark (``VmHWM``), MB."""
    out = {}
    try:
        with open("/proc/self/status") as f:
            for line in f:
                if line.startswith(("VmRSS:", "VmHWM:")):
                    key, value = line.split(":")
                    out[key] = int(value.split()[0]) / 1024
    except OSError:
        pass
    return out


def reset_peak() -> bool:
    """Resets the kernel's resident high-water mark of this process (Linux 4.0+)."""
    try:
        with open("/proc/self/clear_refs", "w") as f:
            f.write("5")
        return True
    except OSError:
        return False


def trim_heap() -> bool:
    """Returns the C heap's free memory to the system (glibc ``malloc_trim``), so that the resident
    memory after a run counts what is still allocated rather than what the allocator keeps."""
    try:
        return bool(ctypes.CDLL("libc.so.6").malloc_trim(0) >= 0)
    except (OSError, AttributeError):
        return False


def bench_eif(cycles: int, repeat: int) -> dict:
    r = bench_fusion.readings(cycles, 100.0)
    # the model both filters implement: the rover filter's own additions (still detection, the
    # non-holonomic pseudo-measurements, accelerometer noise from a window, the manoeuvres' wider
    # acceleration) off; these readings do not fit the model, and would open a manoeuvre
    params = fusion.FilterParams(
        zero_velocity=False, nonholonomic=False, accel_noise_from_window=False, manoeuvre_acceleration_sigma=1e-12
    )
    x0, P0 = fusion.initial_state(params=params)
    eif = bench_fusion.per_cycle(lambda: fusion.RoverFilter(0.0, x0, P0, params), r, cycles, repeat)
    ekf = bench_fusion.per_cycle(lambda: ReferenceEKF(0.0, x0, P0, params), r, cycles, repeat)
    a, b = fusion.RoverFilter(0.0, x0, P0, params), ReferenceEKF(0.0, x0, P0, params)
    for k in range(cycles):
        bench_fusion.one_filter(a, r, k)
        bench_fusion.one_filter(b, r, k)
    return {
        "solero_s": eif,
        "reference_s": ekf,
        "ratio": eif / ekf,
        "cycles": cycles,
        "max_abs_state_difference": float(np.max(np.abs(a.x - b.x))),
        "max_rel_variance_difference": float(np.max(np.abs(np.diag(a.P) / np.diag(b.P) - 1.0))),
    }


def bench_vme(waypoints, repeat: int) -> dict:
    log = bench_vision.render(waypoints)
    cam, cams, true_steps, path_length = bench_vision.truth(log)
    rows = {}
    for name, make in (
        ("solero", lambda: vision.StereoVME(cam)),
        ("solero_two_threads", lambda: vision.StereoVME(cam, threads=2)),
        ("reference", lambda: opencv_vme.OpenCVStereoVO(cam)),
    ):
        med, est = bench_vision.timed(make, log.stereo, repeat)
        drift, step_err, failed = bench_vision.score(est, cams, true_steps, path_length)
        rows[name] = {"s": med, "drift_percent": drift, "median_step_error_m": step_err, "failed": failed}
    return {
        "solero_s": rows["solero"]["s"],
        "reference_s": rows["reference"]["s"],
        "ratio": rows["solero"]["s"] / rows["reference"]["s"],
        "pairs": int(log.stereo.n),
        "size": f"{cam.width}x{cam.height}",
        "path_m": float(path_length),
        "solero": rows["solero"],
        "solero_two_threads": rows["solero_two_threads"],
        "two_threads_ratio": rows["solero_two_threads"]["s"] / rows["reference"]["s"],
        "reference": rows["reference"],
    }


def bench_motion_stage(steps: int, repeat: int) -> dict:
    data = bench_motion.DATA
    if not (data / "kitti00_stereo_pair").is_dir() or not (data / "evo_trajectories").is_dir():
        return {"skipped": f"no KITTI 00 pair and trajectories under {data}"}
    return bench_motion.measure(steps=steps, repeat=repeat)


def bench_torque(cycles: int, scipy_cycles: int) -> dict:
    geom = load_geometry()
    seq = bench_traction.states(cycles)
    out = {}
    for variant in ("paper", "full3d"):
        m = bench_traction.measure(geom, seq, variant, scipy_cycles)
        m["ratio"] = m["solero_s"] / m["scipy_s"]
        m["cycles"] = cycles
        out[variant] = m
    return out


def bench_simulator(seconds: float, repeat: int) -> dict:
    out = {}
    terrains = {"flat": Terrain.flat(0.8), "rocks (3 cm cells)": Terrain.rocks(seed=1, size=6.0)}
    for name, terrain in terrains.items():
        plain = [bench_sim.rtf(terrain, seconds, False) for _ in range(repeat)]
        stereo = [bench_sim.rtf(terrain, seconds / 2, True) for _ in range(repeat)]
        a, b = statistics.median(plain), statistics.median(stereo)
        out[name] = {"rtf_no_rendering": a, "rtf_stereo_2hz": b, "ratio": b / a, "seconds": seconds}
    return out


def bench_memory(minutes: float, runs: int = 3) -> dict:
    log, odo = bench_fusion.long_log(minutes)
    sensors = ("imu", "inclinometer", "odometry")
    rows = []
    for _ in range(runs):
        gc.collect()
        hwm_reset = reset_peak()
        before = memory_mb()
        tracemalloc.start()
        t0 = time.perf_counter()
        res = fusion.run(log, sensors, odometry=odo, output_every=OUTPUT_EVERY)
        wall = time.perf_counter() - t0
        traced_peak = tracemalloc.get_traced_memory()[1] / 2**20
        tracemalloc.stop()
        peak = memory_mb()
        outputs, updates = len(res.trajectory), len(res.diagnostics["t"])
        del res
        gc.collect()
        after = memory_mb()
        trimmed = memory_mb() if trim_heap() else {}
        rows.append(
            {
                "wall_s": wall,
                "rss_before_mb": before.get("VmRSS"),
                "peak_rss_mb": peak.get("VmHWM") if hwm_reset else None,
                "rss_after_mb": after.get("VmRSS"),
                "rss_after_trim_mb": trimmed.get("VmRSS"),
                "traced_peak_mb": traced_peak,
            }
        )

    def growth(key: str) -> float | None:
        first, last = rows[0][key], rows[-1][key]
        return None if first is None or last is None else last - first

    return {
        "minutes": minutes,
        "imu_samples": len(log.imu.t),
        "updates": updates,
        "outputs": outputs,
        "output_every": OUTPUT_EVERY,
        "runs": rows,
        "wall_s": statistics.median(r["wall_s"] for r in rows),
        "rss_growth_mb": growth("rss_after_mb"),
        "rss_growth_trim_mb": growth("rss_after_trim_mb"),
    }


def fmt_time(s: float) -> str:
    if s < 1e-3:
        return f"{s * 1e6:.1f} µs"
    if s < 1.0:
        return f"{s * 1e3:.2f} ms"
    return f"{s:.2f} s"


def fmt_mb(v: float | None) -> str:
    return "n/a" if v is None else f"{v:.0f} MB"


def markdown(res: dict) -> str:
    m = res["machine"]
    v = m["versions"]
    lines = [
        f"Side by side, {m['date']}, {'quick' if res['quick'] else 'full'} sizes, median of {res['repeat']} passes.",
        "",
        f"Machine: {m['cpu']}, {m['cores']} cores ({m['arch']}), load average {m['load_average_start'][0]:.1f} at the "
        f"start and {m['load_average_end'][0]:.1f} at the end; Python {v['python']}, "
        + ", ".join(f"{k} {x}" for k, x in v.items() if k != "python")
        + f"; solero {m['solero']['version']} ({m['solero']['commit']}).",
        "",
        "| case | solero | reference | solero / reference | notes |",
        "|---|---|---|---|---|",
    ]
    e = res.get("eif")
    if e:
        lines.append(
            f"| EIF cycle (predict + IMU + odometry update), from Python | {fmt_time(e['solero_s'])} | "
            f"{fmt_time(e['reference_s'])} (filterpy EKF) | {e['ratio']:.3f} | {e['cycles']} cycles at 100 Hz; states "
            f"apart by {e['max_abs_state_difference']:.1e} at the end, variances by {e['max_rel_variance_difference']:.1e} (rel.) |"
        )
    w = res.get("vme")
    if w:
        s, r = w["solero"], w["reference"]
        lines.append(
            f"| VME per pair, {w['pairs']} pairs {w['size']} | {fmt_time(w['solero_s'])} | {fmt_time(w['reference_s'])} "
            f"(OpenCV ORB + PnP RANSAC) | {w['ratio']:.3f} | {w['path_m']:.2f} m; drift {s['drift_percent']:.3f} % vs "
            f"{r['drift_percent']:.3f} %, median step error {s['median_step_error_m'] * 1e3:.2f} vs "
            f"{r['median_step_error_m'] * 1e3:.2f} mm, failed {s['failed']} vs {r['failed']}; with "
            f"`threads=2` {fmt_time(w['solero_two_threads']['s'])} ({w['two_threads_ratio']:.3f}) |"
        )
    mo = res.get("motion")
    if mo and "skipped" in mo:
        lines.append(f"| motion stage alone, real KITTI 00 points | — | — | — | skipped: {mo['skipped']} |")
    elif mo:
        s, r = mo["solero"], mo["OpenCV"]
        lines.append(
            f"| motion stage alone, real KITTI 00 points | {fmt_time(s['s'])} | {fmt_time(r['s'])} (solvePnPRansac + "
            f"solvePnPRefineLM, {mo['flag']}) | {mo['ratio']:.3f} | {mo['points']} points, {mo['steps']} ground-truth steps, "
            f"{mo['noise_px']} px noise, {100 * mo['outliers']:.0f} % false matches; step error {s['t_mm']:.2f} vs "
            f"{r['t_mm']:.2f} mm, drift {s['drift']:.3f} % vs {r['drift']:.3f} %, failed {s['failed']} vs {r['failed']} |"
        )
    for variant, label in (("paper", "paper (15x20)"), ("full3d", "full3d (15x24)")):
        if "torque" not in res:
            break
        t = res["torque"][variant]
        lines.append(
            f"| torque optimiser per cycle, {label}, warm | {fmt_time(t['solero_s'])} (Rust inside "
            f"{fmt_time(t['solero_inner_s'])}) | {fmt_time(t['scipy_s'])} (scipy HiGHS bisection) | {t['ratio']:.4f} | "
            f"{t['cycles']} / {t['scipy_cycles']} cycles; {t['lp_mean']:.2f} LPs per cycle; optimum within "
            f"{t['max_ratio_difference']:.1e} |"
        )
    if "simulator" in res:
        lines += [
            "",
            "| simulator, real-time factor | no rendering | stereo 2 Hz | rendered / not |",
            "|---|---|---|---|",
        ]
        for name, x in res["simulator"].items():
            lines.append(f"| {name} | {x['rtf_no_rendering']:.1f}x | {x['rtf_stereo_2hz']:.1f}x | {x['ratio']:.2f} |")
    mem = res.get("memory")
    if not mem:
        return "\n".join(lines) + "\n"
    lines += [
        "",
        f"Memory: {mem['minutes']:g} min at 200 Hz ({mem['imu_samples']} IMU samples, {mem['updates']} updates, "
        f"{mem['outputs']} outputs) through `fusion.run(output_every={mem['output_every']})`, "
        f"{len(mem['runs'])} identical runs; median {fmt_time(mem['wall_s'])} per run.",
        "",
        "| run | time | RSS before | peak RSS during | peak - before | RSS after | RSS after malloc_trim | peak traced (Python) |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for k, x in enumerate(mem["runs"], 1):
        rise = None if x["peak_rss_mb"] is None else x["peak_rss_mb"] - x["rss_before_mb"]
        lines.append(
            f"| {k} | {fmt_time(x['wall_s'])} | {fmt_mb(x['rss_before_mb'])} | {fmt_mb(x['peak_rss_mb'])} | "
            f"{'n/a' if rise is None else f'+{rise:.0f} MB'} | {fmt_mb(x['rss_after_mb'])} | {fmt_mb(x['rss_after_trim_mb'])} | {x['traced_peak_mb']:.0f} MB |"
        )

    def mb(v: float | None) -> str:
        return "n/a" if v is None else f"{v:+.1f} MB"

    lines += [
        "",
        f"RSS after the last run minus after the first: {mb(mem['rss_growth_mb'])} "
        f"({mb(mem['rss_growth_trim_mb'])} after malloc_trim).",
    ]
    return "\n".join(lines) + "\n"


def write_atomic(path: Path, text: str) -> None:
    """Writes `text` to `path` atomically (solero's own temporary-file-and-rename writer)."""
    from solero._io import atomic_write

    with atomic_write(path) as f:
        f.write(text)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3, help="passes of each timing (median)")
    ap.add_argument("--quick", action="store_true", help="small inputs (a smoke run; the numbers are noisier)")
    ap.add_argument(
        "--out", type=Path, default=HERE / "results" / "side_by_side.md", help="markdown file (the JSON goes beside it)"
    )
    ap.add_argument(
        "--only",
        help="comma-separated steps to run (memory, eif, vme, motion, torque or traction, simulator or sim); default: all",
    )
    args = ap.parse_args()
    if args.repeat < 1:
        ap.error(f"--repeat: expected 1 or more, got {args.repeat}")
    size = SIZES["quick" if args.quick else "full"]
    res = {"quick": args.quick, "repeat": args.repeat, "sizes": size, "machine": machine()}
    steps = (
        # memory first: later steps leave freed heap behind that the batch would reuse unseen
        ("memory", lambda: bench_memory(size["memory_minutes"])),
        ("eif", lambda: bench_eif(size["fusion_cycles"], args.repeat)),
        ("vme", lambda: bench_vme(size["vme_waypoints"], args.repeat)),
        ("motion", lambda: bench_motion_stage(size["motion_steps"], args.repeat)),
        ("torque", lambda: bench_torque(size["traction_cycles"], size["scipy_cycles"])),
        ("simulator", lambda: bench_simulator(size["sim_seconds"], args.repeat)),
    )
    if args.only:
        aliases = {"traction": "torque", "sim": "simulator"}
        wanted = {aliases.get(x.strip(), x.strip()) for x in args.only.split(",") if x.strip()}
        unknown = wanted - {name for name, _ in steps}
        if unknown or not wanted:
            ap.error(f"--only: expected steps among memory, eif, vme, motion, torque, simulator; got {args.only!r}")
        steps = tuple((name, step) for name, step in steps if name in wanted)
    for name, step in steps:
        t0 = time.perf_counter()
        res[name] = step()
        print(f"[{name} done in {time.perf_counter() - t0:.0f} s]", file=sys.stderr)
    res["machine"]["load_average_end"] = list(os.getloadavg())
    text = markdown(res)
    print(text)
    out = args.out
    write_atomic(out, text)
    write_atomic(out.with_suffix(".json"), json.dumps(res, indent=2) + "\n")
    print(f"wrote {out} and {out.with_suffix('.json')}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
