"""Argument checks shared by the Python API: every public function validates before Rust sees data.

Each helper converts what can be converted without loss of meaning (lists, other float dtypes,
non-contiguous views) and refuses the rest with an :class:`~solero.errors.InputError` that names the
argument and what was expected.
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np

from .errors import InputError

__all__ = ["float_array", "output_dir", "timestamps"]


def _shape_text(shape: Sequence[int | None]) -> str:
    names = iter("NMK")
    dims = [str(d) if d is not None else next(names) for d in shape]
    return "(" + ", ".join(dims) + ("," if len(dims) == 1 else "") + ")"


def float_array(
    value: object,
    name: str,
    shape: Sequence[int | None],
    *,
    finite: bool = True,
    min_rows: int = 0,
    copy: bool = False,
) -> np.ndarray:
    """``value`` as a C-contiguous float64 array of ``shape`` (``None`` = any length).

    With ``copy`` the result never shares memory with ``value`` (for objects that keep it).

    Raises:
        InputError: wrong type or dtype (complex, object, strings, booleans), wrong shape, fewer than
            ``min_rows`` rows, or NaN/infinity when ``finite``.
    """
    expected = f"a float array of shape {_shape_text(shape)}"
    if isinstance(value, (str, bytes)) or value is None:
        raise InputError(f"{name}: expected {expected}, got {type(value).__name__}")
    try:
        arr = np.asarray(value)
    except (TypeError, ValueError) as exc:
        raise InputError(f"{name}: expected {expected}, got {type(value).__name__} ({exc})") from None
    if arr.dtype.kind not in "fiu":
        raise InputError(f"{name}: expected {expected}, got an array of dtype {arr.dtype}")
    if arr.ndim != len(shape) or any(e is not None and a != e for a, e in zip(arr.shape, shape, strict=True)):
        raise InputError(f"{name}: expected {expected}, got shape {arr.shape}")
    if arr.shape and arr.shape[0] < min_rows:
        raise InputError(f"{name}: expected at least {min_rows} rows, got {arr.shape[0]}")
    arr = np.array(arr, dtype=np.float64, order="C", copy=True) if copy else np.ascontiguousarray(arr, dtype=np.float64)
    if finite and not np.all(np.isfinite(arr)):
        bad = np.argwhere(~np.isfinite(arr))[0]
        raise InputError(f"{name}: expected finite values, found {arr[tuple(bad)]} at index {tuple(bad.tolist())}")
    return arr


def body_from_imu(meta: object) -> np.ndarray | None:
    """A log's IMU mounting, ``meta["body_from_imu"]``: ``(7,)`` ``x y z qw qx qy qz`` (the IMU's
    position relative to O and its rotation, body frame), or None where the meta has none.

    Raises:
        InputError: not 7 finite numbers, or a quaternion that is not a unit one.
    """
    if not isinstance(meta, Mapping) or "body_from_imu" not in meta:
        return None
    pose = float_array(meta["body_from_imu"], "log.meta['body_from_imu']", (7,))
    norm = float(np.linalg.norm(pose[3:]))
    if abs(norm - 1.0) > 1e-6:
        raise InputError(
            f"log.meta['body_from_imu']: expected x y z qw qx qy qz with a unit quaternion, got norm {norm:.6g}"
        )
    return pose


def timestamps(value: object, name: str, *, min_len: int = 0, copy: bool = False) -> np.ndarray:
    """``value`` as finite, strictly increasing float64 seconds ``(N,)``.

    Raises:
        InputError: not a 1-D numeric array, NaN/infinity, or a timestamp not after the one before it
            (duplicates included).
    """
    t = float_array(value, name, (None,), min_rows=min_len, copy=copy)
    if t.size > 1:
        steps = np.diff(t)
        if np.any(steps <= 0):
            i = int(np.argmax(steps <= 0)) + 1
            raise InputError(
                f"{name}: expected strictly increasing timestamps (s), but {name}[{i}] = {float(t[i])!r} "
                f"does not follow {name}[{i - 1}] = {float(t[i - 1])!r}"
            )
    return t


def output_dir(value: str | os.PathLike[str], name: str, *, create: bool = True) -> Path:
    """``value`` as a folder to write into, created (with its parents) when ``create``.

    Without ``create`` only what can be told without touching the disk is checked: that neither the
    path nor any existing ancestor of it is something other than a folder.

    Raises:
        InputError: the path, or one of its parents, is an existing file (or anything but a folder),
            or the folder cannot be created (permissions, a read-only file system).
    """
    if not isinstance(value, (str, os.PathLike)):
        raise InputError(f"{name}: expected a folder path, got {type(value).__name__}")
    if os.fspath(value) == "":
        raise InputError(f"{name}: expected a folder, got an empty path")
    out = Path(value)
    if out.exists() and not out.is_dir():
        raise InputError(f"{name}: {out} exists and is not a folder; expected a folder to write into")
    blocker = next((p for p in out.parents if p.exists() and not p.is_dir()), None)
    if blocker is not None:
        raise InputError(f"{name}: {out} cannot be a folder: {blocker} exists and is not a folder")
    if create:
        try:
            out.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise InputError(f"{name}: cannot create the folder {out} ({exc.strerror or exc})") from None
    return out
