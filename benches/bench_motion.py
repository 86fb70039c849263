"""The motion stage alone: solero's ``estimate_motion`` against OpenCV's ``solvePnPRansac`` +
``solvePnPRefineLM`` on the same real stereo observations.

Observations: solero's detector and stereo matching (``vision.stereo_match``, default settings) on
the real KITTI 00 frame-0 pair (``../shared/data/kitti00_stereo_pair``) give real 3D points (real
depths, real pixel distribution). For each of the first ``--steps`` frame-to-frame motions of the
KITTI 00 ground truth (``../shared/data/evo_trajectories/KITTI_00_gt.txt``, ``a_from_b`` =
``cam_k_from_cam_k+1``), the points are moved into frame b and both frames are projected into both
cameras; points that leave either image or come closer than 0.5 m are dropped. Then, with a seed
per step (``--seed`` + step): Gaussian noise of ``--noise`` px (default 0.5) on each of
``u_left``, ``u_right``, ``v`` in both frames, and ``--outliers`` (default 15 %) of the rows get a
frame-b observation anywhere in the image (uniform ``u_left``, ``v``; disparity uniform in 1-80 px):
false temporal matches.

The same ``(obs_a, obs_b)`` go to both sides, interleaved per step in one process (the order
alternates between passes):
- solero: ``vision.estimate_motion(obs_a, obs_b, camera)`` with default settings (``pixel_sigma``
  0.5 px, inliers within 4 sigma, at most 500 RANSAC samples, confidence 0.999).
- OpenCV: frame a's rows triangulated as solero does (rectified stereo: ``z = fx b / d``,
  rows with a disparity below 1 px dropped), frame b's left pixels, ``cv2.solvePnPRansac``
  (``--flag``, default SOLVEPNP_ITERATIVE: EPnP minimal sets and an LM fit on the inliers;
  ``iterationsCount`` 500 as solero's maximum, ``reprojectionError`` 2 px = 4 sigma of 0.5 px,
  confidence 0.999, ``cv2.setRNGSeed(0)`` before each call), then ``cv2.solvePnPRefineLM`` on its
  inliers. Its time includes the triangulation (solero's includes its own).

Reported: the median time per motion on each side and their ratio, the median translation (mm)
and rotation (millidegrees) error per step, the failures, and the drift of the chained motions
(final position error in % of the path length; a failed step repeats nothing: identity).

Run: PYTHONPATH=$PWD/python python benches/bench_motion.py [--steps 500] [--repeat 3]
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import time
from pathlib import Path

import cv2
import numpy as np

import solero
from solero import vision

DATA = Path(__file__).resolve().parents[1] / ".." / "shared" / "data"
FLAGS = {"ITERATIVE": cv2.SOLVEPNP_ITERATIVE, "EPNP": cv2.SOLVEPNP_EPNP, "AP3P": cv2.SOLVEPNP_AP3P}


def load(data: Path) -> tuple[vision.StereoCamera, np.ndarray, np.ndarray]:
    """The KITTI camera, the real points of frame 0 (left camera frame, m) and the GT poses (4x4)."""
    pair = data / "kitti00_stereo_pair"
    cam = vision.StereoCamera.from_kitti(pair / "calib.txt")
    left = cv2.imread(str(pair / "image_0" / "000000.png"), cv2.IMREAD_GRAYSCALE)
    right = cv2.imread(str(pair / "image_1" / "000000.png"), cv2.IMREAD_GRAYSCALE)
    if left is None or right is None:
        raise SystemExit(f"no KITTI pair under {pair}")
    sp = vision.stereo_match(left, right, cam)
    rows = np.loadtxt(data / "evo_trajectories" / "KITTI_00_gt.txt").reshape(-1, 3, 4)
    poses = np.tile(np.eye(4), (len(rows), 1, 1))
    poses[:, :3, :] = rows
    return cam, sp.points, poses


def project(cam: vision.StereoCamera, x: np.ndarray) -> np.ndarray:
    """Rows ``[u_left, u_right, v]`` of points in the left camera frame."""
    z = x[:, 2]
    return np.c_[
        cam.fx * x[:, 0] / z + cam.cx, cam.fx * (x[:, 0] - cam.baseline_m) / z + cam.cx, cam.fy * x[:, 1] / z + cam.cy
    ]


def observations(cam, pts_a, a_from_b, rng, noise, outliers):
    """The noisy stereo observations of the points in frames a and b, false matches included."""
    b_from_a = np.linalg.inv(a_from_b)
    pts_b = pts_a @ b_from_a[:3, :3].T + b_from_a[:3, 3]
    oa, ob = project(cam, pts_a), project(cam, pts_b)

    def inside(o, z):
        return (z > 0.5) & (o[:, 1] >= 0) & (o[:, 0] < cam.width) & (o[:, 2] >= 0) & (o[:, 2] < cam.height)

    keep = inside(oa, pts_a[:, 2]) & inside(ob, pts_b[:, 2])
    oa, ob = oa[keep], ob[keep]
    oa = oa + noise * rng.standard_normal(oa.shape)
    ob = ob + noise * rng.standard_normal(ob.shape)
    bad = rng.random(len(ob)) < outliers
    u = rng.uniform(0, cam.width, bad.sum())
    ob[bad] = np.c_[u, u - rng.uniform(1, 80, bad.sum()), rng.uniform(0, cam.height, bad.sum())]
    return oa, ob


def opencv_motion(cam, k, oa, ob, flag):
    """``a_from_b`` (4x4) from OpenCV's PnP RANSAC + LM refinement, or None."""
    d = oa[:, 0] - oa[:, 1]
    ok = d >= 1.0
    z = cam.fx * cam.baseline_m / d[ok]
    obj = np.c_[(oa[ok, 0] - cam.cx) * z / cam.fx, (oa[ok, 2] - cam.cy) * z / cam.fy, z]
    img = np.ascontiguousarray(ob[ok][:, [0, 2]])
    if len(obj) < 6:
        return None
    cv2.setRNGSeed(0)
    good, rvec, tvec, inl = cv2.solvePnPRansac(
        obj, img, k, None, iterationsCount=500, reprojectionError=2.0, confidence=0.999, flags=flag
    )
    if not good or inl is None or len(inl) < 6:
        return None
    idx = inl[:, 0]
    rvec, tvec = cv2.solvePnPRefineLM(obj[idx], img[idx], k, None, rvec, tvec)
    b_from_a = np.eye(4)
    b_from_a[:3, :3], b_from_a[:3, 3] = cv2.Rodrigues(rvec)[0], tvec[:, 0]
    return np.linalg.inv(b_from_a)


def solero_motion(cam, oa, ob):
    m = vision.estimate_motion(oa, ob, cam)
    return m.matrix if m.ok else None


def errors(est: list, truth: list) -> dict:
    """Median step errors, failures and the drift of the chained estimates."""
    t_err, r_err, failed = [], [], 0
    pose, true_pose, length = np.eye(4), np.eye(4), 0.0
    for m, g in zip(est, truth, strict=True):
        if m is None:
            failed += 1
            m = np.eye(4)
        else:
            t_err.append(np.linalg.norm(m[:3, 3] - g[:3, 3]))
            c = (np.trace(g[:3, :3].T @ m[:3, :3]) - 1) / 2
            r_err.append(np.degrees(np.arccos(np.clip(c, -1, 1))))
        pose, true_pose = pose @ m, true_pose @ g
        length += np.linalg.norm(g[:3, 3])
    drift = 100 * np.linalg.norm(pose[:3, 3] - true_pose[:3, 3]) / length
    return {
        "t_mm": 1e3 * float(np.median(t_err)) if t_err else float("nan"),
        "r_mdeg": 1e3 * float(np.median(r_err)) if r_err else float("nan"),
        "failed": failed,
        "drift": float(drift),
        "length": length,
    }


def measure(
    steps: int = 500,
    repeat: int = 3,
    noise: float = 0.5,
    outliers: float = 0.15,
    flag: str = "ITERATIVE",
    seed: int = 0,
    data: Path = DATA,
) -> dict:
    """Both motion stages on the same rows, interleaved per step in this process: median seconds per
    motion of each, their errors (``errors``), the points and rows used. Used by ``side_by_side.py``."""
    cam, pts, poses = load(data)
    k = np.array([[cam.fx, 0, cam.cx], [0, cam.fy, cam.cy], [0, 0, 1.0]])
    steps = min(steps, len(poses) - 1)
    truth = [np.linalg.inv(poses[i]) @ poses[i + 1] for i in range(steps)]
    obs = [observations(cam, pts, truth[i], np.random.default_rng(seed + i), noise, outliers) for i in range(steps)]
    n_rows = [len(o[0]) for o in obs]
    sides = {
        "solero": lambda oa, ob: solero_motion(cam, oa, ob),
        "OpenCV": lambda oa, ob: opencv_motion(cam, k, oa, ob, FLAGS[flag]),
    }
    times: dict[str, list[float]] = {s: [] for s in sides}
    est: dict[str, list] = {s: [None] * steps for s in sides}
    for rep in range(repeat):
        order = list(sides) if rep % 2 == 0 else list(sides)[::-1]
        for i, (oa, ob) in enumerate(obs):
            for s in order:
                t0 = time.perf_counter()
                est[s][i] = sides[s](oa, ob)
                times[s].append(time.perf_counter() - t0)
    out = {
        "points": len(pts),
        "steps": steps,
        "rows": (min(n_rows), int(np.median(n_rows)), max(n_rows)),
        "noise_px": noise,
        "outliers": outliers,
        "flag": flag,
        "repeat": repeat,
    }
    for s in sides:
        out[s] = {"s": statistics.median(times[s]), **errors(est[s], truth)}
    out["ratio"] = out["solero"]["s"] / out["OpenCV"]["s"]
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=500, help="KITTI 00 frame-to-frame motions (default 500)")
    ap.add_argument("--repeat", type=int, default=3, help="timed passes over the steps (default 3)")
    ap.add_argument("--noise", type=float, default=0.5, help="pixel noise, px (default 0.5)")
    ap.add_argument("--outliers", type=float, default=0.15, help="fraction of false matches (default 0.15)")
    ap.add_argument("--flag", choices=sorted(FLAGS), default="ITERATIVE", help="solvePnPRansac's flags")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--data", type=Path, default=DATA, help="the shared data folder")
    args = ap.parse_args()

    r = measure(args.steps, args.repeat, args.noise, args.outliers, args.flag, args.seed, args.data)
    lo, mid, hi = r["rows"]
    print(
        f"solero {solero.__version__}; {platform.machine()}, {os.cpu_count()} cores, load {os.getloadavg()[0]:.2f}; "
        f"KITTI 00 pair 0: {r['points']} stereo points; {r['steps']} GT steps, {lo}-{hi} rows "
        f"(median {mid}), noise {args.noise} px, {100 * args.outliers:.0f} % outliers; "
        f"OpenCV {cv2.__version__} SOLVEPNP_{args.flag}; median of {args.repeat} passes"
    )
    for s in ("solero", "OpenCV"):
        e = r[s]
        print(
            f"{s:7s} {e['s'] * 1e3:7.3f} ms/motion  step error {e['t_mm']:7.3f} mm {e['r_mdeg']:7.3f} mdeg  "
            f"failed {e['failed']}  drift {e['drift']:6.3f} % of {e['length']:.1f} m"
        )
    print(f"solero / OpenCV time: {r['ratio']:.2f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
