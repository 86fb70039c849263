"""Trajectories: timestamped poses with optional covariances, and the file formats of the field.

A :class:`Trajectory` holds ``N`` poses ``world_from_body`` as rows ``x y z qw qx qy qz`` (metres,
unit quaternion in MuJoCo's ``(w, x, y, z)`` order) at strictly increasing timestamps (seconds), and
optionally a ``(N, 6, 6)`` covariance over ``(x, y, z, rx, ry, rz)``: position in the world frame and
a small rotation vector applied on the left, ``R = exp([r]x) R_hat`` (world frame), in m² and rad².

Readers and writers: TUM RGB-D (``t x y z qx qy qz qw``), KITTI odometry (12 numbers per line, a 3x4
row-major ``[R | t]``, with an optional times file), EuRoC ground-truth CSV (nanosecond timestamps,
``p``, ``q_wxyz``). Files are written atomically.
"""

from __future__ import annotations

import io
import os
from pathlib import Path

import numpy as np

from . import _core
from ._io import atomic_write, open_regular
from ._validate import float_array, timestamps
from .errors import FileFormatError, InputError

__all__ = ["Trajectory"]

PathLike = str | os.PathLike[str]


def _read_rows(path: PathLike, ncols: int, fmt: str, delimiter: str | None = None) -> np.ndarray:
    """Numeric rows of a text file, skipping blank lines and ``#`` comments."""
    p = Path(path)
    rows = []
    with io.TextIOWrapper(open_regular(p, f"a text file ({fmt})"), encoding="utf-8", errors="replace") as fh:
        for lineno, line in enumerate(fh, start=1):
            text = line.strip()
            if not text or text.startswith("#") or text.startswith("%"):
                continue
            fields = text.split(delimiter) if delimiter else text.replace(",", " ").split()
            if len(fields) != ncols:
                raise FileFormatError(f"{p}: line {lineno}: expected {ncols} numbers ({fmt}), got {len(fields)}")
            try:
                rows.append([float(f) for f in fields])
            except ValueError:
                raise FileFormatError(
                    f"{p}: line {lineno}: expected {ncols} numbers ({fmt}), got {text[:80]!r}"
                ) from None
    if not rows:
        raise FileFormatError(f"{p}: no data rows ({fmt} expected)")
    arr = np.asarray(rows, dtype=np.float64)
    if not np.all(np.isfinite(arr)):
        raise FileFormatError(f"{p}: contains NaN or infinite values")
    return arr


#: Relative tolerance of the covariance checks: asymmetry and negative eigenvalues up to this fraction
#: of a matrix's largest entry are rounding (an EIF's inverted information matrix has some).
_COV_RTOL = 1e-9


def _covariances(value: object, n: int) -> np.ndarray:
    """``value`` as ``(n, 6, 6)`` read-only covariances, each symmetric positive semi-definite.

    Raises:
        InputError: wrong shape, NaN/infinity, an asymmetric or indefinite matrix (named by index).
    """
    cov = float_array(value, "covariance", (n, 6, 6), copy=True)
    scale = np.max(np.abs(cov), axis=(1, 2), initial=0.0)  # per matrix: one large matrix hides no small one
    asym = np.max(np.abs(cov - np.swapaxes(cov, 1, 2)), axis=(1, 2), initial=0.0)
    bad = np.flatnonzero(asym > _COV_RTOL * scale)
    if bad.size:
        i = int(bad[0])
        raise InputError(
            f"covariance: expected symmetric 6x6 matrices, covariance[{i}] has max |C - C^T| = {asym[i]:.3g} "
            f"(largest entry {scale[i]:.3g})"
        )
    lowest = np.linalg.eigvalsh(cov)[:, 0]
    bad = np.flatnonzero(lowest < -_COV_RTOL * scale)
    if bad.size:
        i = int(bad[0])
        raise InputError(
            f"covariance: expected positive semi-definite matrices, covariance[{i}] has the eigenvalue "
            f"{lowest[i]:.3g} (largest entry {scale[i]:.3g})"
        )
    cov.flags.writeable = False
    return cov


class Trajectory:
    """Timestamped poses ``world_from_body``, optionally with covariances.

    Args:
        t: timestamps ``(N,)``, seconds, strictly increasing.
        poses: ``(N, 7)`` rows ``x y z qw qx qy qz`` (m; quaternions are normalised, zero ones refused).
        covariance: optional ``(N, 6, 6)`` over ``(x, y, z, rx, ry, rz)`` (see the module docstring):
            finite, symmetric and positive semi-definite, each within ``1e-9`` of its own largest
            entry (so rounding passes and an indefinite matrix does not).
        name: a label for reports and plots.

    Raises:
        InputError: wrong shapes, NaN/infinity, non-increasing timestamps, zero quaternions, or a
            covariance that is not symmetric positive semi-definite (the message names the matrix).
    """

    __slots__ = ("_cov", "_poses", "_t", "name")

    def __init__(self, t: object, poses: object, covariance: object | None = None, *, name: str = "") -> None:
        tt = timestamps(t, "t", min_len=1, copy=True)
        pp = float_array(poses, "poses", (len(tt), 7), copy=True)
        norms = np.linalg.norm(pp[:, 3:], axis=1)
        if np.any(norms < 1e-9):
            i = int(np.argmax(norms < 1e-9))
            raise InputError(f"poses: expected non-zero quaternions (qw, qx, qy, qz), row {i} has norm {norms[i]:.3g}")
        # Renormalise only what is not unit already, so that a file round trip is bit-exact.
        off = np.abs(norms - 1.0) > 1e-14
        pp[off, 3:] /= norms[off, None]
        cov = None if covariance is None else _covariances(covariance, len(tt))
        tt.flags.writeable = False
        pp.flags.writeable = False
        self._t, self._poses, self._cov = tt, pp, cov
        self.name = str(name)

    # ----------------------------------------------------------------------------------------- views
    @property
    def t(self) -> np.ndarray:
        """Timestamps ``(N,)``, seconds (read-only)."""
        return self._t

    @property
    def poses(self) -> np.ndarray:
        """Poses ``(N, 7)``: ``x y z qw qx qy qz`` (read-only)."""
        return self._poses

    @property
    def covariance(self) -> np.ndarray | None:
        """Covariances ``(N, 6, 6)`` over ``(x, y, z, rx, ry, rz)``, or None."""
        return self._cov

    @property
    def positions(self) -> np.ndarray:
        """Positions ``(N, 3)`` in the world frame, metres."""
        return self._poses[:, :3]

    @property
    def quaternions(self) -> np.ndarray:
        """Attitudes ``(N, 4)`` as unit quaternions ``(w, x, y, z)``."""
        return self._poses[:, 3:]

    def rotation_matrices(self) -> np.ndarray:
        """Attitudes ``(N, 3, 3)`` as rotation matrices ``world_from_body``."""
        return _core.quat_to_rotation_matrix(self.quaternions)

    def euler(self) -> np.ndarray:
        """Attitudes ``(N, 3)`` as roll, pitch, yaw (Z-Y-X convention), radians."""
        return _core.euler_zyx_from_quat(self.quaternions)

    def matrices(self) -> np.ndarray:
        """Poses ``(N, 4, 4)`` as homogeneous transforms ``world_from_body``."""
        out = np.zeros((len(self), 4, 4))
        out[:, :3, :3] = self.rotation_matrices()
        out[:, :3, 3] = self.positions
        out[:, 3, 3] = 1.0
        return out

    def distances(self) -> np.ndarray:
        """Accumulated path length ``(N,)`` at every pose, metres (0 at the first)."""
        steps = np.linalg.norm(np.diff(self.positions, axis=0), axis=1)
        return np.concatenate([[0.0], np.cumsum(steps)])

    @property
    def path_length(self) -> float:
        """Total path length, metres."""
        return float(self.distances()[-1])

    @property
    def duration(self) -> float:
        """Time from the first to the last pose, seconds."""
        return float(self._t[-1] - self._t[0])

    def __len__(self) -> int:
        return len(self._t)

    def __getitem__(self, index: slice | np.ndarray | list[int]) -> Trajectory:
        """A sub-trajectory (a slice, integer indices in increasing order, or a boolean mask)."""
        if isinstance(index, (int, np.integer)):
            raise InputError("index: a Trajectory is indexed by a slice or an index array; use .poses[i] for one pose")
        cov = None if self._cov is None else self._cov[index]
        return Trajectory(self._t[index], self._poses[index], cov, name=self.name)

    def __repr__(self) -> str:
        name = f" {self.name!r}" if self.name else ""
        span = f"{self._t[0]:.3f}..{self._t[-1]:.3f} s" if len(self) else "empty"
        cov = ", with covariance" if self._cov is not None else ""
        return f"<Trajectory{name}: {len(self)} poses, {span}, {self.path_length:.3f} m{cov}>"

    def interpolate(self, times: object) -> Trajectory:
        """Poses at ``times`` (s, strictly increasing, within the trajectory's span): positions linearly,
        attitudes by slerp. Covariances are not interpolated (the result has none)."""
        q = timestamps(times, "times", min_len=1)
        return Trajectory(q, _core.interpolate_poses(self._t, self._poses, q), name=self.name)

    @classmethod
    def from_matrices(cls, t: object, matrices: object, *, name: str = "") -> Trajectory:
        """From ``(N, 4, 4)`` (or ``(N, 3, 4)``) transforms ``world_from_body``.

        Raises:
            InputError: a rotation block that is not a rotation (within 1e-4).
        """
        m = np.asarray(matrices)
        if m.ndim != 3 or m.shape[1:] not in ((4, 4), (3, 4)):
            raise InputError(f"matrices: expected shape (N, 4, 4) or (N, 3, 4), got {m.shape}")
        m = float_array(m, "matrices", (None, m.shape[1], 4))
        q = _core.rotation_matrix_to_quat(np.ascontiguousarray(m[:, :3, :3]))
        return cls(t, np.hstack([m[:, :3, 3], q]), name=name)

    # ------------------------------------------------------------------------------------ formats
    @classmethod
    def from_tum(cls, path: PathLike, *, name: str | None = None, duplicates: str = "error") -> Trajectory:
        """Read a TUM RGB-D trajectory: lines ``t x y z qx qy qz qw`` (``#`` comments allowed).

        Args:
            duplicates: what to do with poses sharing a timestamp (some SLAM outputs have them):
                ``"error"`` (refuse, saying where), ``"first"`` or ``"last"`` (keep one per timestamp).

        Raises:
            FileNotFoundError: no such file.
            FileFormatError: not a regular file (a directory, FIFO or device), a line without 8 numbers,
                NaN, no data, or non-increasing timestamps.
        """
        rows = _read_rows(path, 8, "TUM: t x y z qx qy qz qw")
        poses = np.hstack([rows[:, 1:4], rows[:, 7:8], rows[:, 4:7]])
        return cls._from_file(path, rows[:, 0], poses, name, duplicates)

    def to_tum(self, path: PathLike) -> None:
        """Write as TUM RGB-D (``t x y z qx qy qz qw``), atomically, with round-trip precision."""
        p = self._poses
        rows = np.hstack([self._t[:, None], p[:, :3], p[:, 4:7], p[:, 3:4]])
        with atomic_write(path) as fh:
            fh.write("# timestamp tx ty tz qx qy qz qw\n")
            np.savetxt(fh, rows, fmt="%.17g")

    @classmethod
    def from_kitti(
        cls, path: PathLike, times: PathLike | object | None = None, *, name: str | None = None
    ) -> Trajectory:
        """Read a KITTI odometry pose file: 12 numbers per line, the 3x4 row-major ``[R | t]``.

        Args:
            times: a KITTI ``times.txt`` path or an ``(N,)`` array of seconds; None numbers the poses
                ``0, 1, 2, ...`` (KITTI files carry no time; evaluation then pairs poses by index).

        Raises:
            FileFormatError: not a regular file, a line without 12 numbers, a rotation block that is not
                a rotation, or a times file whose length differs from the pose count.
        """
        rows = _read_rows(path, 12, "KITTI: r11 r12 r13 tx r21 r22 r23 ty r31 r32 r33 tz")
        m = rows.reshape(-1, 3, 4)
        if times is None:
            t = np.arange(len(m), dtype=np.float64)
        elif isinstance(times, (str, os.PathLike)):
            t = _read_rows(times, 1, "KITTI times: one timestamp per line")[:, 0]
        else:
            t = float_array(times, "times", (None,))
        if len(t) != len(m):
            raise FileFormatError(f"{path}: {len(m)} poses but {len(t)} timestamps")
        try:
            q = _core.rotation_matrix_to_quat(np.ascontiguousarray(m[:, :3, :3]))
        except InputError as exc:
            raise FileFormatError(f"{path}: {exc}") from None
        return cls._from_file(path, t, np.hstack([m[:, :, 3], q]), name)

    def to_kitti(self, path: PathLike) -> None:
        """Write as a KITTI pose file (3x4 row-major per line, no timestamps), atomically."""
        m = self.matrices()[:, :3, :].reshape(-1, 12)
        with atomic_write(path) as fh:
            np.savetxt(fh, m, fmt="%.17g")

    @classmethod
    def from_euroc(cls, path: PathLike, *, name: str | None = None, duplicates: str = "error") -> Trajectory:
        """Read a EuRoC ground-truth CSV (``state_groundtruth_estimate0/data.csv`` layout): timestamp
        in ns, ``p_RS_R`` xyz, ``q_RS`` wxyz, then optional velocity and biases (ignored).
        ``duplicates`` as for :meth:`from_tum`.

        Raises:
            FileNotFoundError: no such file.
            FileFormatError: not a regular file, fewer than 8 columns, non-numeric fields, or
                non-increasing timestamps.
        """
        p = Path(path)
        try:
            with open_regular(p, "a EuRoC CSV file") as fh:
                raw = np.loadtxt(fh, delimiter=",", comments="#", ndmin=2)
        except FileFormatError:
            raise
        except ValueError as exc:
            raise FileFormatError(f"{p}: not a EuRoC CSV ({exc})") from None
        if raw.shape[0] == 0 or raw.shape[1] < 8:
            raise FileFormatError(
                f"{p}: expected at least 8 comma-separated columns (t_ns, p xyz, q wxyz), got {raw.shape[1] if raw.ndim == 2 else 0}"
            )
        t = raw[:, 0] / 1e9
        return cls._from_file(path, t, raw[:, 1:8], name, duplicates)

    @classmethod
    def _from_file(
        cls, path: PathLike, t: np.ndarray, poses: np.ndarray, name: str | None, duplicates: str = "error"
    ) -> Trajectory:
        if duplicates not in ("error", "first", "last"):
            raise InputError(f"duplicates: expected 'error', 'first' or 'last', got {duplicates!r}")
        same = np.diff(t) == 0
        if np.any(same):
            if duplicates == "error":
                i = int(np.argmax(same)) + 1
                raise FileFormatError(
                    f"{path}: {int(same.sum())} pose(s) repeat the timestamp before them (first: pose {i}, "
                    f"t = {float(t[i])!r}); pass duplicates='first' or 'last' to keep one pose per timestamp"
                )
            keep = np.ones(len(t), dtype=bool)
            if duplicates == "first":
                keep[1:] = ~same
            else:
                keep[:-1] = ~same
            t, poses = t[keep], poses[keep]
        try:
            return cls(t, poses, name=Path(path).stem if name is None else name)
        except InputError as exc:
            raise FileFormatError(f"{path}: {exc}") from None
