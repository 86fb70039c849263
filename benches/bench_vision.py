"""Stereo VME speed and accuracy: solero against the OpenCV reference on the same 640x480 frames.

Renders a rover run over rough ground (``Terrain.rocks``, about 3 m at 0.1 m/s, stereo at the
simulator's 2 Hz; or loads ``--log``), then runs both pipelines over every pair, ``--repeat`` times,
in the same process: the median time per pair (the first pair of each pass, which has no motion,
is not counted), their ratio, and the drift of the chained motions (final position error in % of
the distance travelled) and the median per-motion translation error against the truth.

Run: python3 benches/bench_vision.py [--repeat 3] [--log run.npz]
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import time

import numpy as np

import solero
from solero import vision
from solero.reference import opencv_vme

WAYPOINTS = ((1.5, 0.0), (3.0, 0.3))


def render(waypoints=WAYPOINTS) -> solero.SensorLog:
    """A rover run over rough ground at 0.1 m/s with stereo at the simulator's 2 Hz."""
    from solero.sim import Rover, Terrain

    rover = Rover(Terrain.rocks(seed=3, size=8.0), stereo=True, seed=0)
    log = rover.drive(list(waypoints), speed=0.1, timeout=60)
    rover.close()
    return log


def timed(make, s, repeat: int) -> tuple[float, list]:
    times, out = [], []
    for _ in range(repeat):
        est = make()
        out = []
        for k in range(s.n):
            t0 = time.perf_counter()
            out.append(est.process(float(s.t[k]), s.left[k], s.right[k]))
            if k > 0:
                times.append(time.perf_counter() - t0)
    return statistics.median(times), out


def chain(matrices, start):
    poses = [start]
    for m in matrices:
        poses.append(poses[-1] @ m)
    return np.array(poses)


def truth(log: solero.SensorLog) -> tuple[vision.StereoCamera, np.ndarray, list, float]:
    """The camera, the true left-camera poses at the pairs, the true motions between them and the
    path length."""
    s = log.stereo
    cam = vision.StereoCamera.from_calibration(log.meta["stereo_camera"])
    traj = log.truth.interpolate(s.t)
    body_from_cam = vision._matrix_from_pose(cam.body_from_left, "body_from_left")
    cams = traj.matrices() @ body_from_cam
    true_steps = [np.linalg.inv(cams[k - 1]) @ cams[k] for k in range(1, s.n)]
    return cam, cams, true_steps, traj.path_length


def score(est: list, cams: np.ndarray, true_steps: list, path_length: float) -> tuple[float, float, int]:
    """Drift of the chained motions (% of the distance), median per-motion translation error (m)
    and the count of failed motions, from the estimates of every pair (the first has no motion)."""
    steps = [e.matrix if e.ok else np.eye(4) for e in est[1:]]
    failed = sum(not e.ok for e in est[1:])
    poses = chain(steps, cams[0])
    drift = 100 * np.linalg.norm(poses[-1][:3, 3] - cams[-1][:3, 3]) / path_length
    step_err = np.median([np.linalg.norm(a[:3, 3] - b[:3, 3]) for a, b in zip(steps, true_steps, strict=True)])
    return float(drift), float(step_err), failed


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--log", help="a saved SensorLog with a stereo stream (default: render one)")
    args = ap.parse_args()
    log = solero.SensorLog.load(args.log) if args.log else render()
    s = log.stereo
    cam, cams, true_steps, path_length = truth(log)
    print(
        f"solero {solero.__version__}; {platform.machine()}, {os.cpu_count()} cores; {s.n} pairs "
        f"{cam.width}x{cam.height} over {path_length:.2f} m; median of {args.repeat} passes"
    )
    rows = {}
    for name, make in (
        ("solero", lambda: vision.StereoVME(cam)),
        ("OpenCV", lambda: opencv_vme.OpenCVStereoVO(cam)),
    ):
        med, est = timed(make, s, args.repeat)
        drift, step_err, failed = score(est, cams, true_steps, path_length)
        rows[name] = (med, drift, step_err, failed)
        print(
            f"{name:7s} {med * 1e3:7.2f} ms/pair  drift {drift:6.3f} %  median step error {step_err * 1e3:6.3f} mm  failed {failed}"
        )
    ratio = rows["solero"][0] / rows["OpenCV"][0]
    print(f"solero / OpenCV time: {ratio:.2f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
