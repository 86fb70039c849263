"""An OpenCV stereo visual odometry, the reference the stereo VME (``solero.vision``) is measured
against on the same frames.

The pipeline is the textbook one: ORB features in both rectified images; stereo matches by
cross-checked Hamming matching restricted to the epipolar row (|v_left - v_right| <= 1 px, positive
disparity); triangulation; between frames, the previous frame's 3D points are matched to the
current left ORB features and the motion comes from ``cv2.solvePnPRansac`` followed by
``cv2.solvePnPRefineLM`` on the inliers. Its motion follows solero's convention
(``a_from_b`` = ``cam_prev_from_cam_curr``).
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from ..errors import InputError
from ..log import SensorLog
from ..vision import StereoCamera, _chain, _matrix_from_pose, _pair

__all__ = ["OpenCVEstimate", "OpenCVStereoVO", "run"]


@dataclass(frozen=True)
class OpenCVEstimate:
    """One motion of the reference: ``matrix`` (4x4 ``a_from_b``) or None, and the counts."""

    ok: bool
    matrix: np.ndarray | None
    n_features: int
    n_stereo: int
    n_tracked: int
    n_inliers: int


class OpenCVStereoVO:
    """ORB + row-constrained stereo matching + PnP RANSAC, one rectified pair at a time.

    Args:
        camera: the rectified pair.
        n_features: ORB features per image.
        max_disparity: largest accepted disparity, px.
        reprojection_error_px: RANSAC threshold of ``solvePnPRansac``, px.
    """

    def __init__(
        self,
        camera: StereoCamera,
        *,
        n_features: int = 1500,
        max_disparity: float = 160.0,
        reprojection_error_px: float = 1.5,
        seed: int = 0,
    ) -> None:
        if not isinstance(camera, StereoCamera):
            raise InputError(f"camera: expected a solero.vision.StereoCamera, got {type(camera).__name__}")
        self.camera = camera
        self.orb = cv2.ORB_create(n_features)
        self.matcher = cv2.BFMatcher(cv2.NORM_HAMMING, crossCheck=True)
        self.max_disparity = float(max_disparity)
        self.reprojection_error_px = float(reprojection_error_px)
        self.k = np.array([[camera.fx, 0, camera.cx], [0, camera.fy, camera.cy], [0, 0, 1.0]])
        self.seed = seed
        self._prev: tuple[np.ndarray, np.ndarray] | None = None

    def _stereo(self, left: np.ndarray, right: np.ndarray):
        kl, dl = self.orb.detectAndCompute(left, None)
        kr, dr = self.orb.detectAndCompute(right, None)
        n = len(kl)
        if dl is None or dr is None:
            return n, np.zeros((0, 3)), np.zeros((0, 32), np.uint8), kl, dl
        matches = self.matcher.match(dl, dr)
        pl = np.array([kl[m.queryIdx].pt for m in matches]).reshape(-1, 2)
        pr = np.array([kr[m.trainIdx].pt for m in matches]).reshape(-1, 2)
        disp = pl[:, 0] - pr[:, 0]
        ok = (np.abs(pl[:, 1] - pr[:, 1]) <= 1.0) & (disp > 1.0) & (disp < self.max_disparity)
        c = self.camera
        z = c.fx * c.baseline_m / disp[ok]
        pts = np.c_[(pl[ok, 0] - c.cx) * z / c.fx, (pl[ok, 1] - c.cy) * z / c.fy, z]
        desc = dl[[m.queryIdx for m, g in zip(matches, ok, strict=True) if g]]
        return n, pts, desc, kl, dl

    def process(self, t: float, left: np.ndarray, right: np.ndarray) -> OpenCVEstimate:
        """The motion ``cam_prev_from_cam_curr`` from the previous pair to this one."""
        left, right = _pair(left, right, self.camera)
        n, pts, desc, kl, dl = self._stereo(left, right)
        prev, self._prev = self._prev, (pts, desc)
        if prev is None or dl is None or len(prev[0]) < 6:
            return OpenCVEstimate(False, None, n, len(pts), 0, 0)
        matches = self.matcher.match(prev[1], dl)
        if len(matches) < 6:
            return OpenCVEstimate(False, None, n, len(pts), len(matches), 0)
        obj = np.array([prev[0][m.queryIdx] for m in matches], np.float64)
        img = np.array([kl[m.trainIdx].pt for m in matches], np.float64)
        cv2.setRNGSeed(self.seed)
        ok, rvec, tvec, inl = cv2.solvePnPRansac(
            obj, img, self.k, None, iterationsCount=300, reprojectionError=self.reprojection_error_px,
            confidence=0.999, flags=cv2.SOLVEPNP_EPNP,
        )  # fmt: skip
        if not ok or inl is None or len(inl) < 6:
            return OpenCVEstimate(False, None, n, len(pts), len(matches), 0 if inl is None else len(inl))
        idx = inl[:, 0]
        rvec, tvec = cv2.solvePnPRefineLM(obj[idx], img[idx], self.k, None, rvec, tvec)
        r, _ = cv2.Rodrigues(rvec)
        curr_from_prev = np.eye(4)
        curr_from_prev[:3, :3], curr_from_prev[:3, 3] = r, tvec[:, 0]
        return OpenCVEstimate(True, np.linalg.inv(curr_from_prev), n, len(pts), len(matches), len(idx))


def run(log: SensorLog, *, camera: StereoCamera | None = None, frame: str = "body", **kwargs: object):
    """The reference over a log's ``stereo`` stream, chained as ``solero.vision.run`` chains its
    motions (same start, same frames). Returns ``(trajectory, estimates)``."""
    if "stereo" not in log:
        raise InputError(f"log: the reference needs a 'stereo' stream; the log has {list(log.streams)}")
    cam = camera if camera is not None else StereoCamera.from_calibration(log.meta["stereo_camera"])
    body_from_cam = _matrix_from_pose(cam.body_from_left, "body_from_left") if cam.body_from_left else np.eye(4)
    pose0 = log.meta.get("initial_pose")
    start = _matrix_from_pose(pose0, "initial_pose") if pose0 is not None else np.eye(4)
    world_from_cam = start @ body_from_cam
    vo = OpenCVStereoVO(cam, **kwargs)  # type: ignore[arg-type]
    s = log.stereo
    estimates = [vo.process(float(s.t[k]), s.left[k], s.right[k]) for k in range(s.n)]
    traj, _ = _chain(s.t, estimates, world_from_cam, body_from_cam, frame, f"OpenCV ORB+PnP ({frame})")
    return traj, estimates
