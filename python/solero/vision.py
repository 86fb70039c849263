"""Stereo visual motion estimation (VME), the exteroceptive sensor the paper fuses in Sect. 5.

The method follows Jung and Lacroix (the paper's reference [12]) and runs in the Rust core: Harris
interest points spread over the left image; stereo matching by ZNCC along the epipolar row of the
rectified pair (left-right check, sub-pixel parabola); tracking between consecutive frames; RANSAC
over 3-point absolute orientations, then a two-view refinement of the motion and the points on the
stereo reprojection error ``(u_left, u_right, v)`` in both frames, whose normal equations give the
motion's 6x6 covariance.

**Convention.** A motion is ``a_from_b``: the pose of the camera at the later time ``b`` in the
camera frame at the earlier time ``a`` (``cam_prev_from_cam_curr``), so that
``world_from_b = world_from_a @ a_from_b`` and ``p_a = R p_b + t``. Camera frames are vision frames
(x right, y down, z forward). The covariance is over ``(x, y, z, rx, ry, rz)``: the translation in
frame ``a`` and a rotation vector on the left, ``R = exp([r]x) R_hat`` (m², rad²), as
:class:`~solero.Trajectory` covariances are.

**Quality** (the paper's zone C, Fig. 10): with fewer than ``min_tracked3`` (30) points tracked
across three consecutive images an estimate is ``reliable = False`` and its covariance is inflated
by ``unreliable_inflation * min_tracked3 / n``, so that a filter gives it less weight; with too few
points to solve, ``ok = False``, there is no motion and ``reason`` says why.

This module imports neither MuJoCo nor the renderer; OpenCV is imported only to rectify EuRoC pairs.
"""

from __future__ import annotations

import math
import os
import re
from collections.abc import Mapping
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from . import _core
from ._validate import float_array
from .errors import FileFormatError, InputError
from .log import SensorLog
from .trajectory import Trajectory

__all__ = [
    "MotionEstimate",
    "StereoCamera",
    "StereoPoints",
    "StereoVME",
    "VmeParams",
    "VmeRun",
    "estimate_motion",
    "run",
    "stereo_match",
]

_D = _core.VME_DEFAULT_PARAMS


# ------------------------------------------------------------------------------------------ camera
def _matrix_from_pose(row: object, name: str) -> np.ndarray:
    r = float_array(row, name, (7,))
    q = r[3:] / np.linalg.norm(r[3:])
    m = np.eye(4)
    m[:3, :3] = _core.quat_to_rotation_matrix(q[None, :])[0]
    m[:3, 3] = r[:3]
    return m


def _pose_from_matrix(m: np.ndarray) -> np.ndarray:
    q = _core.rotation_matrix_to_quat(np.ascontiguousarray(m[None, :3, :3]))[0]
    return np.concatenate([m[:3, 3], q])


@dataclass(frozen=True)
class StereoCamera:
    """A rectified stereo pair: pinhole intrinsics shared by both images (pixels), the baseline
    (m), the image size, and optionally the left camera's pose in the body frame.

    Attributes:
        fx, fy, cx, cy: focal lengths and principal point, pixels.
        baseline_m: distance between the optical centres, metres.
        width, height: image size, pixels.
        body_from_left: ``(7,)`` ``x y z qw qx qy qz`` of the left camera (vision axes) in the body
            frame, or None when unknown.

    Raises:
        InputError: non-finite or non-positive focal lengths or baseline, a principal point outside
            the image, or a size below 16 pixels.
    """

    fx: float
    fy: float
    cx: float
    cy: float
    baseline_m: float
    width: int
    height: int
    body_from_left: tuple[float, ...] | None = None
    _maps: tuple | None = field(default=None, repr=False, compare=False)

    def __post_init__(self) -> None:
        for name in ("fx", "fy", "baseline_m"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float, np.floating)) or not (math.isfinite(v) and v > 0):
                raise InputError(f"{name}: expected a finite number > 0, got {v!r}")
            object.__setattr__(self, name, float(v))
        for name in ("width", "height"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < 16:
                raise InputError(f"{name}: expected an image size of 16 pixels or more, got {v!r}")
            object.__setattr__(self, name, int(v))
        for name, size in (("cx", self.width), ("cy", self.height)):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float, np.floating)) or not (0 <= v <= size):
                raise InputError(f"{name}: expected a principal point inside the image (0..{size}), got {v!r}")
            object.__setattr__(self, name, float(v))
        if self.body_from_left is not None:
            row = float_array(self.body_from_left, "body_from_left", (7,))
            if np.linalg.norm(row[3:]) < 1e-9:
                raise InputError("body_from_left: expected a non-zero quaternion (qw, qx, qy, qz)")
            object.__setattr__(self, "body_from_left", tuple(row.tolist()))

    # ---------------------------------------------------------------------------------- builders
    @classmethod
    def from_calibration(cls, calibration: object) -> StereoCamera:
        """From the simulator's :class:`~solero.sim.render.StereoCalibration`, or its dict (a sim
        log's ``meta["stereo_camera"]``).

        Raises:
            InputError: a dict without the calibration's keys.
        """
        d = calibration.to_dict() if hasattr(calibration, "to_dict") else calibration
        if not isinstance(d, Mapping):
            raise InputError(f"calibration: expected a StereoCalibration or its dict, got {type(calibration).__name__}")
        keys = ("fx", "fy", "cx", "cy", "baseline_m", "width", "height")
        missing = [k for k in keys if k not in d]
        if missing:
            raise InputError(f"calibration: missing {missing} (expected the keys of a StereoCalibration)")
        return cls(**{k: d[k] for k in keys}, body_from_left=d.get("body_from_left"))

    @classmethod
    def from_kitti(cls, path: str | os.PathLike[str], *, width: int = 1241, height: int = 376) -> StereoCamera:
        """From a KITTI odometry ``calib.txt`` (rows ``P0`` and ``P1`` of the rectified pair).

        Raises:
            FileFormatError: the file lacks ``P0``/``P1`` rows of 12 numbers.
        """
        rows: dict[str, np.ndarray] = {}
        text = Path(path).read_text()
        for line in text.splitlines():
            if ":" in line:
                key, _, rest = line.partition(":")
                try:
                    rows[key.strip()] = np.array([float(v) for v in rest.split()])
                except ValueError:
                    continue
        try:
            p0, p1 = rows["P0"].reshape(3, 4), rows["P1"].reshape(3, 4)
        except (KeyError, ValueError):
            raise FileFormatError(f"{path}: expected KITTI rows 'P0:' and 'P1:' of 12 numbers each") from None
        return cls(p0[0, 0], p0[1, 1], p0[0, 2], p0[1, 2], -p1[0, 3] / p1[0, 0], width, height)

    @classmethod
    def from_euroc(cls, cam0_yaml: str | os.PathLike[str], cam1_yaml: str | os.PathLike[str]) -> StereoCamera:
        """From EuRoC ``cam0/sensor.yaml`` and ``cam1/sensor.yaml`` (pinhole + radial-tangential,
        ``T_BS`` extrinsics): the rectified pair (OpenCV ``stereoRectify`` with zero disparity at
        infinity, ``alpha = 0``) whose :meth:`rectify` maps raw images onto it.

        Raises:
            FileFormatError: a file without the intrinsics, distortion, resolution or ``T_BS``.
        """
        import cv2  # image preparation only: the estimator itself is solero's

        c0, c1 = _read_euroc(cam0_yaml), _read_euroc(cam1_yaml)
        if c0["size"] != c1["size"]:
            raise FileFormatError(f"{cam1_yaml}: resolution {c1['size']} differs from cam0's {c0['size']}")
        size = c0["size"]
        cam1_from_cam0 = np.linalg.inv(c1["T_BS"]) @ c0["T_BS"]
        r1, r2, p1, p2, _q, _roi1, _roi2 = cv2.stereoRectify(
            c0["K"], c0["D"], c1["K"], c1["D"], size, cam1_from_cam0[:3, :3].copy(), cam1_from_cam0[:3, 3:].copy(),
            flags=cv2.CALIB_ZERO_DISPARITY, alpha=0,
        )  # fmt: skip
        maps = (
            cv2.initUndistortRectifyMap(c0["K"], c0["D"], r1, p1, size, cv2.CV_32FC1),
            cv2.initUndistortRectifyMap(c1["K"], c1["D"], r2, p2, size, cv2.CV_32FC1),
        )
        # The rectified left camera is cam0 turned by R1: body_from_rect = T_BS0 @ [R1ᵀ | 0].
        rect = np.eye(4)
        rect[:3, :3] = r1.T
        body_from_left = _pose_from_matrix(c0["T_BS"] @ rect)
        return cls(
            p1[0, 0], p1[1, 1], p1[0, 2], p1[1, 2], -p2[0, 3] / p2[0, 0], size[0], size[1],
            body_from_left=tuple(body_from_left.tolist()), _maps=maps,
        )  # fmt: skip

    def rectify(self, left: np.ndarray, right: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Raw ``(H, W)`` uint8 images to the rectified pair (cameras built by :meth:`from_euroc`).

        Raises:
            InputError: no rectification maps (the camera is already rectified), or bad images.
        """
        if self._maps is None:
            raise InputError("rectify: this camera has no rectification maps (build it with from_euroc)")
        import cv2

        out = []
        for name, img, (mx, my) in (("left", left, self._maps[0]), ("right", right, self._maps[1])):
            img = _image(img, name, self)
            out.append(cv2.remap(img, mx, my, cv2.INTER_LINEAR))
        return out[0], out[1]

    def _args(self) -> tuple:
        return (self.fx, self.fy, self.cx, self.cy, self.baseline_m, self.width, self.height)


_NUMBERS = r"\[([^\]]*)\]"


def _read_euroc(path: str | os.PathLike[str]) -> dict:
    try:
        text = Path(path).read_text()
    except OSError as exc:
        raise InputError(f"{path}: cannot read the EuRoC sensor.yaml ({exc})") from None

    def numbers(key: str, n: int) -> np.ndarray:
        m = re.search(rf"{key}:\s*(?:\n\s*cols:.*\n\s*rows:.*\n\s*data:)?\s*{_NUMBERS}", text)
        if m is None:
            raise FileFormatError(f"{path}: no '{key}' list in the EuRoC sensor.yaml")
        try:
            v = np.array([float(x) for x in m.group(1).replace("\n", " ").split(",")])
        except ValueError:
            raise FileFormatError(f"{path}: '{key}' is not a list of numbers") from None
        if v.size != n:
            raise FileFormatError(f"{path}: expected {n} numbers in '{key}', got {v.size}")
        return v

    fu, fv, cu, cv = numbers("intrinsics", 4)
    w, h = numbers("resolution", 2).astype(int)
    return {
        "K": np.array([[fu, 0, cu], [0, fv, cv], [0, 0, 1.0]]),
        "D": numbers("distortion_coefficients", 4),
        "size": (int(w), int(h)),
        "T_BS": numbers("T_BS", 16).reshape(4, 4),
    }


# -------------------------------------------------------------------------------------- settings
@dataclass(frozen=True)
class VmeParams:
    """Settings of the stereo VME (defaults from the Rust core).

    Attributes:
        harris_k: Harris' k.
        harris_window_radius: half-size of the gradient box, applied twice (a triangle of 2r), px.
        harris_threshold: minimum Harris response ((grey levels / px)⁴ over the window).
        cell_px, per_cell: the grid that spreads interest points: at most ``per_cell`` per cell.
        border: no interest point closer to the border, px.
        patch_radius: half-size of the ZNCC window (stereo and tracking), px.
        max_disparity, min_disparity: stereo search range, px (smaller disparities are dropped).
        stereo_min_zncc, track_min_zncc: minimum correlation of a stereo / temporal match.
        min_patch_std: flatter patches are not matched (grey levels).
        search_radius_px: tracking window around the position predicted by the last motion, px.
        initial_search_radius_px: tracking window without a prediction (first pair, after a failure).
        pixel_sigma: standard deviation of ``u_left``, ``u_right`` and ``v``, px.
        inlier_threshold_sigma: RANSAC inlier threshold, standard deviations of the stereo error model.
        ransac_iterations, ransac_confidence, seed: RANSAC (deterministic for a seed).
        min_points: fewer inliers than this: no motion.
        refine_iterations: Levenberg-Marquardt iterations of the refinement.
        min_tracked3: the paper's zone C threshold on points tracked across three images.
        unreliable_inflation: covariance factor of an unreliable estimate (times ``min_tracked3 / n``).
    """

    harris_k: float = _D["harris_k"]
    harris_window_radius: int = _D["harris_window_radius"]
    harris_threshold: float = _D["harris_threshold"]
    cell_px: int = _D["cell_px"]
    per_cell: int = _D["per_cell"]
    border: int = _D["border"]
    patch_radius: int = _D["patch_radius"]
    max_disparity: int = _D["max_disparity"]
    min_disparity: float = _D["min_disparity"]
    stereo_min_zncc: float = _D["stereo_min_zncc"]
    min_patch_std: float = _D["min_patch_std"]
    search_radius_px: float = _D["search_radius_px"]
    track_min_zncc: float = _D["track_min_zncc"]
    initial_search_radius_px: float = _D["initial_search_radius_px"]
    pixel_sigma: float = _D["pixel_sigma"]
    inlier_threshold_sigma: float = _D["inlier_threshold_sigma"]
    ransac_iterations: int = _D["ransac_iterations"]
    ransac_confidence: float = _D["ransac_confidence"]
    min_points: int = _D["min_points"]
    refine_iterations: int = _D["refine_iterations"]
    seed: int = _D["seed"]
    min_tracked3: int = _D["min_tracked3"]
    unreliable_inflation: float = _D["unreliable_inflation"]

    def to_dict(self) -> dict:
        return asdict(self)


def _params(params: VmeParams | Mapping | None) -> dict | None:
    if params is None:
        return None
    if isinstance(params, VmeParams):
        return params.to_dict()
    if isinstance(params, Mapping):
        return dict(params)
    raise InputError(f"params: expected a solero.vision.VmeParams or a dict, got {type(params).__name__}")


# --------------------------------------------------------------------------------------- results
@dataclass(frozen=True)
class MotionEstimate:
    """One motion ``a_from_b`` = ``cam_prev_from_cam_curr`` between the frames at ``t0`` and ``t1``.

    Attributes:
        ok: a motion was estimated; when False ``rotation``, ``translation`` and ``covariance`` are
            None and ``reason`` says why.
        reliable: enough points tracked across three images (``min_tracked3``); when False the
            covariance is already inflated and ``reason`` says so.
        reason: empty for a good estimate, else what went wrong or what is doubtful.
        rotation: ``(3, 3)`` R of ``p_a = R p_b + t``.
        translation: ``(3,)`` t, metres, in frame a.
        covariance: ``(6, 6)`` over ``(x, y, z, rx, ry, rz)`` in frame a (m², rad²).
        t0, t1: times of frames a and b, seconds.
        n_features: interest points in the current left image.
        n_stereo: of those, with a stereo match.
        n_tracked: matched to the previous frame.
        n_tracked3: inliers tracked across three consecutive images (the paper's zone C count).
        n_inliers: points used in the final estimate.
        rms_px: RMS stereo reprojection residual of the inliers, pixels (NaN when ``ok`` is False).
        variance_factor: residuals against ``pixel_sigma`` (1: as stated; the covariance is scaled
            up by it when above 1; NaN when ``ok`` is False).
        inliers: per input row, for :func:`estimate_motion` (None for :class:`StereoVME`).
    """

    ok: bool
    reliable: bool
    reason: str
    rotation: np.ndarray | None
    translation: np.ndarray | None
    covariance: np.ndarray | None
    t0: float
    t1: float
    n_features: int
    n_stereo: int
    n_tracked: int
    n_tracked3: int
    n_inliers: int
    rms_px: float
    variance_factor: float
    inliers: np.ndarray | None = None

    @classmethod
    def _from_core(cls, d: dict) -> MotionEstimate:
        ok = bool(d["ok"])
        arrays = {}
        for k in ("rotation", "translation", "covariance"):
            a = d[k] if ok else None
            if a is not None:
                a.flags.writeable = False
            arrays[k] = a
        inl = d.get("inliers")
        if inl is not None:
            inl.flags.writeable = False
        return cls(
            ok=ok,
            reliable=bool(d["reliable"]),
            reason=str(d["reason"]),
            **arrays,
            t0=float(d["t0"]),
            t1=float(d["t1"]),
            n_features=int(d["n_features"]),
            n_stereo=int(d["n_stereo"]),
            n_tracked=int(d["n_tracked"]),
            n_tracked3=int(d["n_tracked3"]),
            n_inliers=int(d["n_inliers"]),
            rms_px=float(d["rms_px"]),
            variance_factor=float(d["variance_factor"]),
            inliers=inl,
        )

    @property
    def quaternion_wxyz(self) -> np.ndarray | None:
        """The rotation as a unit quaternion ``(w, x, y, z)``, or None without a motion."""
        if self.rotation is None:
            return None
        return _core.rotation_matrix_to_quat(np.ascontiguousarray(self.rotation[None]))[0]

    @property
    def matrix(self) -> np.ndarray | None:
        """``a_from_b`` as a 4x4 homogeneous matrix, or None without a motion."""
        if self.rotation is None or self.translation is None:
            return None
        m = np.eye(4)
        m[:3, :3], m[:3, 3] = self.rotation, self.translation
        return m


@dataclass(frozen=True)
class StereoPoints:
    """Stereo matches of one pair: ``pixels (N, 2)`` (left u, v), ``obs (N, 3)``
    ``[u_left, u_right, v]``, ``points (N, 3)`` in the left camera frame (m), ``covariances
    (N, 3, 3)`` from the stereo error model (m²), and ``n_features`` (interest points detected)."""

    pixels: np.ndarray
    obs: np.ndarray
    points: np.ndarray
    covariances: np.ndarray
    n_features: int


# ---------------------------------------------------------------------------------------- inputs
def _image(img: object, name: str, camera: StereoCamera | None) -> np.ndarray:
    if not isinstance(img, np.ndarray):
        raise InputError(f"{name}: expected a uint8 numpy image of shape (H, W), got {type(img).__name__}")
    if img.dtype != np.uint8:
        raise InputError(f"{name}: expected a uint8 image (grey levels 0-255), got dtype {img.dtype}")
    if img.ndim != 2:
        raise InputError(f"{name}: expected a grey image of shape (H, W), got shape {img.shape}")
    if camera is not None and img.shape != (camera.height, camera.width):
        raise InputError(
            f"{name}: expected the camera's image shape (H, W) = ({camera.height}, {camera.width}), got {img.shape}"
        )
    # A C-contiguous image goes to Rust as it is (no copy); any other layout is copied once.
    return img if img.flags.c_contiguous else np.ascontiguousarray(img)


def _pair(left: object, right: object, camera: StereoCamera | None) -> tuple[np.ndarray, np.ndarray]:
    left = _image(left, "left", camera)
    right = _image(right, "right", None)
    if right.shape != left.shape:
        raise InputError(f"right: expected the left image's shape {left.shape} (a rectified pair), got {right.shape}")
    return left, right


def _camera(camera: object) -> StereoCamera:
    if not isinstance(camera, StereoCamera):
        raise InputError(f"camera: expected a solero.vision.StereoCamera, got {type(camera).__name__}")
    return camera


# ----------------------------------------------------------------------------------- estimators
class StereoVME:
    """The online stereo VME: feed it rectified pairs in time order.

    Args:
        camera: the rectified pair's :class:`StereoCamera`.
        params: :class:`VmeParams` (or a dict of some of its fields); default settings otherwise.
        threads: 1 (default) or 2: the threads each pair's detection, stereo search and tracking
            use. The estimates are the same bits either way. Two took 3.06 ms per 640x480 pair
            against one's 4.13 ms on an idle 2-core machine, and were slower on a loaded one (the
            second thread not scheduled).

    Raises:
        InputError: a bad camera or settings, or ``threads`` other than 1 or 2.
    """

    def __init__(self, camera: StereoCamera, params: VmeParams | Mapping | None = None, *, threads: int = 1) -> None:
        self.camera = _camera(camera)
        self.params = params if isinstance(params, VmeParams) else VmeParams(**(_params(params) or {}))
        if isinstance(threads, bool) or not isinstance(threads, (int, np.integer)) or threads not in (1, 2):
            raise InputError(f"threads: expected 1 or 2, got {threads!r}")
        self._core = _core.StereoVME(*self.camera._args(), self.params.to_dict(), int(threads))

    @property
    def threads(self) -> int:
        """The threads each pair's stages use."""
        return int(self._core.threads)

    def process(self, t: float, left: np.ndarray, right: np.ndarray) -> MotionEstimate:
        """The motion from the previous pair to this one.

        Args:
            t: time of the pair, seconds, after the previous pair's.
            left, right: rectified ``(H, W)`` uint8 images of the camera's size (read in place).

        Returns:
            The :class:`MotionEstimate` ``cam_prev_from_cam_curr``; for the first pair ``ok`` is
            False (no previous frame).

        Raises:
            InputError: not numpy uint8 ``(H, W)`` images, a size that is not the camera's or differs
                between left and right, a non-finite time or one not after the previous pair's.
        """
        if isinstance(t, bool) or not isinstance(t, (int, float, np.floating, np.integer)) or not math.isfinite(t):
            raise InputError(f"t: expected a finite time in seconds, got {t!r}")
        left, right = _pair(left, right, self.camera)
        return MotionEstimate._from_core(self._core.process(float(t), left, right))

    def reset(self) -> None:
        """Forget the previous frame (the next pair starts afresh)."""
        self._core.reset()


def estimate_motion(
    obs_a: object, obs_b: object, camera: StereoCamera, params: VmeParams | Mapping | None = None
) -> MotionEstimate:
    """The motion stage alone: ``a_from_b`` from stereo observations of the same points.

    Args:
        obs_a, obs_b: ``(N, 3)`` rows ``[u_left, u_right, v]`` (pixels) of the same N points at
            times a and b (row i is the same point in both); outlying rows are rejected by RANSAC.
        camera: the rectified pair.
        params: settings (only the motion ones matter: ``pixel_sigma``, ``inlier_threshold_sigma``,
            ``ransac_*``, ``min_points``, ``refine_iterations``, ``seed``, ``min_tracked3``,
            ``unreliable_inflation``, ``min_disparity``).

    Returns:
        A :class:`MotionEstimate` with ``inliers`` per row; ``reliable`` is judged on the number of
        inliers against ``min_tracked3`` (there is no third image here); ``t0 = t1 = 0``.

    Raises:
        InputError: arrays that are not finite ``(N, 3)`` or differ in length, bad settings.
    """
    cam = _camera(camera)
    a = float_array(obs_a, "obs_a", (None, 3))
    b = float_array(obs_b, "obs_b", (None, 3))
    if len(a) != len(b):
        raise InputError(f"obs_b: expected {len(a)} rows (one per row of obs_a), got {len(b)}")
    return MotionEstimate._from_core(_core.estimate_motion(a, b, *cam._args(), _params(params)))


def stereo_match(
    left: np.ndarray, right: np.ndarray, camera: StereoCamera, params: VmeParams | Mapping | None = None
) -> StereoPoints:
    """Interest points of the left image, their stereo matches and triangulated points.

    Raises:
        InputError: bad images (see :meth:`StereoVME.process`) or settings.
    """
    cam = _camera(camera)
    left, right = _pair(left, right, cam)
    d = _core.stereo_match(left, right, cam.fx, cam.fy, cam.cx, cam.cy, cam.baseline_m, _params(params))
    return StereoPoints(d["pixels"], d["obs"], d["points"], d["covariances"], int(d["n_features"]))


# ------------------------------------------------------------------------------------ batch run
@dataclass(frozen=True)
class VmeRun:
    """A VME run over a log: the chained ``trajectory`` (of the body, or of the left camera) at the
    stereo timestamps, and one :class:`MotionEstimate` per pair (the first has ``ok = False``).
    ``held`` lists the indices of the pairs without a motion, where the chain repeated the last
    motion (constant velocity)."""

    trajectory: Trajectory
    estimates: list[MotionEstimate]
    held: list[int]


def run(
    log: SensorLog,
    *,
    camera: StereoCamera | None = None,
    params: VmeParams | Mapping | None = None,
    frame: str = "body",
    initial_pose: object | None = None,
    threads: int = 1,
) -> VmeRun:
    """The stereo VME over a log's ``stereo`` stream (``left``, ``right`` ``(N, H, W)`` uint8).

    Args:
        log: a :class:`~solero.SensorLog` with a ``stereo`` stream.
        camera: the pair (default: ``log.meta["stereo_camera"]``).
        params: VME settings.
        frame: ``"body"`` (poses ``world_from_body``, which needs ``camera.body_from_left``) or
            ``"camera"`` (``world_from_left_camera``).
        initial_pose: ``(7,)`` pose of that frame's origin at the first pair, world frame (default:
            ``log.meta["initial_pose"]`` carried to the camera by ``body_from_left``, else the
            origin).
        threads: 1 or 2 (see :class:`StereoVME`).

    Returns:
        A :class:`VmeRun`: poses chained as ``world_from_k = world_from_{k-1} @ a_from_b``.

    Raises:
        InputError: no stereo stream, an unknown frame, no camera, or bad images.
    """
    if not isinstance(log, SensorLog):
        raise InputError(f"log: expected a solero.SensorLog, got {type(log).__name__}")
    if "stereo" not in log:
        raise InputError(f"log: the VME needs a 'stereo' stream; the log has {list(log.streams)}")
    if frame not in ("body", "camera"):
        raise InputError(f"frame: expected 'body' or 'camera', got {frame!r}")
    if camera is None:
        cal = log.meta.get("stereo_camera")
        if cal is None:
            raise InputError("camera: the log's meta has no 'stereo_camera'; pass camera=StereoCamera(...)")
        camera = StereoCamera.from_calibration(cal)
    cam = _camera(camera)
    if cam.body_from_left is None and frame == "body":
        raise InputError("camera: body_from_left is unknown, so the body frame cannot be tracked; use frame='camera'")
    body_from_cam = _matrix_from_pose(cam.body_from_left, "body_from_left") if cam.body_from_left else np.eye(4)
    if initial_pose is None:
        pose0 = log.meta.get("initial_pose")
        start = _matrix_from_pose(pose0, "initial_pose") if pose0 is not None else np.eye(4)
        if frame == "camera":
            start = start @ body_from_cam
    else:
        start = _matrix_from_pose(initial_pose, "initial_pose")
    world_from_cam = start if frame == "camera" else start @ body_from_cam
    stereo = log.stereo
    vme = StereoVME(cam, params, threads=threads)
    estimates = [vme.process(float(stereo.t[k]), stereo.left[k], stereo.right[k]) for k in range(stereo.n)]
    traj, held = _chain(stereo.t, estimates, world_from_cam, body_from_cam, frame, f"stereo VME ({frame})")
    return VmeRun(traj, estimates, held)


def _chain(
    t: np.ndarray, estimates: list, world_from_cam: np.ndarray, body_from_cam: np.ndarray, frame: str, name: str
) -> tuple[Trajectory, list[int]]:
    """Chains the motions of ``estimates`` (objects with ``ok`` and ``matrix``, one per frame) from
    ``world_from_cam`` at the first frame; where a frame has no motion the last one is held (those
    frames are returned). The trajectory is of the ``frame`` (``"body"`` or ``"camera"``)."""
    cam_from_body = np.linalg.inv(body_from_cam)
    mats, held, last = [], [], np.eye(4)
    for k, e in enumerate(estimates):
        if k > 0:
            if e.ok:
                last = e.matrix
            else:
                held.append(k)
            world_from_cam = world_from_cam @ last
        mats.append(world_from_cam @ cam_from_body if frame == "body" else world_from_cam)
    return Trajectory.from_matrices(t, np.array(mats), name=name), held
